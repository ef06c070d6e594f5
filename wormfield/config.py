"""Run configuration: TOML into strict, frozen sections.

Every key is known and typed; an unknown key, a wrong type or a value out of range is a
``ConfigError`` naming the key, the value and what is allowed, whether the config comes
from TOML (``load``), a dict (``from_dict``) or is built in Python (``Config(...)``: each
section checks itself when it is made, ``Config`` checks how they fit together).

The dataclasses below are the one source of defaults: ``Config()`` is the embedded
default that ``wormfield run`` runs with no config (forward crawling on flat ground, the
neural field over the body surface), and ``wormfield check`` prints it (``to_toml``).

Sections: simulation, control, descending, fields, body, contact, terrain, world,
sensors, log. ``fields``, ``body`` and ``contact`` take any field of ``FieldParams``,
``BodyParams`` and ``ContactParams``; the defaults there apply to keys left out.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import stat
from dataclasses import dataclass, field
from typing import Any, ClassVar

import tomllib

from wormfield.fields.params import SIMULATION_GRID, FieldParams
from wormfield.mechanics.params import (END_CAP_CHORDS, RING_BEND_RESTS, SERIAL_SOLVERS, SOFT_BODY, SOFT_SUBSTEP,
                                        SOLVER_PASSES, SOLVER_SUBSTEP, SOLVERS, SUBSTEP, BodyParams, ContactParams)
from wormfield.sensors.params import AROUND, CONTACT_READINGS, CONTACT_SENSORS, SensorParams

from .errors import ConfigError
from .runtime import ARCHES, PRECISIONS


@dataclass(frozen=True)
class Simulation:
    section: ClassVar[str] = "simulation"

    duration: float = 20.0  # s, simulated
    control_dt: float = 0.01  # s between control steps (a record every log.every of them)
    substep: float = SUBSTEP  # s; unless given, the body solver's (mechanics.params.SOLVER_SUBSTEP)
    tau_e: float = 0.0125  # s: the field's unit of time (fields.tau_e = 1)
    arch: str = "cpu"  # "cpu", "gpu" (the best GPU backend found), "cuda" or "vulkan"
    precision: str = "f64"  # "f64" or "f32" (Vulkan: f32 only)
    seed: int = 0  # draws the field's noise (and with world.start_jitter_*, the start)
    # how the field's and the body's kernels share out the work: "fused", a worm a task
    # (the CPU's); "wide", each stage parallel over worms x cells / nodes / springs (a
    # GPU's: mechanics/body_wide.py, fields/field.py); "auto", fused on the CPU and wide
    # elsewhere. The same physics either way, to rounding (tests/physics/test_body_wide.py)
    kernel_schedule: str = "auto"

    def __post_init__(self):
        check_section(self)


@dataclass(frozen=True)
class Control:
    section: ClassVar[str] = "control"

    mode: str = "neural"  # "neural" or "prescribed"
    pattern: str = "wave"  # prescribed: "uniform", "wave" or "turn"
    amplitude: float = 1.0  # 0 to 1
    wavelength: float = 0.67  # body lengths
    frequency: float = 0.5  # Hz, positive: waves to the tail (forward)
    bias: float = 0.0  # prescribed "turn": -1 (right) to 1 (left)
    bias_reach: float = 1.0  # prescribed "turn": body lengths from the head where the bias acts
    longitudinal: float = 0.0  # prescribed: longitudinal group's share of the amplitude
    # neural: E of each group blurred along the body before it becomes the commands, a
    # Gaussian of this standard deviation in field cells (0: none). The field's pulses are
    # square; graded commands let the worm climb slopes and crawl at a seventh of the cost
    # (sensors/CALIBRATION.md, "The readout blur")
    readout_blur: float = 10.0
    # neural: field cells beyond the head end and the tail end of the body (fields.n_axial
    # counts them), so that the field's edges, where its ramp stills it and each wave is
    # born weak, lie off the body and the end rings are squeezed as fully as the rest
    # (sensors/grid.py). The tail's margin climbs (its anchors hold up a slope) and
    # widens the turn; the head's tightens the turn; both roll the body more in it
    # (sensors/CALIBRATION.md, "The field's margin beyond the body")
    field_margin_head: int = 45
    field_margin_tail: int = 34

    def __post_init__(self):
        check_section(self)


@dataclass(frozen=True)
class Descending:
    section: ClassVar[str] = "descending"

    # the descending drive: of the drives swept, the fastest crawl on level ground with
    # feedback, within 3 % of the fastest without (sensors/CALIBRATION.md, "The
    # descending drive")
    w_iae: float = 1.35
    w_ipe: float = 0.40
    turn: float = 0.0  # -1 (right) to 1 (left)
    pitch: float = 0.0  # -1 (head dips) to 1 (head rises)
    # how far a full turn or pitch command scales one side's inhibition: on the Jacobi
    # body 0.2 and 0.25 shrank the radius with the command by more than the seeds' spread
    # (studies/sensors/sweeps/turning_symmetric.toml; 0.45 and up at 0.9 stop the wave);
    # 0.35 on the xpbd body with its rings' bending on their circle, which turn less
    # (studies/sensors/sweeps/turning_reach_circle.toml; sensors/CALIBRATION.md, "On the
    # ring's circle")
    turn_gain: float = 0.35
    turn_circ: float = 0.0  # the circumferential group's share of it (1: as the longitudinal; -1: mirrored)
    # how far a full turn weakens its side's squeeze at the readout (< 0: the far side's)
    # on the rings within turn_reach body lengths of the head, and, times the command's
    # size, behind them: ahead of the body's first anchor the weaker side swings the
    # head toward it, behind it the tail, which turns the body the other way
    # (studies/sensors/sweeps/turning_reach_*.toml; sensors/CALIBRATION.md, "The turn's
    # mapping"); behind at the end of its range on the field's margins of 45 and 34
    # cells, which turn the body less tightly with -0.9 (2.0 body lengths at 0.9 against
    # 1.9; "The field's margin beyond the body")
    turn_squeeze: float = 1.0
    turn_squeeze_behind: float = -1.0
    turn_reach: float = 0.34
    # how far a full pitch weakens the squeeze on its side (head up: the top) over the
    # whole body; the head's pitch reflex climbs the step through it (sensors/
    # CALIBRATION.md, "The turn's mapping")
    pitch_squeeze: float = 0.25
    turn_frame: str = "body"  # "body": the body's own sectors; "ground": turned by the roll the contacts sense
    schedule: tuple = ()  # ({t, w_iae, w_ipe, turn, pitch}, ...) from t = 0 s, sorted by t
    interpolation: str = "step"  # "step" (piecewise constant) or "linear"

    def __post_init__(self):
        check_section(self)


@dataclass(frozen=True)
class Terrain:
    section: ClassVar[str] = "terrain"

    kind: str = "flat"  # flat, slope, bumps, step, rough, channel, bend, patch
    slope_deg: float = 0.0  # "slope": the ground rises toward +x (direction_deg = 0)
    direction_deg: float = 0.0  # "slope": the direction it rises toward, deg from +x
    height: float = 0.05  # m: "bumps" peak to peak, "step" height, "channel" and "bend" wall height
    wavelength: float = 0.25  # m, "bumps"
    rms: float = 0.01  # m, "rough"
    correlation: float = 0.05  # m, "rough"
    at_x: float = 1.0  # m, "step" position, start of the "bend" arc and of the "patch"
    width: float = 0.4  # m, "channel" and "bend" width
    radius: float = 1.4  # m, "bend": radius of the arc's centreline (2 body lengths)
    angle_deg: float = 90.0  # "bend": how far the channel turns (+ to the left, - to the right)
    friction_scale: float = 0.25  # "patch": friction there, times the contact's mu
    length: float = 0.6  # m, "patch": its extent along x, from at_x
    end_x: float = 4.0  # m, "bumps" and "rough": where they end (flat beyond); they start under the body
    seed: int = 0  # "rough": draws the ground (`wormfield bench` sets it to each run's seed)

    def __post_init__(self):
        check_section(self)


@dataclass(frozen=True)
class World:
    section: ClassVar[str] = "world"

    gravity: float = 9.81  # m/s^2, along -z
    # each worm's start drawn from its seed (simulation.seed): its tail end up to
    # start_jitter_m from (0, 0) in x and in y, its heading up to start_jitter_deg from +x
    # (uniform); 0: every seed starts alike (`wormfield bench` sets both, so that its
    # seeds sample the start)
    start_jitter_m: float = 0.0
    start_jitter_deg: float = 0.0

    def __post_init__(self):
        check_section(self)


@dataclass(frozen=True)
class Log:
    section: ClassVar[str] = "log"

    every: int = 10  # control steps between records
    out: str = ""  # MCAP path; empty: runs/<time>.mcap

    def __post_init__(self):
        check_section(self)


@dataclass(frozen=True)
class Config:
    simulation: Simulation = field(default_factory=Simulation)
    control: Control = field(default_factory=Control)
    descending: Descending = field(default_factory=Descending)
    fields: FieldParams = field(default_factory=lambda: FieldParams(**SIMULATION_GRID))  # 150 on the body
    body: BodyParams = field(default_factory=BodyParams)
    contact: ContactParams = field(default_factory=ContactParams)
    terrain: Terrain = field(default_factory=Terrain)
    world: World = field(default_factory=World)
    sensors: SensorParams = field(default_factory=SensorParams)
    log: Log = field(default_factory=Log)

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value, kind = getattr(self, f.name), type(f.default_factory())
            if not isinstance(value, kind):
                raise ConfigError(f"[{f.name}] = {value!r}: must be a {kind.__name__}")
            if f.name in NUMERICS:
                _check_numerics_section(f.name, value)
        _check_consistency(self)

    def to_dict(self) -> dict:
        return {f.name: _section_dict(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def warnings(self) -> list[str]:
        """What is allowed but most likely not meant."""
        out = []
        if self.sensors.feedback and not self.sensors.injects:
            out.append("sensors.feedback = true, but every gain (sensors.strain_Ia, strain_Ip, contact_Ia, "
                       "contact_Ip, head_pitch) is 0: nothing is injected, and the run equals the open loop")
        out += self._unused()
        solver, calibrated = self.body.solver, SOLVER_SUBSTEP[self.body.solver]
        if self.simulation.substep > calibrated * (1 + 1e-9) and self.body.ring_compliance < SOFT_BODY["ring_compliance"]:
            out.append(f"simulation.substep = {self.simulation.substep:g} s with body.solver = {solver!r}, which keeps "
                       f"the calibrated body's shape up to {calibrated:g} s: beyond it its rings are softer than "
                       "calibrated (mechanics/CALIBRATION.md, \"The solver\")")
        if self.body.soft_passes < SOLVER_PASSES[solver]:
            out.append(f"body.soft_passes = {self.body.soft_passes} with body.solver = {solver!r}, which holds the "
                       f"crawl's loaded rings still from {SOLVER_PASSES[solver]}: with fewer they creep "
                       "(mechanics/CALIBRATION.md, \"A whole-body solve at 1 ms\")")
        return out


    PRESCRIBED_ONLY: ClassVar[tuple] = ("pattern", "amplitude", "wavelength", "frequency", "bias", "bias_reach",
                                        "longitudinal")
    NEURAL_ONLY: ClassVar[tuple] = ("readout_blur", "field_margin_head", "field_margin_tail")
    # the terrain's keys each kind reads (``simulation.make_terrain``); the seed aside,
    # which the suite sets for every run
    TERRAIN_READS: ClassVar[dict] = {
        "flat": (), "slope": ("slope_deg", "direction_deg"), "bumps": ("height", "wavelength", "end_x"),
        "step": ("height", "at_x"), "rough": ("rms", "correlation", "end_x"),
        "channel": ("width", "height"), "bend": ("width", "height", "radius", "at_x", "angle_deg"),
        "patch": ("friction_scale", "at_x", "length")}
    # the body's keys only some solvers read (mechanics/body.py): (those solvers, what the
    # others do instead)
    SOLVER_ONLY: ClassVar[dict] = {
        "fiber_passes": (("jacobi", "shape", "gauss_seidel"),
                         "sweeps the fibers with the soft springs, body.soft_passes times a substep"),
        "chebyshev_rho": (("jacobi", "shape"), "runs no Jacobi passes to weight"),
        "sor_omega": (("gauss_seidel",), "runs no Gauss-Seidel sweep to over-relax"),
        "ring_shape_stiffness": (("shape",), "matches no ring to its shape")}
    # what only the feedback reads: with sensors.feedback off nothing is injected
    FEEDBACK_ONLY: ClassVar[tuple] = ("strain_Ia", "strain_Ip", "contact_Ia", "contact_Ip", "head_pitch",
                                      "head_hold", "delay", "around")

    def _unused(self) -> list[str]:
        """Settings given that the run never reads: the control mode's, the body
        solver's, the terrain kind's, the feedback's when it is off."""
        out = self._unused_by_mode()
        solver, default = self.body.solver, BodyParams()
        for key, (readers, instead) in self.SOLVER_ONLY.items():
            if solver not in readers and getattr(self.body, key) != getattr(default, key):
                out.append(f"body.{key} = {getattr(self.body, key)!r} set, but body.solver = {solver!r} {instead}: "
                           f"{key} is read by {', '.join(map(repr, readers))} only")
        t, kind = self.terrain, self.terrain.kind
        given = [f.name for f in dataclasses.fields(Terrain) if f.name not in ("kind", "seed") + self.TERRAIN_READS[kind]
                 and getattr(t, f.name) != getattr(Terrain(), f.name)]
        if given:
            reads = ", ".join(self.TERRAIN_READS[kind])
            out.append(f"terrain.{', terrain.'.join(given)} set, but terrain.kind = {kind!r} reads none of them "
                       f"({'it reads ' + reads if reads else 'flat ground has no settings'}; terrain.kind chooses "
                       "the ground)")
        if not self.sensors.feedback and self.control.mode == "neural":
            default = SensorParams()
            given = [k for k in self.FEEDBACK_ONLY if getattr(self.sensors, k) != getattr(default, k)]
            if given:
                out.append(f"sensors.{', sensors.'.join(given)} set, but sensors.feedback = false: nothing is "
                           "injected (give sensors.feedback = true for them to act)")
        return out

    def _unused_by_mode(self) -> list[str]:
        """Settings given that the run's control mode never reads."""
        c, default = self.control, Control()
        out = []
        if c.mode == "neural":
            given = [k for k in self.PRESCRIBED_ONLY if getattr(c, k) != getattr(default, k)]
            if given:
                out.append(f"control.{', control.'.join(given)} set, but control.mode = 'neural' reads none of "
                           "them (they shape the prescribed wave); the neural field's settings are descending.* "
                           "and fields.*")
            return out
        given = [f"control.{k}" for k in self.NEURAL_ONLY if getattr(c, k) != getattr(default, k)]
        given += [f"descending.{f.name}" for f in dataclasses.fields(Descending)
                  if getattr(self.descending, f.name) != getattr(Descending(), f.name)]
        if self.sensors.feedback:
            given.append("sensors.feedback")
        if given:
            out.append(f"{', '.join(given)} set, but control.mode = 'prescribed' reads none of them (the "
                       "prescribed wave has no field to signal or to feed back into); its settings are "
                       "control.pattern, amplitude, wavelength, frequency, bias")
        return out


