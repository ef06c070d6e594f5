"""Stopping a run and its output: a signal ends it with its recording finished and the
exit code a script can read; the output path is checked before anything compiles; an
existing file is overwritten only when asked."""

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.conftest import ROOT
from wormfield.logs.reader import read_run


def wormfield(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "wormfield.cli", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=timeout)


def _start_and_signal(out, signum, after_s: float):
    """A long run, signalled once its progress line shows ``after_s`` simulated; returns
    (the process, its stdout, its stderr, the simulated time last shown)."""
    proc = subprocess.Popen([sys.executable, "-m", "wormfield.cli", "run", "--duration", "120", "--out", str(out)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    reached, buf, t0 = 0.0, "", time.time()
    while time.time() - t0 < 300:
        ch = proc.stderr.read(1)
        if not ch:
            break
        buf += ch
        if ch in "\r\n":
            if " t " in buf and "/120.00" in buf:
                reached = float(buf.split(" t ")[1].split("/")[0])
            buf = ""
            if reached >= after_s:
                break
    proc.send_signal(signum)
    out_text, err_text = proc.communicate(timeout=120)
    return proc, out_text, buf + err_text, reached


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_ends_the_run_with_its_recording_finished(tmp_path, signum, code):
    out = tmp_path / "stopped.mcap"
    proc, stdout, stderr, reached = _start_and_signal(out, signum, after_s=1.0)
    name = signal.Signals(signum).name
    assert reached >= 1.0, stderr[-2000:]
    assert proc.returncode == code, stderr[-2000:]
    assert f"stopped by {name} at t = " in stdout and "Traceback" not in stderr
    run = read_run(str(out))
    assert not run.truncated  # summary and index written
    assert run.duration >= reached  # everything simulated up to the signal (the line lags)
    assert any(f"stopped by {name}" in m.message for _, m in run.messages["/log"])


def test_an_existing_output_file_is_kept_unless_forced(tmp_path):
    out = tmp_path / "notes.txt"
    out.write_text("my notes")
    r = wormfield("run", "--duration", "0.1", "--quiet", "--out", str(out))
    assert r.returncode == 2 and "--force" in r.stderr and str(out) in r.stderr
    assert out.read_text() == "my notes"
    r = wormfield("run", "--duration", "0.1", "--quiet", "--out", str(out), "--force")
    assert r.returncode == 0, r.stderr[-2000:]
    assert read_run(str(out)).duration == pytest.approx(0.1)


@pytest.mark.parametrize("where, reason", [("missing/run.mcap", "does not exist"), (".", "is a directory"),
                                           # where nothing can be created, even by root
                                           ("/proc/run.mcap", "not writable here")])
def test_a_bad_output_path_is_named_before_anything_runs(tmp_path, where, reason):
    if where.startswith("/proc") and not os.path.isdir("/proc/self"):
        pytest.skip("no /proc here")
    path = str(tmp_path / where)
    r = wormfield("run", "--duration", "0.1", "--quiet", "--out", path, timeout=60)
    assert r.returncode == 2 and reason in r.stderr and "Traceback" not in r.stderr
    assert "simulated" not in r.stdout


def test_a_failed_write_stops_the_run_and_keeps_what_reached_the_disk(tmp_path):
    """A full disk, played by /dev/full (every write fails with ENOSPC) where it exists."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    r = wormfield("run", "--duration", "5", "--quiet", "--out", "/dev/full", "--force")
    assert r.returncode == 2 and "No space left on device" in r.stderr and "Traceback" not in r.stderr
    assert "stopped at t = " in r.stderr


def test_a_progress_display_that_fails_costs_nothing_of_the_run(tmp_path):
    """stderr on a full disk (/dev/full): the progress line fails from its first write;
    the run goes on to its end, exit 0, its file whole, the failure logged in it."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    out = tmp_path / "run.mcap"
    with open("/dev/full", "w") as full:
        r = subprocess.run([sys.executable, "-m", "wormfield.cli", "run", "--duration", "0.3", "--out", str(out)],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=full, text=True, timeout=300)
    assert r.returncode == 0 and "simulated      0.30 s" in r.stdout
    run = read_run(str(out))
    assert not run.truncated and run.duration == pytest.approx(0.3)
    assert any("the progress display failed (OSError" in m.message for _, m in run.messages["/log"])


def test_a_run_that_raises_leaves_its_recording_finished(tmp_path, monkeypatch):
    """A bug in the middle of a run (played by an advance that raises at its third
    call): the exception reaches the caller, and the file is whole up to the last
    record, the reason logged as an error."""
    from wormfield import config, run as run_mod
    from wormfield.simulation import Simulation

    calls = []
    advance = Simulation.advance

    def failing(self, n=1):
        calls.append(n)
        if len(calls) == 3:
            raise ZeroDivisionError("planted")
        return advance(self, n)

    monkeypatch.setattr(Simulation, "advance", failing)
    out = tmp_path / "run.mcap"
    with pytest.raises(ZeroDivisionError):
        run_mod.run(config.load(None, ["simulation.duration=1"]), str(out), quiet=True, summary=False)
    run = read_run(str(out))
    assert not run.truncated and run.duration == pytest.approx(0.2)  # records at 0, 0.1, 0.2 s
    assert any("the run ended early: ZeroDivisionError: planted" in m.message for _, m in run.messages["/log"])


def test_check_refuses_a_substep_over_the_bodys_bound():
    r = wormfield("check", "--set", "simulation.substep=0.005", "--set", "simulation.control_dt=0.01", timeout=60)
    assert r.returncode == 2 and "simulation.substep" in r.stderr


@pytest.mark.parametrize("command, option, name", [
    (["figure", "fig6"], "--out", "fig.png"),
    (["perf", "--quick"], "--json", "perf.json"),
    (["replay", "RUN"], "--save", "run.rrd"),
])
def test_no_output_file_is_overwritten_without_force(tmp_path, command, option, name):
    existing = tmp_path / name
    existing.write_text("kept")
    command = [str(tmp_path / "none.mcap") if c == "RUN" else c for c in command]
    r = wormfield(*command, option, str(existing), timeout=60)
    assert r.returncode == 2 and "the file exists; give --force" in r.stderr and str(existing) in r.stderr
    assert existing.read_text() == "kept"


def test_a_suites_results_are_not_written_over_without_resume_or_force(tmp_path):
    (tmp_path / "rows.jsonl").write_text("")
    r = wormfield("bench", "--quick", "--out", str(tmp_path), timeout=60)
    assert r.returncode == 2 and "--resume" in r.stderr and "--force" in r.stderr and "rows.jsonl" in r.stderr
    assert (tmp_path / "rows.jsonl").read_text() == ""
    (tmp_path / "file").write_text("")
    r = wormfield("bench", "--quick", "--out", str(tmp_path / "file"), timeout=60)
    assert r.returncode == 2 and "is a file" in r.stderr


def test_a_stopped_replay_leaves_no_partial_recording_and_an_earlier_one_as_it_was(tmp_path, monkeypatch, capsys):
    """The replay writes beside --save and renames when whole: stopped half way (here a
    SIGTERM's Stopped raised while it writes), --save holds what it held before and no
    partial file is left; exit 143."""
    from wormfield import cli
    from wormfield.logs import replay as replay_module
    from wormfield.stops import Stopped

    run = tmp_path / "r.mcap"
    assert wormfield("run", "--duration", "0.2", "--quiet", "--out", str(run)).returncode == 0
    save = tmp_path / "r.rrd"
    save.write_bytes(b"an earlier replay")

    def stopped_half_way(runs, save=None, viewer=None):
        with open(save, "wb") as fh:
            fh.write(b"half a recording")
        raise Stopped(signal.SIGTERM)

    monkeypatch.setattr(replay_module, "replay", stopped_half_way)
    assert cli.main(["replay", str(run), "--save", str(save), "--force"]) == 143
    assert save.read_bytes() == b"an earlier replay" and sorted(os.listdir(tmp_path)) == ["r.mcap", "r.rrd"]
    assert "nothing was written to" in capsys.readouterr().err
