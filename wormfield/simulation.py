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

import dataclasses
import hashlib
import json
import warnings
from dataclasses import dataclass

import numpy as np

from wormfield import device
from wormfield.mechanics import observe, prescribed, terrain
from wormfield.mechanics.geometry import FIBER, build, placed
from wormfield.sensors import GridMap, SensorFeedback
from wormfield.sensors.head import PitchReflex, obstacle_ahead
from wormfield.sensors.orientation import contact_roll

from .config import Config
from .descending import in_body_frame, per_column, signals_at, squeeze
from .errors import InputError

# a node this far below the ground, or a non-finite value, stops the run as unstable
PENETRATION_LIMIT = 0.02  # m
FLY_APART = 3.0  # body lengths from the centre of mass
# descending.turn_frame = "ground": the contacts' roll is read every FRAME_EVERY control
# steps, and the field's block of steps from there on takes the roll read one reading
# earlier, so that the field can run that far ahead of the body (``_roll_for``)
FRAME_EVERY = 10


def layout_key(cfg: Config) -> str:
    """Runs with equal keys can share one batched simulation: their configs agree in
    everything but the descending signals, the seed and the output path (the body, the
    field grid, the terrain, the sensors, the time steps and the duration are shared).
    The terrain's seed counts only where it draws the ground (rough), so that the suite's
    seeds of a flat scenario, which set it too, still share one simulation."""
    d = cfg.to_dict()
    d.pop("descending")
    d["simulation"].pop("seed")
    if cfg.terrain.kind != "rough":
        d["terrain"].pop("seed")
    d["log"].pop("out")
    return json.dumps(d, sort_keys=True, default=str)


# parts key (``_parts_key``) -> [(body, field, coupling)] handed on by closed simulations
_SPARE_PARTS: dict[str, list] = {}


