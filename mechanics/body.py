"""The braided-mesh body as Taichi kernels, for a batch of worms.

Integrator: XPBD with small substeps and one constraint pass per substep ("small steps",
Macklin et al. 2019). Why: the helical fibers are nearly inextensible; an explicit
mass-spring integrator would need a step of ~1e-5 s to keep them stiff, while XPBD keeps a
constraint's stiffness independent of the step (compliance alpha / dt^2) and stays stable
at a millisecond. Coulomb friction acts at the position level inside the same substep,
so a node whose tangential slip is below mu_s times its normal correction is held exactly
still: static friction without the creep of regularised friction laws.

One substep, per worm:
0. the actuators move toward their commands (first-order lag, ``actuator_tau``): an
   instant change of a rest length by tens of percent would be an impulse no motor
   gives, and a large one-step projection breaks angular momentum (PBD conserves it only
   to first order in the motion within a step)
1. v = v (1 - drag dt) + g dt; x_prev = x; x += v dt        (semi-implicit prediction)
2. distance constraints, rest lengths of the actuated springs from the activations;
   each end moved by its inverse mass, so each correction conserves momentum (the masses
   differ where ``payload_share`` makes the belly heavier). The soft springs by Jacobi
   (all corrections from the same positions: their sum exerts no torque), then the
   fibers by Gauss-Seidel, swept in their order and in its mirror image and averaged
   (a one-way sweep's residual is chiral and rolls the tube; see mechanics/CALIBRATION.md)
3. contact with the terrain: project out along the ground normal, then Coulomb friction
4. v = (x - x_prev) / dt
5. damping of the relative velocity along every spring (conserves momentum), by Jacobi:
   every spring reads the velocities of step 4 (in series, one spring after another, the
   order made a worm's motion differ from its mirror image's: mechanics/CALIBRATION.md)

Two schedules of the same per-item stages (``schedule``; "auto": fused on the CPU, wide
elsewhere):
- fused: one launch advances any number of substeps, parallel over the worms of the
  batch (one worm per CPU task: ``wormfield/device.py``), each worm's springs in series
  (Gauss-Seidel needs the order; no atomics);
- wide: a launch a substep, each stage parallel over worms x items (a GPU's:
  ``mechanics/body_wide.py``); the fibers are sorted by colour (``geometry.fiber_colours``)
  so that their sweep is the same in series and a colour at a time.
Writes are plain stores (``a[i] = a[i] + d``), never ``a[i] += d``: Taichi compiles
``+=`` on a field to an atomic add even in a serial loop, about 8x slower here.
"""

import math

import numpy as np
import taichi as ti

from wormfield import device
from wormfield.device import FieldGroup

from .geometry import FIBER, FIBER_BEND, LONG, RING, RING_BEND, BodyGeometry, ring_arcs
from .params import DT_MAX, SERIAL_SOLVERS, SOLVER_SUBSTEP, SUBSTEP, ContactParams  # noqa: F401  (DT_MAX: re-exported)
from .ring_shape import RingShape
from .sweep_order import mirror_colouring, soft_mirror
from .terrain import Terrain, flat


SCHEDULES = ("auto", "fused", "wide")


def chebyshev_weights(rho: float, passes: int) -> list[float]:
    """The weight of each of ``passes`` Jacobi passes for spectral radius ``rho`` (Wang
    2015, eq. 12): 1 for the first, 2 / (2 - rho^2) for the second, then
    4 / (4 - rho^2 omega) of the one before."""
    omega = [1.0]
    for k in range(1, passes):
        omega.append(2.0 / (2.0 - rho * rho) if k == 1 else 4.0 / (4.0 - rho * rho * omega[-1]))
    return omega


def _bytes(f) -> int:
    """Bytes per entry of a Taichi scalar or vector field."""
    n = getattr(f, "n", 1)
    return n * (8 if f.dtype in (ti.f64, ti.i64) else 4)




