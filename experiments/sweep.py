"""Parameter sweeps (``wormfield sweep SWEEP.toml``), local backend.

A sweep file:

    [sweep]
    base = "my_config.toml"     # optional, relative to the sweep file; else the default
    duration = 5.0              # optional, overrides simulation.duration
    seeds = [0, 1]              # default [0]
    metrics = ["speed_bl_min", "slip", "heading_change_deg"]   # default: these three
    keep_mcap = false           # one MCAP per run when true
    [sweep.axes]                # dotted config keys: a list, or {start, stop, num}
    "descending.w_iae" = [1.2, 1.3]
    "descending.turn" = {start = 0.0, stop = 0.6, num = 3}
    [config]                    # optional inline overrides of the base, as config sections
    fields = {noise_std = 0.005}

Every combination of the axes runs once per seed. Runs that share a layout (all but the
descending signals and the seed: ``simulation.layout_key``) are batched into units of up
to ``batch`` worms, each unit one batched simulation (``experiments/workers.py``): in a
process of its own, two at a time (``local``), or as a Ray task (``ray``). A bad sweep
file is an error before any run starts, every key checked for its type.

The folder: ``DIR/sweep.toml`` (the sweep file as last run) and ``DIR/results.csv``, a
row per run as it finishes (its key, the swept values, the seed, the metrics, the MCAP
path, the error if any). A row's key is a hash of the run's resolved config
(``workers.job_key``), so a rerun into the same folder runs only what is missing: runs
added to the grid, and rows whose worker failed (killed, timed out). A sweep that
changed (a row whose config is no longer in the grid: the duration, the base file or
an inline setting changed; or other metrics) is refused, naming what changed, unless
``force``: then the old table is kept beside it (``results.before-<time>.csv``) and what
changed is rerun.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import time
import tomllib

import numpy as np

from ..config import ConfigError, load, read_toml
from .folder_lock import folder_lock
from .workers import UNIT_TIMEOUT_S

SWEEP_KEYS = {"base", "duration", "seeds", "metrics", "keep_mcap", "axes"}
METRICS = ("speed_bl_min", "speed_m_s", "forward_m", "distance_m", "slip", "heading_change_deg",
           "turning_radius_bl", "cost_of_transport", "mean_power_w", "time_to_pass_s", "rule_margin",
           "largest_roll_deg", "largest_pitch_deg", "stuck", "flipped", "passed", "success", "stable")
DEFAULT_METRICS = ("speed_bl_min", "slip", "heading_change_deg")
MAX_RUNS = 100_000  # runs of one sweep: a guard against a typo in an axis, not a limit of the machines


class SweepChanged(ConfigError):
    """The sweep differs from the one whose results are in the folder."""


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _values(key: str, spec) -> list:
    if isinstance(spec, list):
        values = spec
    elif isinstance(spec, dict) and set(spec) == {"start", "stop", "num"}:
        if not isinstance(spec["num"], int) or isinstance(spec["num"], bool) or spec["num"] < 1:
            raise ConfigError(f"sweep.axes.{key}.num = {spec['num']!r}: must be an integer >= 1")
        for end in ("start", "stop"):
            if not _is_number(spec[end]):
                raise ConfigError(f"sweep.axes.{key}.{end} = {spec[end]!r}: must be a number")
        values = [float(v) for v in np.linspace(spec["start"], spec["stop"], spec["num"])]
    else:
        raise ConfigError(f"sweep.axes.{key} = {spec!r}: must be a list of values or {{start, stop, num}}")
    if not values:
        raise ConfigError(f"sweep.axes.{key}: empty axis")
    seen = set()
    for v in values:
        if not isinstance(v, (bool, int, float, str)):
            raise ConfigError(f"sweep.axes.{key}: {v!r} is not a value (a number, a string or a boolean)")
        if (type(v), v) in seen:  # the same run twice: twice the work, and two rows of one key
            raise ConfigError(f"sweep.axes.{key}: {v!r} is given twice; give each value once")
        seen.add((type(v), v))
    return values


def _toml_literal(v) -> str:
    return json.dumps(v) if not isinstance(v, bool) else ("true" if v else "false")


def _typed(sw: dict, key: str, check, allowed: str, default, table: str = "sweep"):
    """``sw[key]`` if given and ``check`` passes, ``default`` if not given; else a
    ConfigError naming ``table.key``, the value and what is ``allowed``."""
    if key not in sw:
        return default
    if not check(sw[key]):
        raise ConfigError(f"{table}.{key} = {sw[key]!r}: must be {allowed}")
    return sw[key]


def read_sweep(path: str) -> dict:
    """Parse and check a sweep file; every combination's config is validated here."""
    data = read_toml(path, "sweep file")
    for top in data:
        if top not in ("sweep", "config"):
            raise ConfigError(f"[{top}]: not a known table of a sweep file; allowed: sweep, config")
    sw = data.get("sweep", {})
    if not isinstance(sw, dict):
        raise ConfigError(f"sweep = {sw!r}: must be a table ([sweep])")
    for key in sw:
        if key not in SWEEP_KEYS:
            raise ConfigError(f"sweep.{key}: not a known key; allowed: {', '.join(sorted(SWEEP_KEYS))}")
    axes = _typed(sw, "axes", lambda v: isinstance(v, dict), "a table of dotted config keys ([sweep.axes])", {})
    if not axes:
        raise ConfigError("sweep.axes: no axis; give at least one dotted config key with values")
    axes = {k: _values(k, v) for k, v in axes.items()}
    metrics = _typed(sw, "metrics", lambda v: isinstance(v, list) and v and all(isinstance(m, str) for m in v),
                     "a non-empty list of metric names", list(DEFAULT_METRICS))
    for m in metrics:
        if m not in METRICS:
            raise ConfigError(f"sweep.metrics: {m!r} is not a metric; allowed: {', '.join(METRICS)}")
    seeds = _typed(sw, "seeds", lambda v: isinstance(v, list) and v and all(
        isinstance(s, int) and not isinstance(s, bool) for s in v) and len(set(v)) == len(v),
        "a non-empty list of distinct integers", [0])
    runs = math.prod(len(v) for v in axes.values()) * len(seeds)
    if runs > MAX_RUNS:  # a typo in a num (1000000 for 100) would plan for hours before a word
        raise ConfigError(f"sweep: {runs:,} runs ({' x '.join(str(len(v)) for v in axes.values())} values x "
                          f"{len(seeds)} seeds): more than {MAX_RUNS:,}; give fewer values, or split the sweep")
    keep_mcap = _typed(sw, "keep_mcap", lambda v: isinstance(v, bool), "true or false", False)
    duration = _typed(sw, "duration", lambda v: _is_number(v) and v > 0, "a number of seconds > 0", None)
    base = _typed(sw, "base", lambda v: isinstance(v, str) and v, "the path of a config file", None)
    if base is not None:
        base = os.path.join(os.path.dirname(os.path.abspath(path)), base)
    inline_config = data.get("config", {})
    if not isinstance(inline_config, dict) or not all(isinstance(v, dict) for v in inline_config.values()):
        raise ConfigError("[config]: must hold config sections as tables, e.g. fields = {noise_std = 0.005}")
    inline = [f"{sec}.{k}={_toml_literal(v)}" for sec, vals in inline_config.items() for k, v in vals.items()]
    if duration is not None:
        inline.append(f"simulation.duration={float(duration)}")
    runs = []
    for combo in itertools.product(*axes.values()):
        values = dict(zip(axes, combo))
        sets = inline + [f"{k}={_toml_literal(v)}" for k, v in values.items()]
        load(base, sets)  # raises ConfigError naming the key
        for seed in seeds:
            runs.append(dict(values=values, seed=seed, overrides=sets))
    with open(path) as fh:
        text = fh.read()
    return dict(base=base, axes=axes, metrics=list(metrics), keep_mcap=keep_mcap, runs=runs, text=text)


