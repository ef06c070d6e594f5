"""Work units of the suite and of sweeps, run in local processes or as Ray tasks.

A job is one run: a dict with ``scenario``, ``controller``, ``seed``, ``duration`` (None:
the config's), ``arch``, ``precision``, ``overrides`` (config ``--set`` strings) and
``mcap`` (its recording), optionally ``rule`` (its success rule, ``metrics.judge``) and
``seed_set``; sweeps add ``base`` (a config file, or None for the embedded
default), ``key``, ``values`` and ``keep_mcap``.

``units(jobs, batch)`` groups the jobs whose configs share a layout
(``simulation.layout_key``: all but the descending signals and the seed) into units of
at most ``batch`` runs; a unit is one batched simulation (``run.simulate_batch``), whose
worm b gives what a single run of job b gives. Each unit runs in a process of its own
(``execute``, ``workers`` at a time) or as a Ray task (``execute_ray``), so a unit that
crashes its process becomes failed rows and the rest go on.

A row whose worker failed (killed by a signal, timed out after ``timeout_s``, a Ray task
lost) has an error starting with ``WORKER_FAILED``: it says nothing of the run, and a
resumed sweep or suite runs it again; an unstable run's row is a result and is kept.
SIGINT or SIGTERM stop the workers (``stops.StopRequest``) and raise ``stops.Stopped``;
the rows that had arrived are the caller's (``on_result``). Local workers run in a
process group of their own (a terminal's Ctrl-C reaches the parent only, which stops
them) and die with it (``PR_SET_PDEATHSIG``), so none is left behind even after a SIGKILL.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time


from ..errors import InputError
from ..stops import StopRequest

WORKER_FAILED = "worker failed: "
UNIT_TIMEOUT_S = 3600.0  # a unit's default limit of wall time


def worker_failed(error: str) -> bool:
    """Whether a row's error is its worker's failure, not the run's (rerun on resume)."""
    return (error or "").startswith(WORKER_FAILED)


def job_config(job: dict):
    from .. import config

    sets = job["overrides"] + [f"simulation.seed={job['seed']}", f'simulation.arch="{job["arch"]}"',
                               f'simulation.precision="{job["precision"]}"']
    if job.get("duration") is not None:
        sets.append(f"simulation.duration={job['duration']}")
    return config.load(job.get("base"), sets)


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """The code that runs: the package's version and the commit of its checkout ("+changes"
    when its tracked files differ from it; no commit outside a git checkout)."""
    from .. import __version__

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__}+{commit}" + ("+changes" if dirty else "")


def job_key(job: dict) -> str:
    """A run's identity: a hash of its resolved config (the base file's contents, the
    overrides, seed, arch and precision all in it) with its scenario, controller and rule
    and the code's version (``code_version``), so that a resumed sweep or suite reuses a
    row only for the same run of the same code."""
    from .. import config

    ident = json.dumps([job["scenario"], job["controller"], job.get("rule") or {}, code_version()], sort_keys=True)
    return hashlib.sha256((config.to_toml(job_config(job)) + ident).encode()).hexdigest()[:16]


def units(jobs: list[dict], batch: int = 1) -> list[list[dict]]:
    """The jobs in groups that share a layout, cut into units of at most ``batch``."""
    from ..simulation import layout_key

    if not isinstance(batch, int) or batch < 1:
        raise InputError(f"batch = {batch!r}: must be an integer >= 1")
    groups: dict[str, list] = {}
    for job in jobs:
        groups.setdefault(layout_key(job_config(job)), []).append(job)
    return [members[i:i + batch] for members in groups.values() for i in range(0, len(members), batch)]


# a job with no rule of its own (a sweep's): the tail ring a tenth of a body length on
DEFAULT_RULE_BL = 0.1