@ti.data_oriented
class Body:
    """State of ``batch`` worms of one geometry on one terrain.

    Arrays on the host side: positions and velocities (batch, N, 3) m and m/s, world
    frame; activations (batch, rings, sectors) in [0, 1]; per-node contact (batch, N)
    and forces (batch, N, 3) N, averaged over the last ``step`` call's substeps."""

    # "xpbd" sweeps the fibers with the soft springs; False: the fibers' own mirrored
    # passes after the soft springs' solve, as the other solvers (a study's setting:
    # studies/body/probe_split.py)
    fibers_in_sweeps = True
    # True: the arcs' contact takes the angle of every node of a ring, not only of the
    # ends of the arcs that cross the way down (the same contact, in more time: a study's
    # setting, studies/device/bench_body_parts.py)
    arc_angles_everywhere = False

    def __init__(self, geometry: BodyGeometry, contact: ContactParams = ContactParams(),
                 terrain: Terrain | None = None, batch: int = 1, dt: float = SUBSTEP,
                 gravity=(0.0, 0.0, -9.81), schedule: str = "auto"):
        if not isinstance(batch, int) or batch < 1:
            raise ValueError(f"batch = {batch!r}: must be an integer >= 1")
        if schedule not in SCHEDULES:
            raise ValueError(f"schedule = {schedule!r}: must be one of {', '.join(map(repr, SCHEDULES))}")
        if not (isinstance(dt, (int, float)) and 0 < dt <= DT_MAX):
            raise ValueError(f"dt = {dt!r}: must be in (0, {DT_MAX}] s (beyond it the fibers stretch "
                             f"by more than 1 % with one constraint pass per substep)")
        self.geometry = g = geometry
        self.contact = contact
        self.terrain = terrain or flat()
        self.batch = B = batch
        self.dt = float(dt)
        p = g.params
        self.N, self.S = g.n_nodes, g.n_springs
        self.rings, self.sectors = g.grid
        self.node_mass = np.asarray(g.node_mass, np.float64)  # (N,) kg
        self.node_radius = p.node_radius
        # what only a body whose nodes are rings has (not geometry.block, the friction
        # tests' body): with arc_contact, contact on the rings' arcs between the nodes as
        # well; the ring bending springs' rest lengths from the circle the squeezed ring
        # closes on (BodyParams.ring_bend_rest)
        ring_nodes = g.n_nodes == self.rings * self.sectors
        self.arcs = p.arc_contact and ring_nodes
        self.bend_circle = p.ring_bend_rest == "circle" and ring_nodes
        self.squeeze, self.contract = p.squeeze_max, p.contract_max
        self.fiber_passes = p.fiber_passes
        self.soft_passes = p.soft_passes
        # Chebyshev's weights of the passes after the first (Wang 2015): omega_1 = 1,
        # omega_2 = 2 / (2 - rho^2), omega_k+1 = 4 / (4 - rho^2 omega_k)
        self.chebyshev = p.chebyshev_rho > 0 and p.soft_passes > 1
        self.chebyshev_omega = chebyshev_weights(p.chebyshev_rho, p.soft_passes)
        # the soft springs swept in series: "gauss_seidel" in their order and its mirror
        # image, averaged; "xpbd" in colours closed under the mirror (one sweep its own
        # image: mechanics/sweep_order.py), each spring's multiplier carried from sweep to
        # sweep, at the calibrated stiffness
        self.gauss_seidel, self.sor_omega = p.solver == "gauss_seidel", p.sor_omega
        self.xpbd = p.solver == "xpbd"
        # with the "shape" solver every ring matched to its actuated shape (on a body whose
        # nodes are rings)
        self.ring_shapes = p.solver == "shape" and g.n_nodes == self.rings * self.sectors
        self.stride = device.stride()  # iterations per worm of the parallel loop
        self.serial_copies = device.serial_copies()
        # braid shape for the fiber bending springs: segment length, the chord a segment
        # spans around the body, and the chord two segments span, at rest
        self.fiber_chord = 2 * p.radius * math.sin(math.pi / (2 * p.strands))
        self.fiber_len = math.hypot(p.ring_spacing, self.fiber_chord)
        self.bend_chord = 2 * p.radius * math.sin(math.pi / p.strands)
        self.n_fibers = int((g.kinds == FIBER).sum())
        assert np.all(g.kinds[self.S - self.n_fibers:] == FIBER), "fibers must come last in the solve order"
        # the springs the soft solve takes (the first n_solved of the solve order): the soft
        # springs; with "xpbd" the fibers too, in the same sweeps with their own compliance
        # and multipliers, the whole mesh in one solve toward backward Euler (the stiff
        # fibers far from converged in it). Solving the fibers after the soft springs, as
        # the others do, is a split whose error grows with the substep: at 1 ms it cost a
        # fifth of the neural turn (mechanics/CALIBRATION.md, "One solve for the soft
        # springs and the fibers")
        self.fibers_swept = self.xpbd and self.fibers_in_sweeps
        self.n_solved = self.S if self.fibers_swept else self.S - self.n_fibers
        self.dtype = device.np_float()
        # "xpbd": the sweep's items in colour order (a spring, and its mirror image where the
        # two share a node); computed before any field is made, so that a mesh it cannot
        # take leaves no tree half built
        items, self.colour_starts = (mirror_colouring(g, self.n_solved) if self.xpbd
                                     else (np.zeros((1, 2), np.int32), [0, 1]))
        mem = FieldGroup()  # all fields in one SNode tree (wormfield/device.py)
        # the actuators' positive work since the reset, J (f64: a sum of millions of small
        # terms). Off the CPU in a tree of its own when the other fields are f32: on
        # Vulkan an f64 field in a tree of f32 fields corrupted its neighbours
        self._work_mem = mem if device.on_cpu() or self.dtype == np.float64 else FieldGroup()
        self.work = self._work_mem.field(ti.f64, B)
        self.work_acc = self._work_mem.field(ti.f64, B)  # the wide schedule's sum over a step call
        if self._work_mem is not mem:
            self._work_mem.finalize()  # before any other tree is filled
        self._mem = mem

        self.x = mem.field(float, (B, self.N), n=3)
        self.x_prev = mem.field(float, (B, self.N), n=3)
        self.x_alt = mem.field(float, (B, self.N), n=3)  # the fibers' mirrored sweep
        # Chebyshev's iterate before the last (the soft passes' ``x`` of two passes ago)
        self.x_cheb = mem.field(float, (B, self.N if self.chebyshev else 1), n=3)
        self.v = mem.field(float, (B, self.N), n=3)
        self.v_undamped = mem.field(float, (B, self.N), n=3)  # what the damping pass reads
        self.f_normal = mem.field(float, (B, self.N), n=3)
        self.f_friction = mem.field(float, (B, self.N), n=3)
        # the ground's touch in the last substep, two ways: in_contact, 1 at the nodes that
        # touch and, where a ring's arc touches between two nodes, at the nearer one (a
        # tie: the arc's first); contact_share, 1 at the nodes that touch and, for an arc,
        # each node's weight (the larger where both happen), continuous as the touching
        # point moves along the arc. The symmetric tube's lowest point lies half-way
        # between two nodes: in_contact gives it to one side, contact_share to both
        self.in_contact = mem.field(ti.i32, (B, self.N))
        self.contact_share = mem.field(float, (B, self.N))
        self.axis = mem.field(float, B, n=3)  # unit vector tail -> head, for anisotropy
        self.ring_centre = mem.field(float, (B, self.rings), n=3)  # for the arcs' contact
        self.corr = mem.field(float, (B, self.n_solved), n=3)  # Jacobi corrections, the restart's moves
        self.rest_now = mem.field(float, (B, self.n_solved))  # the solved springs' rest lengths now
        self.jacobi_omega = p.jacobi_omega
        # commanded activations, and what the actuators have reached (first-order lag)
        self.cmd_c = mem.field(float, (B, self.rings, self.sectors))
        self.cmd_l = mem.field(float, (B, self.rings, self.sectors))
        self.act_c = mem.field(float, (B, self.rings, self.sectors))
        self.act_l = mem.field(float, (B, self.rings, self.sectors))
        self.actuator_tau = p.actuator_tau
        # the change of the circumferential activation over the current substep (the ring
        # matching's work, mechanics/ring_shape.py)
        self.dact_c = mem.field(float, (B, self.rings, self.sectors))
        self.gravity = mem.field(float, (), n=3)
        self.zero = mem.field(ti.i32, ())  # a zero the compiler cannot see (``worm``)

        self.ends = mem.field(ti.i32, self.S, n=2, fill=g.springs.astype(np.int32))
        self.mass = self._const(self.node_mass)  # per node: BodyParams.payload_share makes the belly heavier
        self.inv_mass = self._const(1.0 / self.node_mass)
        # per spring, the reduced mass of its ends, 1 / (w_i + w_j): the damping's impulse
        # per unit of relative velocity (``damping_impulse``), a multiplication a spring and
        # substep rather than a division
        self.reduced_mass = self._const(1.0 / (1.0 / self.node_mass[g.springs[:, 0]]
                                               + 1.0 / self.node_mass[g.springs[:, 1]]))
        compliance = np.array([p.fiber_compliance, p.fiber_bending_compliance, p.ring_compliance,
                               p.ring_bending_compliance, p.longitudinal_compliance])[g.kinds]
        compliance[g.cap_chords] = p.end_cap_compliance
        nsoft = self.S - self.n_fibers
        if self.xpbd:  # the stiffness a "jacobi" pass gives each soft spring at its substep
            w = 1.0 / self.node_mass[g.springs[:nsoft, 0]] + 1.0 / self.node_mass[g.springs[:nsoft, 1]]
            compliance[:nsoft] = (compliance[:nsoft] + w * SOLVER_SUBSTEP["jacobi"] ** 2) / p.jacobi_omega
        self.compliance = self._const(compliance)
        # "xpbd": each solved spring's multiplier over a substep's sweeps
        self.lam = mem.field(float, (B, self.n_solved if self.xpbd else 1))
        self.n_items = len(items)
        self.sweep_items = mem.field(ti.i32, self.n_items, n=2, fill=items)
        # per solved spring, for this body's dt: the Jacobi projection's denominator w_i + w_j
        # + alpha / dt^2 (w the ends' inverse masses) and the stiffness a projection
        # realises (``spring_work``), computed once (``_dt_constants``) rather than with
        # two divisions a spring every substep
        self.jacobi_denominator = mem.field(float, self.n_solved)
        # its reciprocal, for the xpbd sweeps' steps: a multiplication where each of a
        # substep's sweeps divided a spring's step by it (``xpbd_step``)
        self.inverse_denominator = mem.field(float, self.n_solved)
        self.work_stiffness = mem.field(float, self.n_solved)
        self.alpha = mem.field(float, self.n_solved)  # compliance / dt^2
        self.rest = self._const(g.rest_lengths)
        self.n_end = len(g.head_nodes)
        self.head_nodes, self.tail_nodes = self._const_int(g.head_nodes), self._const_int(g.tail_nodes)
        self.fiber_mirror = self._const_int(g.fiber_mirror)
        # for the "gauss_seidel" solver's mirrored sweep: each soft spring's mirror image
        self.soft_mirror = self._const_int(soft_mirror(g, self.S - self.n_fibers) if self.gauss_seidel
                                           else np.zeros(1, int))
        self.kind = self._const_int(g.kinds)
        self.ring_of = self._const_int(np.maximum(g.ring_of, 0))
        # an actuated spring's activation: interpolated around the body at its own angle
        # (geometry._sector_position), between sector_of and the next (stored: no modulo
        # per spring and substep)
        self.sector_of = self._const_int(np.maximum(g.sector_of, 0))
        self.sector_next = self._const_int((np.maximum(g.sector_of, 0) + 1) % self.sectors)
        self.sector_frac = self._const(g.sector_frac)
        if self.bend_circle:  # each ring's segments, each bending spring's arc (geometry.ring_arcs)
            ring_seg, arc_start, arc_span = ring_arcs(g)
            self.ring_seg = mem.field(ti.i32, ring_seg.shape, fill=ring_seg)
            self.arc_start, self.arc_span = self._const_int(arc_start), self._const_int(arc_span)
            half_angle = np.pi * arc_span / self.sectors  # half the arc's angle at rest
            self.arc_half_angle = self._const(half_angle)
            self.arc_sin = self._const(np.where(arc_span > 0, np.sin(half_angle), 1.0))
        # the squeezed rings' circumferences as fractions of the rest one
        # (``ring_circumference``), and each ring spring's squeezed length as a fraction of
        # its rest one (``seg_f``: each bending spring sums those of its arc, computed once
        # a substep, not once an arc)
        circle_rings, circle_sectors = (self.rings, self.sectors) if self.bend_circle else (1, 1)
        self.ring_f = mem.field(float, (B, circle_rings))
        self.seg_f = mem.field(float, (B, circle_rings, circle_sectors))
        t = self.terrain
        self.hf = mem.field(float, t.heights.shape, fill=t.heights.astype(self.dtype))
        # friction multiplier, on the same grid
        self.mu_map = mem.field(float, t.friction.shape, fill=t.friction.astype(self.dtype))
        self.hf_nx, self.hf_ny = t.heights.shape
        self.hf_origin = (float(t.origin[0]), float(t.origin[1]))
        self.hf_spacing = float(t.spacing)
        self.plane = (float(t.slope_x), float(t.slope_y))
        self.ring_shape = RingShape(self, mem) if self.ring_shapes else None
        mem.finalize()
        # what reset sets: the positions (twice), all else zero (one kernel: wormfield/device.py)
        self._reset_state = device.Writer(self.x, self.x_prev, self.v, self.f_normal, self.f_friction,
                                          self.in_contact, self.contact_share, self.cmd_c, self.cmd_l, self.act_c,
                                          self.act_l, self.dact_c, self.work)
        self._dt_constants(self.dt)
        self._gravity = tuple(float(c) for c in gravity)
        self.set_gravity(self._gravity)
        # "fused" on the CPU (a worm a task, its springs in series), "wide" elsewhere (the
        # stages parallel over worms x items: mechanics/body_wide.py)
        self.schedule = ("fused" if device.on_cpu() else "wide") if schedule == "auto" else schedule
        self._wide = None
        if self.schedule == "wide" and p.solver in SERIAL_SOLVERS:
            raise ValueError(f"BodyParams.solver = {p.solver!r} runs in the fused schedule only (a sweep in "
                             "series over the springs); use 'jacobi' or 'shape', or kernel_schedule 'fused'")
        if self.schedule == "wide":
            from .body_wide import WideSteps
            self._wide = WideSteps(self)
        self.reset()
        device.remember(self)

    def renew(self) -> None:
        """Back to what the constructor left, its kernels still compiled (how a closed
        ``Simulation`` hands its body on): every field as allocated and filled, the
        attributes as set, the gravity, at rest in the rest shape."""
        device.restore(self)
        self._work_mem.renew()
        if self._mem is not self._work_mem:
            self._mem.renew()
        if self._wide is not None:
            self._wide.renew()
        self._dt_constants(self.dt)
        self.set_gravity(self._gravity)
        self.reset()

    def _const(self, a):
        return self._mem.field(float, len(a), fill=np.asarray(a, self.dtype))

    def _const_int(self, a):
        return self._mem.field(ti.i32, len(a), fill=np.asarray(a, np.int32))

    # --- host interface ----------------------------------------------------------------
    def reset(self, positions=None) -> None:
        """Nodes at ``positions`` ((N, 3) or (batch, N, 3), m; default the rest shape),
        at rest; activations zero."""
        x = self.geometry.rest_positions if positions is None else np.asarray(positions, np.float64)
        x = np.broadcast_to(x, (self.batch, self.N, 3))
        if not np.all(np.isfinite(x)):
            raise ValueError("positions hold non-finite values")
        self._reset_state(x, x, *[0] * (len(self._reset_state.fields) - 2))
        self._rest_lengths_now()
        self.time = 0.0

    def set_gravity(self, g) -> None:
        self.gravity[None] = [float(c) for c in g]

    def set_velocities(self, v) -> None:
        v = np.broadcast_to(np.asarray(v, np.float64), (self.batch, self.N, 3))
        self.v.from_numpy(np.ascontiguousarray(v, self.dtype))

    def set_activation(self, circumferential=None, longitudinal=None) -> None:
        """Commanded activations in [0, 1] on the body grid, shape (batch, rings, sectors)
        or broadcastable; None leaves a group as it is. The actuators follow with the
        time constant ``BodyParams.actuator_tau``."""
        for name, a, f in (("circumferential", circumferential, self.cmd_c),
                           ("longitudinal", longitudinal, self.cmd_l)):
            if a is None:
                continue
            a = np.asarray(a, np.float64)
            try:
                a = np.broadcast_to(a, (self.batch, self.rings, self.sectors))
            except ValueError:
                raise ValueError(f"{name} activation has shape {a.shape}: must broadcast to (batch, rings, "
                                 f"sectors) = ({self.batch}, {self.rings}, {self.sectors})") from None
            if not np.all(np.isfinite(a)) or a.min() < 0 or a.max() > 1:
                raise ValueError(f"{name} activation: values must be in [0, 1]")
            f.from_numpy(np.ascontiguousarray(a, self.dtype))

    def step(self, n: int = 1) -> None:
        """Advance ``n`` substeps of ``dt``."""
        n = int(n)
        if self._wide is not None:
            if n > 0:
                self._wide.step(n)
        elif n > 0 and device.many_steps_per_launch():
            self._advance(n, *self.friction_args())
        else:
            for _ in range(max(n, 0)):
                self._advance(1, *self.friction_args())
        self.count_substeps(n)

    @ti.func
    def command(self, b, k, j, circumferential, longitudinal):
        """Worm b's two actuator commands at ring k, sector j, in [0, 1], set inside a
        kernel (the coupling's readout, wormfield/coupling.py; on the host:
        ``set_activation``). The actuators follow them with their lag."""
        self.cmd_c[b, k, j] = circumferential
        self.cmd_l[b, k, j] = longitudinal

    def count_substeps(self, n: int) -> None:
        """Count ``n`` substeps that another kernel ran through ``advance_worm`` (the
        coupling's launch, wormfield/coupling.py): the body's time, as ``step`` keeps it."""
        self.time += max(int(n), 0) * self.dt

    def friction_args(self) -> tuple:
        """The substep and the friction coefficients, as ``_substeps`` takes them."""
        c = self.contact
        return self.dt, c.mu_static, c.mu_kinetic, c.forward, c.backward, c.sideways

    def positions(self) -> np.ndarray:
        return self.x.to_numpy().astype(np.float64)

    def velocities(self) -> np.ndarray:
        return self.v.to_numpy().astype(np.float64)

    def contacts(self):
        """(in_contact (batch, N) bool, normal force (batch, N, 3) N, friction force
        (batch, N, 3) N), averaged over the substeps of the last ``step``."""
        return (self.in_contact.to_numpy().astype(bool), self.f_normal.to_numpy().astype(np.float64),
                self.f_friction.to_numpy().astype(np.float64))

    def snapshot(self) -> dict:
        """What a record reads, copied to the host in one kernel launch (separate
        ``to_numpy`` calls cost a launch each): x
        (positions), in_contact, f_normal, f_friction (as ``contacts``), contact_share
        (each node's share of the touch), cmd_c, cmd_l (the actuator commands) and work
        (``actuator_work``); float64 arrays."""
        B, N = self.batch, self.N
        grid = (B, self.rings, self.sectors)
        out = dict(x=np.empty((B, N, 3)), in_contact=np.empty((B, N), np.int32), contact_share=np.empty((B, N)),
                   f_normal=np.empty((B, N, 3)), f_friction=np.empty((B, N, 3)), cmd_c=np.empty(grid),
                   cmd_l=np.empty(grid), work=np.empty(B))
        self._snapshot(*out.values())
        out["in_contact"] = out["in_contact"].astype(bool)
        return out

    @ti.kernel
    def _snapshot(self, x: ti.types.ndarray(dtype=ti.f64, ndim=3), contact: ti.types.ndarray(dtype=ti.i32, ndim=2),
                  share: ti.types.ndarray(dtype=ti.f64, ndim=2),
                  fn: ti.types.ndarray(dtype=ti.f64, ndim=3), ft: ti.types.ndarray(dtype=ti.f64, ndim=3),
                  cc: ti.types.ndarray(dtype=ti.f64, ndim=3), cl: ti.types.ndarray(dtype=ti.f64, ndim=3),
                  work: ti.types.ndarray(dtype=ti.f64, ndim=1)):
        ti.loop_config(serialize=self.serial_copies)  # each loop is a dispatch (wormfield/device.py)
        for b, i in ti.ndrange(self.batch, self.N):
            contact[b, i] = self.in_contact[b, i]
            share[b, i] = self.contact_share[b, i]
            for d in ti.static(range(3)):
                x[b, i, d] = self.x[b, i][d]
                fn[b, i, d] = self.f_normal[b, i][d]
                ft[b, i, d] = self.f_friction[b, i][d]
        ti.loop_config(serialize=self.serial_copies)
        for b, k, s in ti.ndrange(self.batch, self.rings, self.sectors):
            cc[b, k, s] = self.cmd_c[b, k, s]
            cl[b, k, s] = self.cmd_l[b, k, s]
        ti.loop_config(serialize=self.serial_copies)
        for b in range(self.batch):
            work[b] = self.work[b]

    def actuator_work(self) -> np.ndarray:
        """(batch,) positive mechanical work of the actuators since the reset, J: per
        substep and actuated spring, max(0, F dr) for a rest-length change dr against
        the spring's force F = k (length - rest) (tension positive; k the stiffness the
        solver realises, see ``spring_work``). A motor
        cannot take energy back, so negative work is not credited."""
        return self.work.to_numpy()

    @property
    def total_mass(self) -> float:
        return float(self.node_mass.sum())

    @property
    def state_bytes(self) -> int:
        """Bytes of Taichi memory the batch's per-worm state holds (the shared constants
        of the geometry and terrain left out)."""
        per_worm = [self.x, self.x_prev, self.x_alt, self.x_cheb, self.v, self.v_undamped, self.f_normal, self.f_friction,
                    self.in_contact, self.contact_share, self.axis, self.ring_centre, self.corr, self.rest_now, self.lam,
                    self.cmd_c, self.cmd_l, self.act_c, self.act_l, self.dact_c, self.ring_f, self.seg_f, self.work]
        return sum(int(np.prod(f.shape)) * _bytes(f) for f in per_worm) + (self._wide.state_bytes if self._wide else 0)

    # --- kernels ----------------------------------------------------------------------
    @ti.func
    def _heightfield(self, u, w):
        """The heightfield's bilinear height at grid coordinates (u, w); 0 outside it."""
        h = 0.0
        if 0.0 <= u and u <= self.hf_nx - 1 and 0.0 <= w and w <= self.hf_ny - 1:
            i = ti.min(ti.cast(ti.floor(u), ti.i32), self.hf_nx - 2)
            j = ti.min(ti.cast(ti.floor(w), ti.i32), self.hf_ny - 2)
            fu, fw = u - i, w - j
            h = ((1 - fu) * (1 - fw) * self.hf[i, j] + fu * (1 - fw) * self.hf[i + 1, j]
                 + (1 - fu) * fw * self.hf[i, j + 1] + fu * fw * self.hf[i + 1, j + 1])
        return h

    @ti.func
    def _ground(self, px, py):
        """Ground height and its gradient (dh/dx, dh/dy) at (px, py)."""
        h = self.plane[0] * px + self.plane[1] * py
        gx, gy = self.plane[0], self.plane[1]
        u = (px - self.hf_origin[0]) / self.hf_spacing
        w = (py - self.hf_origin[1]) / self.hf_spacing
        if 0.0 <= u and u <= self.hf_nx - 1 and 0.0 <= w and w <= self.hf_ny - 1:
            i = ti.min(ti.cast(ti.floor(u), ti.i32), self.hf_nx - 2)
            j = ti.min(ti.cast(ti.floor(w), ti.i32), self.hf_ny - 2)
            fu, fw = u - i, w - j
            h00, h10 = self.hf[i, j], self.hf[i + 1, j]
            h01, h11 = self.hf[i, j + 1], self.hf[i + 1, j + 1]
            h += (1 - fu) * (1 - fw) * h00 + fu * (1 - fw) * h10 + (1 - fu) * fw * h01 + fu * fw * h11
            gx += ((1 - fw) * (h10 - h00) + fw * (h11 - h01)) / self.hf_spacing
            gy += ((1 - fu) * (h01 - h00) + fu * (h11 - h10)) / self.hf_spacing
        return h, gx, gy

    @ti.func
    def _smooth_slope(self, px, py):
        """The ground's slope (dh/dx, dh/dy) differenced across one cell centred on
        (px, py): the way down that a ring's contact is looked for along. The bilinear
        surface's own slope jumps at every edge of its cells, so a ring whose centre lay
        on an edge (the body starts on the line y = 0, one of the grid's) took its way
        down, and so its contact point, from the rounding: worms 1e-15 m apart on rough
        ground were 0.14 mm apart after 10 ms (``studies/body/probe_nudge.py``).
        Differenced across a cell the slope turns continuously with the point; on a
        plane it is the plane's."""
        u = (px - self.hf_origin[0]) / self.hf_spacing
        w = (py - self.hf_origin[1]) / self.hf_spacing
        gx = self.plane[0] + (self._heightfield(u + 0.5, w) - self._heightfield(u - 0.5, w)) / self.hf_spacing
        gy = self.plane[1] + (self._heightfield(u, w + 0.5) - self._heightfield(u, w - 0.5)) / self.hf_spacing
        return gx, gy

    @ti.func
    def _friction_scale(self, px, py):
        """The terrain's friction multiplier at (px, py): the nearest grid node, 1 outside."""
        u = ti.floor((px - self.hf_origin[0]) / self.hf_spacing + 0.5)
        w = ti.floor((py - self.hf_origin[1]) / self.hf_spacing + 0.5)
        scale = 1.0
        if 0.0 <= u and u <= self.hf_nx - 1 and 0.0 <= w and w <= self.hf_ny - 1:
            scale = self.mu_map[ti.cast(u, ti.i32), ti.cast(w, ti.i32)]
        return scale

    @ti.func
    def _at_spring(self, a: ti.template(), b, c):
        """Body-grid array ``a`` (an activation or its change) at spring c's angle."""
        k, f = self.ring_of[c], self.sector_frac[c]
        return (1.0 - f) * a[b, k, self.sector_of[c]] + f * a[b, k, self.sector_next[c]]

    @ti.func
    def ring_circumference(self, b, k):
        """Ring k's squeezed circumference as a fraction of its rest one under the
        activations now, its ring springs' mean factor (``ring_f[b, k]``): the circle
        ``_bend_rest`` puts the ring on; each spring's own factor in ``seg_f``, the arcs'."""
        total = 0.0
        for j in range(self.sectors):
            f = 1.0 - self.squeeze * self._at_spring(self.act_c, b, self.ring_seg[k, j])
            self.seg_f[b, k, j] = f
            total += f
        self.ring_f[b, k] = total / self.sectors

    @ti.func
    def _bend_rest(self, b, c):
        """Ring bending spring (or end cap chord) c's rest length with ``ring_bend_rest =
        "circle"``: the chord of its arc on the circle of the ring's squeezed circumference,
        the arc as long as its ring springs' squeezed rest lengths together (``seg_f``).
        The arc's half angle at rest phi0 grows to phi0 f_arc / f_ring and the circle's
        radius shrinks by f_ring, so the chord is rest f_ring sin(phi0 f_arc / f_ring) /
        sin(phi0); under an even squeeze f_arc = f_ring and the chord is rest f_ring, as
        the local rule gives."""
        k, start, span = self.ring_of[c], self.arc_start[c], self.arc_span[c]
        f_arc = 0.0
        for t in range(span):
            f_arc += self.seg_f[b, k, (start + t) % self.sectors]
        f_arc /= span
        f_ring = self.ring_f[b, k]
        return self.rest[c] * f_ring * ti.sin(self.arc_half_angle[c] * f_arc / f_ring) / self.arc_sin[c]

    @ti.func
    def rest_length(self, b, c):
        """Rest length under the activations: the rings (and their bending springs) shrink
        with the circumferential activation (the bending springs, with ``ring_bend_rest =
        "circle"``, onto their ring's circle: ``_bend_rest``), the longitudinal springs
        with theirs, and the fiber bending springs follow the braid's shape at the
        commanded radius."""
        r = self.rest[c]
        k = self.kind[c]
        if k == RING or k == RING_BEND:
            r *= 1.0 - self.squeeze * self._at_spring(self.act_c, b, c)
            if ti.static(self.bend_circle):
                if k == RING_BEND:
                    r = self._bend_rest(b, c)
        elif k == LONG:
            r *= 1.0 - self.contract * self._at_spring(self.act_l, b, c)
        elif k == FIBER_BEND:
            rho = 1.0 - self.squeeze * self._at_spring(self.act_c, b, c)
            dz = ti.sqrt(ti.max(self.fiber_len ** 2 - (rho * self.fiber_chord) ** 2, 0.0))
            r = ti.sqrt(4.0 * dz * dz + (rho * self.bend_chord) ** 2)
        return r

    @ti.func
    def spring_correction(self, b, c):
        """XPBD multiplier of spring c along its unit direction: node ``ends[c][0]`` moves
        by its inverse mass times it, the other end by its own times the negative."""
        i, j = self.ends[c][0], self.ends[c][1]
        d = self.x[b, i] - self.x[b, j]
        length = d.norm()
        corr = ti.Vector([0.0, 0.0, 0.0])
        if length > 1e-12:
            dlam = -(length - self.rest_now[b, c]) / self.jacobi_denominator[c]
            corr = (dlam / length) * d
        return corr

    @ti.func
    def solve_fiber(self, x: ti.template(), b, c, alpha):
        """A fiber segment on positions ``x``: fixed rest length, one compliance, ``alpha``
        = compliance / dt^2; each end moves by its inverse mass over w_i + w_j + alpha."""
        i, j = self.ends[c][0], self.ends[c][1]
        xi, xj = x[b, i], x[b, j]
        d = xi - xj
        length = d.norm()
        if length > 1e-12:
            wi, wj = self.inv_mass[i], self.inv_mass[j]
            corr = ((self.rest[c] - length) / ((wi + wj + alpha) * length)) * d
            x[b, i] = xi + wi * corr
            x[b, j] = xj - wj * corr

    @ti.func
    def damping_impulse(self, b, c, keep):
        """Spring c's damping: its unit direction n (end 1 to end 0) and dv, each end's
        velocity change along n times its inverse mass being the impulse (0 and a zero
        n for a spring of no length)."""
        i, j = self.ends[c][0], self.ends[c][1]
        d = self.x[b, i] - self.x[b, j]
        length = d.norm()
        n = ti.Vector([0.0, 0.0, 0.0])
        dv = 0.0
        if length > 1e-12:
            n = d * (1.0 / length)
            dv = (1.0 - keep) * (self.v_undamped[b, i] - self.v_undamped[b, j]).dot(n) * self.reduced_mass[c]
        return dv, n

    @ti.func
    def damp_spring(self, b, c, keep):
        dv, n = self.damping_impulse(b, c, keep)
        i, j = self.ends[c][0], self.ends[c][1]
        self.v[b, i] = self.v[b, i] - (self.inv_mass[i] * dv) * n  # an impulse along the spring: momentum kept
        self.v[b, j] = self.v[b, j] + (self.inv_mass[j] * dv) * n

    @ti.func
    def locate_ring_centre(self, b, k):
        """Ring k's centre (for the arcs' contact)."""
        c = ti.Vector([0.0, 0.0, 0.0])
        for j in range(self.sectors):
            c += self.x[b, k * self.sectors + j]
        self.ring_centre[b, k] = c / self.sectors

    @ti.func
    def contact_ring_arcs(self, b, k, dt, mu_s, mu_k, fwd, bwd, side):
        """Ring k's contact on its arcs: the circle's lowest point, on the one arc that
        holds it (``_arc_bottom``; where a dented ring has it on more, the deepest), found
        from the ring as it stands before any correction, then projected out. One touch
        per ring, whatever the order of its arcs: arcs corrected one after the other
        each read what the one before had moved, so that a lowest point close to a node
        touched on both of its arcs in one order and on one in the other, and a run and
        its mirror image parted (tests/physics/test_closed_loop.py). The ring's frame
        (the way down in its plane) is the same for all its arcs and each node's angle
        in it is shared by its two arcs, so both are computed once a ring (a quarter of
        a substep's time when each arc computed its own)."""
        best_i, best_depth = -1, 0.0
        best_wi, best_wj = 0.0, 0.0
        best_p, best_n = ti.Vector([0.0, 0.0, 0.0]), ti.Vector([0.0, 0.0, 1.0])
        a = self.axis[b]
        c = self.ring_centre[b, k]
        gx0, gy0 = self._smooth_slope(c[0], c[1])
        n0 = ti.Vector([-gx0, -gy0, 1.0]).normalized()
        u = -n0 + n0.dot(a) * a  # the way down, in the ring's plane
        if u.norm() > 1e-9:
            u = u.normalized()
            e = a.cross(u)
            first = k * self.sectors
            ri = self._across(b, first, c, a)
            yi, xi = ri.dot(e), ri.dot(u)
            for j in range(self.sectors):
                i = first + j
                rj = self._across(b, self._next_in_ring(i), c, a)
                yj, xj = rj.dot(e), rj.dot(u)
                # an arc can hold the bottom only where its ends' angles from u differ in
                # sign (or one is 0), which needs their sides of u (y) to differ too: so the
                # angles are taken for the two or so arcs of a ring that cross u, not for
                # every arc (the same touches: tests/unit/test_mechanics_units.py; the
                # fidelity figures to the digit in f64, studies/body/results/
                # probe_substep_fidelity_sweeps3.txt), 2 to 5 % sooner a substep
                # (studies/device/results/bench_body_parts_xpbd.txt, "arcs' angles at every node")
                if ti.static(self.arc_angles_everywhere) or yi * yj <= 0.0:
                    found, wi, wj, p, n, depth = self._arc_bottom(ri, rj, ti.atan2(yi, xi), ti.atan2(yj, xj), c, u)
                    if found and depth > best_depth:
                        best_i, best_depth, best_wi, best_wj, best_p, best_n = i, depth, wi, wj, p, n
                ri, yi, xi = rj, yj, xj
        if best_i >= 0:
            self._arc_contact(b, best_i, self._next_in_ring(best_i), best_wi, best_wj, best_p, best_n, best_depth,
                              dt, mu_s, mu_k, fwd, bwd, side)

    @ti.func
    def _next_in_ring(self, i):
        k = i // self.sectors
        return k * self.sectors + (i - k * self.sectors + 1) % self.sectors

    @ti.func
    def _across(self, b, i, c, a):
        """Node i's offset from its ring's centre ``c``, across the body's axis ``a``."""
        r = self.x[b, i] - c
        return r - r.dot(a) * a

    @ti.func
    def _friction_multiplier(self, b, px, py, slip, lt, fwd, bwd, side):
        """The terrain's friction scale at (px, py) times the anisotropy for this slip."""
        mult = self._friction_scale(px, py)
        if lt > 1e-15:
            along = slip.dot(self.axis[b]) / lt
            m_ax = fwd if along > 0 else bwd
            mult *= ti.sqrt((m_ax * along) ** 2 + (side * side) * ti.max(0.0, 1.0 - along * along))
        return mult

    @ti.func
    def _arc_bottom(self, ri, rj, ai, aj, c, u):
        """Where a ring's arc from node i to the next node of its ring touches the ground,
        if it does: (found, wi, wj, the point, the ground's normal there, its depth);
        ``ri``, ``rj`` the two nodes' offsets across the body's axis from the ring's
        centre ``c``, ``ai``, ``aj`` their angles from ``u``, the way down in the ring's
        plane. The fibers between the crossings run round the tube, not straight, so
        each ring's contact surface is the circle through its nodes (about the ring's
        centre, across the body's axis; the radius interpolated between the arc's ends).
        Where the circle's lowest point lies between the two nodes (at node i, or on
        toward the next) and below the ground, that point is the touch (``_arc_contact``
        projects it out and holds it by Coulomb friction, its correction shared by the
        two nodes in proportion to its place between them: the force acts where the ring
        touches, with its moment). With contact at the crossings alone, the section is a
        polygon standing on a line of crossings, which rolls off it
        (mechanics/CALIBRATION.md, "Roll")."""
        found = False
        wi, wj, depth = 0.0, 0.0, 0.0
        p = ti.Vector([0.0, 0.0, 0.0])
        n = ti.Vector([0.0, 0.0, 1.0])
        # the bottom between them (at node i included, at node j left to the next arc)
        if ai * aj <= 0.0 and aj != 0.0 and ti.abs(ai - aj) < math.pi:
            t = ai / (ai - aj)
            wi, wj = 1.0 - t, t
            p = c + (wi * ri.norm() + wj * rj.norm()) * u
            h, gx, gy = self._ground(p[0], p[1])
            n = ti.Vector([-gx, -gy, 1.0]).normalized()
            phi = (p[2] - self.node_radius - h) * n[2]
            if phi < 0.0:
                found, depth = True, -phi
        return found, wi, wj, p, n, depth

    @ti.func
    def _arc_contact(self, b, i, j, wi, wj, p, n, depth, dt, mu_s, mu_k, fwd, bwd, side):
        """Project the touching point ``p`` of the arc from node i to node j (weights wi, wj
        by its place between them) out of the ground by ``depth`` along ``n``, then
        Coulomb friction on the point's motion, the two nodes' interpolated. The point
        has the mass of the two nodes as their weights see it: moving it by d moves node
        i by m_i^-1 wi d / (m_i^-1 wi^2 + m_j^-1 wj^2) (the point's inverse mass in the
        denominator), and the corrections act as one force at the point."""
        point = 1.0 / (self.inv_mass[i] * wi * wi + self.inv_mass[j] * wj * wj)
        si, sj = self.inv_mass[i] * wi * point, self.inv_mass[j] * wj * point  # each node's share
        xi = self.x[b, i] + (si * depth) * n
        xj = self.x[b, j] + (sj * depth) * n
        slip = wi * (xi - self.x_prev[b, i]) + wj * (xj - self.x_prev[b, j])
        slip -= slip.dot(n) * n
        lt = slip.norm()
        mult = self._friction_multiplier(b, p[0], p[1], slip, lt, fwd, bwd, side)
        held = slip  # static: the point held where it was (tangentially)
        if lt > mu_s * mult * depth:
            held = slip * ti.min(mu_k * mult * depth / lt, 1.0)
        for q in ti.static(range(2)):
            node = i if q == 0 else j
            share = si if q == 0 else sj
            scale = self.mass[node] / (dt * dt)
            self.f_normal[b, node] = self.f_normal[b, node] + scale * share * depth * n
            self.f_friction[b, node] = self.f_friction[b, node] - scale * share * held
        self.x[b, i] = xi - si * held
        self.x[b, j] = xj - sj * held
        self.in_contact[b, i if wi >= wj else j] = 1
        self.contact_share[b, i] = ti.max(self.contact_share[b, i], wi)
        self.contact_share[b, j] = ti.max(self.contact_share[b, j], wj)

    @ti.func
    def contact_node(self, b, i, dt, mu_s, mu_k, fwd, bwd, side):
        p = self.x[b, i]
        h, gx, gy = self._ground(p[0], p[1])
        n = ti.Vector([-gx, -gy, 1.0]).normalized()
        phi = (p[2] - self.node_radius - h) * n[2]  # distance along the normal (exact on a plane)
        if phi < 0.0:
            self.in_contact[b, i] = 1
            self.contact_share[b, i] = 1.0
            dn = -phi
            p += dn * n
            slip = p - self.x_prev[b, i]
            slip -= slip.dot(n) * n  # tangential motion over this substep
            lt = slip.norm()
            mult = self._friction_multiplier(b, p[0], p[1], slip, lt, fwd, bwd, side)
            before = p
            if lt <= mu_s * mult * dn:
                p -= slip  # static: held exactly where it was (tangentially)
            else:
                p -= slip * ti.min(mu_k * mult * dn / lt, 1.0)
            scale = self.mass[i] / (dt * dt)
            self.f_normal[b, i] = self.f_normal[b, i] + scale * dn * n
            self.f_friction[b, i] = self.f_friction[b, i] + scale * (p - before)
            self.x[b, i] = p

    @ti.kernel
    def _dt_constants(self, dt: float):
        """The solved springs' constants for the body's dt (the one ``friction_args``
        passes to the substeps), and the swept fibers' rest lengths, which no activation
        changes (``_rest_lengths_and_work`` sets the soft springs' each substep)."""
        if ti.static(self.ring_shapes):
            self.ring_shape.set_dt(dt)
        for b, c in ti.ndrange(self.batch, (self.S - self.n_fibers, self.n_solved)):
            self.rest_now[b, c] = self.rest[c]
        for c in range(self.n_solved):
            alpha = self.compliance[c] / (dt * dt)
            w = self.inv_mass[self.ends[c][0]] + self.inv_mass[self.ends[c][1]]
            self.alpha[c] = alpha
            self.jacobi_denominator[c] = w + alpha
            self.inverse_denominator[c] = 1.0 / (w + alpha)
            if ti.static(self.xpbd):  # the sweeps converge to the springs' own stiffness
                self.work_stiffness[c] = 1.0 / self.compliance[c]
            else:
                self.work_stiffness[c] = self.jacobi_omega / (self.compliance[c] + w * dt * dt)

    @ti.func
    def _rest_lengths_and_work(self, b):
        """The soft springs' rest lengths under this substep's activations, kept in
        ``rest_now`` for the solve (computed once a substep, not twice), where they replace
        the last substep's; returns the actuators' positive work of the substep
        (``spring_work``: each rest length's change is the last one less this one). With
        ``ring_bend_rest = "circle"`` the rings' circles first (``ring_circumference``)."""
        if ti.static(self.bend_circle):
            for k in range(self.rings):
                self.ring_circumference(b, k)
        w = ti.cast(0.0, ti.f64)
        for c in range(self.S - self.n_fibers):
            rest = self.rest_length(b, c)
            w += self.spring_work(b, c, self.rest_now[b, c], rest)
            self.rest_now[b, c] = rest
        return w

    @ti.kernel
    def _rest_lengths_now(self):
        """``rest_now`` under the activations as they stand, as a substep sets it
        (``reset``: the first substep's work takes each rest length's change from it);
        the work the pass returns belongs to no substep and is dropped."""
        for b in range(self.batch):
            self._rest_lengths_and_work(b)

    @ti.func
    def spring_work(self, b, c, before, rest):
        """Positive work of this substep's rest-length change of spring c, if actuated
        (rings and their bending springs, longitudinal springs): the change, the rest
        length ``before`` it (the last substep's) less the one after (``rest``; a bending
        spring's on its ring's circle), times the tension the spring closed the last
        substep with. Jacobi and ring matching: its
        stretch at the substep's start positions from the rest length before the change,
        at the stiffness one Jacobi projection per substep gives a soft spring, omega /
        (compliance + (w_i + w_j) dt^2) (tests/physics/test_body.py). xpbd: its
        multiplier, -lambda / dt^2 (the force the solve applied; the stretch after the
        fibers' pass is not). Not the tension after the change: that adds stiffness x
        change^2 a substep, energy the change puts in at fixed positions and the solve
        spends, which grows with the substep (these springs are stiff, and their stretch
        is of the order of one substep's change); counted so, the default crawl's mean
        power read 2.1x what it reads now and xpbd's at 1 ms 8.3x (mechanics/CALIBRATION.md,
        "The actuators' power")."""
        w = ti.cast(0.0, ti.f64)
        k = self.kind[c]
        if k == RING or k == RING_BEND or k == LONG:
            i, j = self.ends[c][0], self.ends[c][1]
            shrink = before - rest  # how much the rest length fell this substep
            tension = 0.0
            if ti.static(self.xpbd):  # -lambda / dt^2, with alpha = compliance / dt^2
                tension = -self.lam[b, c] * self.alpha[c] * self.work_stiffness[c]
            else:
                tension = ((self.x[b, i] - self.x[b, j]).norm() - before) * self.work_stiffness[c]
            w = ti.cast(ti.max(tension * shrink, 0.0), ti.f64)
        return w

    @ti.func
    def soft_springs_jacobi(self, b):
        """All soft-spring corrections from the same positions, then applied: their sum
        exerts no torque (a Gauss-Seidel sweep over these compliant, mutually inconsistent
        constraints leaves a chiral residual that spins the braid up)."""
        nsoft = self.S - self.n_fibers
        for c in range(nsoft):
            self.corr[b, c] = self.spring_correction(b, c)
        for c in range(nsoft):
            i, j = self.ends[c][0], self.ends[c][1]
            corr = self.jacobi_omega * self.corr[b, c]
            self.x[b, i] = self.x[b, i] + self.inv_mass[i] * corr
            self.x[b, j] = self.x[b, j] - self.inv_mass[j] * corr

    @ti.func
    def solve_soft_springs(self, b):
        """The soft springs by the body's solver: Jacobi passes, mirrored Gauss-Seidel
        sweeps or the xpbd sweeps (the ring matching follows in ``advance_worm``)."""
        if ti.static(self.xpbd):
            self._soft_springs_xpbd(b)
        elif ti.static(self.gauss_seidel):
            self._soft_springs_gauss_seidel(b)
        else:
            self._soft_springs(b)

    @ti.func
    def _soft_springs_gauss_seidel(self, b):
        """``soft_passes`` Gauss-Seidel sweeps over the soft springs in their order on
        ``x`` and, from the same start, in its mirror image on ``x_alt``, averaged (as
        ``fibers_mirrored``: one order's handedness spins the braid, the pair's
        cancels); each projection over-relaxed by ``sor_omega``."""
        nsoft = self.S - self.n_fibers
        for i in range(self.N):
            self.x_alt[b, i] = self.x[b, i]
        for _pass in range(self.soft_passes):
            for c in range(nsoft):
                self._solve_soft(self.x, b, c)
                self._solve_soft(self.x_alt, b, self.soft_mirror[c])
        for i in range(self.N):
            self.x[b, i] = 0.5 * (self.x_alt[b, i] + self.x[b, i])

    @ti.func
    def _solve_soft(self, x: ti.template(), b, c):
        """Soft spring c projected on positions ``x`` (XPBD, its rest length now)."""
        i, j = self.ends[c][0], self.ends[c][1]
        xi, xj = x[b, i], x[b, j]
        d = xi - xj
        length = d.norm()
        if length > 1e-12:
            corr = (self.sor_omega * (self.rest_now[b, c] - length) / (self.jacobi_denominator[c] * length)) * d
            x[b, i] = xi + self.inv_mass[i] * corr
            x[b, j] = xj - self.inv_mass[j] * corr

    @ti.func
    def _soft_springs_xpbd(self, b):
        """``soft_passes`` XPBD sweeps over the soft springs in mirror-closed colours
        (``sweep_items``; a sweep is its own mirror image), each spring's multiplier
        carried from sweep to sweep, from 0 each substep, and half-way through them
        (before sweep ``soft_passes // 2``) one primal restart (``restart_positions``):
        with three sweeps at 1 ms (the default) the crawl's fidelity figures are met, as with four
        (mechanics/CALIBRATION.md, "A whole-body solve at 1 ms"). Sweeps alone converge
        to the substep's implicit solution only in the linear regime: they move the
        nodes along each spring's direction of the moment, and in the crawl the body's
        internal forces (the squeezed rings against the fibers) are rebuilt every
        substep in moves large against the net one, so they end far from it (0.2 to
        1.2 of its motion, whatever the order: ``studies/body/probe_implicit.py
        --one-substep``), and the prescribed turn falls from 16 degrees to 5 at 1 ms.
        The restart brings it back."""
        for i in range(self.N):
            self.x_alt[b, i] = self.x[b, i]  # the predicted positions, x~ (x_alt is free until the fibers)
        for c in range(self.n_solved):
            self.lam[b, c] = 0.0
        for sweep in range(self.soft_passes):
            if sweep > 0 and sweep == self.soft_passes // 2:
                self.restart_positions(b)
            for item in range(self.n_items):
                self.sweep_item(b, item)

    @ti.func
    def restart_positions(self, b):
        """Backward Euler's positions for the multipliers so far: x = x~ + M^-1 sum
        grad C(x) lambda, each spring's along its direction now (``corr``), the nodes moved
        item by item in the sweep's colours (so that the restart is its own mirror
        image, as a sweep is)."""
        for c in range(self.n_solved):
            self.corr[b, c] = self.multiplier_move(b, c)
        for i in range(self.N):
            self.x[b, i] = self.x_alt[b, i]
        for item in range(self.n_items):
            self.restart_item(b, item)

    @ti.func
    def multiplier_move(self, b, c):
        """Soft spring c's multiplier along its direction as it stands (end 0's way)."""
        i, j = self.ends[c][0], self.ends[c][1]
        d = self.x[b, i] - self.x[b, j]
        length = d.norm()
        move = ti.Vector([0.0, 0.0, 0.0])
        if length > 1e-12:
            move = (self.lam[b, c] / length) * d
        return move

    @ti.func
    def xpbd_step(self, b, c, xi, xj):
        """Soft spring c's XPBD step from its ends' positions ``xi`` (node ``ends[c][0]``)
        and ``xj``: its correction along the spring (end 0 moves by its inverse mass times
        it, the other by its own times the negative), the multiplier updated. The step is
        -(C + alpha lambda) / (w_i + w_j + alpha) (Macklin et al. 2016)."""
        d = xi - xj
        length = d.norm()
        corr = ti.Vector([0.0, 0.0, 0.0])
        if length > 1e-12:
            lam = self.lam[b, c]
            dlam = -(length - self.rest_now[b, c] + self.alpha[c] * lam) * self.inverse_denominator[c]
            self.lam[b, c] = lam + dlam
            corr = (dlam / length) * d
        return corr

    @ti.func
    def sweep_item(self, b, item):
        """One item of the xpbd sweep: a spring alone, or a spring and its mirror image
        that share a node, both steps taken from the same positions. A spring alone (nine
        items in ten) moves its ends from the positions its step read: the compiler
        cannot tell that the multiplier's store leaves the ends and the positions as they
        were, and reading them again (``_move_item``, as a pair does) cost 2 % of a
        substep (``python studies/device/bench_body_parts.py --solver xpbd``, "singles as
        pairs", the steadier of the two runs in
        studies/device/results/bench_body_parts_xpbd.txt); the same arithmetic, to the bit."""
        c, m = self.sweep_items[item][0], self.sweep_items[item][1]
        i, j = self.ends[c][0], self.ends[c][1]
        xi, xj = self.x[b, i], self.x[b, j]
        ci = self.xpbd_step(b, c, xi, xj)
        if m < 0:
            self.x[b, i] = xi + self.inv_mass[i] * ci
            self.x[b, j] = xj - self.inv_mass[j] * ci
        else:
            k, l_ = self.ends[m][0], self.ends[m][1]
            self._move_item(b, c, m, ci, self.xpbd_step(b, m, self.x[b, k], self.x[b, l_]))

    @ti.func
    def restart_item(self, b, item):
        """One item of the primal restart: its springs' ``corr`` (``multiplier_move``)."""
        c, m = self.sweep_items[item][0], self.sweep_items[item][1]
        cm = ti.Vector([0.0, 0.0, 0.0])
        if m >= 0:
            cm = self.corr[b, m]
        self._move_item(b, c, m, self.corr[b, c], cm)

    @ti.func
    def _move_item(self, b, c, m, ci, cm):
        """An item's nodes moved by its springs' corrections (end 0 by its inverse mass
        times the correction, end 1 by the negative); a pair's shared node by the sum of
        both (in either order the same sum: the pair is its own mirror image)."""
        i, j = self.ends[c][0], self.ends[c][1]
        if m < 0:
            self.x[b, i] = self.x[b, i] + self.inv_mass[i] * ci
            self.x[b, j] = self.x[b, j] - self.inv_mass[j] * ci
        else:
            k, l_ = self.ends[m][0], self.ends[m][1]
            di, dj = self.inv_mass[i] * ci, -self.inv_mass[j] * ci
            dk, dl = self.inv_mass[k] * cm, -self.inv_mass[l_] * cm
            xi, xj, xk, xl = self.x[b, i], self.x[b, j], self.x[b, k], self.x[b, l_]
            self.x[b, i] = xi + (di + (dk if k == i else (dl if l_ == i else ti.Vector([0.0, 0.0, 0.0]))))
            self.x[b, j] = xj + (dj + (dk if k == j else (dl if l_ == j else ti.Vector([0.0, 0.0, 0.0]))))
            self.x[b, k] = xk + (dk + (di if i == k else (dj if j == k else ti.Vector([0.0, 0.0, 0.0]))))
            self.x[b, l_] = xl + (dl + (di if i == l_ else (dj if j == l_ else ti.Vector([0.0, 0.0, 0.0]))))

    @ti.func
    def _soft_springs(self, b):
        """``soft_passes`` Jacobi passes, Chebyshev-weighted where ``chebyshev``: each
        pass's result y mixed with the iterate two passes back, omega (y - x_k-1) + x_k-1;
        the weights sum to one, so momentum is kept as each pass keeps it."""
        if ti.static(self.chebyshev):
            for i in range(self.N):
                self.x_cheb[b, i] = self.x[b, i]
        for p in ti.static(range(self.soft_passes)):
            if ti.static(self.chebyshev and p > 0):
                for i in range(self.N):
                    self.x_alt[b, i] = self.x[b, i]
            self.soft_springs_jacobi(b)
            if ti.static(self.chebyshev and p > 0):
                w = ti.static(self.chebyshev_omega[p])
                for i in range(self.N):
                    self.x[b, i] = w * (self.x[b, i] - self.x_cheb[b, i]) + self.x_cheb[b, i]
                    self.x_cheb[b, i] = self.x_alt[b, i]

    @ti.func
    def fibers_mirrored(self, b, alpha):
        """Gauss-Seidel over the fibers (last in the spring order), swept in their order and
        in its mirror image (y -> -y) from the same start, and averaged: an order has a
        handedness, and the two sweeps' residual torques cancel; both keep momentum.
        The two sweeps run interleaved, one on ``x`` and the mirrored one on ``x_alt``: each
        is a chain of dependent steps, and two independent chains keep the core busier
        (the same arithmetic as one sweep after the other)."""
        nsoft = self.S - self.n_fibers
        for i in range(self.N):
            self.x_alt[b, i] = self.x[b, i]
        for _pass in range(self.fiber_passes):
            for c in range(self.n_fibers):
                self.solve_fiber(self.x, b, nsoft + c, alpha)
                self.solve_fiber(self.x_alt, b, nsoft + self.fiber_mirror[c], alpha)
        for i in range(self.N):
            self.x[b, i] = 0.5 * (self.x_alt[b, i] + self.x[b, i])

    @ti.kernel
    def _advance(self, n: ti.i32, dt: float, mu_s: float, mu_k: float, fwd: float, bwd: float, side: float):
        self._substeps(n, dt, mu_s, mu_k, fwd, bwd, side)

    @ti.func
    def _substeps(self, n, dt, mu_s, mu_k, fwd, bwd, side):
        """``n`` substeps of every worm (also run inside the coupled control step's kernel,
        wormfield/coupling.py). Worms are independent: the parallel loop, one worm per
        CPU task (wormfield/device.py)."""
        for t in range(self.batch * self.stride):
            if t % self.stride == 0:
                for b in range(self.batch):
                    if b == t // self.stride:
                        self.advance_worm(self.worm(b), n, dt, mu_s, mu_k, fwd, bwd, side)

    @ti.func
    def worm(self, b):
        """Worm index ``b`` as the fused schedule hands it to ``advance_worm``: plus a zero
        read from memory, so that the compiler cannot take it for a constant. In a batch
        of one b is 0, and under Taichi's fast math LLVM then folds and contracts the
        substep's arithmetic otherwise than for a batch of two or more: in f32 the xpbd
        body's worm alone ended 1.9e-4 m from the same worm in a batch after 300
        substeps, and a sweep's row depended on which runs shared its unit
        (``python studies/device/bench_batch_index.py``, its runs in
        studies/device/results/bench_batch_index.txt: the distance both ways, 0 with this
        index, and the cost, 2 to 5 % of a substep in the best blocks and within this
        machine's spread in the medians). The field keeps an index of known range: it
        vectorises on it (fields/field.py)."""
        return b + self.zero[None]

    @ti.func
    def advance_worm(self, b, n, dt, mu_s, mu_k, fwd, bwd, side):
        """``n`` substeps of worm ``b`` alone, inside a kernel (serial: one thread runs
        them): what ``step`` runs for every worm, and what the coupling's kernel runs
        between the field's steps. ``dt`` s and the friction coefficients as
        ``friction_args()`` gives them; the worm's commands ``cmd_c``, ``cmd_l``
        (batch, rings, sectors), in [0, 1], are read as they stand."""
        self.begin_worm(b)
        keep = self.damping_keep(dt)
        fiber_alpha = self.geometry.params.fiber_compliance / (dt * dt)
        work = ti.cast(0.0, ti.f64)
        for sub in range(n):
            for k, j in ti.ndrange(self.rings, self.sectors):
                self.actuator_cell(b, k, j, dt)
            work += self._rest_lengths_and_work(b)
            for i in range(self.N):
                self.predict_node(b, i, dt)
            self.solve_soft_springs(b)
            if ti.static(self.ring_shapes):
                ring_work = ti.cast(0.0, ti.f64)
                for k in range(self.rings):
                    ring_work += self.ring_shape.match(self, b, k)
                work += ring_work
            if ti.static(not self.fibers_swept):
                self.fibers_mirrored(b, fiber_alpha)
            for i in range(self.N):
                self.clear_contact_node(b, i)
            if ti.static(self.arcs):  # the rings' lowest points first, then any node still in the ground
                for k in range(self.rings):
                    self.locate_ring_centre(b, k)
                for k in range(self.rings):
                    self.contact_ring_arcs(b, k, dt, mu_s, mu_k, fwd, bwd, side)
            for i in range(self.N):
                self.contact_node(b, i, dt, mu_s, mu_k, fwd, bwd, side)
            for i in range(self.N):
                self.velocity_node(b, i, dt)
            for c in range(self.S):
                self.damp_spring(b, c, keep)
        for i in range(self.N):
            self.average_forces_node(b, i, n)
        self.work[b] = self.work[b] + work

    # --- the substep's stages, item by item. The ti.funcs without a leading underscore,
    # here and above (rest_length, spring_correction, solve_fiber, damping_impulse,
    # spring_work, locate_ring_centre, contact_ring_arcs, contact_node), are the interface
    # both schedules build a substep from (``advance_worm`` in series,
    # ``mechanics/body_wide.py`` a parallel loop a stage), each for one item (a worm, a
    # node, a spring, a ring, an actuator cell); damp_spring, soft_springs_jacobi and
    # fibers_mirrored are the fused schedule's passes, public so that a study can replace
    # them (studies/device/bench_body_parts.py); those with one are the fused schedule's
    # own. ----
    @ti.func
    def begin_worm(self, b):
        """At the start of a ``step`` call: the body's axis (the anisotropy's), the forces
        cleared for the call's average."""
        head = ti.Vector([0.0, 0.0, 0.0])
        tail = ti.Vector([0.0, 0.0, 0.0])
        for j in range(self.n_end):
            head += self.x[b, self.head_nodes[j]]
            tail += self.x[b, self.tail_nodes[j]]
        self.axis[b] = (head - tail).normalized()
        for i in range(self.N):
            self.f_normal[b, i] = ti.Vector([0.0, 0.0, 0.0])
            self.f_friction[b, i] = ti.Vector([0.0, 0.0, 0.0])

    @ti.func
    def damping_keep(self, dt):
        """The share of a spring's relative velocity its damping keeps over a substep."""
        return ti.max(0.0, 1.0 - self.geometry.params.damping * dt)

    @ti.func
    def actuator_cell(self, b, k, j, dt):
        """Ring k, sector j's actuators one substep toward their commands."""
        follow = ti.min(dt / self.actuator_tau, 1.0)
        ac, al = self.act_c[b, k, j], self.act_l[b, k, j]
        dc, dl = follow * (self.cmd_c[b, k, j] - ac), follow * (self.cmd_l[b, k, j] - al)
        self.act_c[b, k, j] = ac + dc
        self.act_l[b, k, j] = al + dl
        self.dact_c[b, k, j] = dc

    @ti.func
    def predict_node(self, b, i, dt):
        drag_keep = ti.max(0.0, 1.0 - self.geometry.params.drag * dt)
        self.v[b, i] = self.v[b, i] * drag_keep + self.gravity[None] * dt
        self.x_prev[b, i] = self.x[b, i]
        self.x[b, i] = self.x[b, i] + self.v[b, i] * dt

    @ti.func
    def clear_contact_node(self, b, i):
        self.in_contact[b, i] = 0
        self.contact_share[b, i] = 0.0

    @ti.func
    def velocity_node(self, b, i, dt):
        self.v[b, i] = (self.x[b, i] - self.x_prev[b, i]) / dt
        self.v_undamped[b, i] = self.v[b, i]

    @ti.func
    def average_forces_node(self, b, i, n):
        self.f_normal[b, i] = self.f_normal[b, i] / n
        self.f_friction[b, i] = self.f_friction[b, i] / n
