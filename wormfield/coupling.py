"""Field -> body on the device: E of each group, resampled onto the body grid, becomes
that group's actuator command, without a host round trip (the host path,
``sensors.GridMap.to_body`` + ``Body.set_activation``, costs a copy each way every
control step).

The resampling is the same linear map as ``GridMap.to_body``, after an optional blur of
E along the body (``blur``), done as the map is, axis by axis: along the body onto
each ring (2 field cells a ring without the blur, about 62 with a blur of 10 cells),
then around it onto each sector (2 columns), from (index, weight) lists. Axis by axis a
blurred body cell costs its ring's share of the 62 x 8 multiply-adds instead of 62 x 2
of its own (3 x fewer for the default grids).

Open loop the field never reads the body, so it runs a block of control steps ahead
(``run_ahead``): in one launch the body takes the commands the field queued in the
launch before while the field computes the next block's, two CPU tasks per worm. One
worm then keeps two cores busy (``python studies/device/profile_run.py``, part 2, times the
launch of a record interval; ``wormfield perf``'s coupled rows, the whole run).
"""

import numpy as np
import taichi as ti

from wormfield import device
from wormfield.device import FieldGroup

from wormfield.sensors import GridMap


AHEAD_MOST = 10  # control steps the field may run ahead of the body: a default record interval
QUEUE = 2 * AHEAD_MOST  # the body takes from one end while the field adds at the other


def blur_rows(W: np.ndarray, sd: float) -> np.ndarray:
    """``W`` (rows, n), a map with few weights a row (the readout onto the rings), times a
    Gaussian blur along the body of ``sd`` field cells: cut at 3 sd, each row renormalised
    over the cells that exist (no weight beyond the ends); ``W`` itself for sd = 0. Row i
    of the blur is built only where ``W`` uses it, so memory grows with n, not n^2
    (``blur_rows(np.eye(n), sd)`` is the whole (n, n) blur)."""
    if sd == 0:
        return W.copy()
    n, reach = W.shape[1], int(np.ceil(3 * sd))
    out = np.zeros_like(W)
    for k, i in zip(*np.nonzero(W)):
        j = np.arange(max(0, i - reach), min(n, i + reach + 1))
        g = np.exp(-0.5 * ((i - j) / sd) ** 2)
        out[k, j] += W[k, i] * g / g.sum()
    return out


