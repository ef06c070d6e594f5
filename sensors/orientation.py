"""The body's roll about its long axis, as its contact sensors see it.

A round tube on flat ground has nothing that holds its roll, and a worm that turns rolls
(with the field's square pulses as commands, 100 degrees in 40 s at a turn of 0.3). The
turn's sides are the body's own sectors, so a rolled body turns a turn command partly
into a pitch command. The contacts say which side is down: the circular mean of the
rest angles of the nodes touching the ground, each weighted by what the sensors read of
it (``SensorParams.contact_reading``), points at the ground, -90 degrees (-z) in an
unrolled body. It needs nothing a robot would not have (``descending.turn_frame``).
"""

from __future__ import annotations

import numpy as np

from wormfield.mechanics.geometry import BodyGeometry, node_angles


def contact_roll(g: BodyGeometry, contact: np.ndarray) -> np.ndarray:
    """(batch,) rad in (-pi, pi]: the roll, right-handed about the tail -> head axis as
    ``mechanics.observe.roll``, from ``contact`` (batch, nodes): each node's share of the
    touch (``Body.contact_share``) or whether it touches; NaN for a worm with no node
    touching."""
    th = node_angles(g.params).ravel()
    c = np.asarray(contact, dtype=np.float64)
    down = np.arctan2(c @ np.sin(th), c @ np.cos(th))  # the rest angle now facing the ground
    roll = np.angle(np.exp(1j * (-0.5 * np.pi - down)))  # rolled by r: angle a sits at a + r
    roll[c.sum(axis=1) == 0] = np.nan
    return roll
