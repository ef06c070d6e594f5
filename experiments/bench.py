"""The benchmark suite for turning and terrain adaptation (``wormfield bench``).

Scenarios are TOML files in ``experiments/scenarios/``: a ``[scenario]`` table (suite,
description, and for turning the command) and a ``[config]`` table of config sections
that override the embedded default. Each scenario runs with three controllers, each
over seeds (the seed drives a little field noise, so that seeds differ, and draws a
rough scenario's random ground, so that its seeds cross different ground), on the
sweeps' machinery (``experiments/workers.py``): runs that share a layout batched into
one simulation, units in processes of their own or as Ray tasks; every run writes its
MCAP file.

Metrics per run: distance, and speed along the initial heading (body lengths per minute,
negative when the worm goes backward or slides back), slip against the theory, heading
change and turning radius (path length over heading change; "-" when the heading changes
by less than 5 degrees), cost of transport (the actuators' positive work over weight
times distance), time to the scenario's goal (a point, or ``goal_m`` along the initial
heading, default 0.2 m; "-" when no seed reached it, with the share that did), the
largest roll about the body's axis, success (stable, not rolled over (past 90 degrees at
any time), not stuck (a tenth of a body length forward), the goal reached, within the
scenario's ``goal_within_s`` where it sets one); the mean and spread over seeds in the
tables. A scenario may set its own ``duration`` (s) and ``seeds`` (how many, where the
default 2 is too few: random ground). ``--set KEY=VALUE`` changes every run, to compare
a variant (a body, the field, the readout) across the whole suite.

Each run's row is also appended to ``DIR/rows.jsonl`` as it finishes, under its key (a
hash of its resolved config, ``workers.job_key``); ``resume`` takes the rows of the same
runs from there, so a suite that was stopped goes on where it stopped.
"""

from __future__ import annotations

import csv
import glob
import json
import math
import os
import statistics
import sys
from importlib import resources

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .. import config

CONTROLLERS = {
    # the neural field, no sensing
    "open_loop": [],
    # the neural field with the sensors' default gains (sensors/params.py): ground contact
    # into the inhibitory fields (a segment touching the ground inhibits more from
    # behind, less from ahead) and local axial strain, with negative gains, into both (a
    # stretched segment inhibits less); of the sets tried, the one that beats the open
    # loop on the most terrains and keeps the 20 degree slope (sensors/CALIBRATION.md,
    # "The feedback gains")
    "feedback": ["sensors.feedback=true"],
    # the prescribed travelling sine wave (a turn pattern in the turning scenarios)
    "sine": ['control.mode="prescribed"'],
}
SUITES = ("turning", "terrain", "all")
QUICK_SCENARIOS = ("flat", "bumps")
SCENARIO_KEYS = ("suite", "description", "turn", "duration", "seeds", "goal_m", "goal_xy", "goal_radius",
                 "goal_within_s")
SEEDS = 2  # seeds per scenario and controller, unless the scenario or --seeds says otherwise
GOAL_M = 0.2  # m along the initial heading: the default goal, 0.29 body lengths
NOISE = "fields.noise_std=0.005"


def scenario_dir() -> str:
    return str(resources.files("wormfield.experiments") / "scenarios")


def load_scenarios(suite: str) -> dict:
    if suite not in SUITES:
        raise ValueError(f"suite = {suite!r}: must be one of {', '.join(SUITES)}")
    out = {}
    for path in sorted(glob.glob(os.path.join(scenario_dir(), "*.toml"))):
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
        name = os.path.splitext(os.path.basename(path))[0]
        meta = data.get("scenario", {})
        if meta.get("suite") not in ("turning", "terrain"):
            raise ValueError(f"{path}: [scenario] suite must be 'turning' or 'terrain'")
        for key in meta:
            if key not in SCENARIO_KEYS:
                raise ValueError(f"{path}: scenario.{key} is not a known key; allowed: {', '.join(SCENARIO_KEYS)}")
        seeds = meta.get("seeds", SEEDS)
        if not isinstance(seeds, int) or isinstance(seeds, bool) or seeds < 1:
            raise ValueError(f"{path}: scenario.seeds = {seeds!r}: must be a whole number of at least 1")
        within = meta.get("goal_within_s")
        if within is not None and (isinstance(within, bool) or not isinstance(within, (int, float)) or not within > 0):
            raise ValueError(f"{path}: scenario.goal_within_s = {within!r}: must be a number of seconds > 0")
        if suite in ("all", meta["suite"]):
            out[name] = data
    return out


