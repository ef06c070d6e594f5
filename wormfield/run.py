"""``wormfield run``: one simulation from a config, with progress and a summary."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from typing import NamedTuple

from . import runtime
from .config import Config
from .console import say
from .errors import InputError
from .metrics import Metrics
from .simulation import Simulation
from .stops import STOPPED, StopRequest


class Progress:
    """One status line on stderr, refreshed at most twice a second. The rate is
    measured from the first update on (the kernels are compiled by then, and the time
    that took is shown as such): a first run's line does not read as a slow run."""

    def __init__(self, total: float, enabled: bool = True):
        self.total, self.enabled = total, enabled and total > 0
        self.start = self.last = time.perf_counter()
        self.since = None  # (simulated s, wall clock) of the first update
        self.failed = None  # why the display stopped (its stream failed), or None

    def _write(self, text: str) -> None:
        """``text`` to stderr. The display is an extra: a stream that fails (a terminal
        closed, a full disk behind ``2>``) turns it off, the reason kept in ``failed``,
        and the run goes on."""
        if self.enabled:
            self.failed = say(text, end="")
            self.enabled = self.failed is None

    def compiling(self) -> None:
        """Say that the kernels are being compiled (before the first steps)."""
        self._write(f"\r[{'.' * 24}] t {0.0:7.2f}/{self.total:.2f} s  compiling the kernels ...   ")

    def update(self, t: float, extra: str = ""):
        now = time.perf_counter()
        if self.since is None:
            self.since = (t, now)
            self.compile_s = now - self.start
        if not self.enabled or now - self.last < 0.5:
            return
        self.last = now
        t0, wall0 = self.since
        rate = f"{(t - t0) / (now - wall0):5.2f} sim s / wall s" if t > t0 and now > wall0 else "  -  "
        width = 24
        done = int(width * min(t / self.total, 1.0))
        self._write(f"\r[{'#' * done}{'.' * (width - done)}] t {t:7.2f}/{self.total:.2f} s  "
                    f"{rate} (compile {self.compile_s:.1f} s)  {extra}   ")

    def close(self):
        self._write("\n")


class RunResult(NamedTuple):
    """What ``simulate`` returns (a tuple too: ``sim, metrics, wall_s, error = ...``)."""
    sim: Simulation  # the simulation as it ended
    metrics: Metrics  # the worm's measures (``summary()``, ``trajectory()``)
    wall_s: float  # wall seconds, the kernels' compile included
    error: str | None  # the instability that ended the run (when and where), or None


class BatchResult(NamedTuple):
    """What ``simulate_batch`` returns: as ``RunResult``, a ``Metrics`` and an error per worm."""
    sim: Simulation
    metrics: list
    wall_s: float
    errors: list


def simulate(cfg: Config, record=None, progress: Progress | None = None, sim: Simulation | None = None,
             stop=None) -> RunResult:
    """Run ``cfg`` to its duration (on ``sim`` reset, or a new Simulation).
    ``record(sim, metrics_row)`` is called every ``log.every`` control steps; ``stop()``,
    when given, is asked after each record whether to end early."""
    if record is not None and not callable(record):
        raise TypeError(f"record = {type(record).__name__}: must be a callable record(sim, row), or None")
    sim, metrics, wall, errors = simulate_batch([cfg], [record] if record else None, progress, sim, stop)
    return RunResult(sim, metrics[0], wall, errors[0])


