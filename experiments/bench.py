"""The benchmark suite for turning and terrain adaptation (``wormfield bench``).

Scenarios are data: TOML files in ``experiments/scenarios/``, each a ``[scenario]`` table
(suite, description, duration, seeds, for turning the command, and its success rule
``[scenario.success]``) and a ``[config]`` table of config sections over the embedded
default. Ladders (``experiments/scenarios/ladders/``) are scenarios with a ``[ladder]``
table: one config key (``key``) and its ``rungs``, easiest first; each rung is a
scenario named ``LADDER@RUNG`` (``step@0.1``), so that the suite finds where each
controller stops working instead of passing everything.

Success (``rule_of``, judged by ``wormfield.metrics.judge``): stable, never rolled past
90 degrees, and the scenario's rule met within its ``within_s``: ``past``, the whole body
past the feature (the tail ring's centre beyond the step's edge, the far end of the
bumps, the rough ground or the friction patch, or out of the bend along its channel,
from the terrain's own keys); ``forward``, the tail ring ``distance_m`` along the
initial heading (flat ground, slopes); ``heading``, the heading turned ``heading_deg`` the commanded way (the
turning scenarios). Each run's row carries the time to pass and the rule's margin at
the end (m or deg beyond the line, the distance or the angle; negative: short of it).

Seeds sample (``seed_sets``): a seed draws the start (the tail end within
``JITTER_M`` and the heading within ``JITTER_DEG``), the random ground and the field's
noise. The suite's seeds are held out: they start at ``HELD_OUT_SEED``, which no search
used; the feedback controller also runs on the seeds and scenarios its gains were
searched on (``sensors.params.TRAINED_ON``), reported as rows of their own beside the
held-out ones. Each scenario runs with three controllers over its seeds, on the sweeps'
machinery (``experiments/workers.py``): runs that share a layout batched into one
simulation, units in processes of their own or as Ray tasks; every run writes its MCAP
file. ``--set KEY=VALUE`` changes every run, to compare a variant across the suite.

Each run's row is also appended to ``DIR/rows.jsonl`` as it finishes, under its key (a
hash of its resolved config, ``workers.job_key``); ``resume`` takes the rows of the same
runs from there, so a suite that was stopped goes on where it stopped. ``report(DIR)``
(``wormfield bench --report DIR``) rewrites the tables and figures from ``DIR/results.json``.
"""

from __future__ import annotations

import copy
import csv
import glob
import hashlib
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
from ..errors import InputError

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
SUITES = ("turning", "terrain", "ladders", "all")
QUICK_SCENARIOS = ("flat", "bumps@0.02")
# simulated seconds of a --quick run: a smoke test of the machinery, long enough for the
# wave to set in (the six speeds at 5 s lie within 0.08 BL/min, 3 %, of those at 8 s:
# `wormfield bench --quick --duration 8` against `--duration 5`), not for any rule to pass
QUICK_DURATION = 5.0
SCENARIO_KEYS = ("suite", "description", "turn", "duration", "seeds", "success")
SUCCESS_KEYS = ("rule", "within_s", "distance_m", "heading_deg")
LADDER_KEYS = ("key", "rungs", "unit", "description")
SEEDS = 3  # seeds per scenario and controller, unless the scenario or --seeds says otherwise
HELD_OUT_SEED = 100  # the suite's first seed: no search has used 100 or beyond
PASS_SHARE = 5 / 6  # a ladder's rung is passed with at least this share of its seeds
JITTER_M, JITTER_DEG = 0.01, 2.0  # the start's spread over seeds: tail end (x, y) and heading
NOISE = "fields.noise_std=0.005"
HELD_OUT, TRAINING = "held-out", "training"


def scenario_dir() -> str:
    return str(resources.files("wormfield.experiments") / "scenarios")


def _check_keys(path: str, table: str, data: dict, allowed) -> None:
    for key in data:
        if key not in allowed:
            raise InputError(f"{path}: {table}.{key} is not a known key; allowed: {', '.join(allowed)}")