def overrides_of(scenario: dict, controller: str) -> list[str]:
    sets = []
    for section, values in scenario.get("config", {}).items():
        for key, value in values.items():
            sets.append(f"{section}.{key}={json.dumps(value)}")
    sets += CONTROLLERS[controller]
    turn = scenario.get("scenario", {}).get("turn")
    if controller == "sine" and turn is not None:
        sets += ['control.pattern="turn"', f"control.bias={turn}"]
    return sets


def goal_of(scenario: dict) -> dict:
    """The run's goal (``wormfield.metrics.time_to_goal``): a point of the scenario, or a distance
    along the initial heading (``goal_m``, default ``GOAL_M``); with ``goal_within_s`` a
    run succeeds only if it got there within that many simulated seconds (the run may go
    on longer, so that the time to the goal of one that is late is measured too)."""
    meta = scenario.get("scenario", {})
    if "goal_xy" in meta:
        goal = {"xy": list(meta["goal_xy"]), "radius": float(meta.get("goal_radius", 0.2))}
    else:
        goal = {"forward_m": float(meta.get("goal_m", GOAL_M))}
    if "goal_within_s" in meta:
        goal["within_s"] = float(meta["goal_within_s"])
    return goal


def seed_sets(seed: int) -> list[str]:
    """A run's seed as config overrides: it draws the random ground too (``terrain.seed``;
    only rough ground has one), so that a rough scenario's seeds cross different ground
    rather than the same patch with other field noise (the patch decides more: over
    ground seeds 1 to 6 the open loop's speed on 2 cm rough ground ran from 1.08 to 3.09
    BL/min, sensors/CALIBRATION.md, "The feedback gains"). First in a run's overrides, so
    that a ``--set terrain.seed=K`` or a scenario's own seed holds the ground fixed."""
    return [f"terrain.seed={seed}"]


def plan(suite: str, quick: bool, out: str, seeds: int | None, duration: float | None,
         arch: str = "cpu", precision: str = "f32", sets=()) -> list[dict]:
    """The jobs: every scenario x controller x seed, each ``duration`` simulated seconds
    (default: the scenario's ``duration``, else 20 s; 8 s with ``quick``), over ``seeds``
    seeds (default: the scenario's ``seeds``, else ``SEEDS``; 1 with ``quick``). ``sets``:
    config overrides ("key=value") for every run, a variant of the body, the field or
    the readout to compare; the scenario's and the controller's own settings come after
    them. A bad one is a ``ConfigError`` before any run."""
    sets = list(sets)
    if seeds is not None and seeds < 1:
        raise ValueError(f"seeds = {seeds}: must be at least 1")
    config.load(None, sets)  # the variant alone must be a valid config
    scenarios = load_scenarios(suite)
    if quick:
        scenarios = {k: v for k, v in scenarios.items() if k in QUICK_SCENARIOS} or dict(list(scenarios.items())[:2])
    jobs = []
    for name, sc in scenarios.items():
        length = duration or (8.0 if quick else float(sc["scenario"].get("duration", 20.0)))
        count = seeds or (1 if quick else sc["scenario"].get("seeds", SEEDS))
        for ctrl in CONTROLLERS:
            for seed in range(count):
                jobs.append(dict(scenario=name, controller=ctrl, seed=seed, duration=length, arch=arch,
                                 precision=precision, overrides=seed_sets(seed) + sets + overrides_of(sc, ctrl) + [NOISE],
                                 goal=goal_of(sc),
                                 mcap=os.path.join(out, "runs", f"{name}__{ctrl}__s{seed}.mcap")))
    return jobs


def aggregate(results: list[dict]) -> list[dict]:
    rows = {}
    for r in results:
        rows.setdefault((r["scenario"], r["controller"]), []).append(r)
    out = []
    for (sc, ctrl), rs in rows.items():
        def stat(key):
            v = [x[key] for x in rs if x.get(key) is not None and not (isinstance(x[key], float) and math.isnan(x[key]))]
            if not v:
                return float("nan"), float("nan")
            return statistics.fmean(v), (statistics.stdev(v) if len(v) > 1 else 0.0)
        row = dict(scenario=sc, controller=ctrl, runs=len(rs), success=sum(x["success"] for x in rs) / len(rs))
        row["reached"] = sum(not math.isnan(x["time_to_goal_s"]) for x in rs) / len(rs)
        for key in ("speed_bl_min", "slip", "heading_change_deg", "turning_radius_bl", "forward_m",
                    "cost_of_transport", "time_to_goal_s", "largest_roll_deg"):
            row[key], row[key + "_sd"] = stat(key)
        out.append(row)
    return out


