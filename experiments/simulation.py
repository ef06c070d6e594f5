"""The coupled simulation: neural field -> actuators -> body -> sensors -> field.

One control step (``control_step``), as in the design:
1. descending signals at time t, spread around the body -> ``field.set_descending``;
2. with feedback on, the sensors read the body and inject into Ia, Ip of both groups;
3. ``field.step(k)``; E of each group -> that group's activations on the body grid;
4. ``body.step(m)`` substeps.
In the prescribed mode, steps 1-3 are replaced by the pattern at time t.

The host sees the body's state only when the sensors need it (feedback on) or when a
record is made (``observe``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fields.analysis import wave_stats
from mechanics import observe, prescribed, terrain, theory
from mechanics.geometry import FIBER, build, placed
from sensors import GridMap, SensorFeedback

from .config import Config
from .descending import per_column, signals_at

# a node this far below the ground, or a non-finite value, stops the run as unstable
PENETRATION_LIMIT = 0.02  # m
FLY_APART = 3.0  # body lengths from the centre of mass
SLIP_WINDOW = 100  # records over which the running slip is measured


class Unstable(RuntimeError):
    """The run blew up; the message says when and where."""


def make_terrain(t) -> terrain.Terrain:
    if t.kind == "flat":
        return terrain.flat()
    if t.kind == "slope":
        return terrain.slope(t.slope_deg, t.direction_deg)
    if t.kind == "bumps":
        return terrain.bumps(height=t.height, wavelength=t.wavelength)
    if t.kind == "step":
        return terrain.step(height=t.height, at_x=t.at_x)
    if t.kind == "rough":
        return terrain.rough(rms=t.rms, correlation=t.correlation, seed=t.seed)
    return terrain.channel(width=t.width, wall=t.height)


@dataclass
class Observation:
    """What one record holds: host arrays of the whole batch."""
    t: float
    positions: np.ndarray  # (batch, N, 3) m
    in_contact: np.ndarray  # (batch, N) bool
    f_normal: np.ndarray  # (batch, N, 3) N
    f_friction: np.ndarray  # (batch, N, 3) N
    act_c: np.ndarray  # (batch, rings, sectors)
    act_l: np.ndarray
    axial_strain: np.ndarray  # (batch, rings, sectors)
    descending: dict


class Simulation:
    """A batch of worms run by one config (the same for all, B = 1 by default)."""

    def __init__(self, cfg: Config, batch: int = 1):
        from fields import NeuralField
        from mechanics.body import Body

        self.cfg = cfg
        s = cfg.simulation
        self.batch = batch
        self.geometry = build(cfg.body)
        self.ground = make_terrain(cfg.terrain)
        self.body = Body(self.geometry, cfg.contact, self.ground, batch=batch, dt=s.substep,
                         gravity=(0.0, 0.0, -cfg.world.gravity))
        self.start_positions = placed(self.geometry, self.ground)
        self.rings, self.sectors = self.geometry.grid
        self.neural = cfg.control.mode == "neural"
        self.substeps = int(round(s.control_dt / s.substep))
        self.field_steps = int(round(s.control_dt / (cfg.fields.dt * s.tau_e)))
        self.field = NeuralField(cfg.fields, batch=batch) if self.neural else None
        self.grid = GridMap(cfg.fields.n_axial, cfg.fields.n_circ, self.rings, self.sectors)
        self.sensors = SensorFeedback(cfg.sensors, self.grid, batch, s.control_dt, seed=s.seed)
        self.coupling = None
        if self.neural:
            from .coupling import FieldToBody
            self.coupling = FieldToBody(self.field, self.body, self.grid)
        self.last_maps = None
        self.last_injection = None
        self.reset()

    def reset(self) -> None:
        self.body.reset(self.start_positions)
        if self.field is not None:
            self.field.reset(seed=self.cfg.simulation.seed)
        self.sensors.queue.clear()
        self.t, self.steps = 0.0, 0
        self.act_c = np.zeros((self.batch, self.rings, self.sectors))
        self.act_l = np.zeros_like(self.act_c)
        self.signals = signals_at(self.cfg.descending, 0.0)
        self._descending_sent = None

    # --- one control step ----------------------------------------------------------------
    def control_step(self) -> None:
        if self.neural:
            self._neural_commands()
        else:
            self._prescribed_commands()
        self.body.step(self.substeps)
        self.steps += 1
        self.t = self.steps * self.cfg.simulation.control_dt

    def _neural_commands(self) -> None:
        cfg = self.cfg
        self.signals = signals_at(cfg.descending, self.t)
        key = tuple(self.signals.values())
        if key != self._descending_sent:  # a host -> device copy only when they change
            wa, wp = per_column(self.signals, cfg.descending.turn_gain, cfg.fields.n_circ)
            self.field.set_descending(wa[None, :], wp[None, :])
            self._descending_sent = key
        if cfg.sensors.feedback:
            self._feed_sensors()
        self.field.step(self.field_steps)
        self.coupling.apply()  # E -> actuator commands, on the device

    def _prescribed_commands(self) -> None:
        c = self.cfg.control
        if c.pattern == "uniform":
            circ, long = prescribed.uniform(self.rings, self.sectors, c.amplitude)
        elif c.pattern == "wave":
            circ, long = prescribed.wave(self.rings, self.sectors, self.t, c.amplitude, c.wavelength,
                                         c.frequency, c.longitudinal)
        else:
            circ, long = prescribed.turn(self.rings, self.sectors, self.t, c.amplitude, c.wavelength,
                                         c.frequency, c.bias, c.longitudinal)
        self.act_c = np.broadcast_to(circ, self.act_c.shape).copy()
        self.act_l = np.broadcast_to(long, self.act_l.shape).copy()
        self.body.set_activation(self.act_c, self.act_l)

    def _feed_sensors(self) -> None:
        x = self.body.positions()
        contact = self.body.contacts()[0].reshape(self.batch, self.rings, self.sectors)
        self.last_maps = self.sensors.read(observe.axial_strain(self.geometry, x), contact)
        inj = self.sensors.injection(self.last_maps)
        if inj is not None:
            self.last_injection = inj
            for group in ("circumferential", "longitudinal"):
                self.field.inject(group, "Ia", inj[0])
                self.field.inject(group, "Ip", inj[1])

    # --- records ---------------------------------------------------------------------------
    def observe(self) -> Observation:
        """Copy the state to the host and check it; raises Unstable."""
        x = self.body.positions()
        contact, fn, ft = self.body.contacts()
        self.check(x)
        if self.neural:  # the commands live on the device; copy them only for the record
            self.act_c, self.act_l = self.body.cmd_c.to_numpy(), self.body.cmd_l.to_numpy()
        self.last_observation = Observation(
            t=self.t, positions=x, in_contact=contact, f_normal=fn, f_friction=ft, act_c=self.act_c,
            act_l=self.act_l, axial_strain=observe.axial_strain(self.geometry, x), descending=dict(self.signals))
        return self.last_observation

    def logged_maps(self, obs: Observation) -> tuple[dict, dict]:
        """What a record holds on the field grid for worm 0: the populations
        {(group, population): (n_axial, n_circ)} (none in the prescribed mode) and the
        sensor maps {name: (n_axial, n_circ)}: the noise-free readings, and with feedback
        on the readings the field got and what was injected."""
        from fields import GROUPS, POPULATIONS

        pops = {}
        if self.field is not None:
            X = self.field.read_all()
            pops = {(g, p): X[gi, pi, 0] for gi, g in enumerate(GROUPS) for pi, p in enumerate(POPULATIONS)}
        contact = obs.in_contact.reshape(self.batch, self.rings, self.sectors).astype(np.float64)
        sensors = {"axial_strain": self.grid.to_field(np.nan_to_num(obs.axial_strain))[0],
                   "contact": self.grid.to_field(contact)[0]}
        if self.last_maps is not None:
            sensors.update({f"read_{k}": v[0] for k, v in self.last_maps.items()})
        if self.last_injection is not None:
            sensors["injected_Ia"], sensors["injected_Ip"] = self.last_injection[0][0], self.last_injection[1][0]
        return pops, sensors

    def topology(self) -> dict:
        """Mesh topology for drawing, as the recording's attachment."""
        g = self.geometry
        return dict(nodes=g.n_nodes, rings=self.rings, sectors=self.sectors,
                    order="ring by ring from the head, each ring in increasing angle from +y through +z",
                    edges=g.springs[g.kinds == FIBER].tolist(), triangles=g.triangles.tolist())

    def check(self, x: np.ndarray) -> None:
        bad = ~np.isfinite(x).all(axis=-1)
        if bad.any():
            b, i = np.argwhere(bad)[0]
            raise Unstable(f"t = {self.t:.3f} s: node {i} of worm {b} (ring {i // self.sectors}) "
                           f"is no longer finite")
        spread = np.linalg.norm(x - x.mean(axis=1, keepdims=True), axis=-1)
        if spread.max() > FLY_APART * self.cfg.body.length:
            b, i = np.unravel_index(np.argmax(spread), spread.shape)
            raise Unstable(f"t = {self.t:.3f} s: node {i} of worm {b} (ring {i // self.sectors}) is "
                           f"{spread[b, i]:.2f} m from the centre of mass: the body flew apart")
        depth = x[..., 2] - self.cfg.body.node_radius - self.ground.height(x[..., 0], x[..., 1])
        if depth.min() < -PENETRATION_LIMIT:
            b, i = np.unravel_index(np.argmin(depth), depth.shape)
            raise Unstable(f"t = {self.t:.3f} s: node {i} of worm {b} (ring {i // self.sectors}) is "
                           f"{-depth[b, i] * 1000:.1f} mm below the ground at x = {x[b, i, 0]:.3f} m, "
                           f"y = {x[b, i, 1]:.3f} m (limit {PENETRATION_LIMIT * 1000:.0f} mm)")


