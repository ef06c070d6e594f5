"""The bounded record stores (wormfield/records.py) and the run metrics built on them:
the same numbers as keeping every record, in memory fixed when the run starts."""

import numpy as np
import pytest

from wormfield import config
from wormfield.records import RecentRows, ThinnedRows
from wormfield.run import simulate
from wormfield.metrics import Metrics


@pytest.mark.parametrize("count", [0, 1, 4, 5, 6, 13, 40])
def test_recent_rows_are_the_tail_of_all_rows(count):
    rows = np.arange(count * 2, dtype=float).reshape(count, 2)
    ring = RecentRows(5, 2)
    for r in rows:
        ring.add(r)
    assert len(ring) == min(count, 5)
    for n in range(1, 7):
        np.testing.assert_array_equal(ring.last(n), rows[max(0, count - min(n, 5)):])  # at most the 5 kept
    for k in range(1, len(ring) + 1):
        np.testing.assert_array_equal(ring.row(-k), rows[-k])
    with pytest.raises(IndexError, match="rows are kept"):
        ring.row(-len(ring) - 1)


@pytest.mark.parametrize("capacity", [2, 3, 8])
@pytest.mark.parametrize("count", [1, 7, 8, 9, 100, 1000])
def test_thinned_rows_keep_evenly_spaced_records_and_the_last(capacity, count):
    thin = ThinnedRows(capacity, 1)
    buffer_bytes = thin._rows.nbytes
    for k in range(count):
        thin.add([k])
    kept = thin.rows()[:, 0]
    assert kept[0] == 0 and kept[-1] == count - 1
    body = kept[:-1] if (count - 1) % thin.spacing else kept
    assert np.all(np.diff(body) == thin.spacing)  # evenly spaced, from the first record
    assert len(body) <= capacity and 2 * len(body) > min(count, capacity)  # never under half full
    assert thin._rows.nbytes == buffer_bytes  # fixed memory


class SmallMetrics(Metrics):
    KYMOGRAPH_RECORDS = 7
    TRAJECTORY_RECORDS = 8


def test_bounded_metrics_give_the_same_summary_as_keeping_every_record():
    """A run's metrics with room for 7 records of kymograph and 8 of trajectory, against
    the defaults that keep all 61: the run's totals (distance, heading change, work) are
    the same; the trajectory is every 8th record and the last."""
    cfg = config.load(None, ["simulation.duration=6.0", 'control.mode="prescribed"'])
    small = []

    def record(sim, row):
        if not small:
            small.append(SmallMetrics(sim))
        small[0].add(sim.last_observation)

    _, full, _, error = simulate(cfg, record=record)
    assert error is None
    small = small[0]
    assert full.count == small.count == 61 and len(full._recent) == 61 and len(small._recent) == 7
    a, b = full.summary(), small.summary()
    for key in ("simulated_s", "distance_m", "forward_m", "heading_change_deg", "actuator_work_j",
                "cost_of_transport"):
        assert a[key] == b[key], key
    traj, thin = full.trajectory(), small.trajectory()
    np.testing.assert_array_equal(thin[:-1], traj[::small._path.spacing][:len(thin) - 1])
    np.testing.assert_array_equal(thin[-1], traj[-1])
    np.testing.assert_array_equal(small.trajectory_times()[[0, -1]], full.trajectory_times()[[0, -1]])
