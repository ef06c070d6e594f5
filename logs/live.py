"""A rerun viewer for ``replay --spawn`` and ``run --view``, and the live view of a
running simulation.

A viewer started without ``--bind`` serves gRPC on every interface (``0.0.0.0``), and
``rerun.spawn`` passes no bind address, so ``Viewer`` starts the viewer itself, listening
on ``127.0.0.1`` unless told otherwise, waits until it accepts connections and connects
the recording to it. ``Viewer(url=...)`` connects to a viewer already running instead
(``rerun+http://HOST:PORT/proxy``).

``LiveView`` streams a run to the viewer as it runs, record by record, through the same
mapping as the replay (``logs/scene.py``). The maps' colour ranges cannot be the whole
run's there: the populations use 0 .. 1 (their sigmoid's range), the sensor maps the
widest value seen so far.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

from wormfield.console import say

DEFAULT_PORT = 9876
LOCAL = "127.0.0.1"


class ViewerError(Exception):
    """The viewer could not be started or reached; the message says why."""


def viewer_command(bind: str = LOCAL, port: int = DEFAULT_PORT, headless: bool = False) -> list[str]:
    """The command line that starts a viewer listening on ``bind``:``port``."""
    exe = shutil.which("rerun") or shutil.which("rerun", path=str(_venv_bin()))
    if exe is None:
        raise ViewerError("the rerun viewer is not installed (the `rerun` command comes with rerun-sdk)")
    cmd = [exe, "--bind", bind, "--port", str(port), "--expect-data-soon", "--hide-welcome-screen"]
    return cmd + (["--headless"] if headless else [])


def _venv_bin():
    import pathlib

    return pathlib.Path(sys.executable).parent


def free_port() -> int:
    """A TCP port free on this machine now."""
    with socket.socket() as s:
        s.bind((LOCAL, 0))
        return s.getsockname()[1]


def wait_for_port(host: str, port: int, timeout_s: float, process=None) -> bool:
    """Whether ``host:port`` accepts a connection within ``timeout_s``; no longer than
    ``process`` (the server that should open it) lives."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with socket.create_connection((host, port), timeout=0.5):
                return True
        except OSError:
            if process is not None and process.poll() is not None:
                return False
            time.sleep(0.1)
    return False


