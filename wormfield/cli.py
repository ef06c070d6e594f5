"""The ``wormfield`` command line.

Exit codes (``main``): 0 done, 1 a run that went unstable, 2 bad input (config, file,
path; the message names what and what is allowed), 3 an internal error (a bug: the
traceback follows), 130 / 143 / 129 stopped by SIGINT / SIGTERM / SIGHUP.
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import platform
import stat
import sys
import time

from . import runtime
from .console import say
from .errors import InputError
from .files import write_whole


class UsageError(InputError):
    """Bad input from the user: reported in one line, exit code 2."""


def _init(args) -> runtime.Runtime:
    return runtime.init(arch=args.arch, precision=args.precision)


def cmd_figure(args) -> int:
    from .experiments.figures import FIGURES

    if args.name == "run":
        if not args.run:
            raise UsageError("figure run: give the run's file: wormfield figure run RUN.mcap")
        from .experiments.run_figure import plot_run

        out = args.out or os.path.splitext(os.path.basename(args.run))[0] + ".png"
        check_output(out, args.force)
        plot_run(_read(args.run), out)
        print(f"wrote {out}")
        return 0
    if args.run:
        raise UsageError(f"figure {args.name}: takes no run file (only `figure run RUN.mcap` does)")
    out = args.out or f"{args.name}.png"
    check_output(out, args.force)
    _init(args)
    FIGURES[args.name](out)
    print(f"wrote {out}")
    return 0


def cmd_perf(args) -> int:
    from .experiments import perf
    from .experiments.workers import code_version

    if args.json:
        check_output(args.json, args.force, "--json")
    if args.history and os.path.exists(args.history) and not os.path.isdir(args.history):
        raise UsageError(f"--history {args.history!r}: not a folder; give the folder that keeps one JSON a run")
    if args.history:
        check_output_folder(args.history, [], True, option="--history")  # before the minutes of timings
    rt = _init(args)
    print(f"device: {rt.device} ({platform.processor() or platform.machine()}), precision {rt.precision}",
          flush=True)
    machine = perf.machine_mac_rate(rt.precision) / 1e9
    rows = perf.field_rows(quick=args.quick)
    print(perf.format_field_rows(rows, machine))
    print(f"\nmachine multiply-add rate (BLAS matrix product, all cores): {machine:.1f} GMAC/s\n", flush=True)
    body = perf.body_rows(quick=args.quick)
    print(perf.format_body_rows(body) + "\n", flush=True)
    coupled = perf.coupled_rows(quick=args.quick)
    print(perf.format_coupled_rows(coupled) + "\n", flush=True)
    on_gpu = rt.device not in ("x64", "arm64")
    batch = perf.batch_rows(quick=args.quick, sizes=(1, 8, 64) + ((1024, 4096) if on_gpu else ()),
                            schedules=("wide", "fused") if on_gpu else ("auto",))
    print(perf.format_batch_rows(batch) + "\n", flush=True)
    first = perf.first_run_rows(rt.precision) if rt.device in ("x64", "arm64") else []
    if first:
        print(perf.format_first_run_rows(first))
    table = dict(device=rt.device, precision=rt.precision, machine_gmac_s=machine, versions=perf.versions(),
                 commit=code_version(), time=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                 field=rows, body=body, coupled=coupled, batch=batch, first_run=first)
    text = json.dumps(table, indent=1)
    if args.json:
        write_whole(args.json, text, "w")
        print(f"wrote {args.json}")
    if args.history:
        path = perf.history_path(args.history, table)
        write_whole(path, text, "x")  # one file a run, never written over
        print(f"wrote {path}")
    return 0



def _scenario(args) -> dict | None:
    """``--scenario NAME``'s scenario of the suite (None without)."""
    if not getattr(args, "scenario", None):
        if getattr(args, "controller", None):
            raise UsageError("--controller needs --scenario NAME")
        return None
    from .experiments import bench

    scenarios = bench.load_scenarios("all")
    if args.scenario not in scenarios:
        rungs = [n for n, sc in scenarios.items() if sc.get("ladder", {}).get("name") == args.scenario]
        if rungs:
            raise UsageError(f"--scenario {args.scenario!r}: is a ladder; give one of its rungs: {', '.join(rungs)}")
        raise UsageError(f"--scenario {args.scenario!r}: not a scenario of the suite; "
                         f"allowed: {', '.join(sorted(scenarios))}")
    return scenarios[args.scenario]


