"""Where a body substep's time goes: the default body with one part of its solver
removed at a time (an empty replacement), microseconds per substep.

    python studies/device/bench_body_parts.py [--precision f32] [--solver shape|xpbd] [--windows 8] [--seconds 1]

The parts: the per-spring velocity damping, the actuators' work, the soft springs'
Jacobi projection (or ``--solver xpbd``'s sweeps, and their primal restart alone), the
rings' shape matching (``--solver shape``), the fibers' mirrored sweeps (with xpbd, in
its sweeps), the ground contact (the nodes', the rings' arcs). Then ways of doing the
same: the ring bending rest lengths by the local rule against the circle, the circle's
arcs summed from the activations (not read from ``seg_f``), the arcs' contact taking
every node's angle (not only the crossing arcs'), the xpbd sweep's lone springs moved as
its pairs are (``_move_item``, reading the positions again), and the xpbd steps and the
damping dividing where they multiply by a reciprocal. A part's cost is the full
substep's time less the time without it (the bodies without a part do not move right;
only their time is of interest).
"""

import argparse



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--solver", choices=["jacobi", "shape", "xpbd"], default="jacobi")
    ap.add_argument("--windows", type=int, default=8, help="timings of each part, taken in turn")
    ap.add_argument("--seconds", type=float, default=1.0, help="each part's timing in all, s")
    a = ap.parse_args()

    from wormfield import runtime

    runtime.init("cpu", a.precision)
    import taichi as ti

    from wormfield.experiments.perf import rates
    from wormfield.mechanics import terrain
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build, placed
    from wormfield.mechanics.params import SOLVER_PASSES, SOLVER_SUBSTEP, BodyParams

    @ti.data_oriented
    class NoDamping(Body):
        @ti.func
        def damp_spring(self, b, c, keep):
            pass

    @ti.data_oriented
    class NoWork(Body):
        @ti.func
        def spring_work(self, b, c, before, rest):
            return ti.cast(0.0, ti.f64)

    @ti.data_oriented
    class NoSoftSprings(Body):
        @ti.func
        def solve_soft_springs(self, b):
            pass

    @ti.data_oriented
    class NoRestart(Body):
        @ti.func
        def restart_positions(self, b):
            pass

    @ti.data_oriented
    class NoFibers(Body):
        @ti.func
        def fibers_mirrored(self, b, gain):
            pass

    @ti.data_oriented
    class NoContact(Body):
        @ti.func
        def contact_node(self, b, i, dt, mu_s, mu_k, fwd, bwd, side):
            pass

    @ti.data_oriented
    class NoArcContact(Body):
        @ti.func
        def contact_ring_arcs(self, b, k, dt, mu_s, mu_k, fwd, bwd, side):
            pass

    @ti.data_oriented
    class ArcsFromActivations(Body):  # each bending spring's arc summed anew from the activations
        @ti.func
        def _bend_rest(self, b, c):
            k, start, span = self.ring_of[c], self.arc_start[c], self.arc_span[c]
            f_arc = 0.0
            for t in range(span):
                f_arc += 1.0 - self.squeeze * self._at_spring(self.act_c, b, self.ring_seg[k, (start + t) % self.sectors])
            f_arc /= span
            f_ring = self.ring_f[b, k]
            return self.rest[c] * f_ring * ti.sin(self.arc_half_angle[c] * f_arc / f_ring) / self.arc_sin[c]

    @ti.data_oriented
    class AnglesAtEveryNode(Body):  # the arcs' search taking every node's angle, not only where an arc crosses
        arc_angles_everywhere = True

    @ti.data_oriented
    class SinglesAsPairs(Body):  # every xpbd item through xpbd_step and _move_item, as a pair
        @ti.func
        def sweep_item(self, b, item):
            c, m = self.sweep_items[item][0], self.sweep_items[item][1]
            ci = self.xpbd_step(b, c, self.x[b, self.ends[c][0]], self.x[b, self.ends[c][1]])
            cm = ti.Vector([0.0, 0.0, 0.0])
            if m >= 0:
                cm = self.xpbd_step(b, m, self.x[b, self.ends[m][0]], self.x[b, self.ends[m][1]])
            self._move_item(b, c, m, ci, cm)

    @ti.data_oriented
    class Divisions(Body):  # the xpbd steps and the damping dividing, not multiplying by a reciprocal
        @ti.func
        def xpbd_step(self, b, c, xi, xj):
            d = xi - xj
            length = d.norm()
            corr = ti.Vector([0.0, 0.0, 0.0])
            if length > 1e-12:
                dlam = -(length - self.rest_now[b, c] + self.alpha[c] * self.lam[b, c]) / self.jacobi_denominator[c]
                self.lam[b, c] = self.lam[b, c] + dlam
                corr = (dlam / length) * d
            return corr

        @ti.func
        def damping_impulse(self, b, c, keep):
            i, j = self.ends[c][0], self.ends[c][1]
            d = self.x[b, i] - self.x[b, j]
            length = d.norm()
            n = ti.Vector([0.0, 0.0, 0.0])
            dv = 0.0
            if length > 1e-12:
                n = d / length
                dv = (1.0 - keep) * (self.v_undamped[b, i] - self.v_undamped[b, j]).dot(n) / (
                    self.inv_mass[i] + self.inv_mass[j])
            return dv, n

    parts = [("full substep", Body), ("without damping", NoDamping), ("without actuator work", NoWork),
             ("without soft springs", NoSoftSprings), ("without fibers", NoFibers),
             ("without node contact", NoContact), ("without arc contact", NoArcContact)]
    if a.solver == "xpbd":  # its fibers are swept with the soft springs
        parts = [(name, cls) for name, cls in parts if cls is not NoFibers]
        parts[3] = ("without soft springs and fibers", NoSoftSprings)
    if a.solver == "shape":
        @ti.data_oriented
        class NoRingShape(Body):
            def __init__(self, *args, **kw):
                super().__init__(*args, **kw)
                self.ring_shape.match = self._no_match

            @ti.func
            def _no_match(self, body: ti.template(), b, k):
                return ti.cast(0.0, ti.f64)

        parts.append(("without ring matching", NoRingShape))
    if a.solver == "xpbd":
        parts.append(("without the restart", NoRestart))
        parts.append(("singles as pairs", SinglesAsPairs))
    g = build(BodyParams(solver=a.solver, soft_passes=SOLVER_PASSES[a.solver]))  # as a config gives it
    local = build(g.params.replace(ring_bend_rest="local"))
    parts.append(("with the local ring bending rule", Body, local))
    parts.append(("arcs summed from the activations", ArcsFromActivations))
    parts.append(("arcs' angles at every node", AnglesAtEveryNode))
    parts.append(("divisions in steps and damping", Divisions))
    bodies = []
    for name, cls, *geometry in parts:
        body = cls(geometry[0] if geometry else g, dt=SOLVER_SUBSTEP[a.solver])
        body.reset(placed(g, terrain.flat()))
        body.set_activation(0.5, 0.3)
        body.step(1)  # compile
        bodies.append(body)
    # all timed in turn, the best of each's windows: this machine's spells of slowness
    # (a third of a substep's time, for seconds) fall on every part alike
    per_substep = [1e6 / r for r in rates([b.step for b in bodies], [8] * len(bodies), a.seconds, a.windows)]
    full = per_substep[0]
    print(f"default body, {a.solver} solver ({g.params.soft_passes} soft passes), {a.precision}: us per substep "
          f"(and the part's share), the best of {a.windows} windows each, taken in turn")
    for (name, *_), us in zip(parts, per_substep):
        share = "" if us is full else f"  ({100 * (full - us) / full:4.1f} %)"
        print(f"  {name:>32} {us:6.1f}{share}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
