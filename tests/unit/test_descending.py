"""The descending signals spread around the body (experiments/descending.py): the field's
inhibitory weights per group and column, and the readout's squeeze per body sector."""

import numpy as np
import pytest

from experiments.descending import column_angles, per_column, squeeze

SIGNALS = dict(w_iae=1.25, w_ipe=0.55, turn=0.0, pitch=0.0)


def test_no_turn_leaves_every_column_and_sector_alike():
    wa, wp = per_column(SIGNALS, 0.3, 8, turn_circ=0.5)
    assert wa.shape == wp.shape == (2, 8)
    assert np.all(wa == 1.25) and np.all(wp == 0.55)
    assert np.all(squeeze(SIGNALS, -0.6, 8) == 1.0)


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
    near, far = squeeze(left, 0.6, 8), squeeze(left, -0.6, 8)
    # at the side's middle the factor is 1 - |turn_squeeze turn| times the side weight
    np.testing.assert_allclose(near, 1 - 0.3 * 0.5 * (1 + cos))
    np.testing.assert_allclose(far, 1 - 0.3 * 0.5 * (1 - cos))
    assert near[cos > 0].mean() < near[cos < 0].mean() and far[cos < 0].mean() < far[cos > 0].mean()
    # a right turn mirrors a left one, left to right (cos -> -cos: sector k <-> 3 - k mod 8)
    right = squeeze(dict(SIGNALS, turn=-0.5), -0.6, 8)
    np.testing.assert_allclose(right, far[(3 - np.arange(8)) % 8])


def test_the_squeeze_stays_a_factor_in_0_1():
    s = dict(SIGNALS, turn=1.0, pitch=1.0)
    g = squeeze(s, -1.0, 8)
    assert g.min() >= 0.0 and g.max() <= 1.0