def _scenario_sets(args) -> list[str]:
    """``--scenario NAME``: the suite's run of that scenario with ``--controller`` and
    ``--seed`` (its ground, its start, its settings, the suite's field noise and
    duration; the seed defaults to the suite's first)."""
    sc = _scenario(args)
    if sc is None:
        return []
    from .experiments import bench

    seed = bench.HELD_OUT_SEED if args.seed is None else args.seed
    sets = bench.seed_sets(seed) + bench.overrides_of(sc, args.controller or "open_loop") + [bench.NOISE]
    sets.append(f"simulation.seed={seed}")
    if "duration" in sc["scenario"]:
        sets.append(f"simulation.duration={float(sc['scenario']['duration'])}")
    return sets


def _load_config(args):
    """The config of ``args`` (file, scenario, --set and options), validated, and
    refused when it cannot fit in the machine's memory."""
    from . import config, memory

    overrides = _scenario_sets(args) + list(args.set or [])
    for option, key in (("arch_override", "arch"), ("precision_override", "precision")):
        if getattr(args, option, None):
            overrides.append(f'simulation.{key}="{getattr(args, option)}"')
    if getattr(args, "seed", None) is not None:
        overrides.append(f"simulation.seed={args.seed}")
    if getattr(args, "duration", None) is not None:
        overrides.append(f"simulation.duration={args.duration}")
    try:
        cfg = config.load(args.config, overrides)
    except config.ConfigError as e:
        raise UsageError(str(e)) from None
    too_big = memory.check_fits(cfg)
    if too_big:
        raise UsageError(f"the config {too_big}")
    for warning in cfg.warnings():
        print(f"wormfield {args.command}: warning: {warning}", file=sys.stderr)
    return cfg


def cmd_check(args) -> int:
    from . import config

    cfg = _load_config(args)
    print(config.to_toml(cfg, notes=config.key_notes()), end="")
    return 0


def _is_fifo(path: str) -> bool:
    try:
        return stat.S_ISFIFO(os.stat(path).st_mode)
    except OSError:
        return False


def check_output(path: str, force: bool, option: str = "--out", renamed: bool = False) -> None:
    """An output file, checked before anything compiles: its folder exists and is
    writable, it is not a folder, and an existing file is overwritten only with force.
    ``renamed``: the output is written beside and renamed into place when whole, so an
    existing path must be a regular file (a rename onto a device, /dev/null, would replace
    the device itself)."""
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise UsageError(f"{option} {path!r}: is a directory; give the path of a file")
    if _is_fifo(path):  # it would block the open below (a device, /dev/null, is a file to write to)
        raise UsageError(f"{option} {path!r}: a FIFO (named pipe), which would block; give the path of a file")
    if renamed and os.path.exists(path) and not os.path.isfile(path):
        raise UsageError(f"{option} {path!r}: not a regular file (a device); this output is written whole and "
                         "renamed into place, which would replace it: give the path of a file")
    if not os.path.isdir(folder):
        raise UsageError(f"{option} {path!r}: the directory {folder!r} does not exist")
    if os.path.exists(path) and not force:
        raise UsageError(f"{option} {path!r}: the file exists; give --force to overwrite it")
    existed = os.path.exists(path)
    try:  # a real open: access() says yes to root on a read-only file system, or in /proc
        with open(path, "ab"):
            pass
    except OSError as e:
        raise UsageError(f"{option} {path!r}: not writable here ({e.strerror})") from None
    if not existed:
        os.remove(path)


