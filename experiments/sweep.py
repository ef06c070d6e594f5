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
process of its own, two at a time (``local``), or as a Ray task (``ray``). Rows go to
``DIR/results.csv`` as they finish (the swept values, the seed, the metrics, the MCAP
path, the error if any), so an interrupted sweep resumes where it stopped. A bad sweep
file is an error before any run starts.
"""

from __future__ import annotations

import csv
import itertools
import json
import os

import numpy as np

from ..config import ConfigError, load, read_toml

SWEEP_KEYS = {"base", "duration", "seeds", "metrics", "keep_mcap", "axes"}
METRICS = ("speed_bl_min", "forward_m", "distance_m", "slip", "heading_change_deg", "turning_radius_bl",
           "cost_of_transport", "time_to_goal_s", "stuck", "flipped",
           "success", "stable")
DEFAULT_METRICS = ("speed_bl_min", "slip", "heading_change_deg")


def _values(key: str, spec) -> list:
    if isinstance(spec, list):
        values = spec
    elif isinstance(spec, dict) and set(spec) == {"start", "stop", "num"}:
        if not isinstance(spec["num"], int) or spec["num"] < 1:
            raise ConfigError(f"sweep.axes.{key}.num = {spec['num']!r}: must be an integer >= 1")
        values = [float(v) for v in np.linspace(spec["start"], spec["stop"], spec["num"])]
    else:
        raise ConfigError(f"sweep.axes.{key} = {spec!r}: must be a list of values or {{start, stop, num}}")
    if not values:
        raise ConfigError(f"sweep.axes.{key}: empty axis")
    return values


def _toml_literal(v) -> str:
    return json.dumps(v) if not isinstance(v, bool) else ("true" if v else "false")


def read_sweep(path: str) -> dict:
    """Parse and check a sweep file; every combination's config is validated here."""
    data = read_toml(path, "sweep file")
    for top in data:
        if top not in ("sweep", "config"):
            raise ConfigError(f"[{top}]: not a known table of a sweep file; allowed: sweep, config")
    sw = data.get("sweep", {})
    for key in sw:
        if key not in SWEEP_KEYS:
            raise ConfigError(f"sweep.{key}: not a known key; allowed: {', '.join(sorted(SWEEP_KEYS))}")
    axes = sw.get("axes", {})
    if not axes:
        raise ConfigError("sweep.axes: no axis; give at least one dotted config key with values")
    axes = {k: _values(k, v) for k, v in axes.items()}
    metrics = sw.get("metrics", list(DEFAULT_METRICS))
    for m in metrics:
        if m not in METRICS:
            raise ConfigError(f"sweep.metrics: {m!r} is not a metric; allowed: {', '.join(METRICS)}")
    seeds = sw.get("seeds", [0])
    if not seeds or not all(isinstance(s, int) for s in seeds):
        raise ConfigError(f"sweep.seeds = {seeds!r}: must be a non-empty list of integers")
    base = sw.get("base")
    if base is not None:
        base = os.path.join(os.path.dirname(os.path.abspath(path)), base)
    inline = [f"{sec}.{k}={_toml_literal(v)}" for sec, vals in data.get("config", {}).items()
              for k, v in vals.items()]
    if "duration" in sw:
        inline.append(f"simulation.duration={float(sw['duration'])}")
    runs = []
    for combo in itertools.product(*axes.values()):
        values = dict(zip(axes, combo))
        sets = inline + [f"{k}={_toml_literal(v)}" for k, v in values.items()]
        load(base, sets)  # raises ConfigError naming the key
        for seed in seeds:
            runs.append(dict(values=values, seed=seed, overrides=sets))
    return dict(base=base, axes=axes, metrics=list(metrics), keep_mcap=bool(sw.get("keep_mcap", False)), runs=runs)


def _key(values: dict, seed: int) -> str:
    return json.dumps({"values": values, "seed": seed}, sort_keys=True)


def run_sweep(spec: dict, out: str, workers: int = 2, batch: int = 8, backend: str = "local",
              address: str | None = None, progress=print) -> list[dict]:
    """Run what is not yet in ``out/results.csv`` on ``backend`` (``workers.BACKENDS``);
    returns all rows."""
    from .workers import run_jobs

    os.makedirs(out, exist_ok=True)
    table = os.path.join(out, "results.csv")
    done = {}
    if os.path.exists(table):
        with open(table, newline="") as fh:
            for row in csv.DictReader(fh):
                done[row["key"]] = row
    axes = list(spec["axes"])
    fields = ["key"] + axes + ["seed"] + spec["metrics"] + ["mcap", "error"]
    todo = [r for r in spec["runs"] if _key(r["values"], r["seed"]) not in done]
    progress(f"{len(spec['runs'])} runs, {len(done)} already done, {len(todo)} to run")
    if todo:
        jobs = []
        for k, r in enumerate(todo):
            name = "_".join(f"{v}" for v in r["values"].values()).replace("/", "-")
            jobs.append(dict(scenario=name, controller="sweep", seed=r["seed"], duration=None, arch="cpu",
                             precision="f32", base=spec["base"], overrides=r["overrides"],
                             mcap=os.path.join(out, "runs", f"run{len(done) + k:05d}.mcap"),
                             keep_mcap=spec["keep_mcap"], key=_key(r["values"], r["seed"]), values=r["values"]))
        new_file = not os.path.exists(table)
        with open(table, "a", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=fields)
            if new_file:
                writer.writeheader()

            def on_row(job, res):
                row = dict(key=job["key"], seed=job["seed"], error=res["error"],
                           mcap=res["mcap"] if job["keep_mcap"] else "")
                row.update(job["values"])
                row.update({m: res[m] for m in spec["metrics"]})
                writer.writerow(row)
                fh.flush()  # a row is safe as soon as its run ends: resumable
                done[job["key"]] = row
                if not job["keep_mcap"] and os.path.exists(res["mcap"]):
                    os.remove(res["mcap"])

            run_jobs(jobs, backend=backend, workers=workers, batch=batch, address=address, progress=progress,
                     on_result=on_row)
    return list(done.values())
