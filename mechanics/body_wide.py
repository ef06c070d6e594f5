"""The body's wide schedule: one launch a substep, each of its stages a parallel loop over
the batch's worms x their items (actuator cells, nodes, springs, rings), for a GPU, where
a thread per worm (the fused schedule, ``mechanics/body.py``) leaves most of the device
idle and runs each worm's thousands of springs in series.

The same per-item functions as the fused schedule (the body's stage interface, the
section "the substep's stages" of ``mechanics/body.py``), in the same order within a substep,
so the same physics to rounding (``tests/physics/test_body_wide.py``); what a thread per
item changes:
- a node's corrections (the soft springs' Jacobi pass, the damping's impulses) are
  gathered by the node from its springs, in the springs' order, instead of scattered by
  each spring to its two ends: the same terms added in the same order, without atomics;
- the fibers' Gauss-Seidel sweep runs colour by colour (``geometry.fiber_colours``):
  the fibers of one colour share no node, so each colour is one parallel loop. The
  geometry's fibers are sorted by colour, so this is the fused schedule's serial sweep
  (on fibers in another order it is a Gauss-Seidel sweep in another order, which
  differs by more than rounding: each fiber reads what the fibers before it moved). The
  mirrored sweep (``Body.fibers_mirrored``) runs the mirror image of each colour, as
  the fused one does;
- the "xpbd" solver's sweeps (its soft springs and fibers together) run colour by
  colour as well (``sweep_order.mirror_colouring``: no two items of a colour share a
  node), in the order the fused schedule runs them;
- the arcs' contact runs ring by ring (one thread a ring: it finds the arc that holds
  the ring's lowest point, then projects that one, as the fused schedule does);
- the actuators' work is summed per worm by one thread, spring by spring, in f64, as the
  fused schedule sums it.
"""

import numpy as np
import taichi as ti

from wormfield import device
from wormfield.device import FieldGroup

from .geometry import fiber_colours