def result_row(job: dict, cfg, sim, metrics, error: str | None, worm: int, wall_s: float) -> dict:
    """One run's row: distance, signed speed along the initial heading (BL/min and m/s),
    slip, heading change, turning radius (from the path's curvature), cost of transport,
    mean power, the largest roll and pitch, the job's rule (``rule``, else the tail ring
    ``DEFAULT_RULE_BL`` body lengths forward) judged (``metrics.judge``): time to pass and
    margin; success (stable, not rolled over (past 90 degrees at any time, or upside down
    at the end), the rule met in its time)."""
    from ..metrics import judge, rolled_over, stuck, succeeded

    s = metrics.summary()
    flipped = s["rolled_over_at_s"] is not None or rolled_over(sim.body.positions()[worm], *sim.geometry.grid)
    L = cfg.body.length
    rule = job.get("rule") or dict(kind="forward", distance_m=DEFAULT_RULE_BL * L,
                                   text=f"tail ring {DEFAULT_RULE_BL:g} body lengths forward")
    verdict = judge(metrics, rule)
    return dict(scenario=job["scenario"], controller=job["controller"], seed=job["seed"],
                seed_set=job.get("seed_set", ""), stable=error is None, flipped=flipped,
                stuck=stuck(s["forward_m"], L), error=error or "",
                forward_m=s["forward_m"], distance_m=s["distance_m"],
                speed_bl_min=s["forward_speed_bl_min"], speed_m_s=s["forward_speed_m_s"], slip=s["slip"],
                heading_change_deg=s["heading_change_deg"], turning_radius_bl=s["turning_radius_bl"],
                cost_of_transport=s["cost_of_transport"], mean_power_w=s["mean_power_w"],
                time_to_pass_s=verdict["time_to_pass_s"], passed=verdict["passed"],
                rule_margin=verdict["margin"], margin_unit=verdict["margin_unit"], rule_text=rule.get("text", ""),
                largest_roll_deg=s["largest_roll_deg"], largest_pitch_deg=s["largest_pitch_deg"],
                success=succeeded(error is None, flipped, verdict["passed"]),
                trajectory=metrics.trajectory()[:, :2].tolist(), mcap=job["mcap"], wall_s=wall_s)


def failed_row(job: dict, error: str) -> dict:
    nan = float("nan")
    return dict(scenario=job["scenario"], controller=job["controller"], seed=job["seed"],
                seed_set=job.get("seed_set", ""), stable=False, flipped=False, stuck=False, error=error,
                forward_m=nan, distance_m=nan, speed_bl_min=nan, speed_m_s=nan, slip=nan,
                heading_change_deg=nan, turning_radius_bl=nan, cost_of_transport=nan, mean_power_w=nan,
                time_to_pass_s=nan, passed=False, rule_margin=nan, margin_unit="",
                rule_text=(job.get("rule") or {}).get("text", ""), largest_roll_deg=nan, largest_pitch_deg=nan,
                success=False, trajectory=[], mcap=job["mcap"], wall_s=nan)


class UnitTimeout(Exception):
    pass


def run_unit(unit: list[dict], timeout_s: float | None = None) -> list[dict]:
    """Run one unit as one batched simulation in this process (Taichi is set up here,
    once per process); every run writes its MCAP file. A row per job, in order. After
    ``timeout_s`` of wall time (SIGALRM, taken between kernels, in the main thread) every
    job's row is a worker failure saying so."""
    import threading

    alarm = timeout_s is not None and threading.current_thread() is threading.main_thread()
    expired = []
    if alarm:
        def expire(signum, frame):
            expired.append(True)
            raise UnitTimeout

        signal.signal(signal.SIGALRM, expire)
        signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        return _simulate_unit(unit)
    except Exception:
        # a library may catch the alarm's exception and raise its own (Taichi's kernel
        # compiler does), so the flag, not the exception's type, says the unit timed out
        if not expired:
            raise
        return [failed_row(j, f"{WORKER_FAILED}timed out after {timeout_s:g} s") for j in unit]
    finally:
        if alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)


