"""Sensor parameters: which readings reach the inhibitory fields, and how strongly."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SensorParams:
    feedback: bool = False  # off: nothing is injected (the run equals an open-loop one)
    # gains of each reading into Ia / Ip (the same for both actuator groups); a positive
    # gain adds inhibition where the reading is high
    strain_Ia: float = 0.0  # local axial strain (dimensionless)
    strain_Ip: float = 0.0
    contact_Ia: float = 0.0  # local ground contact, the fraction of nodes touching (0..1)
    contact_Ip: float = 0.0
    delay: float = 0.0  # s, from reading to injection (rounded to control steps)
    noise: float = 0.0  # std of normal noise on every reading

    def __post_init__(self):
        for name in ("strain_Ia", "strain_Ip", "contact_Ia", "contact_Ip", "delay", "noise"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"SensorParams.{name} = {v!r}: must be a finite number")
        for name in ("delay", "noise"):
            if getattr(self, name) < 0:
                raise ValueError(f"SensorParams.{name} = {getattr(self, name)!r}: must be >= 0")
