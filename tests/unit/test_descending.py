"""The descending signals spread around the body (wormfield/descending.py): the field's
inhibitory weights per group and column, and the readout's squeeze per body cell."""

import numpy as np
import pytest

from wormfield.config import Descending
from wormfield.descending import column_angles, in_body_frame, per_column, side_weakening, squeeze
from wormfield.mechanics.prescribed import within_reach

SIGNALS = dict(w_iae=1.25, w_ipe=0.55, turn=0.0, pitch=0.0)


def test_no_turn_leaves_every_column_and_sector_alike():
    wa, wp = per_column(SIGNALS, 0.3, 8, turn_circ=0.5)
    assert wa.shape == wp.shape == (2, 8)
    assert np.all(wa == 1.25) and np.all(wp == 0.55)
    assert np.all(side_weakening(SIGNALS, -0.6, 8) == 1.0)


@pytest.mark.parametrize("turn_circ", [0.0, 1.0, -1.0])
def test_the_turn_scales_each_group_by_its_share(turn_circ):
    s = dict(SIGNALS, turn=0.5)
    wa, wp = per_column(s, 0.3, 8, turn_circ=turn_circ)
    cos = np.cos(column_angles(8))
    np.testing.assert_allclose(wa[1], 1.25 * (1 - 0.3 * 0.5 * cos))  # longitudinal: the whole turn
    np.testing.assert_allclose(wa[0], 1.25 * (1 - 0.3 * 0.5 * turn_circ * cos))  # circumferential: its share
    np.testing.assert_allclose(wp / wa, 0.55 / 1.25)
    assert wa[1][cos > 0].max() < 1.25  # less inhibition on the left (+y, cos > 0) for a left turn


def test_the_squeeze_weakens_the_named_side_and_its_sign_picks_the_side():
    cos = np.cos(column_angles(8))
    left = dict(SIGNALS, turn=0.5)
    near, far = side_weakening(left, 0.6, 8), side_weakening(left, -0.6, 8)
    # at the side's middle the factor is 1 - |turn_squeeze turn| times the side weight
    np.testing.assert_allclose(near, 1 - 0.3 * 0.5 * (1 + cos))
    np.testing.assert_allclose(far, 1 - 0.3 * 0.5 * (1 - cos))
    assert near[cos > 0].mean() < near[cos < 0].mean() and far[cos < 0].mean() < far[cos > 0].mean()
    # a right turn mirrors a left one, left to right (cos -> -cos: sector k <-> 3 - k mod 8)
    right = side_weakening(dict(SIGNALS, turn=-0.5), -0.6, 8)
    np.testing.assert_allclose(right, far[(3 - np.arange(8)) % 8])


def test_the_squeeze_ahead_of_the_reach_and_behind_it_and_the_pitch_over_the_whole_body():
    """``squeeze``: the rings within ``turn_reach`` body lengths of the head (to the
    nearest ring) take the ``turn_squeeze`` factor, the rings behind them
    ``turn_squeeze_behind`` times the turn's size (a left turn of 0.5, behind -0.6: the
    amount -0.3, the far side's factor 1 - 0.3 x 0.5 at its middle); a pitch takes
    ``pitch_squeeze`` on every ring, times the turn's factor; no command, no squeeze."""
    rings, sectors = 28, 8
    assert [int(within_reach(rings, r).sum()) for r in (0.0, 0.25, 1 / 27 * 7.49, 1 / 27 * 7.51, 1.0)] == [1, 8, 8, 9, 28]
    d = Descending(turn_squeeze=1.0, turn_squeeze_behind=-0.6, turn_reach=0.25, pitch_squeeze=0.4)
    left = dict(SIGNALS, turn=0.5)
    g = squeeze(left, d, rings, sectors)
    assert g.shape == (rings, sectors)
    np.testing.assert_allclose(g[:8], np.broadcast_to(side_weakening(left, 1.0, sectors), (8, sectors)))
    np.testing.assert_allclose(g[8:], np.broadcast_to(side_weakening(left, -0.3, sectors), (20, sectors)))
    cos = np.cos(column_angles(sectors))
    assert g[0][cos > 0].mean() < g[0][cos < 0].mean() and g[-1][cos < 0].mean() < g[-1][cos > 0].mean()
    np.testing.assert_array_equal(squeeze(SIGNALS, d, rings, sectors), 1.0)
    up = dict(SIGNALS, pitch=0.5)
    np.testing.assert_allclose(squeeze(up, d, rings, sectors), np.broadcast_to(side_weakening(up, 0.4, sectors),
                                                                              (rings, sectors)))
    both = dict(SIGNALS, turn=0.5, pitch=0.5)
    np.testing.assert_allclose(squeeze(both, d, rings, sectors), g * side_weakening(up, 0.4, sectors)[None, :])
    # reach 1: the whole body takes the turn_squeeze amount
    whole = Descending(turn_squeeze=0.4, turn_reach=1.0)
    np.testing.assert_array_equal(squeeze(left, whole, rings, sectors),
                                  np.broadcast_to(side_weakening(left, 0.4, sectors), (rings, sectors)))