def _simulate_unit(unit: list[dict]) -> list[dict]:
    from .. import runtime
    from ..run import Recording, simulate_batch

    runtime.init(arch=unit[0]["arch"], precision=unit[0]["precision"])
    cfgs = [job_config(j) for j in unit]
    for job in unit:
        os.makedirs(os.path.dirname(os.path.abspath(job["mcap"])), exist_ok=True)
    recordings = [Recording(c, j["mcap"], worm=b, force=True) for b, (c, j) in enumerate(zip(cfgs, unit))]
    t0 = time.perf_counter()
    sim, metrics, _, errors = simulate_batch(cfgs, [r.record for r in recordings])
    for rec, error in zip(recordings, errors):
        if rec.started:
            rec.close(sim, error)
    share = (time.perf_counter() - t0) / len(unit)  # each run's share of the unit's wall time
    return [result_row(j, c, sim, m, e, b, share) for b, (j, c, m, e) in enumerate(zip(unit, cfgs, metrics, errors))]


def _report(progress, done: int, total: int, r: dict) -> None:
    progress(f"[{done}/{total}] {r['scenario']:16s} {r['controller']:9s} seed {r['seed']}: "
             f"{r['speed_bl_min']:5.2f} BL/min, heading {r['heading_change_deg']:6.1f} deg"
             f"{'' if r['stable'] else '  FAILED: ' + r['error'][:80]}")


def _in_job_order(jobs: list[dict], results: list[dict]) -> list[dict]:
    order = {j["mcap"]: i for i, j in enumerate(jobs)}
    return sorted(results, key=lambda r: order[r["mcap"]])


def _die_with_parent() -> None:
    """In a local worker before it starts (Linux): SIGTERM when the parent dies."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _stop_processes(procs, grace_s: float = 10.0) -> None:
    """SIGTERM to each worker's process group, SIGKILL to what is left after ``grace_s``."""
    for proc in procs:
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace_s
    for proc in procs:
        try:
            proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _exit_reason(code: int, err: str) -> str:
    if code < 0:
        return f"{WORKER_FAILED}killed by {signal.Signals(-code).name}"
    last = err.strip().splitlines()[-1:] or ["no message"]
    return f"{WORKER_FAILED}process exit {code}: {last[0]}"


def execute(jobs: list[dict], workers: int = 2, batch: int = 1, timeout_s: float | None = UNIT_TIMEOUT_S,
            progress=print, on_result=None) -> list[dict]:
    """Run the jobs as units of up to ``batch`` runs, ``workers`` processes at a time, each
    unit within ``timeout_s`` of wall time. ``on_result(job, row)`` is called as each
    run's row arrives; rows come back in job order."""
    pending = units(jobs, batch)
    running, results = [], []
    with StopRequest() as stop:
        try:
            while pending or running:
                stop.check()
                while pending and len(running) < workers:
                    unit = pending.pop(0)
                    # output to files, not pipes: a unit's rows outgrow a pipe's buffer, and
                    # a worker blocked on a full pipe that nobody reads until it exits never exits
                    out_file, err_file = tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")
                    proc = subprocess.Popen([sys.executable, "-m", "wormfield.experiments.workers"],
                                            stdin=subprocess.PIPE, stdout=out_file, stderr=err_file, text=True,
                                            start_new_session=True, preexec_fn=_die_with_parent)
                    proc.stdin.write(json.dumps(dict(unit=unit, timeout_s=timeout_s)))
                    proc.stdin.close()
                    running.append((unit, proc, out_file, err_file, time.monotonic()))
                time.sleep(0.2)
                for item in list(running):
                    unit, proc, out_file, err_file, started = item
                    late = False
                    if proc.poll() is None:
                        if timeout_s is None or time.monotonic() - started <= timeout_s + 60:
                            continue
                        late = True  # the worker's own alarm did not end it (stuck in a kernel)
                        _stop_processes([proc], grace_s=5.0)
                    running.remove(item)
                    out_file.seek(0), err_file.seek(0)
                    out, err = out_file.read(), err_file.read()
                    out_file.close(), err_file.close()
                    rows = {}
                    if proc.returncode == 0:
                        for line in out.splitlines():
                            if line.startswith("{"):
                                r = json.loads(line)
                                rows[r["mcap"]] = r
                    why = (f"{WORKER_FAILED}timed out after {timeout_s:g} s" if late
                           else _exit_reason(proc.returncode, err))
                    for job in unit:
                        r = rows.get(job["mcap"]) or failed_row(job, why)
                        results.append(r)
                        if on_result is not None:
                            on_result(job, r)
                        _report(progress, len(results), len(jobs), r)
        finally:
            _stop_processes([item[1] for item in running])
    return _in_job_order(jobs, results)