def _read(path: str) -> dict:
    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    meta = data.get("scenario", {})
    _check_keys(path, "scenario", meta, SCENARIO_KEYS)
    seeds = meta.get("seeds", SEEDS)
    if not isinstance(seeds, int) or isinstance(seeds, bool) or seeds < 1:
        raise InputError(f"{path}: scenario.seeds = {seeds!r}: must be a whole number of at least 1")
    success = meta.get("success")
    if not isinstance(success, dict):
        raise InputError(f"{path}: [scenario.success] is missing: every scenario states its rule "
                         f"(rule = {' | '.join(repr(r) for r in ('past', 'forward', 'heading'))}, within_s)")
    _check_keys(path, "scenario.success", success, SUCCESS_KEYS)
    return data


def _rungs(path: str, data: dict) -> dict:
    """A ladder's scenarios, one a rung, named LADDER@RUNG."""
    name = os.path.splitext(os.path.basename(path))[0]
    lad = data["ladder"]
    _check_keys(path, "ladder", lad, LADDER_KEYS)
    section, _, key = str(lad.get("key", "")).partition(".")
    rungs = lad.get("rungs")
    if not key or not isinstance(rungs, list) or not rungs:
        raise InputError(f"{path}: [ladder] needs key = \"section.key\" and rungs = [easiest, ..., hardest]")
    out = {}
    for k, value in enumerate(rungs):
        sc = copy.deepcopy({k2: v for k2, v in data.items() if k2 != "ladder"})
        sc.setdefault("config", {}).setdefault(section, {})[key] = value
        sc["scenario"] = dict(sc["scenario"], suite="ladders")
        sc["ladder"] = dict(name=name, key=f"{section}.{key}", rung=value, index=k, unit=lad.get("unit", ""),
                            description=lad.get("description", ""))
        out[f"{name}@{value:g}"] = sc
    return out


def load_scenarios(suite: str) -> dict:
    """The suite's scenarios by name (``all``: every one, the ladders' rungs included)."""
    if suite not in SUITES:
        raise InputError(f"suite = {suite!r}: must be one of {', '.join(SUITES)}")
    out = {}
    root = scenario_dir()
    for path in sorted(glob.glob(os.path.join(root, "*.toml"))):
        data = _read(path)
        if data["scenario"].get("suite") not in ("turning", "terrain"):
            raise InputError(f"{path}: [scenario] suite must be 'turning' or 'terrain'")
        if suite in ("all", data["scenario"]["suite"]):
            out[os.path.splitext(os.path.basename(path))[0]] = data
    if suite in ("all", "ladders"):
        for path in sorted(glob.glob(os.path.join(root, "ladders", "*.toml"))):
            out.update(_rungs(path, _read(path)))
    for sc in out.values():
        sc["rule"] = rule_of(sc)  # made once; a rule that does not fit its terrain is refused before any run
    return out


def overrides_of(scenario: dict, controller: str) -> list[str]:
    """A scenario's config settings and the controller's, as "key=value" strings; the
    prescribed wave (sine) takes a turn as its bias, not the neural field's descending
    signals, which it never reads (so they are left out of its runs)."""
    sets = []
    for section, values in scenario.get("config", {}).items():
        if controller == "sine" and section == "descending":
            continue
        for key, value in values.items():
            sets.append(f"{section}.{key}={json.dumps(value)}")
    sets += CONTROLLERS[controller]
    turn = scenario.get("scenario", {}).get("turn")
    if controller == "sine" and turn is not None:
        sets += ['control.pattern="turn"', f"control.bias={turn}"]
    return sets


def feature_course(t) -> tuple[list[list[float]], float]:
    """The course through the feature of terrain ``t`` (a ``config.Terrain``) as a
    polyline, and how far along it the feature ends (the whole body is past it when the
    tail ring is): a channel's centreline to the bend's exit, else the line y = 0 from x
    = -1 m to the step's edge, or the far end of the bumps, the rough ground or the
    friction patch."""
    from wormfield.mechanics.terrain import bend_centreline

    if t.kind == "bend":
        path, end = bend_centreline(t.radius, t.at_x, t.angle_deg)
        return path.round(6).tolist(), round(end, 6)
    ends = {"step": t.at_x, "bumps": t.end_x, "rough": t.end_x, "patch": t.at_x + t.length}
    if t.kind not in ends:
        raise InputError(f"terrain.kind = {t.kind!r} has no feature to pass; a 'past' rule needs "
                         "step, bumps, rough, patch or bend")
    return [[-1.0, 0.0], [ends[t.kind] + 10.0, 0.0]], ends[t.kind] + 1.0