SECTIONS = {f.name: f.default_factory for f in dataclasses.fields(Config)}

# (lo, hi, lo_open) per key; strings listed with their choices
RANGES = {
    "simulation.duration": (0, 1e6, True), "simulation.control_dt": (0, 1.0, True),
    "simulation.substep": (0, 1.0, True), "simulation.tau_e": (0, 100.0, True),
    "control.amplitude": (0, 1, False), "control.wavelength": (0, 100, True),
    "control.frequency": (-100, 100, False), "control.bias": (-1, 1, False),
    "control.bias_reach": (0, 1, False),
    "control.longitudinal": (0, 1, False), "control.readout_blur": (0, 100, False),
    "control.field_margin_head": (0, 10 ** 6, False), "control.field_margin_tail": (0, 10 ** 6, False),
    "descending.w_iae": (0, 10, False), "descending.w_ipe": (0, 10, False),
    "descending.turn": (-1, 1, False), "descending.pitch": (-1, 1, False),
    "descending.turn_gain": (0, 1, False), "descending.turn_circ": (-1, 1, False),
    "descending.turn_squeeze": (-1, 1, False), "descending.turn_reach": (0, 1, False),
    "descending.turn_squeeze_behind": (-1, 1, False), "descending.pitch_squeeze": (-1, 1, False),
    "terrain.slope_deg": (-80, 80, False), "terrain.height": (-1, 1, False),
    "terrain.wavelength": (0, 100, True), "terrain.rms": (0, 1, False),
    "terrain.correlation": (0, 100, True), "terrain.width": (0, 100, True),
    "terrain.radius": (0, 100, True), "terrain.angle_deg": (-180, 180, False), "terrain.end_x": (-1, 100, False),
    "terrain.friction_scale": (0, 10, False), "terrain.length": (0, 100, True),
    "simulation.seed": (0, 2 ** 32 - 1, False), "terrain.seed": (0, 2 ** 32 - 1, False),  # NumPy's seeds
    "world.gravity": (0, 100, False), "world.start_jitter_m": (0, 0.1, False),
    "world.start_jitter_deg": (0, 30, False), "sensors.delay": (0, 10, False), "sensors.noise": (0, 10, False),
    "sensors.head_pitch": (0, 10, False), "sensors.head_hold": (0, 100, False),
    "log.every": (1, 10 ** 9, False),
}
CHOICES = {
    "simulation.arch": ARCHES, "simulation.precision": PRECISIONS, "simulation.kernel_schedule": ("auto", "fused", "wide"),
    "control.mode": ("neural", "prescribed"), "control.pattern": ("uniform", "wave", "turn"),
    "descending.interpolation": ("step", "linear"), "descending.turn_frame": ("body", "ground"),
    "sensors.around": AROUND, "sensors.contact_reading": CONTACT_READINGS,
    "sensors.contact_sensors": CONTACT_SENSORS, "body.end_cap_chords": END_CAP_CHORDS, "body.solver": SOLVERS,
    "body.ring_bend_rest": RING_BEND_RESTS,
    "terrain.kind": ("flat", "slope", "bumps", "step", "rough", "channel", "bend", "patch"),
}
SCHEDULE_KEYS = ("t", "w_iae", "w_ipe", "turn", "pitch")


