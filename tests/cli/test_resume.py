"""Sweeps and the suite stopped, edited and resumed: a row is reused only for the same
run (its resolved config's hash), a changed sweep is refused unless forced, a worker's
failure is named and rerun, a unit has a timeout, a signal stops the workers."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest

from tests.cli.test_cli import wormfield
from tests.conftest import ROOT

SWEEP = """
[sweep]
duration = {duration}
metrics = {metrics}
[sweep.axes]
"descending.w_iae" = [1.25, 1.35]
"""


def write_sweep(path, duration=0.3, metrics='["speed_bl_min", "stable"]'):
    path.write_text(SWEEP.format(duration=duration, metrics=metrics))
    return str(path)


def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_a_changed_sweep_is_refused_naming_the_change_and_force_reruns_it(tmp_path):
    f, out = tmp_path / "s.toml", tmp_path / "out"
    assert wormfield("sweep", write_sweep(f), "--out", str(out)).returncode == 0
    before = (out / "results.csv").read_text()
    assert (out / "sweep.toml").read_text() == f.read_text()  # the sweep as run, kept
    # the duration changed: the rows are of other runs
    write_sweep(f, duration=0.4)
    r = wormfield("sweep", str(f), "--out", str(out))
    assert r.returncode == 2 and "sweep.duration: 0.3 -> 0.4" in r.stderr and "--force" in r.stderr
    assert (out / "results.csv").read_text() == before  # nothing touched
    # the metrics changed: the table's columns differ
    write_sweep(f, metrics='["speed_bl_min", "stable", "slip"]')
    r = wormfield("sweep", str(f), "--out", str(out))
    assert r.returncode == 2 and "sweep.metrics" in r.stderr and "columns" in r.stderr
    # forced: the old table kept beside the new one, every run rerun with the new config
    write_sweep(f, duration=0.4)
    r = wormfield("sweep", str(f), "--out", str(out), "--force")
    assert r.returncode == 0, r.stderr[-2000:]
    (backup,) = [p for p in os.listdir(out) if p.startswith("results.before-")]
    assert (out / backup).read_text() == before
    old, new = rows_of(out / backup), rows_of(out / "results.csv")
    assert len(new) == 2 and not {x["key"] for x in old} & {x["key"] for x in new}
    assert [x["speed_bl_min"] for x in new] != [x["speed_bl_min"] for x in old]  # 0.4 s, not 0.3 s
    # a base config file that changed is a change too, though the sweep file is the same
    (tmp_path / "base.toml").write_text("[descending]\nw_ipe = 0.55\n")
    g = tmp_path / "b.toml"
    g.write_text('[sweep]\nbase = "base.toml"\nduration = 0.3\nmetrics = ["stable"]\n'
                 '[sweep.axes]\n"descending.w_iae" = [1.25]\n')
    assert wormfield("sweep", str(g), "--out", str(tmp_path / "b")).returncode == 0
    (tmp_path / "base.toml").write_text("[descending]\nw_ipe = 0.6\n")
    r = wormfield("sweep", str(g), "--out", str(tmp_path / "b"))
    assert r.returncode == 2 and "base config file" in r.stderr


def test_a_grid_grown_runs_only_what_is_new(tmp_path):
    f, out = tmp_path / "s.toml", tmp_path / "out"
    f.write_text('[sweep]\nduration = 0.3\n[sweep.axes]\n"descending.w_iae" = [1.25]\n')
    assert wormfield("sweep", str(f), "--out", str(out)).returncode == 0
    first = rows_of(out / "results.csv")
    f.write_text('[sweep]\nduration = 0.3\n[sweep.axes]\n"descending.w_iae" = [1.25, 1.35]\n')
    r = wormfield("sweep", str(f), "--out", str(out))
    assert r.returncode == 0 and "2 runs, 1 already done, 1 to run" in r.stdout
    rows = rows_of(out / "results.csv")
    assert len(rows) == 2 and rows[0] == first[0]


def test_a_row_whose_worker_failed_is_rerun_on_resume(tmp_path):
    f, out = tmp_path / "s.toml", tmp_path / "out"
    assert wormfield("sweep", write_sweep(f), "--out", str(out)).returncode == 0
    good = rows_of(out / "results.csv")
    planted = [dict(x) for x in good]
    planted[1].update(speed_bl_min="nan", stable="False", error="worker failed: killed by SIGKILL")
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(good[0]))
        w.writeheader()
        w.writerows(planted)
    r = wormfield("sweep", str(f), "--out", str(out))
    assert r.returncode == 0 and "1 already done, 1 to run (1 whose worker failed)" in r.stdout
    assert rows_of(out / "results.csv") == good  # one row per run, the rerun equal to the first


def test_a_unit_over_its_timeout_becomes_a_row_that_says_so(tmp_path):
    f = tmp_path / "long.toml"
    f.write_text('[sweep]\nduration = 120\n[sweep.axes]\n"descending.w_iae" = [1.25]\n')
    t0 = time.monotonic()
    r = wormfield("sweep", str(f), "--out", str(tmp_path / "out"), "--unit-timeout", "3")
    # its one run lost: the sweep measured nothing, and its exit code says so
    assert r.returncode == 3 and "every run failed (1 by their worker" in r.stderr, r.stderr[-2000:]
    assert time.monotonic() - t0 < 60  # stopped long before 120 simulated seconds
    (row,) = rows_of(tmp_path / "out" / "results.csv")
    assert row["error"] == "worker failed: timed out after 3 s" and math.isnan(float(row["speed_bl_min"]))


def test_the_timeout_is_named_when_a_library_wraps_the_alarm(monkeypatch):
    # Taichi's kernel compiler catches the alarm's exception and raises its own: a unit
    # whose timeout strikes while a kernel compiles (a cold cache) still says it timed out
    from wormfield.experiments import workers

    def compiling(unit):
        try:
            time.sleep(5)
        except workers.UnitTimeout as e:
            raise RuntimeError("compile failed") from e

    monkeypatch.setattr(workers, "_simulate_unit", compiling)
    job = dict(scenario="s", controller="c", seed=0, mcap="")
    (row,) = workers.run_unit([job], timeout_s=0.2)
    assert row["error"] == "worker failed: timed out after 0.2 s"


def test_an_error_before_the_timeout_is_not_called_one(monkeypatch):
    from wormfield.experiments import workers

    def broken(unit):
        raise RuntimeError("a real bug")

    monkeypatch.setattr(workers, "_simulate_unit", broken)
    with pytest.raises(RuntimeError, match="a real bug"):
        workers.run_unit([dict(scenario="s", controller="c", seed=0, mcap="")], timeout_s=5)


def _children(pid: int) -> list[int]:
    path = f"/proc/{pid}/task/{pid}/children"
    return [int(c) for c in open(path).read().split()] if os.path.exists(path) else []


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads worker processes from /proc")
def test_sigterm_stops_the_sweep_and_its_workers_and_keeps_the_finished_rows(tmp_path):
    f, out = tmp_path / "two.toml", tmp_path / "out"
    f.write_text('[sweep]\n[sweep.axes]\n"simulation.duration" = [0.2, 120.0]\n')
    proc = subprocess.Popen([sys.executable, "-m", "wormfield.cli", "sweep", str(f), "--out", str(out),
                             "--batch", "1"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    while not any(line.startswith("[1/2]") for line in lines):  # the short run's row is written
        line = proc.stdout.readline()
        assert line, proc.stderr.read()[-2000:]
        lines.append(line)
    workers = _children(proc.pid)
    assert workers  # the long run's worker
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "stopped by SIGTERM" in stderr and "Traceback" not in stderr
    time.sleep(0.5)
    assert not [w for w in workers if _alive(w)]  # no worker left behind
    (row,) = rows_of(out / "results.csv")
    assert row["simulation.duration"] == "0.2" and row["error"] == ""


def without_wall_time(table):
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows_of(table)]


@pytest.mark.slow
def test_a_stopped_suite_resumes_from_its_rows(tmp_path):
    """The quick suite at 0.3 s a run, then --resume: nothing rerun, the same tables;
    a row planted as a worker's failure is the one run again."""
    out = tmp_path / "bench"
    args = ("bench", "--quick", "--duration", "0.3", "--out", str(out))
    r = wormfield(*args)
    assert r.returncode == 0 and "(--quick: runs of 0.3 s," in r.stdout  # the length run, not the default
    table = without_wall_time(out / "results.csv")
    lines = (out / "rows.jsonl").read_text().splitlines()
    assert len(lines) == 6
    r = wormfield(*args, "--resume")
    assert r.returncode == 0 and "6 already done" in r.stdout and "[1/" not in r.stdout
    assert without_wall_time(out / "results.csv") == table
    item = json.loads(lines[0])
    item["row"]["error"] = "worker failed: killed by SIGKILL"
    # and the last line torn by a kill mid-write (no line end): reported, dropped, and the
    # row appended after it a line of its own
    torn = lines[-1][: len(lines[-1]) // 2]
    (out / "rows.jsonl").write_text("\n".join([json.dumps(item)] + lines[1:-1]) + "\n" + torn)
    r = wormfield(*args, "--resume")
    assert r.returncode == 0 and "4 already done" in r.stdout and "[2/2]" in r.stdout
    assert "cut short" in r.stdout
    assert without_wall_time(out / "results.csv") == table  # the rerun rows are the same runs
    assert all(json.loads(line) for line in (out / "rows.jsonl").read_text().splitlines())
    # a line changed by hand is not a stop's: named, nothing run
    (out / "rows.jsonl").write_text("{not a row}\n")
    r = wormfield(*args, "--resume")
    assert r.returncode == 2 and "rows.jsonl, line 1" in r.stderr


@pytest.mark.slow
def test_a_suite_resumed_with_another_plan_is_refused(tmp_path):
    """--resume with a changed --set (or into another suite's folder) reruns nothing and
    writes over nothing: refused naming --force; a sweep's folder is refused too."""
    out = tmp_path / "bench"
    args = ("bench", "--quick", "--duration", "0.3", "--out", str(out))
    assert wormfield(*args).returncode == 0
    before = {p: (out / p).read_bytes() for p in ("rows.jsonl", "results.csv", "results.md")}
    r = wormfield(*args, "--resume", "--set", "descending.w_iae=1.3")
    assert r.returncode == 2 and "6 of its 6 rows" in r.stderr and "--force" in r.stderr
    assert {p: (out / p).read_bytes() for p in before} == before
    (tmp_path / "sweep").mkdir()
    (tmp_path / "sweep" / "sweep.toml").write_text("")
    r = wormfield("bench", "--quick", "--out", str(tmp_path / "sweep"), "--resume")
    assert r.returncode == 2 and "sweep's folder" in r.stderr


def test_a_torn_last_row_of_a_sweep_is_run_again(tmp_path):
    """A sweep's results.csv whose last row a kill cut short: not counted as done, but
    reported and run again; the table then equals the uninterrupted one."""
    f, out = tmp_path / "s.toml", tmp_path / "out"
    assert wormfield("sweep", write_sweep(f), "--out", str(out)).returncode == 0
    whole = (out / "results.csv").read_text()
    good = rows_of(out / "results.csv")
    (out / "results.csv").write_text(whole[: len(whole) - 12])  # the last row torn in its metrics
    r = wormfield("sweep", str(f), "--out", str(out))
    assert r.returncode == 0 and "1 already done, 1 to run" in r.stdout and "cut short" in r.stdout
    assert rows_of(out / "results.csv") == good


def test_an_unreachable_ray_address_is_named_within_30_s(tmp_path):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    f, out = tmp_path / "s.toml", tmp_path / "out"
    t0 = time.monotonic()
    r = wormfield("sweep", write_sweep(f), "--out", str(out), "--backend", "ray", "--address", f"127.0.0.1:{port}",
                  timeout=60)
    assert time.monotonic() - t0 < 30
    assert r.returncode == 2 and f"127.0.0.1:{port}" in r.stderr and "no Ray head answers" in r.stderr
    assert not out.exists()


def test_a_table_that_is_not_a_sweeps_is_named_and_kept(tmp_path):
    f, out = tmp_path / "s.toml", tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_text("my,own\ntable,here\n")
    r = wormfield("sweep", write_sweep(f), "--out", str(out))
    assert r.returncode == 2 and "results.csv: not a sweep's results table" in r.stderr
    assert (out / "results.csv").read_text() == "my,own\ntable,here\n"


def test_a_runs_key_holds_the_codes_version(monkeypatch):
    """Rows of another version of the code are not this code's rows: the same job's key
    changes with ``workers.code_version``, so a resume after the code changed reruns it
    (and a suite or sweep says so) rather than mixing two codes' results."""
    from wormfield.experiments import bench, workers

    job = bench.plan("all", quick=True, out="/tmp", seeds=1, duration=1.0)[0]
    here = workers.job_key(job)
    assert workers.code_version().startswith(__import__("wormfield").__version__)
    monkeypatch.setattr(workers, "code_version", lambda: "0.0.0+another")
    assert workers.job_key(job) != here


def test_a_results_folder_takes_one_command_at_a_time(tmp_path):
    """A second suite, sweep or search in a folder another holds is refused at once,
    naming the holder; the lock goes with its holder (here: the block's end; a killed
    process's descriptors close with it)."""
    from wormfield.errors import InputError
    from wormfield.experiments.folder_lock import folder_lock

    with folder_lock(str(tmp_path / "out"), "wormfield bench"):
        with pytest.raises(InputError, match=r"in use by wormfield bench \(pid \d+\)"):
            with folder_lock(str(tmp_path / "out"), "wormfield sweep"):
                pass
    with folder_lock(str(tmp_path / "out"), "wormfield sweep"):  # free again
        pass