def rule_of(scenario: dict) -> dict:
    """The scenario's success rule as ``wormfield.metrics.judge`` takes it, with its
    ``text`` in words."""
    meta = scenario["scenario"]
    rule = dict(meta["success"])
    kind = rule.pop("rule", None)
    within = rule.get("within_s", meta.get("duration", 20.0))
    if isinstance(within, bool) or not isinstance(within, (int, float)) or not within > 0:
        raise InputError(f"scenario.success.within_s = {within!r}: must be a number of seconds > 0")
    out = dict(kind=kind, within_s=float(within))
    if kind == "past":
        t = config.load(None, overrides_of(scenario, "open_loop")).terrain
        out["path"], out["distance_m"] = feature_course(t)
        if t.kind == "bend":
            ex, ey = out["path"][-2]  # where the arc ends
            out["text"] = f"tail ring out of the bend (its exit at ({ex:.2f}, {ey:.2f}) m)"
        else:
            out["text"] = f"tail ring past x = {out['distance_m'] - 1.0:.2f} m"
    elif kind == "forward":
        d = rule.get("distance_m")
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not d > 0:
            raise InputError(f"scenario.success.distance_m = {d!r}: a 'forward' rule needs a distance in m > 0")
        out["distance_m"], out["text"] = float(d), f"tail ring {d:g} m forward"
    elif kind == "heading":
        a = rule.get("heading_deg", meta.get("turn") and math.copysign(30.0, meta["turn"]))
        if isinstance(a, bool) or not isinstance(a, (int, float)) or a == 0:
            raise InputError(f"scenario.success.heading_deg = {a!r}: a 'heading' rule needs an angle in deg, "
                             "+ to the left")
        out["heading_deg"] = float(a)
        out["text"] = f"turned {abs(a):g} deg {'left' if a > 0 else 'right'}"
    else:
        raise InputError(f"scenario.success.rule = {kind!r}: must be 'past', 'forward' or 'heading'")
    out["text"] += f" within {within:g} s"
    return out


def refuse_overridden(sets, name: str, scenario: dict, controller: str, what: str) -> None:
    """What a scenario and a controller set is what they are, and their settings come
    after the user's: a user's setting ``sets`` ("key=value") of one of their keys would
    be overridden without a word, so it is an InputError naming the key (``what``: where
    the user gave it)."""
    given = {item.split("=", 1)[0].strip() for item in sets}
    clash = sorted(given & {item.split("=", 1)[0].strip() for item in overrides_of(scenario, controller)})
    if clash:
        raise InputError(f"{what} {clash[0]}: scenario {name!r} with controller {controller!r} sets it itself (it "
                         "is part of what they are); leave it to them, or run only the scenarios and controllers "
                         "that leave it alone")


def seed_sets(seed: int) -> list[str]:
    """A run's seed as config overrides: it draws the start (``world.start_jitter_*``),
    and the random ground (``terrain.seed``; only rough ground has one), so that a rough
    scenario's seeds cross different ground rather than the same patch with other field
    noise (the patch decides more: over ground seeds 1 to 6 the open loop's speed on 2 cm
    rough ground ran from 1.08 to 3.09 BL/min, sensors/CALIBRATION.md, "The feedback
    gains"); the field's noise draws from ``simulation.seed``. First in a run's
    overrides, so that a ``--set terrain.seed=K`` or a scenario's own seed holds the
    ground fixed."""
    return [f"terrain.seed={seed}", f"world.start_jitter_m={JITTER_M}", f"world.start_jitter_deg={JITTER_DEG}"]


def seeds_of(count: int) -> list[int]:
    """The suite's held-out seeds."""
    return list(range(HELD_OUT_SEED, HELD_OUT_SEED + count))


def _selected(scenarios: dict, only) -> dict:
    if not only:
        return scenarios
    unknown = [n for n in only if n not in scenarios and not any(n == sc.get("ladder", {}).get("name")
                                                                  for sc in scenarios.values())]
    if unknown:
        raise InputError(f"--scenario {unknown[0]!r}: not a scenario or ladder of the suite; allowed: "
                         + ", ".join(sorted(scenarios)))
    return {k: v for k, v in scenarios.items() if k in only or v.get("ladder", {}).get("name") in only}


