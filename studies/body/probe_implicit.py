"""The soft springs solved exactly implicit, against the solvers that approach it: what a
substep's own length moves when the solve is not the question.

    python studies/body/probe_implicit.py [--substeps 0.001 0.00025] [--duration 10]
                                          [--only implicit xpbd jacobi restart:B:R ...] [--sweeps 4]
    python studies/body/probe_implicit.py --one-substep SWEEPS [SWEEPS ...]

Each variant runs the bare body (f64, flat ground, the default contact) under the
prescribed patterns of ``probe_substep_fidelity`` (control steps of 10 ms):
- the prescribed turn (bias 0.9 on the head's 0.34 body lengths): the heading it turns
  in ``--duration`` s (``observe.heading``, tail to head);
- the prescribed wave: the distance its centre of mass goes in the same time.
The variants: ``implicit``, the soft springs at the "xpbd" solver's compliances (the
stiffness a "jacobi" pass gives each at that solver's 0.25 ms) solved each substep to
backward Euler's minimiser, 1/2 sum m |x - x~|^2 + sum (L - r)^2 / (2 alpha), alpha =
compliance / dt^2, by projected Newton on the host (SciPy's sparse LU, backtracking,
to a gradient of ``TOLERANCE`` of the inertial term); the rest of the substep (the actuators,
the fibers, the contact, the damping) the body's own stages, as ``Body.advance_worm``
runs them. ``xpbd``: the same springs by the xpbd solver's sweeps (``--sweeps``);
``restart:B:R``: the xpbd sweeps with R primal restarts, B sweeps before each and B
after (``restarted_body_class``); ``jacobi``: the calibrated body. Each row's wall time
of the turn (the implicit one's is its host solve, about 15 ms a substep). The study is
of the soft springs' solve: its xpbd bodies solve the fibers after it
(``Body.fibers_in_sweeps = False``), as the solver did when its results were made; the
solver sweeps them with the soft springs (``probe_split.py``).
"""

import argparse
import math

import numpy as np
from probe_split import split_body_class  # the xpbd body with its fibers after its sweeps


TOLERANCE = 1e-5  # the minimiser's gradient against its inertial term (projected Newton: linear, ~25x an iteration)