def simulate_batch(cfgs: list, records: list | None = None, progress: Progress | None = None,
                   sim: Simulation | None = None, stop=None) -> BatchResult:
    """Run configs that share a layout (``simulation.layout_key``) as one batch, worm b
    by ``cfgs[b]``, to their common duration. ``records[b](sim, row)``, when given, is
    called at each of worm b's records. A worm that goes unstable is measured and
    recorded up to then, and the others go on. ``stop()``, when given, is asked after
    each record whether to end there."""
    cfgs = list(cfgs)
    if not cfgs:
        raise InputError("cfgs = []: must hold at least one config")
    if progress is not None and not isinstance(progress, Progress):
        raise TypeError(f"progress = {type(progress).__name__}: must be a wormfield.run.Progress, or None")
    if stop is not None and not callable(stop):
        raise TypeError(f"stop = {type(stop).__name__}: must be a callable stop() -> bool, or None")
    if records is not None and (len(records) != len(cfgs) or not all(callable(r) for r in records)):
        raise TypeError(f"records: must be one callable record(sim, row) per config ({len(cfgs)}), or None")
    cfg = cfgs[0]
    if sim is None:
        sim = Simulation(cfg, worms=cfgs)
    else:
        if [_any_length(c) for c in cfgs] != [_any_length(w) for w in sim.worms]:
            raise InputError("sim: was built from other configs than these (they may differ in "
                             "simulation.duration only); give sim=None, or the Simulation of these configs")
        sim.reset()
    metrics = [Metrics(sim, worm=b) for b in range(sim.batch)]
    errors = [None] * sim.batch
    n_steps = int(round(cfg.simulation.duration / cfg.simulation.control_dt))
    every = cfg.log.every

    def take_record():
        obs = sim.observe()
        for b, message in sim.problems(obs.positions).items():
            errors[b] = errors[b] or message
        rows = {}
        for b, m in enumerate(metrics):
            if errors[b] is None:
                rows[b] = m.add(obs)
                if records:
                    records[b](sim, rows[b])
        return rows

    t0 = time.perf_counter()
    if progress:
        progress.compiling()
    take_record()
    k = 0
    while k < n_steps:
        n = min(every - k % every, n_steps - k)  # control steps to the next record
        sim.advance(n)
        k += n
        rows = take_record()
        if not rows or (stop is not None and stop()):  # every worm has failed, or asked to stop
            break
        if progress:
            row = next(iter(rows.values()))
            progress.update(sim.t, f"speed {row['speed'] * 100:5.2f} cm/s")
    wall = time.perf_counter() - t0
    return BatchResult(sim, metrics, wall, errors)


def _any_length(cfg: Config) -> Config:
    """``cfg`` with a duration of 1 s: what a Simulation of it is, whatever it is run for."""
    return dataclasses.replace(cfg, simulation=dataclasses.replace(cfg.simulation, duration=1.0))


class Recording:
    """The MCAP recorder of a run (worm ``worm`` of its simulation), opened at the first
    record (when the simulation, and so the mesh topology, exists). ``record(sim, row,
    obs)`` writes one record: the observation ``obs`` (``sim.observe()``'s; default the
    one ``sim.observe()`` returned last, ``sim.last_observation``) and the worm's
    ``Metrics.add`` row. A failed write (a full disk) is kept in ``failed`` and ends the
    recording; the run asks ``failed`` and stops (``run``). ``out`` must not exist unless
    ``force``, and its folder must; ``worm`` must be one of the simulation's (checked at
    the first record, before the file is made). ``close(sim, error, stopped)`` finishes
    the file; ``started`` says whether it was made. Its other public names are what it
    was given: ``cfg``, ``out``, ``worm``."""

    def __init__(self, cfg: Config, out: str, worm: int = 0, force: bool = False):
        if not isinstance(cfg, Config):
            raise TypeError(f"cfg = {type(cfg).__name__}: must be a wormfield.Config (wormfield.load_config(...))")
        if isinstance(worm, bool) or not isinstance(worm, int) or worm < 0:
            raise InputError(f"worm = {worm!r}: must be an integer >= 0")
        folder = os.path.dirname(os.path.abspath(out))
        if not os.path.isdir(folder):
            raise FileNotFoundError(f"out = {out!r}: the folder {folder!r} does not exist")
        if os.path.exists(out) and not force:
            raise FileExistsError(f"out = {out!r}: exists; give force=True to write over it, or another path")
        self.cfg, self.out, self.worm, self._recorder = cfg, out, worm, None
        self.failed = None  # why writing failed, or None
        self._last_t = 0.0  # the last record's time

    @property
    def started(self) -> bool:
        """Whether the file was made (at the first record)."""
        return self._recorder is not None

    def record(self, sim, row, obs=None) -> None:
        if self.failed is None:
            try:
                self._record(sim, row, sim.last_observation if obs is None else obs)
            except OSError as e:
                self.failed = f"writing {self.out}: {e.strerror or e}"
                if self._recorder is not None:
                    self._recorder.abandon()

    def _record(self, sim, row, obs) -> None:
        from wormfield.logs.recorder import Recorder

        from . import __version__
        from . import config as config_mod

        cfg = self.cfg
        if self._recorder is None:
            if self.worm >= sim.batch:
                raise InputError(f"worm = {self.worm}: the simulation has {sim.batch} worm(s), 0 to {sim.batch - 1}")
            rt = runtime.current()
            self._recorder = Recorder(self.out, config_mod.to_toml(cfg),
                                      dict(version=__version__, seed=cfg.simulation.seed, arch=rt.arch,
                                           device=rt.device, precision=rt.precision, mode=cfg.control.mode),
                                      sim.topology(), sim.ground)
            self._recorder.log(0.0, "info", f"start: {cfg.control.mode} mode, {cfg.simulation.duration} s")
        w = self.worm
        pops, sensors = sim.logged_maps(obs, w)
        self._last_t = obs.t
        self._recorder.record(obs.t, sim.steps, obs.positions[w], obs.in_contact[w], obs.f_normal[w],
                             obs.f_friction[w], pops, sensors, obs.descending[w], row)

    def close(self, sim, error: str | None = None, stopped: str | None = None, warnings=()) -> None:
        """Finish the file (summary and index): with the instability ``error``, the
        ``stopped`` message and the ``warnings`` (what went wrong beside the run: a
        progress display or a view that failed) logged when there are any. After a failed
        write, what the writer had flushed stays on disk, readable as a file cut short."""
        lines = [("error", f"unstable: {error}")] if error else []
        lines += [("warning", w) for w in warnings] + ([("warning", stopped)] if stopped else [])
        self._finish(sim.t, lines + [("info", f"end at t = {sim.t:.3f} s")])

    def abort(self, why: str) -> None:
        """Finish the file after the run raised (a bug, a second Ctrl-C), ``why`` logged
        as an error at the last record: what was recorded stays a whole file."""
        self._finish(self._last_t, [("error", f"the run ended early: {why}")])

    def _finish(self, t: float, lines) -> None:
        if self._recorder is None or self._recorder.closed:
            return
        try:
            for level, text in lines:
                self._recorder.log(t, level, text)
            self._recorder.close()
        except OSError as e:
            self.failed = self.failed or f"writing {self.out}: {e.strerror or e}"
            self._recorder.abandon()


