"""Parameters of the neural field controller (paper eq. 6), all defaults in one place.

Units: time in tau_e (the excitatory time constant), axial distances in cells (one cell
per actuator pair along the body), circumferential widths in radians around the body.
Values marked "seed" are the paper's; the rest the paper leaves open and were calibrated
by ``python studies/field/calibrate_field.py`` (see ``fields/CALIBRATION.md``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from wormfield.errors import ConfigError

BOUNDARIES = ("soft", "zero", "mirror", "circular")
INTEGRATORS = ("euler", "heun")
INITIAL_PATTERNS = ("sine", "bump")
GROUPS = ("circumferential", "longitudinal")
POPULATIONS = ("E", "Ia", "Ip")


# The simulation's field (``Config().fields``): 150 cells on the body, as the seed's,
# and ``control.field_margin_head`` = 45 and ``field_margin_tail`` = 34 beyond its ends
# (the wave enters and leaves the body whole), 8 around the body for the turns and
# pitches. ``FieldParams()`` itself is
# the seed's 1-D field (150 x 1): the paper's claims and figures are made on it
# (tests/physics/test_field_claims.py, ``wormfield figure``).
SIMULATION_GRID = dict(n_axial=229, n_circ=8)


@dataclass(frozen=True)
class FieldParams:
    """The field's parameters; the defaults are the seed's 1-D field (150 x 1), the
    simulation's is ``FieldParams(**SIMULATION_GRID)``."""

    # --- grid ---
    n_axial: int = 150  # cells along the body (the paper's 150 actuator pairs); row 0 is the head
    n_circ: int = 1  # 1 = the paper's 1-D model; >1 = field over the body surface

    # --- eq. 6 (seed values) ---
    tau_e: float = 1.0  # excitatory time constant (the unit of time)
    tau_i: float = 1.5  # inhibitory time constant, in tau_e
    w_ee: float = 3.2  # E -> E
    w_ei: float = 2.4  # E -> Ia, Ip
    w_ice: float = 1.6  # cross-inhibition from the other group's Ia, Ip
    w_ii: float = 0.6  # Ia -> Ia, Ip -> Ip
    # sigmoid S(x) = sig_gain / (1 + sig_a exp(-sig_slope x)) - sig_shift   (seed)
    sig_gain: float = 1.05
    sig_a: float = 20.0
    sig_slope: float = 7.0
    sig_shift: float = 0.05

    # --- left open by the paper (calibrated) ---
    sigma_e: float = 4.0  # sd of K_e, axial cells
    sigma_i: float = 10.0  # sd of K_a, K_p and K_c (equal widths, as the paper's Fig. 5 draws them)
    offset: int = 12  # K_a is shifted this many cells toward the head, K_p toward the tail
    sigma_e_circ: float = 0.7  # sd of K_e around the body, radians (2-D only)
    sigma_i_circ: float = 0.35  # sd of K_a, K_p, K_c around the body, radians (2-D only)
    truncate: float = 3.0  # kernels are cut at truncate * sd and renormalised to sum 1
    dt: float = 0.2  # field step, in tau_e
    integrator: str = "euler"  # "euler" (forward) or "heun" (2nd-order)
    boundary: str = "soft"  # axial boundary; around the body it is always periodic
    ramp_fraction: float = 0.1  # "soft": E is ramped 0 -> 1 over this fraction at each end

    # --- the activity that starts the pattern (the same in every circumferential column) ---
    initial_pattern: str = "sine"  # "sine": a wave of initial_waves; "bump": one Gaussian bump
    initial_amplitude: float = 0.2
    initial_waves: float = 1.5  # the paper's Fig. 6 starts with 1.5 waves on the body
    initial_position: float = 0.5  # bump centre, fraction of the body from the head
    initial_width: float = 6.0  # bump sd, cells

    # --- noise on E (off by default): dE += noise_std * sqrt(dt) * N(0, 1) ---
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        _check_int(self, "n_axial", lo=8)
        _check_int(self, "n_circ", lo=1)
        for name in ("tau_e", "tau_i", "sig_gain", "sig_a", "sig_slope", "sigma_e",
                     "sigma_i", "sigma_e_circ", "sigma_i_circ", "dt"):
            _check_float(self, name, lo=0.0, lo_open=True)
        for name in ("w_ee", "w_ei", "w_ice", "w_ii", "sig_shift", "initial_amplitude",
                     "initial_waves", "noise_std"):
            _check_float(self, name, lo=0.0)
        _check_float(self, "truncate", lo=1.0)
        _check_float(self, "ramp_fraction", lo=0.0, hi=0.5)
        _check_float(self, "initial_position", lo=0.0, hi=1.0)
        _check_float(self, "initial_width", lo=0.0, lo_open=True)
        _check_int(self, "offset", lo=0)
        _check_choice(self, "boundary", BOUNDARIES)
        _check_choice(self, "integrator", INTEGRATORS)
        _check_choice(self, "initial_pattern", INITIAL_PATTERNS)
        # forward Euler of dX/dt = (-X + S(.)) / tau is stable only for dt < 2 tau; keep a
        # margin so that the relaxation itself is not oscillatory (dt < tau).
        if self.dt >= min(self.tau_e, self.tau_i):
            raise ConfigError(
                f"fields.dt = {self.dt}: must be < min(tau_e, tau_i) = "
                f"{min(self.tau_e, self.tau_i)} for the integrator to relax without overshoot")

    def replace(self, **changes) -> "FieldParams":
        """A copy with some values changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # --- derived sizes (compile-time layout) ---
    @property
    def radius_e(self) -> int:
        """Half width of the truncated K_e, cells."""
        return int(math.ceil(self.truncate * self.sigma_e))

    @property
    def radius_i(self) -> int:
        """Half width of the truncated K_c (K_a, K_p are K_c shifted by +-offset), cells."""
        return int(math.ceil(self.truncate * self.sigma_i))

    @property
    def halo(self) -> int:
        """Axial padding each population needs for the convolutions, cells."""
        return max(self.radius_e, self.radius_i + self.offset)

    @property
    def n_ramp(self) -> float:
        return self.ramp_fraction * self.n_axial


def _fail(p, name, allowed):
    raise ConfigError(f"fields.{name} = {getattr(p, name)!r}: must be {allowed}")


def _check_int(p, name, lo):
    v = getattr(p, name)
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        _fail(p, name, f"an integer >= {lo}")


def _check_float(p, name, lo=None, hi=None, lo_open=False):
    v = getattr(p, name)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        _fail(p, name, "a finite number")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        _fail(p, name, f"{'>' if lo_open else '>='} {lo}" + (f" and <= {hi}" if hi is not None else ""))
    if hi is not None and v > hi:
        _fail(p, name, f">= {lo} and <= {hi}")


def _check_choice(p, name, choices):
    if getattr(p, name) not in choices:
        _fail(p, name, "one of " + ", ".join(repr(c) for c in choices))