def check_output_folder(path: str, holds: list[str], force: bool, resume: str = "", option: str = "--out") -> None:
    """An output folder: not a file, makeable where it is missing, and not holding
    ``holds`` (earlier results) unless ``force`` (or the caller's ``resume`` option,
    named in the message)."""
    if os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(f"{option} {path!r}: is a file; give a folder")
    if not os.path.isdir(path):  # a folder made later must be makeable: tried now, in the nearest that exists
        import tempfile

        parent = os.path.dirname(os.path.abspath(path))
        while not os.path.exists(parent):
            parent = os.path.dirname(parent)
        try:
            os.rmdir(tempfile.mkdtemp(dir=parent))
        except OSError as e:
            raise UsageError(f"{option} {path!r}: cannot be made in {parent!r} ({e.strerror})") from None
    found = [h for h in holds if os.path.exists(os.path.join(path, h))]
    if found and not force:
        raise UsageError(f"{option} {path!r}: holds earlier results ({', '.join(found)}); give "
                         + (f"{resume} to go on with them, or " if resume else "") + "--force to write over them")


def _run_config(args):
    """The run's config, and its output path checked (``check_output``)."""
    from .run import default_out

    cfg = _load_config(args)
    out = args.out or cfg.log.out
    if out:
        check_output(out, args.force, "--out" if args.out else "log.out =")
    else:
        try:
            out = default_out()
        except OSError as e:
            raise UsageError(f"the default output folder {os.path.abspath('runs')!r} cannot be made here "
                             f"({e.strerror}); give --out PATH, or run from a folder you can write") from None
    return cfg, out


def _viewer(args):
    """The viewer of ``--spawn`` / ``--view``, started (or reached) now, before any work."""
    from wormfield.logs.live import Viewer, ViewerError

    viewer = Viewer(bind=args.viewer_bind, port=args.viewer_port, url=args.connect)
    try:
        viewer.start()
    except ViewerError as e:
        raise UsageError(str(e)) from None
    return viewer


def _rule(args) -> dict | None:
    """``--scenario``'s success rule, to judge the run by (None without a scenario)."""
    sc = _scenario(args)
    return None if sc is None else sc["rule"]


def cmd_run(args) -> int:
    if args.connect and not args.view:
        raise UsageError("run: --connect is where --view sends the run; give --view too")
    if not args.json:
        from .run import run

        cfg, out = _run_config(args)
        return run(cfg, out=out, quiet=args.quiet, viewer=_viewer(args) if args.view else None, rule=_rule(args))
    # everything but the JSON line to stderr, Taichi's banner and native logs included:
    # file descriptor 1 itself points at stderr from before Taichi is imported
    sys.stdout.flush()
    json_out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    try:
        from .run import run

        cfg, out = _run_config(args)
        return run(cfg, out=out, quiet=args.quiet, json_out=json_out, viewer=_viewer(args) if args.view else None,
                   rule=_rule(args))
    finally:
        sys.stdout.flush()
        json_out.close()


def _read(path):
    from wormfield.logs.reader import RecordingError, read_run

    try:
        run = read_run(path)
    except RecordingError as e:
        raise UsageError(str(e)) from None
    if run.truncated:
        print(f"note: {path} was not finished (the run was cut short); recovered what was complete "
              f"up to t = {run.duration:.2f} s", file=sys.stderr)
    for first, last, why in run.corrupt:
        print(f"note: {path} is damaged: the chunk of t = {first:.2f} to {last:.2f} s is corrupt ({why}); "
              f"its messages are lost, the rest was read through the index", file=sys.stderr)
    if run.damage and not run.truncated:
        print(f"note: {path}: {run.damage}", file=sys.stderr)
    return run


