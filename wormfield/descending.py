"""Descending signals over time, and their spread around the body.

A schedule is a list of knots ``{t, w_iae, w_ipe, turn, pitch}`` (keys left out keep the
constant of the ``[descending]`` section); between knots the value holds ("step") or
is interpolated ("linear"). Around the body, column j at angle theta_j (from +y, the
left side, through +z, the top) gets both inhibitory weights scaled by
``1 - turn_gain (turn cos theta_j + pitch sin theta_j)`` in the longitudinal group, and
the same with ``turn_gain * turn_circ`` in the circumferential group: a positive turn
lowers the longitudinal inhibition on the left side, whose bands of contraction widen,
and the body turns left (tests/physics/test_closed_loop.py). With ``turn_circ = 1`` (both
groups alike, as before it existed) a small command turned the worm slightly the wrong
way; 0, the default, leaves the circumferential group's weights alone
(sensors/CALIBRATION.md, "The turn's mapping"). A positive pitch does the same to the top.

At the readout (``squeeze``), the turn also weakens the circumferential commands on one
side, by ``|turn_squeeze * turn|`` at that side's middle, fading to none on the other:
on the turn's side for a positive ``turn_squeeze`` (as the prescribed sine's ``bias``,
mechanics/prescribed.py), on the far side for a negative one. It does so on the rings
within ``turn_reach`` body lengths of the head; behind them ``turn_squeeze_behind``
times the command's size does the same. The pitch weakens its side (the top, for the
head up) by ``|pitch_squeeze * pitch|`` on every ring, a factor of its own times the
turn's. Where the uneven squeeze is made decides which way it turns the body: ahead of
the body's first anchor (the first wide section, about half a wave behind the head)
the side squeezed less elongates less and swings the head toward it; behind that
anchor, with the head held, it swings the tail, and the body turns the other way; over
the whole body the two nearly cancel (sensors/CALIBRATION.md, "The turn's mapping"). So the turn's side is weakened near the
head, and, for large commands, the far side behind. The pitch keeps the whole body: by
place, the head's pitch reflex no longer got the worm up a step. The field's own turn
leaves the bands' width alone until the weights around the body differ by about 15 %
and then adds to the turn.

The sides are the body's own columns and sectors. The body's payload keeps it upright
(a few degrees of roll under a turn; ``python studies/body/probe_roll.py`` measures it);
a body that rolls further turns a turn command partly into a pitch command. With ``turn_frame = "ground"`` the command is meant
in the ground's frame: turn and pitch are rotated by the roll the contact sensors read
(``in_body_frame``, ``sensors.orientation.contact_roll``; when: ``_roll_for`` in
``wormfield.simulation``). It keeps a rolled body turning as told, but the squeeze's
fat side, held on the turn's side of the ground, rolls the body on like a barrel
(sensors/CALIBRATION.md, "The turn's mapping"), hence "body" is the default.
"""

from __future__ import annotations

import numpy as np

from wormfield.mechanics.prescribed import sector_angles, within_reach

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


def squeeze(s: dict, d: Descending, rings: int, sectors: int) -> np.ndarray:
    """(rings, sectors): the factor on each body cell's circumferential command, for the
    signals ``s`` under the mapping ``d``: the turn's factor times the pitch's. The
    turn: on the rings within ``d.turn_reach`` body lengths of the head, the side that
    ``d.turn_squeeze`` weakens (``side_weakening``); on the rings behind them, the side
    ``d.turn_squeeze_behind`` times the turn's size weakens (so there it grows with the
    square of the command). The pitch: ``d.pitch_squeeze`` over the whole body."""
    turn, pitch = dict(s, pitch=0.0), dict(s, turn=0.0)
    within = within_reach(rings, d.turn_reach)[:, None]
    ahead = side_weakening(turn, d.turn_squeeze, sectors)[None, :]
    behind = side_weakening(turn, d.turn_squeeze_behind * abs(s["turn"]), sectors)[None, :]
    return np.where(within, ahead, behind) * side_weakening(pitch, d.pitch_squeeze, sectors)[None, :]


def side_weakening(s: dict, amount: float, sectors: int) -> np.ndarray:
    """(sectors,): 1 less ``|amount|`` times the command's size at the middle of the
    command's side (``amount`` > 0) or of the far side (< 0), fading to 1 on the other;
    the command is turn and pitch together, one direction around the body (as in
    ``per_column``; ``squeeze`` passes each alone)."""
    th = sector_angles(sectors)
    way = np.sign(amount)  # +1: the command's own side, -1: the far side
    weak = 0.5 * (np.hypot(s["turn"], s["pitch"]) + way * (s["turn"] * np.cos(th) + s["pitch"] * np.sin(th)))
    return np.clip(1.0 - abs(amount) * weak, 0.0, 1.0)


def in_body_frame(s: dict, roll: float) -> dict:
    """The signals ``s`` with their turn and pitch, meant in the ground's frame (turn:
    toward +y of the unrolled body, pitch: toward +z), turned into the frame of a body
    rolled by ``roll`` rad (right-handed about its tail -> head axis, as
    ``sensors.orientation.contact_roll``): the side a rolled body's column at rest angle
    theta faces is theta + roll."""
    c, sn = np.cos(roll), np.sin(roll)
    return dict(s, turn=s["turn"] * c + s["pitch"] * sn, pitch=-s["turn"] * sn + s["pitch"] * c)


def per_column(s: dict, turn_gain: float, n_circ: int, turn_circ: float = 1.0):
    """(w_iae, w_ipe), each of shape (2, n_circ): the circumferential group's row, then
    the longitudinal group's, for the signals ``s``."""
    th = column_angles(n_circ)
    side = s["turn"] * np.cos(th) + s["pitch"] * np.sin(th) if n_circ > 1 else np.zeros(1)
    scale = 1.0 - turn_gain * np.stack([turn_circ * side, side])
    return s["w_iae"] * scale, s["w_ipe"] * scale