def _jobs(spec: dict, out: str, arch: str, precision: str) -> list[dict]:
    from .workers import job_key

    jobs = []
    for r in spec["runs"]:
        name = "_".join(f"{v}" for v in r["values"].values()).replace("/", "-")
        job = dict(scenario=name, controller="sweep", seed=r["seed"], duration=None, arch=arch, precision=precision,
                   base=spec["base"], overrides=r["overrides"], keep_mcap=spec["keep_mcap"], values=r["values"])
        job["key"] = job_key(job)
        job["mcap"] = os.path.join(out, "runs", f"{job['key']}.mcap")
        jobs.append(job)
    return jobs


def read_results(table: str) -> tuple[list[str], list[dict]]:
    """A sweep folder's results.csv as (header, rows); ([], []) when there is none. A
    file that is not a sweep's table is a ConfigError naming it."""
    if not os.path.exists(table):
        return [], []
    try:
        with open(table, newline="") as fh:
            reader = csv.DictReader(fh)
            header = list(reader.fieldnames or [])
            rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as e:
        raise ConfigError(f"{table}: not a sweep's results table ({e}); move it away or give another --out") from None
    if not {"key", "seed", "error"} <= set(header) or any(None in r or not r["key"] for r in rows):
        raise ConfigError(f"{table}: not a sweep's results table (no key, seed and error columns, or a row "
                          f"without its key); move it away or give another --out")
    return header, rows


