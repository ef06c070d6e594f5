"""The replay read back by rerun's own reader (``rerun.chunk.RrdReader``), not ours:
every entity's times on the ``sim_time`` timeline and its values are the recording's."""

import datetime

import numpy as np
import pytest

from tests.cli.test_cli import wormfield
from wormfield.logs.reader import read_run


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    mcap, rrd = d / "run.mcap", d / "run.rrd"
    r = wormfield("run", "--duration", "1", "--quiet", "--out", str(mcap))
    assert r.returncode == 0, r.stderr[-2000:]
    r = wormfield("replay", str(mcap), "--save", str(rrd))
    assert r.returncode == 0, r.stderr[-2000:]
    from rerun.chunk import RrdReader

    columns = {}  # entity -> (sim_time s, values)
    for chunk in RrdReader(str(rrd)).stream():
        batch = chunk.to_record_batch()
        if "sim_time" not in batch.schema.names:
            continue
        times = [t / datetime.timedelta(seconds=1) for t in batch.column("sim_time").to_pylist()]
        values = batch.column(batch.schema.names[-1]).to_pylist()
        old_t, old_v = columns.get(chunk.entity_path, ([], []))
        columns[chunk.entity_path] = (old_t + times, old_v + values)
    return read_run(str(mcap)), columns


def test_the_metrics_keep_their_times_and_values(replayed):
    run, columns = replayed
    logged = run.messages["/metrics"]
    times, values = columns["/metrics/speed"]
    order = np.argsort(times)
    assert np.allclose(np.asarray(times)[order], [t / 1e9 for t, _ in logged], atol=1e-9, rtol=0)
    assert np.allclose([values[k][0] for k in order], [m.speed for _, m in logged])
    assert max(times) == pytest.approx(1.0)  # seconds, not ms or ns


def test_the_body_is_drawn_at_every_record(replayed):
    run, columns = replayed
    times, _ = columns["/body/mesh"]
    assert sorted(times) == pytest.approx([t / 1e9 for t, _ in run.messages["/body/nodes"]], abs=1e-9)
