"""The head's contact reading and the pitch reflex it drives (sensors/head.py), against
hand-made forces and the reflex's closed form. NumPy only."""

import math

import numpy as np
import pytest

from wormfield.mechanics.geometry import build
from wormfield.mechanics.params import BodyParams
from wormfield.sensors.head import FACING_BACK, FADED, LEDGE_DEPTH, PitchReflex, obstacle_ahead


def body_turned(heading_deg):
    """The rest body turned in the plane by ``heading_deg`` (its axis then points along
    (cos h, sin h, 0)), and that axis."""
    g = build(BodyParams())
    x = g.rest_positions.copy()
    h = math.radians(heading_deg)
    rz = np.array([[math.cos(h), -math.sin(h), 0], [math.sin(h), math.cos(h), 0], [0, 0, 1]])
    return g, (x @ rz.T)[None], np.array([math.cos(h), math.sin(h), 0.0])


@pytest.mark.parametrize("heading_deg", [0.0, 70.0, -150.0])
def test_the_head_reads_the_share_of_its_contact_force_from_a_ledge_ahead(heading_deg):
    """Two head nodes on the ground (1 N each) and the ring's bottom (node 9 of 12, from +y
    through +z) pushed back along the axis by a step's face (2 N): 2 / 4, whichever way
    the body points. On node 8 (0.87 radii down) it counts, on 7 (0.5) or the flank's 0
    (a wall) not; nor a 20 degree slope's normal or forces behind the head."""
    g, x, axis = body_turned(heading_deg)
    n = g.grid[1]
    f = np.zeros_like(x)
    f[0, [8, 10], 2] = 1.0
    f[0, 9] = -2.0 * axis
    f[0, n + 9] = -5.0 * axis  # the second ring: not the head's
    assert obstacle_ahead(g, x, f)[0] == pytest.approx(0.5, abs=1e-12)
    for node, counts in ((8, True), (7, False), (0, False)):
        moved = f.copy()
        moved[0, [node, 9]] = moved[0, [9, node]]
        assert (obstacle_ahead(g, x, moved)[0] > 0) == counts, node
    assert -math.sin(2 * math.pi * 7 / n) < LEDGE_DEPTH < -math.sin(2 * math.pi * 8 / n)
    slope = math.radians(20.0)
    f[0, 9] = 2.0 * (-math.sin(slope) * axis + [0, 0, math.cos(slope)])
    assert obstacle_ahead(g, x, f)[0] == 0.0
    for lean, counts in ((46.0, True), (44.0, False)):
        a = math.radians(lean)
        f[0, 9] = 2.0 * (-math.sin(a) * axis + [0, 0, math.cos(a)])
        assert (obstacle_ahead(g, x, f)[0] > 0) == counts, lean
    assert math.sin(math.radians(45.0)) == FACING_BACK
    assert obstacle_ahead(g, x, np.zeros_like(x))[0] == 0.0  # touching nothing


def test_the_reflex_rises_at_once_fades_with_its_hold_and_keeps_the_pitch_in_range():
    """held(t) = max(reading, held(t - dt) exp(-dt / hold)), dropped to 0 once under
    FADED; pitch + gain held, clipped."""
    dt, hold, gain = 0.01, 0.5, 0.6
    r = PitchReflex(gain, hold, batch=2, control_dt=dt)
    assert r.update(np.array([1.0, 0.25])) == pytest.approx([gain, 0.25 * gain], abs=1e-15)
    for _ in range(50):
        out = r.update(np.zeros(2))
    assert out == pytest.approx(gain * np.array([1.0, 0.25]) * math.exp(-50 * dt / hold), rel=1e-12)
    steps_to_fade = math.ceil(math.log(0.25 / FADED) * hold / dt)  # the weaker one's
    for _ in range(steps_to_fade - 51):
        out = r.update(np.zeros(2))
    assert out[1] > 0.0
    out = r.update(np.zeros(2))
    assert out[1] == 0.0 and out[0] > 0.0
    r.reset()
    s = r.apply([{"pitch": 0.7, "turn": 0.1}, {"pitch": -0.2, "turn": 0.0}], np.array([1.0, 0.5]))
    assert s[0] == {"pitch": 1.0, "turn": 0.1} and s[1]["pitch"] == pytest.approx(-0.2 + 0.3, abs=1e-15)
    no_hold = PitchReflex(gain, 0.0, batch=1, control_dt=dt)
    no_hold.update(np.ones(1))
    assert no_hold.update(np.zeros(1))[0] == 0.0