def node_springs(springs: np.ndarray, n_nodes: int):
    """Each node's springs in the springs' order, as a compressed table: ``start`` (n + 1,)
    the offsets, ``spring`` the spring of each entry, ``end0`` 1 where the node is the
    spring's end 0 (it moves by +correction; end 1 by -correction)."""
    node = springs.ravel()  # spring c's ends at 2c, 2c + 1
    order = np.lexsort((np.arange(node.size), node))  # by node, then by spring (and end)
    counts = np.bincount(node, minlength=n_nodes)
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    return start, (order // 2).astype(np.int32), (order % 2 == 0).astype(np.int32)


@ti.data_oriented
class WideSteps:
    """The wide schedule's tables and kernels for ``body`` (a ``mechanics.body.Body``)."""

    def __init__(self, body):
        self.body = bd = body
        self.B, self.N = B, N = bd.batch, bd.N
        S = bd.S
        self.nsoft = S - bd.n_fibers
        springs = bd.geometry.springs
        start, spring, end0 = node_springs(springs, N)
        # each node's soft springs come first in its list (they come first in the solve order)
        soft_count = np.bincount(springs[:self.nsoft].ravel(), minlength=N)
        fibers = springs[self.nsoft:]
        colours = fiber_colours(fibers, N)
        by_colour = np.argsort(colours, kind="stable").astype(np.int32)
        counts = np.bincount(colours)
        self.colour_spans = [(int(a), int(b)) for a, b in zip(np.cumsum(counts) - counts, np.cumsum(counts))]
        starts = bd.colour_starts  # the xpbd solver's items by colour
        self.soft_colour_spans = [(int(a), int(b)) for a, b in zip(starts[:-1], starts[1:])]
        self.work_acc = bd.work_acc  # the actuators' work of a call, f64 (in the body's work tree)
        self._mem = mem = FieldGroup()
        self.node_start = mem.field(ti.i32, N + 1, fill=start)
        self.node_soft_end = mem.field(ti.i32, N, fill=start[:-1] + soft_count)
        self.node_spring = mem.field(ti.i32, len(spring), fill=spring)
        self.node_end0 = mem.field(ti.i32, len(spring), fill=end0)
        self.fiber_by_colour = mem.field(ti.i32, len(by_colour), fill=by_colour)
        self.spring_work = mem.field(float, (B, max(self.nsoft, 1)))
        self.ring_work = mem.field(ti.f64, (B, bd.rings))  # the "shape" solver's, per ring
        self.damp_dv = mem.field(float, (B, S))
        self.damp_n = mem.field(float, (B, S), n=3)
        mem.finalize()
        device.remember(self)

    def renew(self) -> None:
        """Back to what the constructor left (``Body.renew``)."""
        device.restore(self)
        self._mem.renew()

    @property
    def state_bytes(self) -> int:
        """Bytes of the schedule's per-worm scratch (the springs' work, the damping's
        impulses)."""
        from .body import _bytes

        return sum(int(np.prod(f.shape)) * _bytes(f) for f in (self.spring_work, self.ring_work, self.damp_dv,
                                                               self.damp_n))

    def step(self, n: int) -> None:
        """``n`` substeps of every worm: a launch each, between a launch that begins the
        call (the axis, the forces' average) and one that ends it."""
        args = self.body.friction_args()
        self._begin()
        for _ in range(n):
            self._substep(*args)
        self._end(n)

    @ti.kernel
    def _begin(self):
        for b in range(self.body.batch):
            self.body.begin_worm(b)
            self.work_acc[b] = ti.cast(0.0, ti.f64)

    @ti.kernel
    def _end(self, n: ti.i32):
        for b, i in ti.ndrange(self.body.batch, self.body.N):
            self.body.average_forces_node(b, i, n)
        for b in range(self.body.batch):
            self.body.work[b] = self.body.work[b] + self.work_acc[b]

    @ti.kernel
    def _substep(self, dt: float, mu_s: float, mu_k: float, fwd: float, bwd: float, side: float):
        B, N = ti.static(self.B, self.N)
        for b, k, j in ti.ndrange(B, self.body.rings, self.body.sectors):
            self.body.actuator_cell(b, k, j, dt)
        if ti.static(self.body.bend_circle):
            for b, k in ti.ndrange(B, self.body.rings):
                self.body.ring_circumference(b, k)
        for b, c in ti.ndrange(B, self.nsoft):
            rest = self.body.rest_length(b, c)
            self.spring_work[b, c] = ti.cast(self.body.spring_work(b, c, self.body.rest_now[b, c], rest), float)
            self.body.rest_now[b, c] = rest
        for b in range(B):  # the substep's work, summed as Body._rest_lengths_and_work sums it
            w = ti.cast(0.0, ti.f64)
            for c in range(self.nsoft):
                w += ti.cast(self.spring_work[b, c], ti.f64)
            self.work_acc[b] = self.work_acc[b] + w
        for b, i in ti.ndrange(B, N):
            self.body.predict_node(b, i, dt)
        # the soft springs by Jacobi (Body.soft_springs_jacobi): all corrections, then
        # each node's gathered
        cheb = ti.static(self.body.chebyshev)  # Chebyshev-weighted passes (Body._soft_springs)
        if ti.static(cheb):
            for b, i in ti.ndrange(B, N):
                self.body.x_cheb[b, i] = self.body.x[b, i]
        for p in ti.static(range(0 if self.body.xpbd else self.body.soft_passes)):
            if ti.static(cheb and p > 0):
                for b, i in ti.ndrange(B, N):
                    self.body.x_alt[b, i] = self.body.x[b, i]
            for b, c in ti.ndrange(B, self.nsoft):
                self.body.corr[b, c] = self.body.spring_correction(b, c)
            for b, i in ti.ndrange(B, N):
                x = self.body.x[b, i]
                for e in range(self.node_start[i], self.node_soft_end[i]):
                    corr = self.body.jacobi_omega * self.body.corr[b, self.node_spring[e]]
                    if self.node_end0[e] == 1:
                        x = x + self.body.inv_mass[i] * corr
                    else:
                        x = x - self.body.inv_mass[i] * corr
                self.body.x[b, i] = x
            if ti.static(cheb and p > 0):
                w = ti.static(self.body.chebyshev_omega[p])
                for b, i in ti.ndrange(B, N):
                    xc = self.body.x_cheb[b, i]
                    self.body.x[b, i] = w * (self.body.x[b, i] - xc) + xc
                    self.body.x_cheb[b, i] = self.body.x_alt[b, i]
        if ti.static(self.body.xpbd):  # the xpbd sweeps and restarts (Body._soft_springs_xpbd), colour by colour
            for b, i in ti.ndrange(B, N):
                self.body.x_alt[b, i] = self.body.x[b, i]
            for b, c in ti.ndrange(B, self.body.n_solved):
                self.body.lam[b, c] = 0.0
            spans = ti.static(self.soft_colour_spans)
            for sweep in ti.static(range(self.body.soft_passes)):
                if ti.static(sweep > 0 and sweep == self.body.soft_passes // 2):  # the restart (Body.restart_positions)
                    for b, c in ti.ndrange(B, self.body.n_solved):
                        self.body.corr[b, c] = self.body.multiplier_move(b, c)
                    for b, i in ti.ndrange(B, N):
                        self.body.x[b, i] = self.body.x_alt[b, i]
                    for lo, hi in ti.static(spans):
                        for b, item in ti.ndrange(B, (lo, hi)):
                            self.body.restart_item(b, item)
                for lo, hi in ti.static(spans):
                    for b, item in ti.ndrange(B, (lo, hi)):
                        self.body.sweep_item(b, item)
        if ti.static(self.body.ring_shapes):  # a thread a ring (mechanics/ring_shape.py)
            for b, k in ti.ndrange(B, self.body.rings):
                self.ring_work[b, k] = self.body.ring_shape.match(self.body, b, k)
            for b in range(B):  # summed as the fused schedule sums it, ring by ring
                w = ti.cast(0.0, ti.f64)
                for k in range(self.body.rings):
                    w += self.ring_work[b, k]
                self.work_acc[b] = self.work_acc[b] + w
        if ti.static(not self.body.fibers_swept):
            # the fibers, colour by colour, and the mirrored sweep beside (Body.fibers_mirrored)
            for b, i in ti.ndrange(B, N):
                self.body.x_alt[b, i] = self.body.x[b, i]
            # alpha in each loop: a statement between the loops would be a serial task of
            # its own, a launch a substep on a GPU
            for _pass in ti.static(range(self.body.fiber_passes)):
                for colour in ti.static(range(len(self.colour_spans))):
                    lo, hi = ti.static(self.colour_spans[colour])
                    for b, k in ti.ndrange(B, (lo, hi)):
                        alpha = self.body.geometry.params.fiber_compliance / (dt * dt)
                        c = self.fiber_by_colour[k]
                        self.body.solve_fiber(self.body.x, b, self.nsoft + c, alpha)
                        self.body.solve_fiber(self.body.x_alt, b, self.nsoft + self.body.fiber_mirror[c], alpha)
            for b, i in ti.ndrange(B, N):
                self.body.x[b, i] = 0.5 * (self.body.x_alt[b, i] + self.body.x[b, i])
        for b, i in ti.ndrange(B, N):
            self.body.clear_contact_node(b, i)
        if ti.static(self.body.arcs):
            for b, k in ti.ndrange(B, self.body.rings):
                self.body.locate_ring_centre(b, k)
            for b, k in ti.ndrange(B, self.body.rings):
                self.body.contact_ring_arcs(b, k, dt, mu_s, mu_k, fwd, bwd, side)
        for b, i in ti.ndrange(B, N):
            self.body.contact_node(b, i, dt, mu_s, mu_k, fwd, bwd, side)
        for b, i in ti.ndrange(B, N):
            self.body.velocity_node(b, i, dt)
        # the damping (Body.damp_spring): every spring's impulse, then each node's gathered
        for b, c in ti.ndrange(B, self.body.S):
            dv, n = self.body.damping_impulse(b, c, self.body.damping_keep(dt))
            self.damp_dv[b, c] = dv
            self.damp_n[b, c] = n
        for b, i in ti.ndrange(B, N):
            v = self.body.v[b, i]
            for e in range(self.node_start[i], self.node_start[i + 1]):
                c = self.node_spring[e]
                impulse = (self.body.inv_mass[i] * self.damp_dv[b, c]) * self.damp_n[b, c]
                if self.node_end0[e] == 1:
                    v = v - impulse
                else:
                    v = v + impulse
            self.body.v[b, i] = v
