"""The paper's claims about the controller (claims 1-6), measured with
fields/analysis.py on real runs of the Taichi field (f64, seed 1-D field, 150 cells).

Operating range (fields/CALIBRATION.md): sum w_iae + w_ipe in [2.0, 2.8], difference
up to 0.9; below a sum of about 1.8 the travelling waves slow and stall."""

import numpy as np
import pytest

from wormfield.fields import FieldParams, NeuralField
from wormfield.fields.analysis import kymograph, kymographs, phase_relation, wave_stats

P = FieldParams()
SETTLE, RECORD = 250.0, 150.0  # time units (tau_e) to let the pattern form, then to measure


@pytest.fixture(scope="module")
def field():
    return NeuralField(P)  # compiled once, reset per run


def measure(field, w_iae, w_ipe):
    field.reset()
    field.set_descending(w_iae, w_ipe)
    field.step(int(SETTLE / P.dt))
    c, l = kymographs(field, int(RECORD / P.dt))
    return wave_stats(c, P.dt), phase_relation(c, l)


def test_claim1_equal_signals_hold_a_static_wave(field):
    st, _ = measure(field, 1.0, 1.0)
    assert st.amplitude > 0.8  # a pattern, not an empty body
    assert st.temporal_freq < 1e-4
    before = field.read("circumferential", "E")
    field.step(int(800 / P.dt))  # held "indefinitely": 800 more tau_e
    assert np.abs(field.read("circumferential", "E") - before).max() < 1e-3


def test_claim2_sign_of_the_difference_sets_the_direction(field):
    fwd, _ = measure(field, 1.3, 0.7)  # more anterior inhibition: waves run to the tail
    back, _ = measure(field, 0.7, 1.3)
    assert fwd.phase_velocity > 0.1 and back.phase_velocity < -0.1
    assert fwd.temporal_freq == pytest.approx(back.temporal_freq, rel=0.05)  # mirror symmetry


@pytest.mark.parametrize("total", [2.0, 2.4])
def test_claim3_temporal_frequency_grows_with_the_difference(field, total):
    f = [measure(field, 0.5 * (total + d), 0.5 * (total - d))[0].temporal_freq for d in (0.3, 0.6, 0.9)]
    assert f[0] > 0 and f[1] > 1.5 * f[0] and f[2] > 1.3 * f[1], f


def test_claim4_spatial_frequency_grows_with_the_sum_largely_independently(field):
    stats = {(s, d): measure(field, 0.5 * (s + d), 0.5 * (s - d))[0]
             for s in (2.0, 2.8) for d in (0.3, 0.6, 0.9)}
    for d in (0.3, 0.6, 0.9):
        assert stats[(2.8, d)].waves_on_body > stats[(2.0, d)].waves_on_body + 0.15, d
        # decoupled: the sum moves the temporal frequency far less than the difference does
        f_lo, f_hi = stats[(2.0, d)].temporal_freq, stats[(2.8, d)].temporal_freq
        assert abs(f_hi - f_lo) < 0.2 * max(f_lo, f_hi), (d, f_lo, f_hi)
    # and the difference barely moves the number of waves at a fixed sum
    for s in (2.0, 2.8):
        w = [stats[(s, d)].waves_on_body for d in (0.3, 0.6, 0.9)]
        assert max(w) - min(w) < 0.3, (s, w)


@pytest.mark.parametrize("signals", [(1.0, 1.0), (1.3, 0.7), (0.8, 1.6), (1.6, 1.2)])
def test_claim5_groups_stay_phase_locked_in_alternation(field, signals):
    st, phase = measure(field, *signals)
    assert st.amplitude > 0.8
    assert abs(phase) > 0.85 * np.pi  # anti-phase: one group's peak at the other's trough


@pytest.mark.parametrize("amplitude", [0.2, 0.05])
def test_claim6_pattern_forms_from_near_rest_within_50_time_units(amplitude):
    f = NeuralField(P.replace(initial_amplitude=amplitude))
    f.set_descending(1.3, 0.7)
    k = kymograph(f, int(50 / P.dt))
    interior = k[-1, 15:135]
    assert interior.max() > 0.9 and interior.min() < 0.05  # saturated bands at t = 50


def test_claim6_survives_sudden_changes_of_the_descending_signals(field):
    field.reset()
    schedule = [(1.4, 0.6), (0.6, 1.4), (1.0, 1.0), (1.6, 1.2), (0.9, 1.5), (1.2, 1.2)]
    lo, hi = np.inf, -np.inf
    for w_iae, w_ipe in schedule:  # switch abruptly every 60 tau_e
        field.set_descending(w_iae, w_ipe)
        for _ in range(6):
            field.step(int(10 / P.dt))
            x = field.read_all()
            lo, hi = min(lo, x.min()), max(hi, x.max())
        e = field.read("circumferential", "E")[0, 15:135, 0]
        assert e.max() - e.min() > 0.8, (w_iae, w_ipe)  # the pattern lives on
    # activities stay within the sigmoid's range: S is in (-0.05, 1.0)
    assert lo > -0.05 - 1e-9 and hi < 1.0