def plan(suite: str, quick: bool, out: str, seeds: int | None, duration: float | None,
         arch: str = "cpu", precision: str = "f32", sets=(), only=(), controllers=None,
         trained_on: dict | None = None) -> list[dict]:
    """The jobs: every scenario x controller x held-out seed, each ``duration`` simulated
    seconds (default: the scenario's ``duration``, else 20 s; ``QUICK_DURATION`` with ``quick``), over
    ``seeds`` seeds (default: the scenario's ``seeds``, else ``SEEDS``; 1 with ``quick``),
    and the trained controller on its training seeds in its training scenarios
    (``trained_on``: ``{"controller", "seeds", "scenarios"}``, default the shipped gains'
    ``sensors.params.TRAINED_ON``, ``trained_of(TUNE_DIR)`` a search's; none with
    ``quick``). ``only``: scenario or ladder names (default all of the suite);
    ``controllers``: names of ``CONTROLLERS`` (default all). ``sets``: config overrides
    ("key=value") for every run, a variant of the body, the field or the readout to
    compare: after the suite's field noise (``NOISE``, so that they may change it), before
    the scenario's and the controller's own settings, whose keys they may not set
    (``refuse_overridden``). A bad one is an ``InputError`` before any run."""
    from wormfield.sensors.params import TRAINED_ON

    trained_on = TRAINED_ON if trained_on is None else trained_on
    sets = list(sets)
    if seeds is not None and seeds < 1:
        raise InputError(f"seeds = {seeds}: must be at least 1")
    if duration is not None and not duration > 0:  # 0 must not read as "the scenario's"
        raise InputError(f"duration = {duration}: must be a number of seconds > 0")
    config.load(None, sets)  # the variant alone must be a valid config
    controllers = list(controllers or CONTROLLERS)
    for c in controllers:
        if c not in CONTROLLERS:
            raise InputError(f"controller {c!r}: must be one of {', '.join(CONTROLLERS)}")
    scenarios = _selected(load_scenarios(suite), only)
    if quick:
        scenarios = {k: v for k, v in scenarios.items() if k in QUICK_SCENARIOS} or dict(list(scenarios.items())[:2])
    jobs = []
    for name, sc in scenarios.items():
        length = duration or (QUICK_DURATION if quick else float(sc["scenario"].get("duration", 20.0)))
        count = seeds or (1 if quick else sc["scenario"].get("seeds", SEEDS))
        rule = sc["rule"]
        for ctrl in controllers:
            refuse_overridden(sets, name, sc, ctrl, "--set")
            runs = [(s, HELD_OUT) for s in seeds_of(count)]
            if not quick and ctrl == trained_on["controller"] and name in trained_on["scenarios"]:
                runs += [(s, TRAINING) for s in trained_on["seeds"] if s not in seeds_of(count)]
            for seed, kind in runs:
                jobs.append(dict(scenario=name, controller=ctrl, seed=seed, seed_set=kind, duration=length,
                                 arch=arch, precision=precision, rule=rule,
                                 overrides=seed_sets(seed) + [NOISE] + sets + overrides_of(sc, ctrl),
                                 mcap=os.path.join(out, "runs", f"{name}__{ctrl}__s{seed}.mcap")))
    return jobs


def trained_of(folder: str) -> dict:
    """What a ``wormfield tune`` search in ``folder`` was trained on (its ``tune.toml``)."""
    from .tune import read_tune

    path = os.path.join(folder, "tune.toml")
    if not os.path.isfile(path):
        raise InputError(f"--trained-on {folder!r}: holds no tune.toml (a folder `wormfield tune --out` wrote)")
    spec = read_tune(path)
    return dict(controller=spec["controller"], seeds=tuple(spec["seeds"]), scenarios=tuple(spec["scenarios"]))


STATS = ("speed_bl_min", "speed_m_s", "slip", "heading_change_deg", "turning_radius_bl", "forward_m",
         "cost_of_transport", "mean_power_w", "time_to_pass_s", "rule_margin", "largest_roll_deg",
         "largest_pitch_deg")


