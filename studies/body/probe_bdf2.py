"""The xpbd body with a second-order implicit step (BDF2) instead of backward Euler: does
the neural turn the 1 ms substep loses come back?

    python studies/body/probe_bdf2.py [probe_roll.py's options]

Backward Euler damps a body's motion in proportion to the step (a mode of frequency w
loses about w dt / 2 of its amplitude a step); BDF2 (x' = (4 x_n - x_n-1) / 3 + 2 dt / 3
v_n+1) is second order, so it damps the motion the crawl and the turn live in far less,
and the stiffest modes still die out. Written as backward Euler it is one substep of
length h = 2 dt / 3 from the point q = (4 x_n - x_n-1) / 3 at the velocity (4 v_n -
v_n-1) / 3, the new velocity (x_n+1 - q) / h. So the body's own stages run unchanged with
h in place of dt wherever backward Euler has it (the prediction, the springs'
compliances, the fibers, the contacts, whose static hold keeps a node at q, which is
what leaves it at rest, and the velocities), and the real dt where time itself passes
(the actuators' lag, the springs' damping, the drag). The first substep after a reset
takes x_n-1 = x_n and v_n-1 = v_n.

The body class is substituted for the simulation's (``wormfield.mechanics.body.Body``)
and ``probe_roll.py`` run with the options given, e.g. ``--duration 30 --every 10 --only
"turn 0.8" --set 'body.solver="xpbd"'``: the fused schedule on the CPU only (the wide
schedule and the GPU are not written for it).
"""

import sys

import taichi as ti

from probe_roll import main as probe_roll

BDF2_STEP = 2.0 / 3.0  # h / dt


def bdf2_body_class():
    from wormfield.device import FieldGroup
    from wormfield.mechanics.body import Body

    @ti.data_oriented
    class BDF2Body(Body):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            if self._wide is not None or self.ring_shapes:
                raise ValueError("the BDF2 study runs the fused schedule, and not the ring-matching solver")
            self._bdf2_mem = mem = FieldGroup()
            self.x_before = mem.field(float, (self.batch, self.N), n=3)  # x_n-1
            self.v_before = mem.field(float, (self.batch, self.N), n=3)  # v_n-1
            mem.finalize()
            self._dt_constants(BDF2_STEP * self.dt)  # the compliances at h
            self._start_history()

        def reset(self, positions=None) -> None:
            super().reset(positions)
            if "_bdf2_mem" in self.__dict__:  # (the constructor resets before the history exists)
                self._start_history()

        @ti.kernel
        def _start_history(self):
            for b, i in ti.ndrange(self.batch, self.N):
                self.x_before[b, i] = self.x[b, i]
                self.v_before[b, i] = self.v[b, i]

        @ti.func
        def predict_node(self, b, i, dt):
            """``dt`` here is h (``friction_args``): the real substep is dt / BDF2_STEP."""
            real = dt / BDF2_STEP
            drag_keep = ti.max(0.0, 1.0 - self.geometry.params.drag * real)
            x, v = self.x[b, i], self.v[b, i] * drag_keep
            q = (4.0 * x - self.x_before[b, i]) / 3.0
            v_hat = (4.0 * v - self.v_before[b, i]) / 3.0 + self.gravity[None] * dt
            self.x_before[b, i] = x
            self.v_before[b, i] = v
            self.x_prev[b, i] = q
            self.x[b, i] = q + v_hat * dt

        def friction_args(self) -> tuple:
            """The substep the kernels take is h (``Body.advance_worm`` and the coupled
            kernel run the body's stages unchanged on it)."""
            return (BDF2_STEP * self.dt,) + super().friction_args()[1:]

        @ti.func
        def actuator_cell(self, b, k, j, dt):
            Body.actuator_cell(self, b, k, j, dt / BDF2_STEP)  # time passes: the real substep

        @ti.func
        def damping_keep(self, dt):
            return Body.damping_keep(self, dt / BDF2_STEP)

    return BDF2Body


def main() -> int:
    import wormfield.mechanics.body as body_module

    body_module.Body = bdf2_body_class()
    print("the body's step: BDF2 (studies/body/probe_bdf2.py)")
    return probe_roll()


if __name__ == "__main__":
    sys.exit(main())