def implicit_body_class():
    """A Body whose soft springs are solved on the host (built after Taichi's init)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    import taichi as ti

    from wormfield.mechanics.body import Body

    @ti.data_oriented
    class ImplicitBody(Body):
        fibers_in_sweeps = False  # the soft springs' solve alone, the fibers after it

        def step(self, n: int = 1) -> None:
            dt, *friction = self.friction_args()
            self._begin()
            for _ in range(n):
                self._before(dt)
                x = self.x.to_numpy()[0].astype(np.float64)
                self.x.from_numpy(self.solve(x, self.rest_now.to_numpy()[0]).reshape(1, -1, 3))
                self._after(dt, *friction)
            self._end(n)
            self.count_substeps(n)

        @ti.kernel
        def _begin(self):
            for _ in range(1):
                self.begin_worm(0)

        @ti.kernel
        def _before(self, dt: float):
            for _ in range(1):
                for k, j in ti.ndrange(self.rings, self.sectors):
                    self.actuator_cell(0, k, j, dt)
                self.work[0] = self.work[0] + self._rest_lengths_and_work(0)
                for i in range(self.N):
                    self.predict_node(0, i, dt)

        @ti.kernel
        def _after(self, dt: float, mu_s: float, mu_k: float, fwd: float, bwd: float, side: float):
            for _ in range(1):
                self.fibers_mirrored(0, self.geometry.params.fiber_compliance / (dt * dt))
                for i in range(self.N):
                    self.clear_contact_node(0, i)
                if ti.static(self.arcs):
                    for k in range(self.rings):
                        self.locate_ring_centre(0, k)
                    for k in range(self.rings):
                        self.contact_ring_arcs(0, k, dt, mu_s, mu_k, fwd, bwd, side)
                for i in range(self.N):
                    self.contact_node(0, i, dt, mu_s, mu_k, fwd, bwd, side)
                for i in range(self.N):
                    self.velocity_node(0, i, dt)
                keep = self.damping_keep(dt)
                for c in range(self.S):
                    self.damp_spring(0, c, keep)

        @ti.kernel
        def sweep_soft(self):
            """The body's own solver's soft-spring stage alone, on the positions as they stand."""
            for _ in range(1):
                self.solve_soft_springs(0)

        @ti.kernel
        def _end(self, n: ti.i32):
            for i in range(self.N):
                self.average_forces_node(0, i, n)

        def solve(self, x_tilde: np.ndarray, rest_now: np.ndarray, tolerance: float = TOLERANCE) -> np.ndarray:
            """Backward Euler's positions of the soft springs from the predicted ``x_tilde``
            (N, 3): projected Newton (each spring's Hessian with its negative part, a
            compressed spring's, left out), a backtracking line search."""
            if not hasattr(self, "_pattern"):
                self._setup()
            springs, alpha, m = self._springs, self._alpha, self._m
            rest = rest_now[: len(springs)]
            x = x_tilde.copy()

            def energy(x):
                d = x[springs[:, 0]] - x[springs[:, 1]]
                length = np.linalg.norm(d, axis=1)
                return 0.5 * (m[:, None] * (x - x_tilde) ** 2).sum() + ((length - rest) ** 2 / (2 * alpha)).sum()

            lu = None
            for _ in range(60):
                d = x[springs[:, 0]] - x[springs[:, 1]]
                length = np.linalg.norm(d, axis=1)
                u = d / length[:, None]
                stretch = length - rest
                grad = m[:, None] * (x - x_tilde)
                f = (stretch / alpha)[:, None] * u
                np.add.at(grad, springs[:, 0], f)
                np.subtract.at(grad, springs[:, 1], f)
                inertia = np.abs(m[:, None] * (x - x_tilde)).max()
                if np.abs(grad).max() <= tolerance * max(inertia, 1e-12):
                    break
                if lu is None:  # the Hessian here, factored once and kept while it descends
                    uu = u[:, :, None] * u[:, None, :]
                    block = (uu + np.maximum(stretch / length, 0.0)[:, None, None] * (np.eye(3) - uu)) / alpha[:, None, None]
                    values = np.concatenate([np.repeat(m, 3), block.ravel(), block.ravel(), -block.ravel(),
                                             -block.ravel()])
                    lu = spla.splu(sp.csc_matrix((values, self._pattern), shape=(3 * len(m), 3 * len(m))))
                step = -lu.solve(grad.ravel()).reshape(-1, 3)
                e0, t = energy(x), 1.0
                while energy(x + t * step) > e0 + 1e-12 * abs(e0) and t > 1e-3:  # beyond rounding
                    t *= 0.5
                if t < 1.0:
                    lu = None  # refactor where it stands
                x = x + t * step
            return x

        def _setup(self):
            nsoft = self.S - self.n_fibers
            self._springs = self.geometry.springs[:nsoft]
            self._alpha = self.alpha.to_numpy()
            self._m = self.node_mass
            i, j = self._springs[:, 0], self._springs[:, 1]
            a = np.arange(3)
            diag = np.arange(3 * self.N)

            def blocks(p, q):  # the 3 x 3 block (p, q) of each spring, row-major
                rows = (3 * p[:, None, None] + a[None, :, None]).repeat(3, axis=2)
                cols = (3 * q[:, None, None] + a[None, None, :]).repeat(3, axis=1)
                return rows.ravel(), cols.ravel()

            parts = [(diag, diag), blocks(i, i), blocks(j, j), blocks(i, j), blocks(j, i)]
            self._pattern = (np.concatenate([r for r, _ in parts]), np.concatenate([c for _, c in parts]))

    return ImplicitBody


def restarted_body_class(between: int, restarts: int):
    """A Body of the xpbd solver with another schedule of its primal restarts
    (``Body.restart_positions``): ``restarts`` times, ``between`` sweeps and a restart;
    then ``between`` sweeps more. Built after Taichi's init."""
    import taichi as ti

    from wormfield.mechanics.body import Body

    @ti.data_oriented
    class RestartedBody(Body):
        fibers_in_sweeps = False

        @ti.func
        def _soft_springs_xpbd(self, b):
            for i in range(self.N):
                self.x_alt[b, i] = self.x[b, i]  # the predicted positions (x_alt is free until the fibers)
            for c in range(self.S - self.n_fibers):
                self.lam[b, c] = 0.0
            for _round in range(restarts):
                for _pass in range(between):
                    for item in range(self.n_items):
                        self.sweep_item(b, item)
                self.restart_positions(b)  # the solver's own restart
            for _pass in range(between):
                for item in range(self.n_items):
                    self.sweep_item(b, item)

    return RestartedBody


def run(variant: str, dt: float, duration: float, sweeps: int) -> tuple[float, float, float]:
    """(heading turned, deg; distance of the wave's crawl, m; the turn's wall seconds per
    simulated second) of one variant: "implicit", "xpbd", "jacobi", or "restart:B:R"
    (``restarted_body_class(B, R)``)."""
    import time

    from wormfield.mechanics import observe, prescribed, terrain
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build, placed
    from wormfield.mechanics.params import BodyParams

    solver = "jacobi" if variant == "jacobi" else "xpbd"
    g = build(BodyParams(solver=solver, soft_passes=sweeps if solver == "xpbd" else 1))
    rings, sectors = g.grid
    if variant.startswith("restart:"):
        cls = restarted_body_class(*(int(v) for v in variant.split(":")[1:]))
    else:
        cls = implicit_body_class() if variant == "implicit" else split_body_class(1, 1) if solver == "xpbd" else Body
    out = []
    for pattern in ("turn", "wave"):
        ground = terrain.flat()
        body = cls(g, terrain=ground, dt=dt)
        start = placed(g, ground)
        body.reset(start)
        per_step = int(round(0.01 / dt))
        body.step(1)  # compiled before the clock starts
        body.reset(start)
        t0 = time.perf_counter()
        for k in range(int(round(duration / 0.01))):
            t = 0.01 * k
            if pattern == "turn":
                body.set_activation(*prescribed.turn(rings, sectors, t, 1.0, 0.67, 0.5, 0.9, reach=0.34))
            else:
                body.set_activation(*prescribed.wave(rings, sectors, t, 1.0, 0.67, 0.5))
            body.step(per_step)
        x = body.positions()
        wall = (time.perf_counter() - t0) / duration
        if pattern == "turn":
            out.append(math.degrees(float(observe.heading(g, x)[0] - observe.heading(g, start[None])[0])))
        else:
            out.append(float(observe.centre_of_mass(x, g.node_mass)[0, 0] - observe.centre_of_mass(start[None], g.node_mass)[0, 0]))
    return out[0], out[1], wall


def numpy_sweeps(x, x_tilde_rest, springs, alpha, den, w, sweeps, order):
    """XPBD sweeps over ``springs`` in ``order`` on a copy of ``x`` (the multipliers from 0)."""
    x, lam = x.copy(), np.zeros(len(springs))
    for _ in range(sweeps):
        for c in order:
            i, j = springs[c]
            d = x[i] - x[j]
            length = np.linalg.norm(d)
            dlam = -(length - x_tilde_rest[c] + alpha[c] * lam[c]) / den[c]
            lam[c] += dlam
            x[i] += w[i] * dlam / length * d
            x[j] -= w[j] * dlam / length * d
    return x


def one_substep(sweep_counts) -> None:
    """One substep of the soft springs (1 ms) from the state after 1 s of the prescribed
    turn under the xpbd solver with that many sweeps: its sweeps (in its mirror colours),
    the same sweeps in the springs' order, and that order averaged with its mirror
    image, each against backward Euler's minimiser (Newton to 1e-10)."""
    from wormfield.mechanics import prescribed, terrain
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build, placed
    from wormfield.mechanics.params import BodyParams
    from wormfield.mechanics.sweep_order import soft_mirror

    cls = implicit_body_class()
    ground = terrain.flat()
    print("one substep (1 ms) after 1 s of the prescribed turn: the largest node distance from the minimiser, "
          "over the minimiser's largest node motion")
    print("| sweeps | the xpbd solver's colours | the springs' order | it and its mirror image, averaged "
          "| the minimiser's motion, mm |")
    print("|---|---|---|---|---|")
    for sweeps in sweep_counts:
        g = build(BodyParams(solver="xpbd", soft_passes=sweeps))
        body = cls(g, terrain=ground, dt=1e-3)
        body.reset(placed(g, ground))
        for k in range(100):
            body.set_activation(*prescribed.turn(*g.grid, 0.01 * k, 1.0, 0.67, 0.5, 0.9, reach=0.34))
            Body.step(body, 10)  # the solver's own substeps
        body._before(1e-3)
        x_tilde, rest = body.x.to_numpy()[0], body.rest_now.to_numpy()[0]
        exact = body.solve(x_tilde, rest, tolerance=1e-10)
        scale = np.abs(exact - x_tilde).max()
        body.sweep_soft()
        nsoft = len(body._springs)
        args = (x_tilde, rest, body._springs, body._alpha, body.jacobi_denominator.to_numpy(), 1.0 / g.node_mass,
                sweeps)
        in_order = numpy_sweeps(*args, range(nsoft))
        averaged = 0.5 * (in_order + numpy_sweeps(*args, soft_mirror(g, nsoft)))
        off = [np.abs(x - exact).max() / scale for x in (body.positions()[0], in_order, averaged)]
        print(f"| {sweeps} | " + " | ".join(f"{v:.3f}" for v in off) + f" | {1e3 * scale:.2f} |", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--substeps", type=float, nargs="+", default=[1e-3, 2.5e-4])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--only", nargs="*", default=["implicit", "xpbd", "jacobi"])
    ap.add_argument("--sweeps", type=int, default=4, help="the xpbd variant's sweeps a substep")
    ap.add_argument("--one-substep", type=int, nargs="+", metavar="SWEEPS",
                    help="instead: one substep's sweeps against the minimiser, for these sweep counts")
    a = ap.parse_args()
    from wormfield import runtime

    runtime.init("cpu", "f64")
    if a.one_substep:
        one_substep(a.one_substep)
        return 0
    print(f"f64, the bare body on flat ground, {a.duration:g} s; the prescribed turn (bias 0.9, reach 0.34) "
          "and wave")
    print("| variant | substep ms | turn, deg | wave's distance, m | wall s per simulated s |")
    print("|---|---|---|---|---|")
    for dt in a.substeps:
        for variant in a.only:
            name = variant
            if variant == "xpbd":
                name = f"xpbd ({a.sweeps} sweeps)"
            elif variant.startswith("restart:"):
                between, restarts = variant.split(":")[1:]
                name = f"xpbd, {restarts} restarts after {between} sweeps each, {between} more"
            turn, distance, wall = run(variant, dt, a.duration, a.sweeps)
            print(f"| {name} | {1e3 * dt:g} | {turn:.1f} | {distance:.4f} | {wall:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
