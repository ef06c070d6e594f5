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

    def advance(self, field_steps: int, substeps: int) -> None:
        """One control step in one kernel launch: the field's steps, its E onto the
        actuator commands, the body's substeps. The same as ``field.step``, ``apply``,
        ``body.step`` one after the other (three launches; a launch costs about 45 us of
        host time here, Taichi 1.7.4), and only for the field's fused schedule."""
        if self.field.schedule != "fused":
            raise ValueError("FieldToBody.advance needs the field's fused schedule; "
                             "use field.step, apply and body.step")
        self._control_step(field_steps, self.field.n_steps, substeps, *self.body.friction_args())
        self.field.n_steps += field_steps
        self.body.time += substeps * self.body.dt

    @ti.kernel
    def _control_step(self, field_steps: ti.i32, step0: ti.i32, substeps: ti.i32, dt: float, mu_s: float,
                      mu_k: float, fwd: float, bwd: float, side: float):
        # three parallel loops, run one after the other
        self.field._fused_steps(field_steps, step0)
        self._apply()
        self.body._substeps(substeps, dt, mu_s, mu_k, fwd, bwd, side)

    @ti.kernel
    def apply(self):
        """body.cmd_c, body.cmd_l = clip(resampled E of each group, 0, 1)."""
        self._apply()

    @ti.func
    def _apply(self):
        for b, k, s in ti.ndrange(self.body.batch, self.rings, self.sectors):
            ec, el = 0.0, 0.0
            for t in range(TAPS):
                i, j = self.idx[k, s, t][0], self.idx[k, s, t][1]
                ec += self.w[k, s, t] * self.field.X[0, 0, b, i, j]
                el += self.w[k, s, t] * self.field.X[1, 0, b, i, j]
            self.body.cmd_c[b, k, s] = ti.min(ti.max(ec, 0.0), 1.0)
            self.body.cmd_l[b, k, s] = ti.min(ti.max(el, 0.0), 1.0)