def cmd_replay(args) -> int:
    from wormfield.logs.replay import replay

    from .stops import StopNow, Stopped

    if args.connect and not args.spawn:
        raise UsageError("replay: --connect is where --spawn sends the recording; give --spawn too")
    if not args.save and not args.spawn:
        raise UsageError("replay: give --save RUN.rrd or --spawn")
    if args.save:
        check_output(args.save, args.force, "--save", renamed=True)
    runs = [_read(path) for path in args.runs]
    viewer = _viewer(args) if args.spawn else None
    # written beside under another name and renamed when whole: a replay stopped or
    # failing half way leaves no partial .rrd at --save (and an earlier one as it was)
    partial = args.save and os.path.join(os.path.dirname(os.path.abspath(args.save)),
                                         "." + os.path.basename(args.save) + ".partial")
    try:
        with StopNow():
            counts = replay(runs, save=partial or None, viewer=viewer)
        if partial:
            os.replace(partial, args.save)
    except Stopped as e:
        print(f"wormfield replay: {e}; " + (f"nothing was written to {args.save}" if args.save else
                                           "the viewer holds what was sent"), file=sys.stderr)
        return e.exit_code
    finally:
        if partial and os.path.exists(partial):
            os.remove(partial)
    print(f"replayed {counts['mesh']} frames, {counts['fields']} field images, {counts['metrics']} metric rows"
          + (f" of {len(runs)} runs side by side" if len(runs) > 1 else "")
          + (f" into {args.save}" if args.save else f" into the rerun viewer at {viewer.url}"))
    return 0


def cmd_info(args) -> int:
    run = _read(args.run)
    print(f"file      {run.path}{' (truncated, recovered)' if run.truncated else ''}"
          + (f" (damaged: {len(run.corrupt)} corrupt chunks)" if run.corrupt else ""))
    print(f"duration  {run.duration:.3f} s simulated")
    metrics = run.messages.get("/metrics", [])
    if len(metrics) >= 2:  # the centre of mass's path, from the first record to the last
        (_, a), (_, b) = metrics[0], metrics[-1]
        distance = math.hypot(b.com_x - a.com_x, b.com_y - a.com_y)
        span = b.t - a.t
        try:  # body lengths of the rest length, as the run's summary counts them
            import tomllib

            length = float(tomllib.loads(run.metadata["config"]["toml"])["body"]["length"])
        except (KeyError, TypeError, ValueError):
            length = 0.0
        speed = (f", {100 * distance / span:.2f} cm/s" + (f", {distance / span * 60 / length:.2f} body lengths / min"
                                                          if length > 0 else "")) if span > 0 else ""
        print(f"distance  {distance:.4f} m (the centre of mass, t = {a.t:.2f} to {b.t:.2f} s){speed}")
    info = run.metadata.get("run", {})
    if info:
        print("run       " + ", ".join(f"{k}={v}" for k, v in info.items()))
    print("topics")
    for topic in sorted(run.messages):
        print(f"  {topic:34s} {run.schemas.get(topic, ''):24s} {len(run.messages[topic]):7d} messages")
    print("config")
    print(run.metadata.get("config", {}).get("toml", "(none)"))
    return 0


def _stopped(command: str, e, where: str, resume: str) -> int:
    print(f"wormfield {command}: {e}; its workers are stopped and the finished rows kept in {where}; "
          f"{resume} to go on", file=sys.stderr)
    return e.exit_code


def cmd_bench(args) -> int:
    from .experiments import bench, workers

    if args.report:
        if args.out:
            raise UsageError(f"--report {args.report!r} writes its tables and plots into that folder; --out does not "
                             "apply (copy the folder first to keep the old ones)")
        written = bench.report(args.report)  # a missing results.json is an InputError
        print(written["table"])
        print(f"wrote {args.report}/results.md, " + ", ".join(os.path.basename(f) for f in written["files"]))
        return 0
    out = args.out or "bench"
    check_output_folder(out, [] if args.resume else ["rows.jsonl", "results.csv"], args.force, resume="--resume")
    trained_on = bench.trained_of(args.trained_on) if args.trained_on else None
    jobs = bench.plan(args.suite, args.quick, out, args.seeds, args.duration, arch=args.arch,
                      precision=args.precision, sets=args.set or (), only=args.scenario or (),
                      controllers=args.controller, trained_on=trained_on)  # bad input: an InputError
    for job in jobs:
        job["key"] = workers.job_key(job)
    if args.resume and os.path.exists(os.path.join(out, "sweep.toml")):
        raise UsageError(f"--out {out!r}: is a sweep's folder (it holds sweep.toml); give the suite a folder of its own")
    from .experiments.folder_lock import folder_lock

    with folder_lock(out, "wormfield bench"):  # one command at a time in a folder
        return _run_suite(args, out, jobs)


