"""Field -> body on the device: E of each group, resampled onto the body grid, becomes
that group's actuator command, without a host round trip (the host path,
``sensors.GridMap.to_body`` + ``Body.set_activation``, costs ~0.5 ms a control step).

The resampling is the same linear map as ``GridMap.to_body``; each body cell takes at
most 2 x 2 field cells, stored as (index, weight) lists.
"""

import numpy as np
import taichi as ti

from fields.alloc import FieldGroup

from sensors import GridMap

TAPS = 4  # 2 axial x 2 circumferential neighbours


@ti.data_oriented
class FieldToBody:
    def __init__(self, field, body, grid: GridMap):
        self.field, self.body = field, body
        A, C = grid.to_body_axial, grid.to_body_circ  # (rings, n_axial), (sectors, n_circ)
        rings, sectors = A.shape[0], C.shape[0]
        idx = np.zeros((rings, sectors, TAPS, 2), np.int32)
        w = np.zeros((rings, sectors, TAPS))
        for k in range(rings):
            ia = np.nonzero(A[k])[0]
            for s in range(sectors):
                jc = np.nonzero(C[s])[0]
                pairs = [(i, j) for i in ia for j in jc]
                assert len(pairs) <= TAPS
                for t, (i, j) in enumerate(pairs):
                    idx[k, s, t] = (i, j)
                    w[k, s, t] = A[k, i] * C[s, j]
        self.rings, self.sectors = rings, sectors
        mem = FieldGroup()  # one SNode tree (fields/alloc.py)
        self.idx = mem.field(ti.i32, (rings, sectors, TAPS), n=2, fill=idx)
        self.w = mem.field(float, (rings, sectors, TAPS), fill=w.astype(body._dtype))
        mem.finalize()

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
        """body.cmd_c, body.cmd_l = clip(resampled E of each group, 0, 1)."""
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
        for t in range(TAPS):
            i, j = self.idx[k, s, t][0], self.idx[k, s, t][1]
            ec += self.w[k, s, t] * self.field.X[0, 0, b, i, j]
            el += self.w[k, s, t] * self.field.X[1, 0, b, i, j]
        self.body.cmd_c[b, k, s] = ti.min(ti.max(ec, 0.0), 1.0)
        self.body.cmd_l[b, k, s] = ti.min(ti.max(el, 0.0), 1.0)