def default_out() -> str:
    """runs/<date>-<time>.mcap, a new file (a suffix when that second's exists)."""
    os.makedirs("runs", exist_ok=True)
    stem = os.path.join("runs", time.strftime("%Y%m%d-%H%M%S"))
    path, k = stem + ".mcap", 1
    while os.path.exists(path):
        path, k = f"{stem}-{k}.mcap", k + 1
    return path


def run(cfg: Config, out: str | None = None, quiet: bool = False, summary: bool = True,
        json_out=None, viewer=None, rule: dict | None = None) -> int:
    """``wormfield run``: ``cfg`` to its duration, recorded to ``out``; the summary on
    stdout, or as one JSON object on the stream ``json_out`` (and the rest on stderr).
    SIGINT, SIGTERM or SIGHUP end the run at its next record, with the file finished;
    a raised exception finishes it too (``Recording.abort``). Returns the exit code: 0
    done, 1 unstable, 2 the recording could not be written, 130 / 143 / 129 stopped by
    SIGINT / SIGTERM / SIGHUP. ``viewer`` (a ``logs.live.Viewer``): the run is also
    streamed to it as it runs. ``rule``: a success rule (``metrics.judge``; a suite
    scenario's, ``experiments.bench.rule_of``) judged into the summary."""
    as_json = json_out is not None
    rt = runtime.init(arch=cfg.simulation.arch, precision=cfg.simulation.precision)
    out = out or cfg.log.out or default_out()
    progress = Progress(cfg.simulation.duration, enabled=not quiet)
    recording = Recording(cfg, out, force=True)  # the command line checked the path (--force)
    record = recording.record
    if viewer is not None:
        from wormfield.logs.live import LiveView

        live = LiveView(cfg, viewer)

        def record(sim, row):
            recording.record(sim, row)
            live.record(sim, row)  # a view that fails says so and stops; the run goes on
    with StopRequest() as stop:
        try:
            sim, metrics, wall, error = simulate(cfg, record=record, progress=progress,
                                                 stop=lambda: stop() or recording.failed is not None)
        except BaseException as e:  # a bug, a second Ctrl-C: what was recorded stays a whole file
            recording.abort(f"{type(e).__name__}: {e}")
            raise
        finally:
            progress.close()
        stopped = f"stopped by {stop.name} at t = {sim.t:.3f} s" if stop() else None
        extras = []  # what failed beside the run, logged in its file
        if progress.failed:
            extras.append(f"the progress display failed ({progress.failed}); the run went on without it")
        if viewer is not None and live.failed:
            extras.append(live.failed)
        recording.close(sim, error, stopped, warnings=extras)
        if viewer is not None:  # the recording first: the view may fail, never cost it
            live.close()
    # the run is over and recorded: from here on a console that fails (a closed terminal)
    # loses only its messages, and the exit code still says how the run ended
    if summary and recording.started:
        say(f"recording      {out}", file=sys.stderr if as_json else sys.stdout)
    result = metrics.summary()
    result.update(wall_s=wall, sim_s_per_wall_s=result["simulated_s"] / wall if wall > 0 else 0.0,
                  device=rt.device, precision=rt.precision, mode=cfg.control.mode, recording=out,
                  stopped=stopped)
    if rule is not None and metrics.count:
        from .metrics import judge

        verdict = judge(metrics, rule)
        result.update(rule=rule.get("text", rule["kind"]), passed=verdict["passed"],
                      time_to_pass_s=verdict["time_to_pass_s"], rule_margin=verdict["margin"],
                      margin_unit=verdict["margin_unit"])
    failed = None  # why the summary could not be written
    if as_json:
        failed = say(json.dumps(_json_safe(result)), file=json_out)
    elif summary:
        failed = say(_summary_text(result), file=sys.stdout)
    if failed:
        say(f"wormfield run: warning: the summary could not be written ({failed}); the recording is complete")
    if error:
        say(f"wormfield run: unstable: {error}; stopped, what was computed up to then is kept")
        return 1
    if recording.failed:
        say(f"wormfield run: error: {recording.failed}; the run stopped at t = {sim.t:.3f} s, and what "
            f"reached the disk is readable as a file cut short")
        return 2
    if stopped:
        say(f"wormfield run: {stopped}; the recording holds everything up to then")
        return STOPPED[stop.signum]
    return 0


