"""The live view and the viewer it starts: ``run --view`` streams the same entities as
the replay to a viewer while it runs, and a viewer started here listens on this machine
only."""

import contextlib
import datetime
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from tests.cli.test_cli import wormfield
from wormfield.logs.live import Viewer, ViewerError, free_port, viewer_command, wait_for_port
from wormfield.logs.reader import read_run


def listening_on(port: int) -> set[str]:
    """The IPv4 addresses with a socket listening on ``port``, from /proc/net/tcp."""
    out = set()
    for line in open("/proc/net/tcp").read().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, p = local.split(":")
        if int(p, 16) == port and state == "0A":  # 0A: LISTEN
            out.add(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
    return out


def rrd_columns(path) -> dict:
    """entity -> (sim_time s, values), read with rerun's own reader."""
    from rerun.chunk import RrdReader

    columns = {}
    for chunk in RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        if "sim_time" not in batch.schema.names:
            continue
        times = [t / datetime.timedelta(seconds=1) for t in batch.column("sim_time").to_pylist()]
        values = batch.column(batch.schema.names[-1]).to_pylist()
        old_t, old_v = columns.get(chunk.entity_path, ([], []))
        columns[chunk.entity_path] = (old_t + times, old_v + values)
    return columns


@contextlib.contextmanager
def saving_rerun_server(rrd):
    """A rerun server on this machine saving what it receives to ``rrd`` (a viewer without
    a window); yields the URL to connect to."""
    port = free_port()
    server = subprocess.Popen([viewer_command()[0], "--bind", "127.0.0.1", "--port", str(port), "--save", str(rrd)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        assert wait_for_port("127.0.0.1", port, 30), "the rerun server did not start"
        yield f"rerun+http://127.0.0.1:{port}/proxy"
    finally:
        # to the process group: `rerun` is a Python wrapper around the viewer's binary.
        # The server writes as it receives; SIGINT lets it finish the file, and where it
        # is slow to exit on a loaded machine what it wrote is read as it stands
        os.killpg(server.pid, signal.SIGINT)
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()


def test_run_view_streams_the_run_as_the_replay_would(tmp_path):
    """A rerun server saving what it receives stands in for the viewer: what arrived is
    the run's records, at their simulated times."""
    rrd, mcap = tmp_path / "live.rrd", tmp_path / "run.mcap"
    with saving_rerun_server(rrd) as url:
        r = wormfield("run", "--duration", "0.5", "--quiet", "--out", str(mcap), "--view", "--connect", url)
        assert r.returncode == 0, r.stderr[-2000:]
    columns = rrd_columns(rrd)
    run = read_run(str(mcap))
    logged = [t / 1e9 for t, _ in run.messages["/body/nodes"]]
    assert sorted(columns["/body/mesh"][0]) == pytest.approx(logged, abs=1e-9)
    times, values = columns["/metrics/speed"]
    order = np.argsort(times)
    speeds = [m.speed for _, m in run.messages["/metrics"]]
    finite = np.isfinite(speeds)
    assert np.allclose(np.asarray([values[k][0] for k in order]), np.asarray(speeds)[finite])
    assert "/fields/longitudinal/E" in columns and "/sensors/contact" in columns


def test_connect_without_view_is_a_usage_error():
    r = wormfield("run", "--connect", "rerun+http://127.0.0.1:1/proxy")
    assert r.returncode == 2 and "--view" in r.stderr


def test_a_viewer_that_exits_at_once_is_reported_at_once(monkeypatch):
    """A viewer that cannot start (no display: rerun's window exits with an error) is
    named with its last message as soon as it exits, not after the start timeout."""
    from wormfield.logs import live

    monkeypatch.setattr(live, "viewer_command", lambda *a: [
        sys.executable, "-c", "import sys; print('Error: neither DISPLAY nor WAYLAND_DISPLAY is set.', "
        "file=sys.stderr); sys.exit(1)"])
    t0 = time.monotonic()
    with pytest.raises(ViewerError, match=r"exited at once \(code 1\): Error: neither DISPLAY nor WAYLAND_DISPLAY is "
                                          r"set; without a display, record the run"):
        Viewer(port=free_port(), start_timeout_s=30.0).start()
    assert time.monotonic() - t0 < 10.0  # the 30 s timeout not waited out


def test_a_viewer_that_cannot_be_reached_is_named_before_any_work(tmp_path):
    port = free_port()
    busy = socket.socket()
    busy.bind(("127.0.0.1", port))
    busy.listen()
    try:
        r = wormfield("run", "--view", "--viewer-port", str(port), "--out", str(tmp_path / "x.mcap"))
    finally:
        busy.close()
    assert r.returncode == 2 and f"port {port}" in r.stderr and "taken" in r.stderr
    assert not os.path.exists(tmp_path / "x.mcap")


def test_connect_to_no_viewer_is_refused_before_any_work(tmp_path):
    """``--connect`` where nothing listens: exit 2 naming the address, no recording begun
    (a stream to nowhere would time out at the end and hold the process at exit)."""
    port = free_port()
    r = wormfield("run", "--view", "--connect", f"rerun+http://127.0.0.1:{port}/proxy", "--duration", "0.1",
                  "--out", str(tmp_path / "x.mcap"))
    assert r.returncode == 2 and f"127.0.0.1:{port}" in r.stderr and "Traceback" not in r.stderr
    assert not os.path.exists(tmp_path / "x.mcap")


def test_a_viewer_that_dies_during_the_run_costs_nothing_of_the_recording(tmp_path):
    """The viewer killed as soon as the run has connected to it: the run ends 0 with its
    recording complete (every record, the file finished); the view's failure is a warning."""
    port, mcap = free_port(), tmp_path / "run.mcap"
    # a server saving what it receives (no window), as test_run_view_streams_... starts it
    server = subprocess.Popen([viewer_command()[0], "--bind", "127.0.0.1", "--port", str(port), "--save",
                               str(tmp_path / "live.rrd")],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        assert wait_for_port("127.0.0.1", port, 30), "the rerun server did not start"
        before = connected(port)  # the probe's own connection may linger
        run = subprocess.Popen([sys.executable, "-m", "wormfield.cli", "run", "--duration", "1", "--quiet",
                                "--out", str(mcap), "--view", "--connect", f"rerun+http://127.0.0.1:{port}/proxy"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120  # the run connects once its kernels are compiled
        while time.monotonic() < deadline and connected(port) <= before and run.poll() is None:
            time.sleep(0.1)
    finally:
        os.killpg(server.pid, signal.SIGKILL)
        server.wait()
    _, err = run.communicate(timeout=300)
    assert run.returncode == 0, err[-2000:]
    recorded = read_run(str(mcap))
    assert len(recorded.messages["/body/nodes"]) == 11 and abs(recorded.duration - 1.0) < 1e-9


def connected(port: int) -> int:
    """How many established TCP connections there are to ``port`` here (/proc/net/tcp)."""
    n = 0
    for line in open("/proc/net/tcp").read().splitlines()[1:]:
        local, remote, state = line.split()[1:4]
        n += state == "01" and int(remote.split(":")[1], 16) == port
    return n


def test_a_started_viewer_listens_on_this_machine_only():
    """rerun's own default is every interface (0.0.0.0); the viewer started here binds
    127.0.0.1. Headless (no window), which needs a Vulkan device (lavapipe in CI)."""
    port = free_port()
    viewer = Viewer(port=port, headless=True, start_timeout_s=60)
    try:
        viewer.start()
    except ViewerError as e:
        pytest.skip(f"no headless rerun viewer here: {e}")
    try:
        assert listening_on(port) == {"127.0.0.1"}
    finally:
        viewer.stop()


def test_a_view_that_fails_mid_run_stops_and_the_run_goes_on(monkeypatch, tmp_path, capsys):
    """The view is an extra: a failure in it (here, the viewer's mapping raising at the
    third record) is reported once, and the run ends as it would have, recorded."""
    from wormfield import config
    from wormfield.logs import live
    from wormfield.run import run

    calls = []

    def broken(self, sim, row):
        calls.append(sim.t)
        if len(calls) == 3:
            raise ConnectionError("the viewer went away")

    monkeypatch.setattr(live.LiveView, "_record", broken)
    cfg = config.load(None, ["simulation.duration=0.5"])
    out = tmp_path / "run.mcap"
    assert run(cfg, out=str(out), quiet=True, summary=False, viewer=live.Viewer(url="rerun+http://127.0.0.1:1/proxy")) == 0
    assert len(calls) == 3 and "the live view stopped" in capsys.readouterr().err
    assert abs(read_run(str(out)).duration - 0.5) < 1e-9