def aggregate(results: list[dict]) -> list[dict]:
    """A row per scenario, controller and seed set: the runs' share that succeeded and
    passed (in any time), each measure's mean and spread (``_sd``) over seeds; the time
    to pass over the runs that passed."""
    rows = {}
    for r in results:
        rows.setdefault((r["scenario"], r["controller"], r.get("seed_set", HELD_OUT)), []).append(r)
    out = []
    for (sc, ctrl, kind), rs in rows.items():
        def stat(key):
            v = [x[key] for x in rs if isinstance(x.get(key), (int, float)) and not math.isnan(x[key])]
            if not v:
                return float("nan"), float("nan")
            return statistics.fmean(v), (statistics.stdev(v) if len(v) > 1 else 0.0)
        row = dict(scenario=sc, controller=ctrl, seed_set=kind, runs=len(rs),
                   seeds=sorted(x["seed"] for x in rs), rule=rs[0].get("rule_text", ""),
                   margin_unit=rs[0].get("margin_unit", ""),
                   success=sum(x["success"] for x in rs) / len(rs),
                   passed=sum(not math.isnan(x["time_to_pass_s"]) for x in rs) / len(rs))
        for key in STATS:
            row[key], row[key + "_sd"] = stat(key)
        out.append(row)
    return out


def relative_speeds(rows: list[dict]) -> dict:
    """Speed on each scenario as a fraction of the same controller's flat speed (held-out seeds)."""
    flat = {r["controller"]: r["speed_bl_min"] for r in rows if r["scenario"] == "flat" and r["seed_set"] == HELD_OUT}
    return {(r["scenario"], r["controller"], r["seed_set"]): r["speed_bl_min"] / flat[r["controller"]]
            for r in rows if r["controller"] in flat and flat[r["controller"]] > 0}


def ladders(rows: list[dict], scenarios: dict) -> list[dict]:
    """Per ladder and controller (held-out seeds): the rungs in order with their share of
    success, and the headline: the hardest rung passed in at least ``PASS_SHARE`` of its
    runs with every easier rung passed too (None: not the first), and the first rung not
    passed with its mean margin (how far short)."""
    by = {}
    for r in rows:
        lad = scenarios.get(r["scenario"], {}).get("ladder")
        if lad is None or r["seed_set"] != HELD_OUT:
            continue
        by.setdefault((lad["name"], r["controller"]), []).append((lad["index"], lad, r))
    out = []
    for (name, ctrl), items in by.items():
        items.sort(key=lambda item: item[0])
        hardest, failed = None, None
        for _, lad, r in items:
            if failed is None and r["success"] >= PASS_SHARE - 1e-9:
                hardest = lad["rung"]
            elif failed is None:
                failed = (lad["rung"], r["rule_margin"], r["margin_unit"])
        out.append(dict(ladder=name, controller=ctrl, key=items[0][1]["key"], unit=items[0][1]["unit"],
                        rungs=[lad["rung"] for _, lad, _ in items], success=[r["success"] for _, _, r in items],
                        speed_bl_min=[r["speed_bl_min"] for _, _, r in items], runs=[r["runs"] for _, _, r in items],
                        hardest=hardest, first_failed=failed))
    return out


def _opt(v, fmt):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def _seeds_text(row: dict) -> str:
    s = row["seeds"]
    span = f"{s[0]}-{s[-1]}" if len(s) > 2 and s == list(range(s[0], s[-1] + 1)) else ", ".join(map(str, s))
    return f"{row['seed_set']} {span}"