def test_a_command_beyond_full_weakens_the_facing_sector_to_zero_and_no_further():
    """Turn and pitch both 1 with turn_squeeze -1: the command points at 45 degrees
    (between the left and the top) with size sqrt 2, so the far side's sector facing
    225 degrees would get 1 - sqrt 2 < 0: it gets 0 (no squeeze, not a push), and the
    sectors facing across the command, at 135 and 315 degrees, get 1 - sqrt 2 / 2."""
    g = side_weakening(dict(SIGNALS, turn=1.0, pitch=1.0), -1.0, 8)  # sectors at 22.5 + 45 j degrees
    facing_far = 1 - np.sqrt(2) * (1 + np.cos(np.radians(22.5))) / 2  # sectors 4, 5: 22.5 deg off 225
    assert facing_far < 0
    np.testing.assert_array_equal(g[[4, 5]], 0.0)
    across = 1 - np.sqrt(2) * (1 + np.cos(np.radians(67.5))) / 2  # sectors 3, 6: 67.5 deg off 225
    np.testing.assert_allclose(g[[3, 6]], max(across, 0.0), atol=1e-15)
    np.testing.assert_allclose(g[[0, 1]], 1 - np.sqrt(2) * (1 - np.cos(np.radians(22.5))) / 2)  # facing the command


def test_a_command_in_the_ground_frame_follows_the_roll_around_the_body():
    """``in_body_frame``: a body rolled by a whole number of columns (sectors) gives its
    columns the weights (squeeze) that the unrolled body's columns facing the same way
    get: column j of a body rolled by k columns faces where column j + k faced."""
    s = dict(SIGNALS, turn=0.6, pitch=-0.2)
    for n, k in ((8, 2), (8, -3), (12, 3)):
        roll = 2 * np.pi * k / n
        rolled = in_body_frame(s, roll)
        wa, wp = per_column(rolled, 0.3, n, turn_circ=0.5)
        wa0, wp0 = per_column(s, 0.3, n, turn_circ=0.5)
        j = np.arange(n)
        np.testing.assert_allclose(wa, wa0[:, (j + k) % n], atol=1e-12)
        np.testing.assert_allclose(wp, wp0[:, (j + k) % n], atol=1e-12)
        np.testing.assert_allclose(side_weakening(rolled, -0.6, n), side_weakening(s, -0.6, n)[(j + k) % n], atol=1e-12)
    assert in_body_frame(s, 0.0) == s
    # the squeeze's size depends on the command's size only, not on its direction
    g = side_weakening(dict(SIGNALS, turn=0.6), -0.6, 12)
    np.testing.assert_allclose(np.sort(side_weakening(in_body_frame(dict(SIGNALS, turn=0.6), 2 * np.pi / 12), -0.6, 12)),
                               np.sort(g), atol=1e-12)