def _digest(h, value) -> None:
    """Feed ``value`` (dataclasses, arrays, containers, scalars) into the hash ``h``."""
    if dataclasses.is_dataclass(value):
        h.update(type(value).__name__.encode())
        for f in dataclasses.fields(value):
            h.update(f.name.encode())
            _digest(h, getattr(value, f.name))
    elif isinstance(value, np.ndarray):
        h.update(f"{value.dtype}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, (list, tuple)):
        h.update(b"[")
        for v in value:
            _digest(h, v)
        h.update(b"]")
    elif isinstance(value, dict):
        _digest(h, sorted(value.items()))
    else:
        h.update(repr(value).encode())


def _parts_key(*built_from) -> str:
    """What the device parts are built from (the geometry and the ground themselves, not
    the config that names them), hashed: parts of equal keys are interchangeable."""
    h = hashlib.sha256()
    _digest(h, list(built_from))
    return h.hexdigest()


def check_worm(worm, batch: int) -> None:
    """A worm's index into a batch of ``batch``, or an InputError naming it."""
    if not (isinstance(worm, (int, np.integer)) and not isinstance(worm, bool) and 0 <= worm < batch):
        raise InputError(f"worm = {worm!r}: must be an integer in [0, {batch - 1}]")


def steers(d) -> bool:
    """Whether the descending signals ``d`` ever turn or pitch (only then does the turn's
    frame matter, and a ground-frame worm read its roll)."""
    return bool(d.turn or d.pitch or any(e.get("turn") or e.get("pitch") for e in d.schedule))


def make_terrain(t) -> terrain.Terrain:
    if t.kind == "flat":
        return terrain.flat()
    if t.kind == "slope":
        return terrain.slope(t.slope_deg, t.direction_deg)
    if t.kind == "bumps":
        return terrain.bumps(height=t.height, wavelength=t.wavelength, end_x=t.end_x)
    if t.kind == "step":
        return terrain.step(height=t.height, at_x=t.at_x)
    if t.kind == "rough":
        return terrain.rough(rms=t.rms, correlation=t.correlation, seed=t.seed, end_x=t.end_x)
    if t.kind == "bend":
        return terrain.bend(width=t.width, wall=t.height, radius=t.radius, at_x=t.at_x, angle_deg=t.angle_deg)
    if t.kind == "patch":
        return terrain.patch(scale=t.friction_scale, at_x=t.at_x, length=t.length)
    return terrain.channel(width=t.width, wall=t.height)


# grounds made of planes and walls, on which a tube at rest lies on every ring (a rough
# or bumpy ground is meant to hold it up in places)
SMOOTH_GROUNDS = ("flat", "slope", "step", "channel", "bend", "patch")
PERCHED_M = 0.005  # a start ring that much higher above the ground than on its plane hangs off a wall or an edge


def start_positions(g, ground: terrain.Terrain, world, seeds: list[int]) -> np.ndarray:
    """(batch, N, 3) m: each worm placed on the ground at rest, its tail end at (0, 0)
    heading +x, moved and turned by the jitter its seed draws (``world.start_jitter_m``,
    ``world.start_jitter_deg``; none by default). On smooth ground every ring must rest on
    it: a start that lays the body across a wall or a step's edge (the lowest node set on
    top of it, the rest hanging) is an InputError naming the seed."""
    out = []
    for seed in seeds:
        dx = dy = dh = 0.0
        if world.start_jitter_m or world.start_jitter_deg:
            # a stream of its own: the field's noise draws from the seed alone
            u = np.random.default_rng([seed, 0x5354415254]).uniform(-1.0, 1.0, 3)
            dx, dy, dh = u[0] * world.start_jitter_m, u[1] * world.start_jitter_m, u[2] * world.start_jitter_deg
        x = placed(g, ground, x=dx, y=dy, heading_deg=dh)
        if ground.kind in SMOOTH_GROUNDS:
            # against the same start on the ground's plane alone: the rings of a polygon
            # tube, staggered, touch it in turn (every other one a few mm up)
            plane = terrain.Terrain(slope_x=ground.slope_x, slope_y=ground.slope_y)
            hanging = _highest_ring(g, ground, x) - _highest_ring(g, plane, placed(g, plane, dx, dy, dh))
            if hanging > PERCHED_M:
                raise InputError(f"the start of seed {seed} (tail at ({dx:.3f}, {dy:.3f}) m, heading {dh:.1f} deg; "
                                 f"world.start_jitter_m = {world.start_jitter_m:g}, start_jitter_deg = "
                                 f"{world.start_jitter_deg:g}) lays the body across the {ground.kind}'s wall or "
                                 f"edge: a ring hangs {hanging:.3f} m higher than on a plane; give a smaller jitter, "
                                 "or move the feature away from the start (terrain.at_x, terrain.width)")
        out.append(x)
    return np.stack(out)


def _highest_ring(g, ground: terrain.Terrain, x: np.ndarray) -> float:
    """How high the ring hanging highest above the ground under it is (m): its lowest
    node's clearance; 0 for a tube lying on a plane."""
    rings, sectors = g.grid
    clearance = x[:, 2] - g.params.node_radius - ground.height(x[:, 0], x[:, 1])
    return float(clearance.reshape(rings, sectors).min(axis=1).max())


@dataclass
class Observation:
    """One record of the whole batch, copied to the host (``Simulation.observe``).

    Frames and orders: positions in the world frame, m, z up, the ground's height at
    (x, y) given by the run's terrain; N = rings x sectors nodes, ring by ring from the
    head, each ring in increasing angle from +y through +z (``Simulation.topology``);
    the body grid (rings, sectors) in the same order. Forces are averaged over the
    substeps of the last control step."""
    t: float  # s, simulated time of the record
    positions: np.ndarray  # (batch, N, 3) m, the nodes' centres
    in_contact: np.ndarray  # (batch, N) bool: the node, or an arc of its ring nearest to it, touched the ground
    contact_share: np.ndarray  # (batch, N) each node's share of its ring's touch, 0 to 1 (mechanics.Body.contact_share)
    f_normal: np.ndarray  # (batch, N, 3) N, the ground's push on each node, along the ground's normal
    f_friction: np.ndarray  # (batch, N, 3) N, the ground's friction on each node, tangential
    act_c: np.ndarray  # (batch, rings, sectors) circumferential commands, 0 (none) to 1 (full squeeze)
    act_l: np.ndarray  # (batch, rings, sectors) longitudinal commands, 0 to 1
    axial_strain: np.ndarray  # (batch, rings, sectors) length / rest - 1 of the longitudinal springs spanning
    # rings k-1 to k+1, at ring k (the end rings copy their neighbours')
    descending: list  # per worm, the descending signals it ran under: {w_iae, w_ipe, turn, pitch}
    work: np.ndarray  # (batch,) J, the actuators' positive work since the start


class Simulation:
    """A batch of worms: ``batch`` copies of ``cfg`` (B = 1 by default), or one worm per
    config of ``worms``, configs that share ``cfg``'s layout (``layout_key``) and differ
    in their descending signals and seeds. Worm b then computes what a single run of
    ``worms[b]`` computes. ``ground``: a ``mechanics.terrain.Terrain`` of the caller's
    (``terrain.heightfield(heights, origin, spacing)``) instead of ``cfg.terrain``'s; it
    is recorded with the run. Taichi must be set up first (``wormfield.init``).

    Running it:
    - ``advance(n)``: n control steps of ``cfg.simulation.control_dt`` s
      (``control_step()``: one); ``reset()``: back to the start;
    - ``set_descending(worm, w_iae=..., turn=...)``: a worm's descending signals (every
      worm's with ``worm=None``) from the next control step on;
    - ``observe()``: the batch's state on the host, an ``Observation`` (the latest is
      kept as ``last_observation``, None before the first);
    - ``logged_maps(obs, worm)``: that worm's field populations and sensor maps on the
      field grid, each (n_axial, n_circ), row 0 at the head;
    - ``topology()``: the mesh for drawing; ``problems(x)``: the worms of ``x`` (batch,
      N, 3) that went unsound, with why.
    Where it stands: ``t`` (s) and ``steps`` (control steps) since the start; ``batch``;
    ``substeps_per_step`` and ``field_steps_per_step``, the body's substeps and the
    field's steps a control step takes.
    What it is made of: ``cfg``; ``worms``, the worms' configs (``cfg`` for each of a
    batch of copies); ``geometry`` (``mechanics.geometry.BodyGeometry``: the
    mesh, ``geometry.grid`` = (rings, sectors)); ``ground`` (the terrain);
    ``start_positions`` (batch, N, 3) m, where ``reset()`` puts the worms (each its
    seed's start, ``world.start_jitter_*``); ``grid`` (``sensors.GridMap``: the field's
    grid onto the body's and back); the parts ``body`` (``mechanics.body.Body``),
    ``field`` and ``coupling`` (None in the prescribed mode) and ``sensors``.

    ``close()`` (or leaving a ``with Simulation(...) as sim:`` block) hands the body, field
    and coupling on, their memory and compiled kernels, to the next Simulation built in
    the process of the same body, ground, contact, field, batch, substep and schedule
    (``_parts_key``: what the parts are built from, the sensors and signals aside); that one
    starts as a new one would, bit for bit, without compiling (Taichi frees neither
    memory nor kernels, so a process that builds simulations without closing them
    compiles each anew, and after about 170 runs out of SNode trees:
    ``wormfield/device.py``). A closed simulation, and the parts it held, must not be
    used again.
    """

    def __init__(self, cfg: Config, batch: int = 1, worms: list | None = None, ground: terrain.Terrain | None = None):
        from . import runtime

        if not isinstance(cfg, Config):
            raise TypeError(f"cfg = {type(cfg).__name__}: must be a wormfield.Config (wormfield.load_config(...))")
        rt = runtime.current()
        if rt is None:
            raise RuntimeError("Taichi is not set up: call wormfield.init(arch, precision) first")
        if cfg.simulation.precision != rt.precision:  # said, not refused: scripts run configs in either
            warnings.warn(f"simulation.precision = {cfg.simulation.precision!r}, but Taichi was set up with "
                          f"precision {rt.precision!r} in this process: the run is in {rt.precision!r}",
                          RuntimeWarning, stacklevel=2)
        self.cfg = cfg
        if ground is not None and not isinstance(ground, terrain.Terrain):
            raise TypeError(f"ground = {type(ground).__name__}: must be a wormfield.mechanics.terrain.Terrain "
                            "(terrain.heightfield(...), terrain.step(...), ...) or None for cfg.terrain's")
        s = cfg.simulation
        if worms is not None:
            worms = list(worms)
            key = layout_key(cfg)
            if batch != 1 and batch != len(worms):
                raise InputError(f"batch = {batch!r} with worms of {len(worms)} configs: give one of the two")
            for k, w in enumerate(worms):
                if not isinstance(w, Config):
                    raise TypeError(f"worms[{k}] = {type(w).__name__}: must be a wormfield.Config")
                if layout_key(w) != key:
                    raise InputError(f"worm {k}: its config differs from the batch's beyond descending.* "
                                     f"and simulation.seed; such runs cannot share one batch")
            if not worms:
                raise InputError("worms = []: must hold at least one config (or give None for batch copies of cfg)")
            batch = len(worms)
        elif isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
            raise InputError(f"batch = {batch!r}: must be an integer >= 1")
        self._worms = worms or [cfg] * batch
        self._seeds = [w.simulation.seed for w in self._worms]
        self.batch = batch
        self.geometry = build(cfg.body)
        self.ground = ground if ground is not None else make_terrain(cfg.terrain)
        self.start_positions = start_positions(self.geometry, self.ground, cfg.world, self._seeds)
        self._rings, self._sectors = self.geometry.grid
        self._neural = cfg.control.mode == "neural"
        self._substeps = int(round(s.control_dt / s.substep))
        self._field_steps = int(round(s.control_dt / (cfg.fields.dt * s.tau_e)))
        self.grid = GridMap(cfg.fields.n_axial, cfg.fields.n_circ, self._rings, self._sectors,
                            margin=cfg.control.field_margin_head, margin_tail=cfg.control.field_margin_tail)
        self.body, self.field, self.coupling = self._parts(cfg, batch)
        self.sensors = SensorFeedback(cfg.sensors, self.grid, batch, s.control_dt, seed=self._seeds)
        self._reflex = (PitchReflex(cfg.sensors.head_pitch, cfg.sensors.head_hold, batch, s.control_dt)
                        if cfg.sensors.feedback and cfg.sensors.head_pitch else None)
        # the field's steps, the readout and the body's substeps of a control step in one
        # launch (FieldToBody): on the CPU, with the fused schedule; elsewhere one launch
        # a step (wormfield/device.py, many_steps_per_launch)
        self._one_launch = self._neural and self.field.schedule == "fused" and device.many_steps_per_launch()
        self._ground_frame = np.array([w.descending.turn_frame == "ground" and steers(w.descending) for w in self._worms])
        self._last_maps = None
        self._last_injection = None
        self._maps_of, self._maps = None, None  # the observation _batch_maps last mapped
        self.reset()

    @property
    def worms(self) -> tuple:
        """The worms' configs, one a worm (``cfg`` for each of a batch of copies)."""
        return tuple(self._worms)

    @property
    def substeps_per_step(self) -> int:
        """The body's substeps in a control step (``control_dt / substep``)."""
        return self._substeps

    @property
    def field_steps_per_step(self) -> int:
        """The field's steps in a control step (``control_dt / (fields.dt tau_e)``)."""
        return self._field_steps

    def _parts(self, cfg: Config, batch: int) -> tuple:
        """The body, field and coupling: a closed simulation's of the same key, renewed
        (as built, without compiling), or new ones."""
        from wormfield.fields import NeuralField
        from wormfield.mechanics.body import Body

        from .coupling import FieldToBody

        s = cfg.simulation
        gravity = (0.0, 0.0, -cfg.world.gravity)
        fields = cfg.fields if self._neural else None
        self._parts_key = _parts_key(self.geometry, cfg.contact, self.ground, batch, s.substep, gravity,
                                     s.kernel_schedule, fields, cfg.control.field_margin_head,
                                     cfg.control.field_margin_tail, cfg.control.readout_blur,
                                     str(device.np_float()))
        spare = _SPARE_PARTS.get(self._parts_key)
        if spare:
            parts = spare.pop()
            for part in parts:
                if part is not None:
                    part.renew()
            return parts
        body = Body(self.geometry, cfg.contact, self.ground, batch=batch, dt=s.substep, gravity=gravity,
                    schedule=s.kernel_schedule)
        if fields is None:
            return body, None, None
        field = NeuralField(fields, batch=batch, schedule=s.kernel_schedule)
        return body, field, FieldToBody(field, body, self.grid, blur=cfg.control.readout_blur)

    def close(self) -> None:
        """Hand the body, field and coupling on to the next Simulation of the same parts
        (the class's docstring); nothing of this one may be used after."""
        if self.body is not None:
            _SPARE_PARTS.setdefault(self._parts_key, []).append((self.body, self.field, self.coupling))
            self.body = self.field = self.coupling = None

    def __enter__(self) -> "Simulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _check_open(self) -> None:
        if self.body is None:
            raise RuntimeError("this Simulation was closed: its parts went on to another; build a new one")

    def reset(self) -> None:
        self._check_open()
        self.body.reset(self.start_positions)
        if self.field is not None:
            self.field.reset(seed=self._seeds)
            self.coupling.reset()
        self.sensors.reset()
        if self._reflex is not None:
            self._reflex.reset()
        self.t, self.steps = 0.0, 0
        self._act_c = np.zeros((self.batch, self._rings, self._sectors))
        self._act_l = np.zeros_like(self._act_c)
        self._held = {}  # worm -> the signals set_descending holds
        self._signals = self._signals_at(0.0)  # per worm
        self._descending_sent = None
        self._rolls = {}  # control step -> (batch,) rad: the contacts' roll read then
        self.last_observation = None

    # --- descending signals ---------------------------------------------------------------
    def set_descending(self, worm: int | None = None, **signals: float) -> None:
        """Hold worm ``worm``'s descending signals (every worm's when None) at the values
        given from the next control step on, in place of its config's constants and
        schedule: any of ``w_iae``, ``w_ipe`` (0 to 10), ``turn`` (-1 right to 1 left) and
        ``pitch`` (-1 head down to 1 head up); those not given keep following the config.
        ``reset`` drops what was held. Whatever the field had run ahead under the old
        signals is run again."""
        self._check_open()
        from .config import RANGES

        worms = range(self.batch) if worm is None else [worm]
        if worm is not None:
            self._check_worm(worm)
        if not signals:
            raise InputError("set_descending: no signal given; give any of w_iae, w_ipe, turn, pitch (e.g. turn=0.5)")
        for name, value in signals.items():
            if name not in ("w_iae", "w_ipe", "turn", "pitch"):
                raise InputError(f"set_descending: {name!r} is not a descending signal; "
                                 "allowed: w_iae, w_ipe, turn, pitch")
            lo, hi, _ = RANGES[f"descending.{name}"]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
                raise InputError(f"set_descending: {name} = {value!r}: must be a number in [{lo}, {hi}]")
        for b in worms:
            self._held[b] = {**self._held.get(b, {}), **{k: float(v) for k, v in signals.items()}}
        if self.coupling is not None:
            self.coupling.rewind()
        self._signals = self._signals_at(self.t)

    def _check_worm(self, worm) -> None:
        check_worm(worm, self.batch)

    def _signals_at(self, t: float) -> list[dict]:
        """Each worm's descending signals at time ``t``: its config's, and what
        ``set_descending`` holds over them."""
        return [{**signals_at(w.descending, t), **self._held.get(b, {})} for b, w in enumerate(self._worms)]

    # --- one control step ----------------------------------------------------------------
    def control_step(self) -> None:
        self.advance(1)

    def advance(self, count: int) -> None:
        """``count`` control steps. In the neural mode (the field's fused schedule, on
        the CPU) without sensory feedback, the field runs ahead of the body
        (``_advance_ahead``); else one control step at a time."""
        self._check_open()
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise InputError(f"count = {count!r}: must be a whole number of control steps >= 0")
        if self._one_launch and not self.cfg.sensors.feedback:
            self._advance_ahead(count)
            return
        for _ in range(count):
            self._one_control_step()

    def _advance_ahead(self, count: int) -> None:
        """Open loop the field never reads the body, so it runs one block of control
        steps ahead: each launch the body takes the block the field computed in the
        launch before, while the field computes the next (``FieldToBody.run_ahead``), on
        two threads even for one worm. A block is at most ``AHEAD_MOST`` control steps
        under the same descending signals, as many as this call asked for: the next call
        is expected to ask as many again (the run's records are evenly spaced); when it
        asks fewer, what ran ahead is dropped and run again (``rewind``)."""
        from .coupling import AHEAD_MOST

        c, asked = self.coupling, count
        while count > 0:
            self._sense_roll()
            if c.ahead > count:
                c.rewind()
            if c.ahead == 0:
                c.run_ahead(0, self._field_block(self.steps, min(count, AHEAD_MOST)), self._field_steps, self._substeps)
            taken = c.ahead
            count -= taken
            ahead = self._field_block(self.steps + taken, min(count or asked, AHEAD_MOST))
            c.run_ahead(taken, ahead, self._field_steps, self._substeps)
            self.steps += taken
            self.t = self.steps * self.cfg.simulation.control_dt
        self._signals = self._signals_at(self.t)  # the body's, for the record

    def _field_block(self, start: int, most: int) -> int:
        """The field's descending signals set as at control step ``start``; how many
        control steps from there (at most ``most``) they stay the same."""
        dt = self.cfg.simulation.control_dt
        if self._ground_frame.any():  # a block takes one roll reading: it ends where the next one is due
            most = min(most, FRAME_EVERY - start % FRAME_EVERY)
        at = self._signals_at(start * dt)
        self._send_descending(at, start)
        if not any(w.descending.schedule for w in self._worms):
            return most
        for n in range(1, most):
            if self._signals_at((start + n) * dt) != at:
                return n
        return most

    def _one_control_step(self) -> None:
        self._sense_roll()
        if self._one_launch:
            self._neural_inputs()
            self.coupling.advance(self._field_steps, self._substeps)  # field, commands, body: one launch
        else:
            if self._neural:
                self._neural_commands()
            else:
                self._prescribed_commands()
            self.body.step(self._substeps)
        self.steps += 1
        self.t = self.steps * self.cfg.simulation.control_dt

    def _neural_commands(self) -> None:
        self._neural_inputs()
        self.field.step(self._field_steps)
        self.coupling.apply()  # E -> actuator commands, on the device

    def _neural_inputs(self) -> None:
        """The descending signals (with the head's pitch reflex) and the sensors'
        injection, into the field."""
        self._signals = self._signals_at(self.t)
        state = self.body.snapshot() if self.cfg.sensors.feedback else None  # one launch
        if self._reflex is not None:
            self._signals = self._reflex.apply(self._signals, obstacle_ahead(self.geometry, state["x"], state["f_normal"]))
        self._send_descending(self._signals, self.steps)
        if state is not None:
            self._feed_sensors(state)

    def _send_descending(self, signals: list, start: int) -> None:
        """The field's weights around the body and the readout's squeeze for ``signals``
        (one dict per worm), for the field's steps from control step ``start`` on (the
        ground-frame worms' turn and pitch rotated into the body's frame by the roll
        their contacts sensed): a host -> device copy only when they change."""
        if self._ground_frame.any():
            roll = self._roll_for(start)
            signals = [in_body_frame(s, r) if g else s for s, g, r in zip(signals, self._ground_frame, roll)]
        key = tuple(tuple(s.values()) for s in signals)
        if key != self._descending_sent:
            n_circ = self.cfg.fields.n_circ
            cols = [per_column(s, w.descending.turn_gain, n_circ, w.descending.turn_circ)
                    for s, w in zip(signals, self._worms)]  # per worm: (2 groups, n_circ)
            self.field.set_descending(np.stack([c[0] for c in cols], axis=1), np.stack([c[1] for c in cols], axis=1))
            self.coupling.set_squeeze([squeeze(s, w.descending, self._rings, self._sectors)
                                       for s, w in zip(signals, self._worms)])
            self._descending_sent = key

    def _sense_roll(self) -> None:
        """With a ground-frame turn, at every FRAME_EVERY-th control step, the roll the
        contacts sense now (``sensors.orientation.contact_roll``; a worm touching nothing
        keeps its last reading). Called where the body has just reached ``self.steps``."""
        if not self._ground_frame.any() or self.steps % FRAME_EVERY or self.steps in self._rolls:
            return
        roll = contact_roll(self.geometry, device.read(getattr(self.body, self._contact_key())))  # a serial copy
        if self._rolls:
            roll = np.where(np.isnan(roll), self._rolls[max(self._rolls)], roll)
        self._rolls = {k: v for k, v in self._rolls.items() if k >= self.steps - FRAME_EVERY}
        self._rolls[self.steps] = np.nan_to_num(roll)

    def _roll_for(self, start: int) -> np.ndarray:
        """(batch,) rad: the roll the field's steps from control step ``start`` take, read
        at the start of the FRAME_EVERY steps before theirs (the first block's: at 0)."""
        at = max(start // FRAME_EVERY - 1, 0) * FRAME_EVERY
        if at not in self._rolls:
            raise RuntimeError(f"no roll read at control step {at} for the field's steps from {start}: "
                               "a ground-frame turn needs the body stepped through advance()")
        return self._rolls[at]

    def _prescribed_commands(self) -> None:
        c = self.cfg.control
        if c.pattern == "uniform":
            circ, long = prescribed.uniform(self._rings, self._sectors, c.amplitude)
        elif c.pattern == "wave":
            circ, long = prescribed.wave(self._rings, self._sectors, self.t, c.amplitude, c.wavelength,
                                         c.frequency, c.longitudinal)
        else:
            circ, long = prescribed.turn(self._rings, self._sectors, self.t, c.amplitude, c.wavelength,
                                         c.frequency, c.bias, c.longitudinal, c.bias_reach)
        self._act_c = np.broadcast_to(circ, self._act_c.shape).copy()
        self._act_l = np.broadcast_to(long, self._act_l.shape).copy()
        self.body.set_activation(self._act_c, self._act_l)

    def _contact_key(self) -> str:
        """What the contact sensors read (``sensors.contact_reading``): the name of the
        body's field, and of a snapshot's or an observation's entry."""
        return "contact_share" if self.cfg.sensors.contact_reading == "share" else "in_contact"

    def _feed_sensors(self, state: dict) -> None:
        x = state["x"]
        contact = observe.contact_fraction(self.geometry, state[self._contact_key()])
        self._last_maps = self.sensors.read(observe.axial_strain(self.geometry, x), contact)
        inj = self.sensors.injection(self._last_maps)
        if inj is not None:
            self._last_injection = inj
            self.field.inject_inhibitory(inj[0], inj[1])

    # --- records ---------------------------------------------------------------------------
    def observe(self) -> Observation:
        """Copy the state to the host (``problems`` checks it)."""
        self._check_open()
        state = self.body.snapshot()  # one launch
        x = state["x"]
        if self._neural:  # the commands live on the device; copied only for the record
            self._act_c, self._act_l = state["cmd_c"], state["cmd_l"]
        self.last_observation = Observation(
            t=self.t, positions=x, in_contact=state["in_contact"], contact_share=state["contact_share"],
            f_normal=state["f_normal"], f_friction=state["f_friction"], act_c=self._act_c, act_l=self._act_l,
            axial_strain=observe.axial_strain(self.geometry, x), descending=[dict(s) for s in self._signals],
            work=state["work"])
        return self.last_observation

    def logged_maps(self, obs: Observation, worm: int = 0) -> tuple[dict, dict]:
        """What a record holds on the field grid for one worm: the populations
        {(group, population): (n_axial, n_circ)} (none in the prescribed mode) and the
        sensor maps {name: (n_axial, n_circ)}: the noise-free readings, and with feedback
        on the readings the field got and what was injected."""
        from wormfield.fields import GROUPS, POPULATIONS

        if not isinstance(obs, Observation):
            raise InputError(f"obs = {type(obs).__name__}: must be an Observation (sim.observe())")
        self._check_worm(worm)
        X, strain, contact = self._batch_maps(obs)
        pops = {}
        if X is not None:
            pops = {(g, p): X[gi, pi, worm] for gi, g in enumerate(GROUPS) for pi, p in enumerate(POPULATIONS)}
        sensors = {"axial_strain": strain[worm], "contact": contact[worm]}
        if self._last_maps is not None:
            sensors.update({f"read_{k}": v[worm] for k, v in self._last_maps.items()})
        if self._last_injection is not None:
            sensors["injected_Ia"], sensors["injected_Ip"] = self._last_injection[0][worm], self._last_injection[1][worm]
        return pops, sensors

    def _batch_maps(self, obs: Observation):
        """The whole batch's field state and sensor maps of ``obs``, copied and mapped
        once per record however many worms are recorded."""
        if self._maps_of is not obs:
            contact = observe.contact_fraction(self.geometry, getattr(obs, self._contact_key()))
            self._maps = (self.coupling.field_state() if self.field is not None else None,
                          self.grid.to_field(np.nan_to_num(obs.axial_strain)), self.grid.to_field(contact))
            self._maps_of = obs
        return self._maps

    def topology(self) -> dict:
        """Mesh topology for drawing, as the recording's attachment."""
        g = self.geometry
        return dict(nodes=g.n_nodes, rings=self._rings, sectors=self._sectors,
                    order="ring by ring from the head, each ring in increasing angle from +y through +z",
                    edges=g.springs[g.kinds == FIBER].tolist(), triangles=g.triangles.tolist())

    def problems(self, x: np.ndarray) -> dict:
        """{worm: what went wrong} for the worms of ``x`` (batch, N, 3) that are no longer
        sound: a non-finite node, a body flown apart, a node deep under the ground."""
        x = np.asarray(x)
        if x.ndim != 3 or x.shape[1:] != (self.geometry.n_nodes, 3):
            raise InputError(f"x has shape {x.shape}: must be (batch, {self.geometry.n_nodes}, 3), as "
                             "Observation.positions")
        out = {}
        L = self.cfg.body.length
        depth = x[..., 2] - self.cfg.body.node_radius - self.ground.height(x[..., 0], x[..., 1])
        for b in range(x.shape[0]):
            xb = x[b]
            bad = ~np.isfinite(xb).all(axis=-1)
            if bad.any():
                i = int(np.argmax(bad))
                out[b] = f"t = {self.t:.3f} s: node {i} (ring {i // self._sectors}) is no longer finite"
                continue
            spread = np.linalg.norm(xb - xb.mean(axis=0), axis=-1)
            if spread.max() > FLY_APART * L:
                i = int(np.argmax(spread))
                out[b] = (f"t = {self.t:.3f} s: node {i} (ring {i // self._sectors}) is {spread[i]:.2f} m "
                          f"from the centre of mass: the body flew apart")
            elif depth[b].min() < -PENETRATION_LIMIT:
                i = int(np.argmin(depth[b]))
                out[b] = (f"t = {self.t:.3f} s: node {i} (ring {i // self._sectors}) is {-depth[b, i] * 1000:.1f} mm "
                          f"below the ground at x = {xb[i, 0]:.3f} m, y = {xb[i, 1]:.3f} m "
                          f"(limit {PENETRATION_LIMIT * 1000:.0f} mm)")
        return out