def _section_dict(obj) -> dict:
    d = dataclasses.asdict(obj)
    if "schedule" in d:
        d["schedule"] = [dict(e) for e in d["schedule"]]
    return d


def _coerce(key: str, value: Any, default: Any):
    """Check ``value`` against the type of ``default`` and the key's range or choices."""
    kind = type(default)
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} = {value!r}: must be true or false")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} = {value!r}: must be an integer")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{key} = {value!r}: must be a finite number")
        value = float(value)
    elif kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} = {value!r}: must be a string")
    if key in CHOICES and value not in CHOICES[key]:
        raise ConfigError(f"{key} = {value!r}: must be one of {', '.join(map(repr, CHOICES[key]))}")
    if key in RANGES:
        lo, hi, lo_open = RANGES[key]
        if value < lo or value > hi or (lo_open and value == lo):
            raise ConfigError(f"{key} = {value!r}: must be {'>' if lo_open else '>='} {lo} and <= {hi}")
    return value


# the sections whose dataclasses live in the numerics packages (they check themselves, by
# their own rules): a Config checks them again by TOML's (types, RANGES, CHOICES), so
# that a section built in Python is held to what a config file is
NUMERICS = ("fields", "body", "contact", "sensors")


def _check_numerics_section(name: str, obj) -> None:
    for f in dataclasses.fields(obj):
        if f.default is not dataclasses.MISSING:
            _coerce(f"{name}.{f.name}", getattr(obj, f.name), f.default)


