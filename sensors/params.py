"""Sensor parameters: which readings reach the inhibitory fields, and how strongly."""

from __future__ import annotations

import math
from dataclasses import dataclass

from wormfield.errors import ConfigError


AROUND = ("local", "mean", "mirror")
CONTACT_READINGS = ("nearest", "share")
CONTACT_SENSORS = ("everywhere", "flanks")
GAINS = ("strain_Ia", "strain_Ip", "contact_Ia", "contact_Ip", "head_pitch")
# what the search for the default gains saw (studies/sensors/tune/feedback.toml, by the
# suite's names of today): the suite reports the feedback controller on other seeds, and
# these beside them (`wormfield bench`, experiments/bench.py)
TRAINED_ON = dict(controller="feedback", seeds=(0, 1),
                  scenarios=("rough@0.02", "friction_patch", "slope_up@10", "slope_up@20", "step@0.05"))


@dataclass(frozen=True)
class SensorParams:
    feedback: bool = False  # off: nothing is injected (the run equals an open-loop one)
    # gains of each reading into Ia / Ip (the same for both actuator groups); a positive
    # gain adds inhibition where the reading is high. The defaults are the calibrated set
    # (sensors/CALIBRATION.md, "The feedback gains": a tuning search, rounded to two
    # places, then strain_Ip 0, which slipped uphill), what ``feedback = true`` injects
    # unless gains are given: contact on the flanks inhibits more from behind and from
    # ahead, a stretched segment inhibits less from behind
    strain_Ia: float = -0.40  # local axial strain (dimensionless)
    strain_Ip: float = 0.0
    contact_Ia: float = 0.43  # local ground contact, the fraction of nodes touching (0..1)
    contact_Ip: float = 1.83
    # the head's pitch reflex (sensors/head.py): a surface facing back against the axis
    # (a step's face) pushing on the head ring adds head_pitch times its share of the
    # ring's contact force to the descending pitch (the sum clipped to 1), held head_hold
    # s after; 0: no reflex. Above 1 the pitch is full before the face carries all of the
    # head's force: 2 climbs the 10 cm step, 1.5 and below do not at the default
    # descending.pitch_squeeze (sensors/CALIBRATION.md, "The head's pitch reflex")
    head_pitch: float = 2.0
    head_hold: float = 1.0
    delay: float = 0.0  # s, from reading to injection (rounded to control steps)
    noise: float = 0.0  # std of normal noise on every reading
    # around the body, what each field cell is given: "local", its own readings; "mirror",
    # the mean of its own and its mirror image's across the body's vertical midplane
    # (left <-> right), so that the feedback keeps its top/bottom pattern but cannot steer
    # the worm; "mean", each ring's mean around the body (sensors/CALIBRATION.md, "Readings
    # around the body": both slower than "local" on rough ground, "mean" on every terrain)
    around: str = "local"
    # how a node reads a ring touching the ground between it and its neighbour:
    # "nearest", the nearer node reads 1 (the calibrated gains were found with it; the
    # symmetric tube's lowest point, half-way between two nodes, is given to one of
    # them, so the reading of a straight tube is not its own mirror image); "share",
    # each node reads its share of the touch by its nearness, continuous and symmetric
    # (``mechanics.body.Body``; sensors/CALIBRATION.md, "How a touch between two nodes
    # is read": with the calibrated gains it no longer climbs the step)
    contact_reading: str = "nearest"
    # where around the body the contact sensors sit: "everywhere"; "flanks", within 45
    # degrees of either side's horizontal, each field column's reading weighted by
    # max(0, cos 2 theta) (theta its angle from the left side), so that walls are felt
    # and the ground under the belly is not (sensors/CALIBRATION.md, "Which channels hold
    # the worm back uphill"; "everywhere" slipped uphill)
    contact_sensors: str = "flanks"

    @property
    def injects(self) -> bool:
        """Whether anything reaches the fields: feedback on and some gain not zero."""
        return self.feedback and any(getattr(self, g) != 0 for g in GAINS)

    def __post_init__(self):
        for name in ("strain_Ia", "strain_Ip", "contact_Ia", "contact_Ip", "head_pitch", "head_hold", "delay", "noise"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"sensors.{name} = {v!r}: must be a finite number")
        for name in ("head_hold", "delay", "noise"):
            if getattr(self, name) < 0:
                raise ConfigError(f"sensors.{name} = {getattr(self, name)!r}: must be >= 0")
        if self.contact_reading not in CONTACT_READINGS:
            raise ConfigError(f"sensors.contact_reading = {self.contact_reading!r}: must be one of "
                             f"{', '.join(map(repr, CONTACT_READINGS))}")
        if self.contact_sensors not in CONTACT_SENSORS:
            raise ConfigError(f"sensors.contact_sensors = {self.contact_sensors!r}: must be one of "
                             f"{', '.join(map(repr, CONTACT_SENSORS))}")
        if self.around not in AROUND:
            raise ConfigError(f"sensors.around = {self.around!r}: must be one of {', '.join(map(repr, AROUND))}")