class Viewer:
    """Where a recording goes to be seen: a viewer started here (``bind``, ``port``), or
    the one at ``url``. ``connect(blueprint)`` starts it if need be and connects the
    current recording."""

    def __init__(self, bind: str = LOCAL, port: int = DEFAULT_PORT, url: str | None = None,
                 headless: bool = False, start_timeout_s: float = 30.0):
        self.bind, self.port, self.url, self.headless = bind, port, url, headless
        self.start_timeout_s = start_timeout_s
        self.process = None
        self.checked = None  # the url found listening

    def start(self) -> str:
        """Start the viewer (unless given a ``url`` or started already); returns the URL
        to connect to."""
        if self.url:
            if self.checked != self.url:
                self._reachable(self.url)
            return self.url
        host = LOCAL if self.bind in ("0.0.0.0", "::", "") else self.bind
        if wait_for_port(host, self.port, 0.2):
            raise ViewerError(f"port {self.port} on {host} is taken (a viewer already running?): connect to it "
                              f"with --connect rerun+http://{host}:{self.port}/proxy, or give another --viewer-port")
        # its messages to a file, not a pipe: a viewer outlives this process (``--spawn``),
        # and one writing into a pipe nobody reads would block, or die once it closed
        log = tempfile.TemporaryFile()
        self.process = subprocess.Popen(viewer_command(self.bind, self.port, self.headless),
                                        stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
        if not wait_for_port(host, self.port, self.start_timeout_s, self.process):
            code = self.process.poll()
            self.stop()
            log.seek(0)
            err = log.read().decode(errors="replace").strip().splitlines()[-1:]
            why = (f"the rerun viewer exited at once (code {code})" if code is not None else
                   f"the rerun viewer did not open port {self.port} within {self.start_timeout_s:g} s")
            raise ViewerError(why + (f": {err[0].rstrip('.')}" if err else "") + "; without a display, record the run and "
                              "replay it into a file (wormfield replay RUN.mcap --save RUN.rrd)")
        self.url = self.checked = f"rerun+http://{host}:{self.port}/proxy"
        return self.url

    def _reachable(self, url: str) -> None:
        """A viewer listens at ``url``, or ViewerError before any work: a stream to nowhere
        would time out at the run's end and hold the process at exit."""
        from urllib.parse import urlsplit

        try:
            parts = urlsplit(url)
            host, port = parts.hostname, parts.port
        except ValueError as e:
            raise ViewerError(f"--connect {url!r}: {e}; give rerun+http://HOST:PORT/proxy") from None
        if not parts.scheme.startswith("rerun") or not host or port is None:
            raise ViewerError(f"--connect {url!r}: not a viewer's address; give rerun+http://HOST:PORT/proxy")
        if not wait_for_port(host, port, min(self.start_timeout_s, 5.0)):
            raise ViewerError(f"--connect {url}: no viewer answers at {host}:{port}; start one (rerun --serve-web, "
                              f"or wormfield run --view without --connect) or give its address")
        self.checked = url

    def stop(self) -> None:
        """End a viewer started here (its process group: ``rerun`` is a Python wrapper
        around the viewer's binary)."""
        if self.process is not None and self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()

    def connect(self, blueprint=None) -> None:
        import rerun as rr

        rr.connect_grpc(self.start(), default_blueprint=blueprint)


def screenshot(runs, png: str, settle_s: float = 5.0, start_timeout_s: float = 60.0) -> dict:
    """Replay ``runs`` (``logs.reader.RunFile``, or a list side by side) into a headless
    viewer started here and save what it shows as the PNG ``png`` (the viewer writes
    it, so the path is made absolute). Returns the replay's counts. A viewer that
    cannot start (no Vulkan device: lavapipe on a machine without a GPU) is a
    ``ViewerError``."""
    import rerun as rr
    from rerun.experimental import ViewerClient

    from .replay import replay

    viewer = Viewer(port=free_port(), headless=True, start_timeout_s=start_timeout_s)
    viewer.start()
    try:
        counts = replay(runs, viewer=viewer)  # returns once everything was sent
        time.sleep(settle_s)  # the viewer takes in what it received
        for attempt in range(3):  # each waits at most 15 s for the paint: a software renderer can be slower
            try:
                ViewerClient(viewer.url).save_screenshot(os.path.abspath(png))
                break
            except Exception:  # noqa: BLE001 (the client's timeout; the last one is raised)
                if attempt == 2:
                    raise
        return counts
    finally:
        rr.disconnect()
        viewer.stop()


class LiveView:
    """Streams a run (worm ``worm`` of its simulation) to a viewer as it runs: pass
    ``record`` as the simulation's record callback (``wormfield.run.simulate``)."""

    def __init__(self, cfg, viewer: Viewer, worm: int = 0):
        self.cfg, self.viewer, self.worm = cfg, viewer, worm
        self.scene = None
        self.failed = None  # why the view stopped, or None
        self.com: list[np.ndarray] = []
        self.sensor_range: dict[str, tuple[float, float]] = {}

    def _open(self, sim) -> None:
        import rerun as rr

        from wormfield.fields.params import GROUPS

        from .replay import blueprint
        from .scene import Scene

        rr.init("wormfield", recording_id=f"live:{time.time_ns()}", spawn=False)
        _, sensors = sim.logged_maps(sim.last_observation, self.worm)
        start = sim.last_observation.positions[self.worm].mean(axis=0)
        self.viewer.connect(blueprint(tuple(start), 2 * self.cfg.body.length, sorted(sensors)))
        rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.scene = Scene(sim.topology(), self.cfg.body.radius)
        # the ground around the start, as far as the run could go at a fast crawl (10 body
        # lengths a minute) in its duration
        reach = self.cfg.body.length * (1 + self.cfg.simulation.duration / 6.0)
        self.scene.terrain(sim.ground, np.array([start[:2] - reach, start[:2] + reach]), margin=0.0)
        self.groups = GROUPS

    def record(self, sim, row) -> None:
        """One record of the run to the viewer. The view is an extra: where it fails (the
        viewer gone, a bug), it says so once and stops, and the run and its recording go on."""
        if self.failed:
            return
        try:
            self._record(sim, row)
        except Exception as e:  # noqa: BLE001 (any failure of the view, reported)
            self.failed = f"the live view stopped at t = {sim.t:.2f} s ({type(e).__name__}: {e}); the run went on"
            say(f"wormfield: {self.failed}")

    def _record(self, sim, row) -> None:
        if self.scene is None:
            self._open(sim)
        obs, w, scene = sim.last_observation, self.worm, self.scene
        scene.at(obs.t)
        pts = obs.positions[w]
        scene.body(pts, obs.in_contact[w])
        self.com.append(pts.mean(axis=0))
        scene.com_path(np.array(self.com), static=False)
        pops, sensors = sim.logged_maps(obs, w)
        for g in self.groups:
            maps = {p: a for (group, p), a in pops.items() if group == g}
            if maps:
                scene.maps(f"fields/{g}", maps, {p: (0.0, 1.0) for p in maps})
        for name, a in sensors.items():
            lo, hi = self.sensor_range.get(name, (np.inf, -np.inf))
            self.sensor_range[name] = (min(lo, float(np.nanmin(a))), max(hi, float(np.nanmax(a))))
        scene.maps("sensors", sensors, self.sensor_range)
        scene.metrics(obs.t, _Row(row))
        scene.descending(_Row(obs.descending[w]))

    def close(self) -> None:
        """What is left sent to the viewer (30 s at most). A view that cannot finish says
        so and returns: the run's recording is the caller's, closed before this."""
        import rerun as rr

        if self.scene is None or self.failed:
            return
        try:
            rr.get_global_data_recording().flush(timeout_sec=30.0)
        except Exception as e:  # noqa: BLE001 (any failure of the view, reported)
            self.failed = f"the live view could not send its last records ({type(e).__name__}: {e})"
            say(f"wormfield: warning: {self.failed}; the recording is complete")


class _Row:
    """A dict's items as attributes (a metrics row, the descending signals in force);
    a missing or None value reads as NaN."""

    def __init__(self, d: dict):
        self._d = d

    def __getattr__(self, name):
        v = self._d.get(name)
        return float("nan") if v is None else v
