"""A run's roll in its measures: the body rolled rigidly a little more at each record
reads the angle rolled, unwrapped past a half turn, its largest value, and the time it
first rolled past 90 degrees."""

import math

import numpy as np
import pytest

import wormfield
from wormfield import config
from wormfield.simulation import Observation


def _rolled(x: np.ndarray, angle: float) -> np.ndarray:
    """x (N, 3) rolled by ``angle`` rad about the body's axis (+x, toward the head),
    right-handed."""
    c = x.mean(axis=0)
    r = np.array([[1, 0, 0], [0, math.cos(angle), -math.sin(angle)], [0, math.sin(angle), math.cos(angle)]])
    return (x - c) @ r.T + c


def test_the_summary_reads_the_roll_unwrapped_its_largest_and_when_it_rolled_over():
    wormfield.init()
    cfg = config.load(None, ["simulation.duration=1.0"])
    sim = wormfield.Simulation(cfg)
    m = wormfield.Metrics(sim)
    x0 = sim.geometry.rest_positions
    n, (rings, sectors) = sim.geometry.n_nodes, sim.geometry.grid
    angles = np.radians([0, 40, 80, 120, 160, 200, 150])  # past 180: unwrapped, not -160
    upright = wormfield.Metrics(sim)
    for k, a in enumerate(angles):
        obs = Observation(t=0.1 * k, positions=_rolled(x0, a)[None], in_contact=np.zeros((1, n), bool),
                          contact_share=np.zeros((1, n)),
                          f_normal=np.zeros((1, n, 3)), f_friction=np.zeros((1, n, 3)),
                          act_c=np.zeros((1, rings, sectors)), act_l=np.zeros((1, rings, sectors)),
                          axial_strain=np.zeros((1, rings, sectors)), descending=[{}], work=np.zeros(1))
        row = m.add(obs)
        assert row["roll"] == pytest.approx(a, abs=1e-9)
        if k < 2:
            upright.add(obs)
    s = m.summary()
    assert s["roll_deg"] == pytest.approx(150.0, abs=1e-6)
    assert s["largest_roll_deg"] == pytest.approx(200.0, abs=1e-6)
    assert s["rolled_over_at_s"] == pytest.approx(0.3)  # the first record past 90 degrees
    assert upright.summary()["rolled_over_at_s"] is None  # 40 degrees at most: never rolled over