def relative_speeds(rows: list[dict]) -> dict:
    """Speed on each terrain scenario as a fraction of the same controller's flat speed."""
    flat = {r["controller"]: r["speed_bl_min"] for r in rows if r["scenario"] == "flat"}
    return {(r["scenario"], r["controller"]): r["speed_bl_min"] / flat[r["controller"]]
            for r in rows if r["controller"] in flat and flat[r["controller"]] > 0}


def markdown(rows: list[dict]) -> str:
    rel = relative_speeds(rows)
    def opt(v, fmt):
        return "-" if math.isnan(v) else format(v, fmt)

    out = ["| scenario | controller | runs | success | speed (BL/min) | vs flat | slip | heading change (deg) "
           "| turning radius (BL) | cost of transport | time to goal (s) | largest roll (deg) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        vs = rel.get((r["scenario"], r["controller"]))
        out.append(f"| {r['scenario']} | {r['controller']} | {r['runs']} | {100 * r['success']:.0f} % | "
                   f"{r['speed_bl_min']:.2f} ± {r['speed_bl_min_sd']:.2f} | {'-' if vs is None else f'{100 * vs:.0f} %'} | "
                   f"{r['slip']:.2f} | {r['heading_change_deg']:.1f} ± {r['heading_change_deg_sd']:.1f} | "
                   f"{opt(r['turning_radius_bl'], '.1f')} | {opt(r['cost_of_transport'], '.1f')} | "
                   f"{opt(r['time_to_goal_s'], '.1f')} ({100 * r['reached']:.0f} %) | "
                   f"{opt(r['largest_roll_deg'], '.1f')} |")
    return "\n".join(out)


def write(results: list[dict], out: str, command: str) -> dict:
    rows = aggregate(results)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "results.json"), "w") as fh:
        json.dump(dict(command=command, runs=results, table=rows), fh, indent=1, default=str)
    with open(os.path.join(out, "results.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=[k for k in results[0] if k != "trajectory"])
        w.writeheader()
        for r in results:
            w.writerow({k: v for k, v in r.items() if k != "trajectory"})
    md = markdown(rows)
    with open(os.path.join(out, "results.md"), "w") as fh:
        fh.write(f"Made by `{command}`\n\n{md}\n")
    from .suite_plots import plots

    files = plots(results, rows, out)
    return dict(table=md, files=files, rows=rows)


class RowLog:
    """``DIR/rows.jsonl``: a line per finished run, ``{"key": ..., "row": ...}``, flushed
    as it comes. Opened with ``resume``, it keeps its lines and ``done(jobs)`` gives the
    rows of those jobs that are there (the last of each key; a worker's failure is not a
    row to keep); without, it starts empty."""

    def __init__(self, out: str, resume: bool, progress=None):
        from .appended import drop_torn_tail
        from .workers import worker_failed

        os.makedirs(out, exist_ok=True)
        self.path, self.rows = os.path.join(out, "rows.jsonl"), {}
        if resume and os.path.exists(self.path):
            drop_torn_tail(self.path, progress)  # cut short by a stop: its run runs again
            with open(self.path) as fh:
                for number, line in enumerate(fh, 1):
                    try:
                        item = json.loads(line)
                        key, row = item["key"], item["row"]
                    except (ValueError, KeyError, TypeError):
                        raise ValueError(f"{self.path}, line {number}: not a row of the suite ({line[:60]!r}); "
                                         "the file was changed by hand: move it away, or run without --resume "
                                         "(--force)") from None
                    if worker_failed(row.get("error", "")):
                        self.rows.pop(key, None)
                    else:
                        self.rows[key] = row
        self._fh = open(self.path, "a" if resume else "w")

    def done(self, jobs: list[dict]) -> dict:
        return {j["key"]: self.rows[j["key"]] for j in jobs if j["key"] in self.rows}

    def add(self, job: dict, row: dict) -> None:
        # the line whole in one write, its line end last (experiments/appended.py)
        self._fh.write(json.dumps(dict(key=job["key"], row=row), default=str) + "\n")
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()