def _run_suite(args, out: str, jobs: list[dict]) -> int:
    """The suite's ``jobs`` into ``out``, resumed from its rows where ``--resume``."""
    from .experiments import bench, workers
    from .stops import Stopped

    log = bench.RowLog(out, resume=args.resume, progress=lambda m: print(m, flush=True))
    stale = set(log.rows) - {j["key"] for j in jobs}
    if stale and not args.force:
        log.close()
        raise UsageError(f"--out {out!r}: {len(stale)} of its {len(log.rows)} rows are of runs this command does not "
                         "plan (another suite, or --quick, --seeds, --duration, --set, the defaults or the code's "
                         f"version, now {workers.code_version()}, changed since they ran); give --force to run "
                         "this suite over them, or another --out")
    done = log.done(jobs)
    todo = [j for j in jobs if j["key"] not in done]
    print(f"{len(jobs)} runs ({args.suite}{', quick' if args.quick else ''}), "
          + (f"{len(done)} already done, " if args.resume else "")
          + f"batches of up to {args.batch}, {args.backend} backend; results in {out}/", flush=True)
    t0 = time.perf_counter()

    def on_result(job, row):
        done[job["key"]] = row
        log.add(job, row)

    try:
        workers.run_jobs(todo, backend=args.backend, workers=args.workers, batch=args.batch, address=args.address,
                         timeout_s=args.unit_timeout, progress=lambda m: print(m, flush=True), on_result=on_result)
    except Stopped as e:
        return _stopped("bench", e, log.path, "run the same command with --resume")
    finally:
        log.close()
    results = [done[j["key"]] for j in jobs]
    wall = time.perf_counter() - t0
    command = "wormfield bench " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["bench"] else "wormfield bench"
    written = bench.write(results, out, command, wall_s=wall if not args.resume else None, sets=args.set or ())
    print(written["table"])
    if args.quick:
        length = jobs[0]["duration"] if jobs else bench.QUICK_DURATION
        print(f"(--quick: runs of {length:g} s, shorter than the scenarios' rules allow for, so the success column "
              "says nothing; a smoke test of the suite's machinery)")
    print(f"wrote {out}/results.md, results.csv, results.json, " + ", ".join(os.path.basename(f) for f in written["files"])
          + f" and {len(jobs)} MCAP files; {len(todo)} runs in {wall:.0f} s ({wall / 60:.1f} min) of wall time "
          f"on {args.workers} workers")
    return 0


def cmd_sweep(args) -> int:
    from . import config
    from .experiments import sweep
    from .stops import Stopped

    out = args.out or os.path.splitext(os.path.basename(args.sweep))[0] + "_sweep"
    check_output_folder(out, [], args.force)  # its rows are resumed: only the path is checked
    try:
        spec = sweep.read_sweep(args.sweep)
        rows = sweep.run_sweep(spec, out, workers=args.workers, batch=args.batch, backend=args.backend,
                               address=args.address, timeout_s=args.unit_timeout, force=args.force,
                               arch=args.arch, precision=args.precision, progress=lambda m: print(m, flush=True))
    except config.ConfigError as e:
        raise UsageError(str(e)) from None
    except Stopped as e:
        return _stopped("sweep", e, os.path.join(out, "results.csv"), "run the same command")
    from .experiments.workers import worker_failed

    failed = [r for r in rows if r.get("error")]
    print(f"wrote {out}/results.csv: {len(rows)} rows, {len(failed)} failed")
    if rows and len(failed) == len(rows):  # nothing measured: the exit code says so
        lost = [r for r in failed if worker_failed(r["error"])]
        print(f"wormfield sweep: every run failed ({len(lost)} by their worker, {len(failed) - len(lost)} "
              f"unstable); the first: {failed[0]['error']}", file=sys.stderr)
        return 3 if lost else 1
    return 0


