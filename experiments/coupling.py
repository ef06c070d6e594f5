"""Field -> body on the device: E of each group, resampled onto the body grid, becomes
that group's actuator command, without a host round trip (the host path,
``sensors.GridMap.to_body`` + ``Body.set_activation``, costs ~0.5 ms a control step).

The resampling is the same linear map as ``GridMap.to_body``, after an optional blur of
E along the body (``blur``); each body cell takes at most 2 x 2 field cells without the
blur, stored as (index, weight) lists.
"""

import numpy as np
import taichi as ti

from fields.alloc import FieldGroup

from sensors import GridMap



def axial_blur(n_axial: int, sd: float) -> np.ndarray:
    """(n_axial, n_axial) Gaussian blur along the body, ``sd`` in field cells, cut at 3 sd
    and each row renormalised over the cells that exist (no weight beyond the ends);
    the identity for sd = 0."""
    if sd == 0:
        return np.eye(n_axial)
    reach = int(np.ceil(3 * sd))
    i = np.arange(n_axial)
    d = i[:, None] - i[None, :]
    g = np.where(np.abs(d) <= reach, np.exp(-0.5 * (d / sd) ** 2), 0.0)
    return g / g.sum(axis=1, keepdims=True)


@ti.data_oriented
class FieldToBody:
    def __init__(self, field, body, grid: GridMap, blur: float = 0.0):
        """``blur``: the standard deviation, in field cells, of a Gaussian blur of E along
        the body before the commands (``axial_blur``; 0: none)."""
        self.field, self.body = field, body
        A = grid.to_body_axial @ axial_blur(grid.to_body_axial.shape[1], blur)  # (rings, n_axial)
        C = grid.to_body_circ  # (sectors, n_circ)
        rings, sectors = A.shape[0], C.shape[0]
        cells = [[[(i, j) for i in np.nonzero(A[k])[0] for j in np.nonzero(C[s])[0]] for s in range(sectors)]
                 for k in range(rings)]
        self.taps = max(len(pairs) for row in cells for pairs in row)
        idx = np.zeros((rings, sectors, self.taps, 2), np.int32)
        w = np.zeros((rings, sectors, self.taps))
        for k in range(rings):
            for s in range(sectors):
                for t, (i, j) in enumerate(cells[k][s]):
                    idx[k, s, t] = (i, j)
                    w[k, s, t] = A[k, i] * C[s, j]
        self.rings, self.sectors = rings, sectors
        mem = FieldGroup()  # one SNode tree (fields/alloc.py)
        self.idx = mem.field(ti.i32, (rings, sectors, self.taps), n=2, fill=idx)
        self.w = mem.field(float, (rings, sectors, self.taps), fill=w.astype(body._dtype))
        self.squeeze = mem.field(float, (body.batch, sectors), fill=np.ones((body.batch, sectors), body._dtype))
        mem.finalize()

    def set_squeeze(self, gains) -> None:
        """Per worm and sector, the factor on the circumferential commands (the turn's
        weaker side, ``descending.side_gains``); shape (batch, sectors), in [0, 1]."""
        g = np.broadcast_to(np.asarray(gains, np.float64), self.squeeze.shape)
        if not np.all((g >= 0) & (g <= 1)):
            raise ValueError("squeeze gains must lie in [0, 1]")
        self.squeeze.from_numpy(np.ascontiguousarray(g, self.body._dtype))

    def advance(self, field_steps: int, substeps: int, control_steps: int = 1) -> None:
        """``control_steps`` control steps in one kernel launch, each of them the field's
        steps, its E onto the actuator commands, the body's substeps: the same as
        ``field.step``, ``apply``, ``body.step`` one after the other, control step after
        control step (three launches each; a launch costs about 45 us of host time here,
        Taichi 1.7.4). Each worm runs all of it in one CPU task (the worms are
        independent), so nothing waits between the stages. Only for the field's fused
        schedule, and only where the host has nothing to do between the control steps
        (no sensors to read, the same descending signals)."""
        if self.field.schedule != "fused":
            raise ValueError("FieldToBody.advance needs the field's fused schedule; "
                             "use field.step, apply and body.step")
        if control_steps < 1:
            raise ValueError(f"control_steps = {control_steps}: must be >= 1")
        self._control_steps(control_steps, field_steps, self.field.n_steps, substeps, *self.body.friction_args())
        self.field.n_steps += control_steps * field_steps
        for _ in range(control_steps):  # the same sum as one control step at a time
            self.body.time += substeps * self.body.dt

    @ti.kernel
    def _control_steps(self, count: ti.i32, field_steps: ti.i32, step0: ti.i32, substeps: ti.i32, dt: float,
                       mu_s: float, mu_k: float, fwd: float, bwd: float, side: float):
        stride = self.body.stride  # the parallel loop over worms, as the body's and the field's own
        for t in range(self.body.batch * stride):
            if t % stride == 0:
                for b in range(self.body.batch):  # an index of known range (see fields/field.py)
                    if b == t // stride:
                        for k in range(count):
                            self.field._advance_worm(b, field_steps, step0 + k * field_steps)
                            self._apply_worm(b)
                            self.body._advance_worm(b, substeps, dt, mu_s, mu_k, fwd, bwd, side)

    @ti.kernel
    def apply(self):
        """body.cmd_c, body.cmd_l = clip(resampled E of each group, 0, 1), the
        circumferential one times its sector's squeeze gain."""
        self._apply()

    @ti.func
    def _apply(self):
        for b, k, s in ti.ndrange(self.body.batch, self.rings, self.sectors):
            self._apply_cell(b, k, s)

    @ti.func
    def _apply_worm(self, b):
        for k in range(self.rings):
            for s in range(self.sectors):
                self._apply_cell(b, k, s)

    @ti.func
    def _apply_cell(self, b, k, s):
        ec, el = 0.0, 0.0
        for t in range(self.taps):
            i, j = self.idx[k, s, t][0], self.idx[k, s, t][1]
            ec += self.w[k, s, t] * self.field.X[0, 0, b, i, j]
            el += self.w[k, s, t] * self.field.X[1, 0, b, i, j]
        self.body.cmd_c[b, k, s] = ti.min(ti.max(ec, 0.0), 1.0) * self.squeeze[b, s]
        self.body.cmd_l[b, k, s] = ti.min(ti.max(el, 0.0), 1.0)
