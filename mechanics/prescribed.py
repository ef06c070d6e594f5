"""Prescribed activation patterns on the body grid (rings x sectors): the baseline every
controller is judged against. Ring 0 is the head; sector j spans the angles of ring
springs j..j+1, centred at ``theta_j = 2 pi (j + 0.5) / sectors`` from +y (the left side)
through +z (the top).

Each function returns (circumferential, longitudinal) activations, shape (rings, sectors),
in [0, 1], at time t (s).
"""

from __future__ import annotations

import numpy as np


def sector_angles(sectors: int) -> np.ndarray:
    return 2 * np.pi * (np.arange(sectors) + 0.5) / sectors


def within_reach(rings: int, reach: float) -> np.ndarray:
    """(rings,) bool: the rings within ``reach`` body lengths of the head (ring 0),
    to the nearest ring."""
    return np.arange(rings) / (rings - 1) <= reach + 0.5 / (rings - 1)


def uniform(rings: int, sectors: int, amplitude: float):
    """The circumferential group at ``amplitude`` everywhere, the longitudinal group off."""
    _check_amplitude(amplitude)
    return np.full((rings, sectors), float(amplitude)), np.zeros((rings, sectors))


def wave(rings: int, sectors: int, t: float, amplitude: float, wavelength: float, frequency: float,
         longitudinal: float = 0.0):
    """A travelling squeeze: ``amplitude * (1 - cos(phase)) / 2`` with phase
    ``2 pi (s / wavelength - frequency t)``, s the ring's position in body lengths from
    the head. A positive frequency sends the wave toward the tail (forward crawling). The
    longitudinal group (``longitudinal`` times the amplitude) runs in anti-phase."""
    _check_amplitude(amplitude)
    if wavelength <= 0:
        raise ValueError(f"wavelength = {wavelength}: must be > 0 (body lengths)")
    s = np.arange(rings) / (rings - 1)
    phase = 2 * np.pi * (s / wavelength - frequency * t)
    shape = 0.5 * (1 - np.cos(phase))
    circ = np.repeat((amplitude * shape)[:, None], sectors, axis=1)
    long = np.repeat((longitudinal * amplitude * (1 - shape))[:, None], sectors, axis=1)
    return circ, long


def turn(rings: int, sectors: int, t: float, amplitude: float, wavelength: float, frequency: float,
         bias: float, longitudinal: float = 0.0, reach: float = 1.0):
    """The travelling wave with the sides squeezed unequally on the rings within
    ``reach`` body lengths of the head. ``bias`` in [-1, 1]: positive weakens the squeeze
    on the left (+y) side, which then elongates less, so that part of the body curves
    to the left. Ahead of the body's first anchor that swings the head to the left, and
    the body turns left (counter-clockwise seen from above); behind it, with the head
    anchored, it swings the tail, and turns the body the other way (sensors/
    CALIBRATION.md, "The turn's mapping")."""
    if not -1 <= bias <= 1:
        raise ValueError(f"bias = {bias}: must be in [-1, 1]")
    circ, long = wave(rings, sectors, t, amplitude, wavelength, frequency, longitudinal)
    left = 0.5 * (1 + np.cos(sector_angles(sectors)))  # 1 on the left, 0 on the right
    side = 1 - max(bias, 0) * left - max(-bias, 0) * (1 - left)
    return np.where(within_reach(rings, reach)[:, None], circ * side[None, :], circ), long


def _check_amplitude(a):
    if not 0 <= a <= 1:
        raise ValueError(f"amplitude = {a}: must be in [0, 1]")
