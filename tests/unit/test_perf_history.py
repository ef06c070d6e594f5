"""``wormfield perf --history DIR``: one JSON a run, named so that none is written over
and the folder's files in name order are the history (asv's habit)."""

import os


def test_each_perf_run_keeps_a_file_of_its_own(tmp_path):
    from wormfield.experiments.perf import history_path

    table = dict(time="2026-12-24T03:30:00Z", commit="0.1.0+abc1234", device="x64", precision="f32")
    folder = str(tmp_path / "history")
    first = history_path(folder, table)
    assert os.path.basename(first) == "20261224T033000Z-0.1.0-abc1234-x64-f32.json"
    open(first, "w").close()
    second = history_path(folder, table)  # the same second, commit and machine: a file beside it
    assert second != first and not os.path.exists(second) and os.path.dirname(second) == folder
    later = history_path(folder, dict(table, time="2026-12-25T00:00:00Z"))
    assert sorted([first, later]) == [first, later]  # name order is time order