BACKENDS = ("local", "ray")


def run_jobs(jobs: list[dict], backend: str = "local", workers: int = 2, batch: int = 1,
             address: str | None = None, timeout_s: float | None = UNIT_TIMEOUT_S, progress=print,
             on_result=None) -> list[dict]:
    """Run the jobs on the named backend (``BACKENDS``), each unit within ``timeout_s``."""
    if backend == "local":
        return execute(jobs, workers=workers, batch=batch, timeout_s=timeout_s, progress=progress,
                       on_result=on_result)
    if backend == "ray":
        return execute_ray(jobs, batch=batch, address=address, cpus=workers, timeout_s=timeout_s,
                           progress=progress, on_result=on_result)
    raise InputError(f"backend = {backend!r}: must be one of {', '.join(BACKENDS)}")


def check_ray_address(address: str, timeout_s: float = 10.0) -> None:
    """A Ray head's address answers at all (a TCP connection to its port within
    ``timeout_s``); else ValueError naming it. ``ray.init`` itself retries for minutes."""
    import socket

    if address in ("auto", "local"):
        return
    hostport = address.split("://", 1)[-1].rstrip("/")
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        raise InputError(f"--address {address!r}: give the Ray head as HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as e:
        raise InputError(f"--address {address!r}: no Ray head answers there ({e.strerror or e}); start one "
                         f"with `ray start --head`, or leave --address out for a local Ray instance") from None


def execute_ray(jobs: list[dict], batch: int = 1, address: str | None = None, cpus: int = 2, retries: int = 2,
                timeout_s: float | None = UNIT_TIMEOUT_S, progress=print, on_result=None) -> list[dict]:
    """The same units as Ray tasks: on the cluster at ``address`` (every node with
    wormfield installed), or on a local Ray instance of ``cpus`` CPUs (started here,
    unless one is already running; one CPU per task). Each task runs in a fresh worker process
    (``max_calls=1``: Taichi is set up once per process) and is retried ``retries``
    times when its process dies; rows arrive as tasks finish. Stopped, the tasks not
    finished are cancelled, and a Ray instance started here is shut down."""
    try:
        import ray
    except ImportError:
        raise InputError("backend ray: Ray is not installed; pip install 'wormfield[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            check_ray_address(address)
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
    task = ray.remote(num_cpus=1, max_calls=1, max_retries=retries)(run_unit)
    refs = {task.remote(unit, timeout_s): unit for unit in units(jobs, batch)}
    pending, results = list(refs), []
    with StopRequest() as stop:
        try:
            while pending:
                stop.check()
                done, pending = ray.wait(pending, num_returns=1, timeout=0.5)
                if not done:
                    continue
                unit = refs[done[0]]
                try:
                    rows = {r["mcap"]: r for r in ray.get(done[0])}
                except Exception as e:  # the task failed after its retries
                    why = f"{WORKER_FAILED}ray task: {type(e).__name__}: {str(e).strip().splitlines()[-1:] or ''}"
                    rows = {j["mcap"]: failed_row(j, why) for j in unit}
                for job in unit:
                    r = rows[job["mcap"]]
                    results.append(r)
                    if on_result is not None:
                        on_result(job, r)
                    _report(progress, len(results), len(jobs), r)
        finally:
            if pending:
                for ref in pending:
                    ray.cancel(ref, force=True)
                if started_here:
                    ray.shutdown()
    return _in_job_order(jobs, results)


if __name__ == "__main__":  # one unit from stdin (JSON), a row per run on stdout
    request = json.loads(sys.stdin.read())
    for row in run_unit(request["unit"], request.get("timeout_s")):
        print(json.dumps(row, default=str), flush=True)
