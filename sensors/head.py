"""Contact sensing at the head, and the pitch reflex it drives.

A step's face met head on stops the worm: the head's squeezed ring lifts its lowest point
about as high as a 5 cm step, so whether it gets over the edge is decided by millimetres
(sensors/CALIBRATION.md, "The head's pitch reflex"). The paper's tools for climbing are
contact sensing at the head and the pitch command: here the head ring's touch of a
surface facing back against the body's axis raises the descending pitch (head up) for as
long as the touch lasts and ``head_hold`` seconds after, so that the head keeps rising
while it clears the edge.
"""

from __future__ import annotations

import math

import numpy as np

# a touch counts as an obstacle ahead where the surface's normal leans back against the
# body's axis by more than 45 degrees from the vertical: a step's face (90 degrees), not
# a 20 degree slope up (its normal leans back by 20 degrees)
FACING_BACK = math.sin(math.radians(45.0))

# a push counts as a ledge's only on the ring's bottom, its nodes more than this share of
# its radius below its centre (within 37 degrees of its lowest point): a ledge to climb
# meets the head's underside, a wall its flank. In the suite's step runs all of the
# facing-back force lay there, in its bends' channel walls 0 to 8 %
# (``python studies/sensors/probe_head_touch.py``), where the reflex, reading them as
# steps, pitched the head up in 37 to 56 % of the records and rolled the body by up to
# 81 degrees (sensors/CALIBRATION.md, "At the 10 cm step")
LEDGE_DEPTH = 0.8

# a held reading under this counts as faded out: the pitch returns exactly to the
# descending command (about 7 hold times after the last touch) instead of creeping
# towards it for ever
FADED = 1e-3


def obstacle_ahead(g, x: np.ndarray, f_normal: np.ndarray) -> np.ndarray:
    """(batch,) in [0, 1]: the share of the head ring's contact force that a ledge ahead
    gives: from surfaces facing back against the body's axis (``head_touch``) on the
    ring's bottom (``LEDGE_DEPTH``), from positions ``x`` and the ground's normal forces
    ``f_normal`` (both (batch, N, 3)); 0 where the head touches nothing. A share of the
    force, not of the nodes: a step's face pushes on the one or two nodes that meet it."""
    facing, depth, size = head_touch(g, x, f_normal)
    total = size.sum(axis=1)
    ledge = np.where(depth > LEDGE_DEPTH, facing, 0.0).sum(axis=1)
    return np.where(total > 0, ledge / np.maximum(total, 1e-300), 0.0)


def head_touch(g, x: np.ndarray, f_normal: np.ndarray):
    """Per head node, (batch, h) each: its contact force's size where the surface faces
    back against the body's axis (tail -> head) by more than 45 degrees from the
    vertical, else 0; the node's depth below the ring's centre in radii (1 at a round
    ring's bottom, -1 at its top); its contact force's size."""
    ring = x[:, g.head_nodes]
    centre = ring.mean(axis=1, keepdims=True)
    axis = centre[:, 0] - x[:, g.tail_nodes].mean(axis=1)
    axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-12)
    radius = np.linalg.norm(ring - centre, axis=2).mean(axis=1, keepdims=True)
    depth = (centre[..., 2] - ring[..., 2]) / np.maximum(radius, 1e-12)
    f = f_normal[:, g.head_nodes]
    size = np.linalg.norm(f, axis=2)
    along = np.einsum("bnk,bk->bn", f, axis)
    return np.where(along < -FACING_BACK * size, size, 0.0), depth, size


class PitchReflex:
    """Per worm, the pitch the head's touch adds: ``gain`` times the reading held at its
    peak and fading with time constant ``hold`` s (it rises at once, so the head lifts
    while it meets the face, and falls slowly, so the head is still up as it clears the
    edge); a held reading that has faded below ``FADED`` is dropped to 0."""

    def __init__(self, gain: float, hold: float, batch: int, control_dt: float):
        self.gain = gain
        self.fade = math.exp(-control_dt / hold) if hold > 0 else 0.0
        self.held = np.zeros(batch)

    def reset(self) -> None:
        self.held[:] = 0.0

    def update(self, reading: np.ndarray) -> np.ndarray:
        """(batch,) the pitch to add after this control step's ``reading``."""
        faded = self.held * self.fade
        faded[faded < FADED] = 0.0
        self.held = np.maximum(np.asarray(reading, np.float64), faded)
        return self.gain * self.held

    def apply(self, signals: list, reading: np.ndarray) -> list:
        """The descending ``signals`` (one dict per worm) with the reflex's pitch added,
        the sum clipped to the command's range [-1, 1]."""
        extra = self.update(reading)
        return [dict(s, pitch=float(np.clip(s["pitch"] + e, -1.0, 1.0))) for s, e in zip(signals, extra)]