def cmd_tune(args) -> int:
    from . import config
    from .experiments import tune
    from .stops import Stopped

    out = args.out or os.path.splitext(os.path.basename(args.tune))[0] + "_tune"
    check_output_folder(out, [], args.force)  # its rows are resumed: only the path is checked
    try:
        spec = tune.read_tune(args.tune)
        if args.trials is not None:
            spec["trials"] = args.trials
        result = tune.run_tune(spec, out, workers=args.workers, batch=args.batch, backend=args.backend,
                               address=args.address, timeout_s=args.unit_timeout, force=args.force,
                               arch=args.arch, precision=args.precision, progress=lambda m: print(m, flush=True))
    except config.ConfigError as e:
        raise UsageError(str(e)) from None
    except Stopped as e:
        return _stopped("tune", e, os.path.join(out, "study.journal"), "run the same command")
    best = result["best"]
    if best is None:
        print(f"wrote {out}/trials.csv: {result['trials']} trials, none completed", file=sys.stderr)
        return 1
    print(f"best: trial {best.number}, score {best.value:.4g}: "
          + ", ".join(f"{k} = {v:.4g}" for k, v in best.params.items()))
    print(f"wrote {out}/trials.csv ({result['trials']} trials) and {out}/best.toml")
    return 0


def _port(text: str) -> int:
    value = _positive(text)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"{text!r}: a TCP port is 1 to 65535")
    return value


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be an integer >= 1")
    return value


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be a number of seconds > 0")
    return value


def _config_options(p) -> None:
    """The options ``_load_config`` reads into a run's config, as ``run`` and ``check`` take them."""
    p.add_argument("config", nargs="?", help="TOML config (default: the embedded one)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key, e.g. "
                   "--set descending.turn=0.5 (repeatable)")
    p.add_argument("--scenario", metavar="NAME", help="one of the suite's scenarios (wormfield bench), "
                   "its settings before the config's and --set's")
    p.add_argument("--controller", choices=["open_loop", "feedback", "sine"],
                   help="with --scenario: the suite's controller (default open_loop)")
    p.add_argument("--seed", type=int, help="override simulation.seed (with --scenario: its ground too)")
    p.add_argument("--duration", type=float, help="override simulation.duration (s)")