def check_section(obj) -> None:
    """Check every key of a section of this module (type, range, choices), naming the key;
    whole numbers given for float keys become floats."""
    for f in dataclasses.fields(obj):
        key, value = f"{obj.section}.{f.name}", getattr(obj, f.name)
        if f.name == "schedule":
            value = _schedule(list(value) if isinstance(value, tuple) else value)
        else:
            value = _coerce(key, value, f.default)
        object.__setattr__(obj, f.name, value)  # frozen: the checked value in place


def _schedule(value) -> tuple:
    if not isinstance(value, list):
        raise ConfigError(f"descending.schedule = {value!r}: must be a list of tables "
                          f"with keys {', '.join(SCHEDULE_KEYS)}")
    out, last = [], -math.inf
    for k, entry in enumerate(value):
        if not isinstance(entry, dict) or "t" not in entry:
            raise ConfigError(f"descending.schedule[{k}] = {entry!r}: must be a table with a time t")
        for name in entry:
            if name not in SCHEDULE_KEYS:
                raise ConfigError(f"descending.schedule[{k}].{name}: not a known key; allowed: "
                                  f"{', '.join(SCHEDULE_KEYS)}")
        e = {}
        for name, v in entry.items():
            rng = RANGES.get(f"descending.{name}", (0, 1e6, False))
            e[name] = _coerce(f"descending.schedule[{k}].{name}", v, 0.0)
            if not rng[0] <= e[name] <= rng[1]:
                raise ConfigError(f"descending.schedule[{k}].{name} = {v!r}: must be in [{rng[0]}, {rng[1]}]")
        if e["t"] < last:
            raise ConfigError(f"descending.schedule[{k}].t = {e['t']}: times must not decrease")
        last = e["t"]
        out.append(e)
    return tuple(out)