def _flat(table: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in table.items():
        if isinstance(v, dict) and not (set(v) == {"start", "stop", "num"}):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _what_changed(old_text: str | None, new_text: str, stale: int, header_changed: bool) -> str:
    """The keys of the sweep file whose values differ from the stored copy's."""
    changes = []
    if old_text is not None:
        old, new = _flat(tomllib.loads(old_text)), _flat(tomllib.loads(new_text))
        for k in sorted(set(old) | set(new)):
            if old.get(k) != new.get(k):
                changes.append(f"{k}: {old.get(k, '(none)')!r} -> {new.get(k, '(none)')!r}")
    if not changes:
        from .workers import code_version

        changes.append(f"the same sweep file, so its base config file, the defaults or the code's version "
                       f"(now {code_version()}) changed")
    what = []
    if stale:
        what.append(f"{stale} rows are of runs no longer in the sweep")
    if header_changed:
        what.append("the table's columns (axes or metrics) differ")
    return "; ".join(what) + " (" + ", ".join(changes) + ")"


def _write_table(table: str, fields: list[str], rows: list[dict]) -> None:
    """The table rewritten whole, atomically (a stop mid-write leaves the old one)."""
    tmp = table + ".tmp"
    with open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, table)


def run_sweep(spec: dict, out: str, workers: int = 2, batch: int = 8, backend: str = "local",
              address: str | None = None, timeout_s: float | None = UNIT_TIMEOUT_S, force: bool = False,
              arch: str = "cpu", precision: str = "f32", progress=print) -> list[dict]:
    """Run what is not yet in ``out/results.csv`` on ``backend`` (``workers.BACKENDS``),
    each unit within ``timeout_s`` (None: no limit), its kernels on
    ``arch`` in ``precision`` (part of each run's key); returns all rows.
    A sweep that changed since its rows were written is a ``SweepChanged`` unless
    ``force``."""
    from .appended import drop_torn_tail
    from .workers import check_ray_address, run_jobs, worker_failed

    if backend == "ray" and address:
        check_ray_address(address)  # before the folder is touched
    with folder_lock(out, "wormfield sweep"):  # one command at a time in a folder
        table = os.path.join(out, "results.csv")
        stored = os.path.join(out, "sweep.toml")
        drop_torn_tail(table, progress)  # a row cut short by a stop is not a row (experiments/appended.py)
        header, old_rows = read_results(table)
        fields = ["key"] + list(spec["axes"]) + ["seed"] + spec["metrics"] + ["mcap", "error"]
        jobs = _jobs(spec, out, arch, precision)
        planned = {j["key"] for j in jobs}
        stale = sum(1 for r in old_rows if r["key"] not in planned)
        header_changed = bool(old_rows) and header != fields
        if stale or header_changed:
            old_text = open(stored).read() if os.path.exists(stored) else None
            change = _what_changed(old_text, spec["text"], stale, header_changed)
            if not force:
                raise SweepChanged(f"{out}: the sweep changed since its results were written: {change}; give "
                                   f"--force to rerun what changed (the old table is kept beside it), or another --out")
            backup = os.path.join(out, f"results.before-{time.strftime('%Y%m%d-%H%M%S')}.csv")
            os.replace(table, backup)
            progress(f"the sweep changed ({change}); the old table is now {backup}")
        done = {r["key"]: r for r in old_rows
                if r["key"] in planned and not worker_failed(r["error"]) and set(fields) <= set(header)}
        os.makedirs(out, exist_ok=True)
        with open(stored, "w") as fh:
            fh.write(spec["text"])
        _write_table(table, fields, [done[j["key"]] for j in jobs if j["key"] in done])
        todo = [j for j in jobs if j["key"] not in done]
        rerun = sum(1 for r in old_rows if r["key"] in planned and worker_failed(r["error"]))
        progress(f"{len(jobs)} runs, {len(done)} already done, {len(todo)} to run"
                 + (f" ({rerun} whose worker failed)" if rerun else ""))
        if todo:
            with open(table, "a", newline="") as fh:
                writer = csv.DictWriter(fh, fieldnames=fields)

                def on_row(job, res):
                    # one line a row (the rule of experiments/appended.py): no line end inside
                    row = dict(key=job["key"], seed=job["seed"], error=" / ".join(res["error"].splitlines()),
                               mcap=res["mcap"] if job["keep_mcap"] else "")
                    row.update(job["values"])
                    row.update({m: res[m] for m in spec["metrics"]})
                    writer.writerow(row)
                    fh.flush()  # a row is safe as soon as its run ends: resumable
                    done[job["key"]] = row
                    if not job["keep_mcap"] and os.path.exists(res["mcap"]):
                        os.remove(res["mcap"])

                run_jobs(todo, backend=backend, workers=workers, batch=batch, address=address,
                         timeout_s=timeout_s, progress=progress,
                         on_result=on_row)
        return [done[j["key"]] for j in jobs if j["key"] in done]