class Metrics:
    """Accumulates records into the run's summary numbers (worm 0)."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        self.g = sim.geometry
        self.times, self.com, self.heading, self.length = [], [], [], []
        self.strain, self.squeeze = [], []

    def add(self, obs: Observation) -> dict:
        x = obs.positions
        com = observe.centre_of_mass(x)[0]
        head = float(observe.heading(self.g, x)[0])
        if self.heading:  # unwrap
            head = self.heading[-1] + math.remainder(head - self.heading[-1], 2 * math.pi)
        self.times.append(obs.t)
        self.com.append(com)
        self.heading.append(head)
        self.length.append(float(observe.body_length(self.g, x)[0]))
        self.strain.append(np.nanmean(obs.axial_strain[0], axis=1))
        self.squeeze.append(obs.act_c[0].mean(axis=1))
        speed = 0.0
        if len(self.times) > 1:
            dt = self.times[-1] - self.times[-2]
            speed = float(np.linalg.norm((self.com[-1] - self.com[-2])[:2]) / dt) if dt > 0 else 0.0
        return dict(t=obs.t, com=com, heading=head, speed=speed, body_length=self.length[-1],
                    slip=self.slip(window=SLIP_WINDOW))

    def wave_speed(self, window: int | None = None) -> float:
        """Speed of the squeeze wave along the undeformed body, m/s (+ toward the tail),
        measured from the activation kymograph of the (last ``window``) records."""
        sl = slice(-window, None) if window else slice(None)
        if len(self.times[sl]) < 8:
            return float("nan")
        dt = self.times[1] - self.times[0]
        st = wave_stats(np.array(self.squeeze[sl]), dt, margin=0.05)
        if st.amplitude < 0.1:
            return 0.0
        return st.phase_velocity * self.g.params.ring_spacing

    def slip(self, window: int | None = None) -> float:
        """1 - distance / the theory's no-slip distance, over the (last ``window``) records:
        the theory's speed is the measured wave speed times the measured mean strain."""
        sl = slice(-window, None) if window else slice(None)
        times = self.times[sl]
        if len(times) < 8:
            return float("nan")
        V = self.wave_speed(window)
        predicted = theory.predicted_speed(np.array(self.strain[sl])[:, 2:-2], abs(V))
        actual = self.forward_distance(window) / (times[-1] - times[0])
        return theory.slip(actual, predicted) if predicted > 1e-9 else float("nan")

    def forward_distance(self, window: int | None = None) -> float:
        """Distance of the centre of mass along the heading at the start (of the window), m."""
        k = max(0, len(self.com) - window) if window else 0
        h0 = self.heading[k]
        d = (self.com[-1] - self.com[k])[:2]
        return float(d[0] * math.cos(h0) + d[1] * math.sin(h0))

    def summary(self) -> dict:
        duration = self.times[-1] - self.times[0] if len(self.times) > 1 else 0.0
        dist = float(np.linalg.norm((self.com[-1] - self.com[0])[:2])) if self.com else 0.0
        L = self.g.params.length
        return dict(
            simulated_s=duration,
            distance_m=dist,
            forward_m=self.forward_distance() if self.com else 0.0,
            speed_body_lengths_per_min=(dist / L) / duration * 60 if duration > 0 else 0.0,
            heading_change_deg=math.degrees(self.heading[-1] - self.heading[0]) if self.heading else 0.0,
            wave_speed_m_s=self.wave_speed(),
            slip=self.slip(),
        )