def _build_section(name: str, data: dict):
    factory = SECTIONS[name]
    base = factory()
    allowed = {f.name: f for f in dataclasses.fields(base)}
    kw = {}
    for key, value in data.items():
        if key not in allowed:
            raise ConfigError(f"{name}.{key}: not a known key; allowed: {', '.join(sorted(allowed))}")
        if name == "descending" and key == "schedule":
            kw[key] = _schedule(value)
        else:
            kw[key] = _coerce(f"{name}.{key}", value, getattr(base, key))
    # a section's own ``replace`` where it has one (BodyParams': a new solver brings its passes)
    replace = getattr(base, "replace", None) or (lambda **changes: dataclasses.replace(base, **changes))
    try:
        return replace(**kw)
    except ConfigError:
        raise
    except ValueError as e:  # the numerical packages' own validation names the field
        raise ConfigError(f"{name}: {e}") from None


def from_dict(data: dict) -> Config:
    if not isinstance(data, dict):
        raise ConfigError("the config must be a table of sections")
    sections = {}
    for name, section in data.items():
        if name not in SECTIONS:
            raise ConfigError(f"[{name}]: not a known section; allowed: {', '.join(SECTIONS)}")
        if not isinstance(section, dict):
            raise ConfigError(f"[{name}]: must be a table of keys")
        sections[name] = _build_section(name, section)
    body = sections.get("body")
    if body is not None and "substep" not in data.get("simulation", {}):
        # the substep follows the solver unless given (one key picks a solver)
        simulation = sections.get("simulation") or SECTIONS["simulation"]()
        sections["simulation"] = dataclasses.replace(simulation, substep=SOLVER_SUBSTEP[body.solver])
    return Config(**sections)


