"""Descending signals over time, and their spread around the body.

A schedule is a list of knots ``{t, w_iae, w_ipe, turn, pitch}`` (keys left out keep the
constant of the ``[descending]`` section); between knots the value holds ("step") or
is interpolated ("linear"). Around the body, column j at angle theta_j (from +y, the
left side, through +z, the top) gets both inhibitory weights scaled by
``1 - turn_gain (turn cos theta_j + pitch sin theta_j)``: a positive turn lowers the
inhibition on the left side, whose bands of activity widen in both groups. Measured
(tests/physics/test_closed_loop.py): the body turns left, toward the side of less
inhibition; the longitudinal group's extra contraction on that side outweighs the
circumferential group's extra lengthening. A positive pitch does the same to the top.
"""

from __future__ import annotations

import numpy as np

from .config import Descending

NAMES = ("w_iae", "w_ipe", "turn", "pitch")


def signals_at(d: Descending, t: float) -> dict:
    """w_iae, w_ipe, turn, pitch in force at time t (s)."""
    out = {k: getattr(d, k) for k in NAMES}
    if not d.schedule:
        return out
    for k in NAMES:
        knots = [(e["t"], e[k]) for e in d.schedule if k in e]
        if not knots:
            continue
        ts = np.array([kt for kt, _ in knots])
        vs = np.array([kv for _, kv in knots])
        if t < ts[0]:
            continue
        if d.interpolation == "linear":
            out[k] = float(np.interp(t, ts, vs))
        else:
            out[k] = float(vs[np.searchsorted(ts, t, side="right") - 1])
    return out


def column_angles(n_circ: int) -> np.ndarray:
    return 2 * np.pi * (np.arange(n_circ) + 0.5) / n_circ


def per_column(s: dict, turn_gain: float, n_circ: int):
    """(w_iae, w_ipe), each of shape (n_circ,), for the signals ``s``."""
    th = column_angles(n_circ)
    if n_circ == 1:
        scale = np.ones(1)
    else:
        scale = 1.0 - turn_gain * (s["turn"] * np.cos(th) + s["pitch"] * np.sin(th))
    return s["w_iae"] * scale, s["w_ipe"] * scale