def taps_of(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row k of the map ``M`` as (column index, weight) lists, padded with weight 0 to
    the longest row: (rows, taps) int32, (rows, taps)."""
    taps = max(1, max(np.count_nonzero(row) for row in M))
    idx, w = np.zeros((M.shape[0], taps), np.int32), np.zeros((M.shape[0], taps))
    for k, row in enumerate(M):
        nz = np.nonzero(row)[0]
        idx[k, :len(nz)], w[k, :len(nz)] = nz, row[nz]
    return idx, w


@ti.data_oriented
class FieldToBody:
    def __init__(self, field, body, grid: GridMap, blur: float = 0.0):
        """``blur``: the standard deviation, in field cells, of a Gaussian blur of E along
        the body before the commands (``blur_rows``; 0: none)."""
        self.field, self.body = field, body
        A = blur_rows(grid.to_body_axial, blur)  # (rings, n_axial)
        C = grid.to_body_circ  # (sectors, n_circ)
        (a_idx, a_w), (c_idx, c_w) = taps_of(A), taps_of(C)
        rings, sectors = self.rings, self.sectors = A.shape[0], C.shape[0]
        self.n_circ = C.shape[1]
        self.taps = a_idx.shape[1] * c_idx.shape[1]  # the field cells a body cell's command reads
        self._mem = mem = FieldGroup()  # one SNode tree (wormfield/device.py)
        self.a_idx = mem.field(ti.i32, a_idx.shape, fill=a_idx)
        self.a_w = mem.field(float, a_w.shape, fill=a_w.astype(body.dtype))
        self.c_idx = mem.field(ti.i32, c_idx.shape, fill=c_idx)
        self.c_w = mem.field(float, c_w.shape, fill=c_w.astype(body.dtype))
        self.ring_e = mem.field(float, (2, body.batch, self.rings, self.n_circ))  # E along the body, onto the rings
        self.squeeze = mem.field(float, (body.batch, rings, sectors), fill=np.ones((body.batch, rings, sectors), body.dtype))
        # running the field ahead of the body (run_ahead): the queued commands, a ring of
        # QUEUE control steps, and the field's state at the body's time
        self.queue_c = mem.field(float, (body.batch, QUEUE, rings, sectors))
        self.queue_l = mem.field(float, (body.batch, QUEUE, rings, sectors))
        self.held = mem.field(float, (2, 3, field.B, field.N, field.M))
        mem.finalize()
        self.serial_copies = device.serial_copies()
        self.by_worm = device.on_cpu()  # ``apply``'s loop
        self.ahead, self.head, self._ahead_field_steps = 0, 0, 0  # control steps queued; the body's next slot
        device.remember(self)

    def renew(self) -> None:
        """Back to what the constructor left, its kernels still compiled (after its
        field's and body's own ``renew``: how a closed ``Simulation`` hands it on)."""
        device.restore(self)
        self._mem.renew()

    @property
    def state_bytes(self) -> int:
        """Bytes of Taichi memory the coupling holds per batch: the queued commands, the
        held field state, the squeeze and E on the rings (the resampling's tables left
        out)."""
        size = np.dtype(self.body.dtype).itemsize
        return size * sum(int(np.prod(f.shape)) for f in (self.queue_c, self.queue_l, self.held, self.squeeze,
                                                          self.ring_e))

    def set_squeeze(self, gains) -> None:
        """Per worm, ring and sector, the factor on the circumferential commands (the
        turn's weaker side, ``wormfield.descending.squeeze``); shape (batch, rings,
        sectors), in [0, 1]."""
        g = np.broadcast_to(np.asarray(gains, np.float64), self.squeeze.shape)
        if not np.all((g >= 0) & (g <= 1)):
            raise ValueError("squeeze gains must lie in [0, 1]")
        self.squeeze.from_numpy(np.ascontiguousarray(g, self.body.dtype))

    def advance(self, field_steps: int, substeps: int, control_steps: int = 1) -> None:
        """``control_steps`` control steps, each the field's steps, its E onto the actuator
        commands, the body's substeps: the same as ``field.step``, ``apply``, ``body.step``
        one after the other, control step after control step, each worm in one CPU task,
        in launches of up to ``AHEAD_MOST`` control steps (the feedback path: the host
        reads the sensors between control steps). Nothing is left ahead. Only for the
        field's fused schedule."""
        if self.ahead:
            raise RuntimeError("the field runs ahead of the body: rewind() first")
        while control_steps > 0:
            n = min(control_steps, AHEAD_MOST)
            self._launch(n, n, field_steps, substeps, chained=True)
            control_steps -= n

    def run_ahead(self, body_count: int, field_count: int, field_steps: int, substeps: int) -> None:
        """One kernel launch: the body takes the ``body_count`` control steps the field
        ran ahead of it (all of them: ``body_count == ahead``), their queued commands,
        while the field runs ``field_count`` control steps further ahead under the
        descending signals set now, their commands queued. Each worm's body and field
        are two CPU tasks, so one worm keeps two threads busy (the body's substeps and
        the field's steps take about the same time). Bit for bit the same as the steps
        one after the other: the field's steps never read the body (open loop). While
        the field runs ahead, ``held`` keeps its state at the body's time (the record's)."""
        if body_count != self.ahead:
            raise ValueError(f"body_count = {body_count}: the body takes all {self.ahead} control steps queued")
        if not 0 <= field_count <= AHEAD_MOST:
            raise ValueError(f"field_count = {field_count}: must be in [0, {AHEAD_MOST}]")
        self._launch(body_count, field_count, field_steps, substeps, chained=False)
        self.ahead, self._ahead_field_steps = field_count, field_steps

    def _launch(self, body_count: int, field_count: int, field_steps: int, substeps: int, chained: bool) -> None:
        """One launch of ``_run_ahead``, then the host's counters: the field's steps, the
        body's time, the queue's head."""
        if self.field.schedule != "fused":
            raise ValueError("FieldToBody needs the field's fused schedule; use field.step, apply and body.step")
        self._run_ahead(int(chained), body_count, self.head, field_count, (self.head + self.ahead) % QUEUE,
                        field_steps, self.field.n_steps, substeps, *self.body.friction_args())
        self.field.count_steps(field_count * field_steps)
        for _ in range(body_count):  # the same sum as one control step at a time
            self.body.count_substeps(substeps)
        self.head = (self.head + body_count) % QUEUE

    def rewind(self) -> None:
        """Drop what the field ran ahead: its state back to ``held``, the body's time."""
        if self.ahead:
            self._restore()
            self.field.count_steps(-self.ahead * self._ahead_field_steps)
            self.ahead = 0

    def reset(self) -> None:
        """Nothing queued (after the field's and the body's own reset)."""
        self.ahead, self.head = 0, 0

    def field_state(self) -> np.ndarray:
        """The field's whole state at the body's time, (2, 3, batch, n_axial, n_circ):
        ``held`` while the field runs ahead, else the field's own."""
        return device.read(self.held) if self.ahead else self.field.read_all()

    @ti.kernel
    def _run_ahead(self, chained: ti.i32, body_count: ti.i32, body_at: ti.i32, field_count: ti.i32,
                   field_at: ti.i32, field_steps: ti.i32, step0: ti.i32, substeps: ti.i32, dt: float,
                   mu_s: float, mu_k: float, fwd: float, bwd: float, side: float):
        """Two tasks per worm: the body's (even), the field's (odd), each over its own
        control steps. ``chained``: the body's task runs the field's step before each of
        its own, from the queue slot it has just filled, and the field's task idles (the
        control steps in series, nothing ahead). One call site each for the field's and
        the body's steps: each is inlined once (they take most of the compile time)."""
        stride = self.body.stride  # the parallel loop over tasks, as the body's and the field's own
        for t in range(2 * self.body.batch * stride):
            if t % stride == 0:
                task = t // stride
                for b in range(self.body.batch):  # an index of known range (see fields/field.py)
                    if b == task // 2:
                        body_task = task % 2 == 0
                        runs_field = (chained == 1 and body_task) or (chained == 0 and not body_task)
                        if chained == 0 and not body_task and field_count > 0:
                            self._hold_worm(b)
                        for k in range(ti.max(body_count, field_count)):
                            if runs_field and k < field_count:
                                self.field.advance_worm(b, field_steps, step0 + k * field_steps)
                                self._readout_worm(b, (field_at + k) % QUEUE, True)
                            if body_task and k < body_count:
                                self._take_commands(b, (body_at + k) % QUEUE)
                                self.body.advance_worm(self.body.worm(b), substeps, dt, mu_s, mu_k, fwd, bwd, side)

    @ti.func
    def _hold_worm(self, b):
        for g, q, i, j in ti.ndrange(2, 3, self.field.N, self.field.M):
            self.held[g, q, b, i, j] = self.field.state(g, q, b, i, j)

    @ti.func
    def _take_commands(self, b, slot):
        for k in range(self.rings):
            for s in range(self.sectors):
                self.body.command(b, k, s, self.queue_c[b, slot, k, s], self.queue_l[b, slot, k, s])

    @ti.func
    def _readout_worm(self, b, slot, queued: ti.template()):
        """Worm b's E onto its rings, then its commands: into the queue's ``slot``
        (``queued``) or the body's commands. One code for both paths, so that the same
        sums come out to the last bit (the blur's 60-odd taps are summed in an order the
        compiler picks, fast math being on)."""
        for k in range(self.rings):
            for j in range(self.n_circ):
                self._ring_cell(b, k, j)
        for k in range(self.rings):
            for s in range(self.sectors):
                c, l = self._commands(b, k, s)
                if ti.static(queued):
                    self.queue_c[b, slot, k, s] = c
                    self.queue_l[b, slot, k, s] = l
                else:
                    self.body.command(b, k, s, c, l)

    @ti.kernel
    def _restore(self):
        ti.loop_config(serialize=self.serial_copies)
        for g, q, b, i, j in ti.ndrange(2, 3, self.field.B, self.field.N, self.field.M):
            self.field.set_state(g, q, b, i, j, self.held[g, q, b, i, j])

    def apply(self) -> None:
        """body.cmd_c, body.cmd_l = clip(resampled E of each group, 0, 1), the
        circumferential one times its cell's squeeze gain. On the CPU worm by worm, as
        the run-ahead kernel reads out (the same sums to the last bit); elsewhere a
        thread a body cell (a GPU's: one thread a worm would leave it idle)."""
        if self.by_worm:
            self._apply_by_worm()
        else:
            self._apply_by_cell()

    @ti.kernel
    def _apply_by_worm(self):
        for b in range(self.body.batch):
            self._readout_worm(b, 0, False)

    @ti.kernel
    def _apply_by_cell(self):
        for b, k, j in ti.ndrange(self.body.batch, self.rings, self.n_circ):
            self._ring_cell(b, k, j)
        for b, k, s in ti.ndrange(self.body.batch, self.rings, self.sectors):  # after all of the above
            c, l = self._commands(b, k, s)
            self.body.command(b, k, s, c, l)

    @ti.func
    def _ring_cell(self, b, k, j):
        """Both groups' E of worm b's field column j, along the body onto ring k."""
        ec, el = 0.0, 0.0
        for t in range(self.a_idx.shape[1]):
            i = self.a_idx[k, t]
            ec += self.a_w[k, t] * self.field.excitatory(0, b, i, j)
            el += self.a_w[k, t] * self.field.excitatory(1, b, i, j)
        self.ring_e[0, b, k, j] = ec
        self.ring_e[1, b, k, j] = el

    @ti.func
    def _commands(self, b, k, s):
        """Ring k, sector s's two commands from worm b's E on the rings (``_ring_cell``)."""
        ec, el = 0.0, 0.0
        for t in range(self.c_idx.shape[1]):
            j = self.c_idx[s, t]
            ec += self.c_w[s, t] * self.ring_e[0, b, k, j]
            el += self.c_w[s, t] * self.ring_e[1, b, k, j]
        return ti.min(ti.max(ec, 0.0), 1.0) * self.squeeze[b, k, s], ti.min(ti.max(el, 0.0), 1.0)