def build_parser() -> argparse.ArgumentParser:
    from . import __version__
    from .logs.live import DEFAULT_PORT, LOCAL

    ap = argparse.ArgumentParser(prog="wormfield", description="Neurally controlled soft worm robot simulator")
    ap.add_argument("--version", action="version", version=f"wormfield {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    from .experiments.workers import UNIT_TIMEOUT_S

    def units(p):  # how the suite and sweeps run their runs (experiments/workers.py)
        p.add_argument("--backend", choices=["local", "ray"], default="local",
                       help="local processes (default) or Ray tasks (pip install 'wormfield[ray]')")
        p.add_argument("--address", help="Ray cluster address (default: a local Ray instance)")
        p.add_argument("--workers", type=_positive, default=2,
                       help="processes at a time, or the local Ray instance's CPUs (default 2)")
        p.add_argument("--batch", type=_positive, default=8,
                       help="runs that share a layout per batched simulation (default 8; 1: one run per process)")
        p.add_argument("--unit-timeout", type=_positive_seconds, default=UNIT_TIMEOUT_S, metavar="S",
                       help="wall seconds a unit may take before its worker is stopped and its rows marked "
                            f"failed (default {UNIT_TIMEOUT_S:g})")

    def viewer_options(p):
        p.add_argument("--connect", metavar="URL", help="send to the rerun viewer already running at URL "
                       "(rerun+http://HOST:PORT/proxy) instead of starting one")
        p.add_argument("--viewer-bind", default=LOCAL, metavar="ADDR",
                       help=f"the address the started viewer listens on (default {LOCAL}: this machine only; "
                            "0.0.0.0: every interface)")
        p.add_argument("--viewer-port", type=_port, default=DEFAULT_PORT, metavar="PORT",
                       help=f"the started viewer's port (default {DEFAULT_PORT})")

    def common(p, precision="f64"):
        p.add_argument("--arch", choices=runtime.ARCHES, default="cpu", help="where the kernels run")
        p.add_argument("--precision", choices=runtime.PRECISIONS, default=precision)

    p = sub.add_parser("run", help="run a simulation (the embedded default: forward crawling on flat ground)")
    _config_options(p)
    p.add_argument("--out", help="MCAP file to write (default runs/<time>.mcap)")
    p.add_argument("--force", action="store_true", help="overwrite the --out file if it exists")
    p.add_argument("--arch", dest="arch_override", choices=runtime.ARCHES, help="override simulation.arch")
    p.add_argument("--precision", dest="precision_override", choices=runtime.PRECISIONS,
                   help="override simulation.precision")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--json", action="store_true",
                   help="the summary as one JSON object on stdout (everything else on stderr)")
    p.add_argument("--view", action="store_true", help="stream the run to a rerun viewer as it runs "
                   "(started here, or the one at --connect)")
    viewer_options(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("replay", help="replay runs' MCAP files in rerun (several: side by side)")
    p.add_argument("runs", nargs="+", metavar="RUN.mcap")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--save", metavar="RUN.rrd", help="write a rerun recording")
    g.add_argument("--spawn", action="store_true", help="open a rerun viewer (or send to the one at --connect)")
    viewer_options(p)
    p.add_argument("--force", action="store_true", help="overwrite the --save file if it exists")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("info", help="duration, topics and config of a run's MCAP file")
    p.add_argument("run", help="RUN.mcap")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("check", help="validate a config and print it resolved (no config: the defaults), "
                       "as `run` with the same options would run it")
    _config_options(p)
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("bench", help="the benchmark suite: turning, terrain and ladders of difficulty")
    p.add_argument("--suite", default="all", choices=["turning", "terrain", "ladders", "all"],
                   help="which scenarios (default all: the ladders' rungs too)")
    p.add_argument("--scenario", action="append", metavar="NAME",
                   help="only this scenario or ladder (repeatable; e.g. flat, step, step@0.1)")
    p.add_argument("--controller", action="append", choices=["open_loop", "feedback", "sine"],
                   help="only this controller (repeatable; default all three)")
    p.add_argument("--quick", action="store_true", help="a smoke test: two scenarios, one seed, runs of a few seconds")
    p.add_argument("--out", help="results folder (default bench/)")
    p.add_argument("--seeds", type=_positive,
                   help="held-out seeds per scenario and controller (default: the scenario's own, else 3; "
                        "1 with --quick)")
    p.add_argument("--duration", type=_positive_seconds,
                   help="simulated seconds per run (default: the scenario's; 8 with --quick)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="a config override for every run, before the scenario's and the controller's (repeatable)")
    p.add_argument("--trained-on", metavar="TUNE_DIR",
                   help="a `wormfield tune` folder: its controller's training seeds and scenarios reported beside "
                        "the held-out ones (default: those of the shipped feedback gains)")
    p.add_argument("--resume", action="store_true",
                   help="keep the rows of the same runs from DIR/rows.jsonl (a suite that was stopped)")
    p.add_argument("--force", action="store_true", help="run the suite again over the results in DIR")
    p.add_argument("--report", metavar="DIR", help="run nothing: write DIR's table and figures again from "
                   "DIR/results.json")
    units(p)
    common(p, precision="f32")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("sweep", help="a grid of runs from a sweep file, local or on a Ray cluster")
    p.add_argument("sweep", help="SWEEP.toml")
    p.add_argument("--out", help="results folder (default <name>_sweep)")
    p.add_argument("--force", action="store_true",
                   help="rerun what changed when the folder holds the results of another version of the sweep")
    units(p)
    common(p, precision="f32")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("tune", help="search controller parameters against the suite's metrics (Optuna), "
                       "local or on a Ray cluster; resumable")
    p.add_argument("tune", help="TUNE.toml")
    p.add_argument("--out", help="results folder (default <name>_tune)")
    p.add_argument("--trials", type=_positive, help="trials in all, instead of the file's tune.trials")
    p.add_argument("--force", action="store_true",
                   help="start again when the folder holds the trials of another version of the search")
    units(p)
    common(p, precision="f32")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("figure", help="the paper's Fig. 6, the (difference, sum) phase diagram, or a run's figure")
    p.add_argument("name", choices=["fig6", "phase", "run"])
    p.add_argument("run", nargs="?", metavar="RUN.mcap", help="with `run`: the run's file")
    p.add_argument("--out", help="PNG file to write (default NAME.png; for a run, its file's name)")
    p.add_argument("--force", action="store_true", help="overwrite the PNG file if it exists")
    common(p)
    p.set_defaults(func=cmd_figure)

    p = sub.add_parser("perf", help="performance table, each row against its baseline")
    p.add_argument("--quick", action="store_true", help="shorter timings")
    p.add_argument("--json", help="also write the table as JSON here")
    p.add_argument("--force", action="store_true", help="overwrite the JSON file if it exists")
    p.add_argument("--history", metavar="DIR",
                   help="also keep this run's table as a new JSON file in DIR, named by time, commit, device and "
                        "precision (benchmarks/results/history/ is the project's)")
    common(p, precision="f32")
    p.set_defaults(func=cmd_perf)
    return ap


def main(argv=None) -> int:
    """Exit codes: 0 done, 1 unstable, 2 bad input, 3 an internal error (a bug), 130 /
    143 / 129 stopped by SIGINT / SIGTERM / SIGHUP."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:  # the user's (UsageError and ConfigError are ones); any other ValueError is a bug
        print(f"wormfield {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # a second Ctrl-C
        print(f"wormfield {args.command}: stopped by SIGINT", file=sys.stderr)
        return 130
    except RuntimeError as e:
        if runtime.LAUNCH_REFUSED not in str(e):
            return internal_error(args)
        print(f"wormfield {args.command}: error: the GPU device refused to launch a kernel this large "
              f"({e.__class__.__name__}: {e}): a loop over more elements than the device allows in one "
              f"launch ({runtime.VULKAN_MIN_GROUPS * runtime.VULKAN_BLOCK_DIM:,} where it allows "
              f"{runtime.VULKAN_MIN_GROUPS:,} work groups, the Vulkan minimum); use fewer worms or a "
              "smaller field, or CUDA", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of stdout went away (| head): not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as e:
        if e.errno not in WRITE_REFUSED:
            return internal_error(args)
        where = f" {e.filename}" if e.filename else " its output"
        say(f"wormfield {args.command}: error: writing{where}: {e.strerror}; what was written before it is kept")
        return 2
    except Exception:
        return internal_error(args)


# a file the machine would not let us write (a full disk or quota, a read-only file
# system, no permission): the user's to fix, exit 2, not a bug
WRITE_REFUSED = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM}


def internal_error(args) -> int:
    """Exit code 3, after the traceback of the exception being handled."""
    import traceback

    print(f"wormfield {args.command}: internal error: this is a bug; the traceback follows", file=sys.stderr)
    traceback.print_exc()
    return 3


if __name__ == "__main__":
    raise SystemExit(main())