def _check_consistency(cfg: Config) -> None:
    s = cfg.simulation
    from wormfield.mechanics.params import DT_MAX

    if s.substep > DT_MAX:
        raise ConfigError(f"simulation.substep = {s.substep}: must be <= {DT_MAX} s (beyond it the body's "
                          f"fibers stretch under the squeeze)")
    if s.duration < s.control_dt * (1 - 1e-9):  # fewer than one control step: a run of nothing
        raise ConfigError(f"simulation.duration = {s.duration:g}: must be at least one control step, "
                          f"simulation.control_dt = {s.control_dt:g} s")
    steps = s.control_dt / s.substep
    if abs(steps - round(steps)) > 1e-6:
        raise ConfigError(f"simulation.control_dt = {s.control_dt}: must be a whole number of "
                          f"simulation.substep = {s.substep}")
    fsteps = s.control_dt / (cfg.fields.dt * s.tau_e)
    if abs(fsteps - round(fsteps)) > 1e-6 or round(fsteps) < 1:
        raise ConfigError(f"simulation.control_dt = {s.control_dt}: must be a whole number (>= 1) of "
                          f"field steps, fields.dt x simulation.tau_e = {cfg.fields.dt * s.tau_e:g} s")
    if cfg.body.solver in SERIAL_SOLVERS and s.kernel_schedule == "wide":
        raise ConfigError(f"body.solver = {cfg.body.solver!r} runs in the fused schedule only; with "
                          "simulation.kernel_schedule = 'wide' use 'jacobi' or 'shape'")
    t = cfg.terrain
    if t.kind == "bend" and t.angle_deg == 0:
        raise ConfigError("terrain.angle_deg = 0: a bend must turn; allowed: -180 to 180 except 0 "
                          "(+ to the left, - to the right)")
    if t.kind in ("channel", "bend") and t.width <= 2 * cfg.body.radius:
        raise ConfigError(f"terrain.width = {t.width}: the channel must be wider than the body (its diameter, "
                          f"2 x body.radius = {2 * cfg.body.radius:g} m), or the worm starts on top of its walls")
    if t.kind == "bend" and t.radius <= t.width / 2:
        raise ConfigError(f"terrain.radius = {t.radius}: a bend's radius must exceed half its width "
                          f"(terrain.width / 2 = {t.width / 2:g} m)")
    head, tail, n = cfg.control.field_margin_head, cfg.control.field_margin_tail, cfg.fields.n_axial
    if head + tail >= n - 1:
        raise ConfigError(f"control.field_margin_head = {head} and control.field_margin_tail = {tail}: together "
                          f"must leave at least two of fields.n_axial = {n} cells on the body (at most "
                          f"{max(0, n - 2)} in all)")