def markdown(rows: list[dict], scenarios: dict | None = None) -> str:
    rel = relative_speeds(rows)
    out = ["| scenario | controller | seeds | success | speed (BL/min) | speed (m/s) | vs flat | slip | heading change (deg) "
           "| turning radius (BL) | time to pass (s) | margin | largest roll / pitch (deg) | mean power (W) | rule |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        vs = rel.get((r["scenario"], r["controller"], r["seed_set"]))
        out.append(f"| {r['scenario']} | {r['controller']} | {_seeds_text(r)} | {100 * r['success']:.0f} % | "
                   f"{r['speed_bl_min']:.2f} ± {r['speed_bl_min_sd']:.2f} | {_opt(r['speed_m_s'], '.3f')} | "
                   f"{'-' if vs is None else f'{100 * vs:.0f} %'} | {_opt(r['slip'], '.2f')} | "
                   f"{r['heading_change_deg']:.1f} ± {r['heading_change_deg_sd']:.1f} | "
                   f"{_opt(r['turning_radius_bl'], '.1f')} | "
                   f"{_opt(r['time_to_pass_s'], '.1f')} ({100 * r['passed']:.0f} %) | "
                   f"{_opt(r['rule_margin'], '+.2f')} {r['margin_unit']} | "
                   f"{_opt(r['largest_roll_deg'], '.1f')} / {_opt(r['largest_pitch_deg'], '.1f')} | "
                   f"{_opt(r['mean_power_w'], '.2f')} | {r['rule']} |")
    if scenarios is not None and ladders(rows, scenarios):
        out += ["", ladder_markdown(ladders(rows, scenarios))]
    return "\n".join(out)


def ladder_markdown(items: list[dict]) -> str:
    out = [f"| ladder | controller | rungs (success, held-out seeds) | hardest passed (>= {PASS_SHARE * 6:.0f} of 6) "
           "| first not passed: mean margin |", "|---|---|---|---|---|"]
    for it in items:
        rungs = ", ".join(f"{v:g}: {100 * s:.0f} %" for v, s in zip(it["rungs"], it["success"]))
        short = "-" if it["first_failed"] is None else (
            f"{it['first_failed'][0]:g}: {_opt(it['first_failed'][1], '+.2f')} {it['first_failed'][2]}")
        out.append(f"| {it['ladder']} ({it['key']}, {it['unit']}) | {it['controller']} | {rungs} | "
                   f"{'none' if it['hardest'] is None else format(it['hardest'], 'g')} | {short} |")
    return "\n".join(out)


def provenance(sets=()) -> dict:
    """The code the suite ran (``workers.code_version``: version, commit, "+changes") and
    a hash of the config every run starts from (the embedded default with the suite's
    ``--set``)."""
    from .workers import code_version

    base = config.to_toml(config.load(None, list(sets)))
    return dict(commit=code_version(), config_hash=hashlib.sha256(base.encode()).hexdigest()[:12])


def write(results: list[dict], out: str, command: str, wall_s: float | None = None, sets=()) -> dict:
    data = dict(command=command, **provenance(sets), wall_s=wall_s, runs=results, table=aggregate(results))
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "results.json"), "w") as fh:
        json.dump(data, fh, indent=1, default=str)
    with open(os.path.join(out, "results.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=[k for k in results[0] if k != "trajectory"])
        w.writeheader()
        for r in results:
            w.writerow({k: v for k, v in r.items() if k != "trajectory"})
    return report(out)


def worker_minutes(runs: list[dict]) -> float:
    """The runs' wall time summed over the workers, min: each run's share of its unit's
    (``wall_s``), so a suite resumed in parts is counted whole."""
    shares = [r.get("wall_s") for r in runs]
    return sum(w for w in shares if isinstance(w, (int, float)) and math.isfinite(w)) / 60


def report(out: str) -> dict:
    """``DIR/results.md`` and the figures, made again from ``DIR/results.json``."""
    path = os.path.join(out, "results.json")
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such file (a folder `wormfield bench --out` wrote)")
    try:
        with open(path) as fh:
            data = json.load(fh)
        rows, runs = data["table"], data["runs"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InputError(f"{path}: not the results of a suite ({type(e).__name__}: {e})") from None
    scenarios = load_scenarios("all")
    md = markdown(rows, scenarios)
    wall = "" if data.get("wall_s") is None else f", {data['wall_s'] / 60:.1f} min of wall time"
    wall += f"; its {len(runs)} runs {worker_minutes(runs):.0f} worker-minutes"
    with open(os.path.join(out, "results.md"), "w") as fh:
        fh.write(f"Made by `{data['command']}` at commit {data['commit']}, config {data['config_hash']}{wall}\n\n"
                 f"{md}\n")
    from .suite_plots import plots

    files = plots(runs, rows, out, scenarios)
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
                        if not isinstance(row, dict):
                            raise TypeError
                    except (ValueError, KeyError, TypeError):
                        raise InputError(f"{self.path}, line {number}: not a row of the suite ({line[:60]!r}); "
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