def _summary_text(s: dict) -> str:
    """The summary's lines as ``wormfield run`` prints them, the JSON object last."""
    lines = []

    def f(v, fmt):
        return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)

    lines.append(f"simulated      {f(s['simulated_s'], '.2f')} s ({s['mode']}, {s['device']}, {s['precision']})")
    lines.append(f"distance       {f(s['distance_m'], '.4f')} m (forward {f(s['forward_m'], '.4f')} m)")
    lines.append(f"speed          {f(s['speed_body_lengths_per_min'], '.2f')} body lengths / min; along the first heading "
                 f"{f(s['forward_speed_bl_min'], '.2f')} BL/min, {f(s['forward_speed_m_s'], '.4f')} m/s")
    lines.append(f"slip           {f(s['slip'], '.3f')} (1 - distance / theory's no-slip distance)")
    lines.append(f"heading change {f(s['heading_change_deg'], '.1f')} deg (+ counter-clockwise), turning radius "
                 f"{f(s['turning_radius_bl'], '.2f')} body lengths")
    lines.append(f"actuator work  {f(s['actuator_work_j'], '.3f')} J, mean power {f(s['mean_power_w'], '.3f')} W, "
                 f"cost of transport {f(s['cost_of_transport'], '.2f')}")
    over = s["rolled_over_at_s"]
    lines.append(f"roll           {f(s['roll_deg'], '.1f')} deg at the end, largest {f(s['largest_roll_deg'], '.1f')} deg"
                 + (f", rolled past 90 deg at t = {over:.2f} s" if over is not None and not math.isnan(over) else "")
                 + f"; largest pitch {f(s['largest_pitch_deg'], '.1f')} deg")
    if "rule" in s:
        lines.append(f"success rule   {s['rule']}: {'passed' if s['passed'] else 'not passed'}, time to pass "
                     f"{f(s['time_to_pass_s'], '.1f')} s, margin {f(s['rule_margin'], '+.3f')} {s['margin_unit']}")
    lines.append(f"wall time      {f(s['wall_s'], '.1f')} s, {f(s['sim_s_per_wall_s'], '.2f')} simulated s per wall s")
    if s.get("stopped"):
        lines.append(f"status         {s['stopped']}")
    lines.append("summary " + json.dumps(_json_safe(s)))
    return "\n".join(lines)


def _json_safe(s: dict) -> dict:
    """NaN (a measure that does not apply) as JSON's null."""
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in s.items()}