def read_toml(path: str, what: str) -> dict:
    """A TOML file as a dict; a path that is missing, not a regular file (a folder, a
    FIFO: never opened, so never waited on), unreadable, not UTF-8 text or not valid TOML
    is a ConfigError naming it."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        hint = (f" (a setting? each takes its own --set: --set {path})"
                if "=" in path and "." in path.split("=")[0] else "")
        raise ConfigError(f"{what} {path!r}: not found{hint}") from None
    except OSError as e:
        raise ConfigError(f"{what} {path!r}: cannot be read ({e.strerror})") from None
    if stat.S_ISDIR(mode):
        raise ConfigError(f"{what} {path!r}: is a directory; give a TOML file")
    if not stat.S_ISREG(mode):
        raise ConfigError(f"{what} {path!r}: not a regular file (a pipe or a device); give a TOML file")
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as e:
        raise ConfigError(f"{what} {path!r}: cannot be read ({e.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark (some editors write one) is not TOML's
    except UnicodeDecodeError as e:
        raise ConfigError(f"{what} {path!r}: not a text file (byte {e.start} is not UTF-8); "
                          f"give a TOML file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{what} {path!r}: not valid TOML ({e})") from None


def load(path: str | None = None, overrides: list[str] | tuple = ()) -> Config:
    """The embedded default (``Config()``), updated by the TOML file at ``path`` and
    ``key=value`` overrides (``section.key=value``, the value in TOML syntax, strings bare
    or quoted)."""
    if isinstance(overrides, (str, bytes)) or not hasattr(overrides, "__iter__"):
        raise ConfigError(f"overrides = {overrides!r}: must be a list of 'section.key=value' strings")
    overrides = list(overrides)
    for k, item in enumerate(overrides):
        if not isinstance(item, str):
            raise ConfigError(f"overrides[{k}] = {item!r}: must be a 'section.key=value' string")
    data = {}
    if path:
        data = _merge(data, read_toml(path, "config file"))
    for item in overrides:
        data = _merge(data, _parse_override(item))
    return from_dict(data)


def soft_body_overrides() -> list[str]:
    """The ``KEY=VALUE`` overrides (as ``--set`` takes them) that run the soft body,
    ``mechanics.params.SOFT_BODY`` at ``SOFT_SUBSTEP``, for comparison with the default."""
    return [f"body.{k}={_toml_value(v)}" for k, v in SOFT_BODY.items()] + [f"simulation.substep={SOFT_SUBSTEP!r}"]


def _merge(base: dict, new: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _parse_override(item: str) -> dict:
    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise ConfigError(f"--set {item!r}: must be section.key=value")
    key, raw = item.split("=", 1)
    section, name = key.strip().split(".", 1)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # a bare string
    return {section: {name: value}}


def key_notes() -> dict[str, str]:
    """"section.key" -> the comment beside its field in its dataclass's source (its
    unit and meaning, where the line has one): what ``wormfield check`` prints."""
    import inspect
    import re

    field_line = re.compile(r"^\s+(\w+)\s*:[^=#]*=[^#]*?(?:#\s*(.+?))?\s*$")
    notes = {}
    for f in dataclasses.fields(Config):
        try:
            source = inspect.getsource(type(f.default_factory()))
        except (OSError, TypeError):  # no source to read (a frozen build): no notes
            continue
        above = []  # the comment lines just above a field, where it has none beside it
        for line in source.splitlines():
            if line.strip().startswith("#"):
                above.append(line.strip().lstrip("#").strip())
                continue
            m = field_line.match(line)
            if m and not m.group(1).isupper():
                note = m.group(2) or " ".join(above)
                if len(note) > 110:
                    note = note[:note.rfind(" ", 0, 106)] + " ..."
                if note:
                    notes[f"{f.name}.{m.group(1)}"] = note
            above = []
    return notes


def to_toml(cfg: Config, notes: dict[str, str] | None = None) -> str:
    """The resolved config as TOML text; with ``notes`` ("section.key" -> text, as
    ``key_notes`` gives), each key's note as a comment beside it."""
    lines = []
    for section, values in cfg.to_dict().items():
        lines.append(f"[{section}]")
        for k, v in values.items():
            if k == "schedule":
                continue
            note = (notes or {}).get(f"{section}.{k}")
            lines.append(f"{k} = {_toml_value(v)}" + (f"  # {note}" if note else ""))
        for e in values.get("schedule", []):
            lines.append("")
            lines.append(f"[[{section}.schedule]]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in e.items())
        lines.append("")
    return "\n".join(lines)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(v)
