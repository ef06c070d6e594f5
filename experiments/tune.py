"""A search over controller parameters against the suite's metrics (``wormfield tune TUNE.toml``).

A tune file:

    [tune]
    scenarios = ["flat", "rough"]     # the suite's scenarios (experiments/scenarios/) to score on
    controller = "feedback"           # the suite controller whose settings the search starts from
    seeds = [0, 1]                    # the seeds (and rough grounds) scored; keep others for reporting
    duration = 10.0                   # optional: simulated s per run (default: each scenario's)
    trials = 20                       # trials in all; a rerun with a larger number goes on
    parallel = 2                      # trials run side by side (their runs batched together)
    sampler = "tpe"                   # "tpe", "cmaes" or "random" (Optuna's)
    sampler_seed = 0
    direction = "maximize"            # or "minimize"
    [tune.objective]                  # the score: the sum of weight x metric, each averaged
    speed_bl_min = 1.0                #   over the scenarios' seeds, then over the scenarios
    success = 2.0
    [tune.params]                     # dotted config keys, each {low, high} and optionally log = true
    "sensors.contact_Ip" = {low = 0.0, high = 2.0}
    "sensors.strain_Ia" = {low = -2.0, high = 0.0}
    [config]                          # optional: settings for every run, as config sections
    fields = {noise_std = 0.005}

Each trial runs every scenario x seed with the controller's settings and the trial's
values (last, so they win); a run's metrics are the suite's (``workers.result_row``).
The first trial is the starting point, the values the config already has (the
hand-found ones) where they lie within the bounds, so the table shows what the search
gained. Trials run on the sweeps' machinery (``experiments/workers.py``), local or on
Ray.

The folder: ``DIR/tune.toml`` (the tune file as last run), ``DIR/study.journal``
(Optuna's journal of every trial: what a rerun resumes from), ``DIR/trials.csv`` (a row
per trial: its values, score, each scenario's metrics, its state) and ``DIR/best.toml``
(the best trial's config: the controller's settings and its values, without a
scenario's, for ``wormfield run`` or as a suite ``--set``). A rerun goes on to
``trials``; trials a stop interrupted, or whose worker failed (killed, timed out), are
run again. A search that changed (other scenarios, seeds, objective, bounds, config) is
refused, naming what changed, unless ``force``: then the old journal and table are kept
beside the new ones.
"""

from __future__ import annotations

import csv
import math
import os
import statistics
import time
import tomllib

from ..config import ConfigError, load, read_toml
from . import bench
from .folder_lock import folder_lock
from .sweep import _flat, _is_number, _toml_literal
from .sweep import _typed as _sweep_typed
from .workers import worker_failed

TUNE_KEYS = {"scenarios", "controller", "seeds", "duration", "trials", "parallel", "sampler", "sampler_seed",
             "direction", "objective", "params"}
OBJECTIVE_METRICS = ("speed_bl_min", "forward_m", "distance_m", "heading_change_deg", "largest_roll_deg",
                     "success", "passed", "flipped", "stuck", "rule_margin")
SAMPLERS = ("tpe", "cmaes", "random")
BUDGET_KEYS = ("tune.trials", "tune.parallel")  # may change between runs of one search


def _typed(tu: dict, key: str, check, allowed: str, default):
    return _sweep_typed(tu, key, check, allowed, default, table="tune")


def read_tune(path: str) -> dict:
    """Parse and check a tune file; the configs at both ends of every bound are validated."""
    data = read_toml(path, "tune file")
    for top in data:
        if top not in ("tune", "config"):
            raise ConfigError(f"[{top}]: not a known table of a tune file; allowed: tune, config")
    tu = data.get("tune", {})
    if not isinstance(tu, dict):
        raise ConfigError(f"tune = {tu!r}: must be a table ([tune])")
    for key in tu:
        if key not in TUNE_KEYS:
            raise ConfigError(f"tune.{key}: not a known key; allowed: {', '.join(sorted(TUNE_KEYS))}")
    known = bench.load_scenarios("all")
    scenarios = _typed(tu, "scenarios", lambda v: isinstance(v, list) and v and all(isinstance(s, str) for s in v),
                       "a non-empty list of scenario names", None)
    if scenarios is None:
        raise ConfigError(f"tune.scenarios: missing; give the suite's scenarios to score on ({', '.join(known)})")
    for s in scenarios:
        if s not in known:
            raise ConfigError(f"tune.scenarios: {s!r} is not a scenario; allowed: {', '.join(known)}")
    controller = _typed(tu, "controller", lambda v: v in bench.CONTROLLERS,
                        f"one of {', '.join(bench.CONTROLLERS)}", "feedback")
    seeds = _typed(tu, "seeds", lambda v: isinstance(v, list) and v and all(
        isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in v), "a non-empty list of integers >= 0", [0])
    duration = _typed(tu, "duration", lambda v: _is_number(v) and v > 0, "a number of seconds > 0", None)
    whole = lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1
    trials = _typed(tu, "trials", whole, "an integer >= 1", 20)
    parallel = _typed(tu, "parallel", whole, "an integer >= 1", 2)
    sampler = _typed(tu, "sampler", lambda v: v in SAMPLERS, f"one of {', '.join(SAMPLERS)}", "tpe")
    sampler_seed = _typed(tu, "sampler_seed", lambda v: isinstance(v, int) and not isinstance(v, bool),
                          "an integer", 0)
    direction = _typed(tu, "direction", lambda v: v in ("maximize", "minimize"), "maximize or minimize", "maximize")
    objective = _typed(tu, "objective", lambda v: isinstance(v, dict) and v,
                       "a table of metric = weight ([tune.objective])", None)
    if objective is None:
        raise ConfigError(f"tune.objective: missing; give metric = weight pairs of {', '.join(OBJECTIVE_METRICS)}")
    for m, w in objective.items():
        if m not in OBJECTIVE_METRICS:
            raise ConfigError(f"tune.objective.{m}: not a metric; allowed: {', '.join(OBJECTIVE_METRICS)}")
        if not _is_number(w) or not math.isfinite(w):
            raise ConfigError(f"tune.objective.{m} = {w!r}: must be a number (the metric's weight)")
    params = _typed(tu, "params", lambda v: isinstance(v, dict) and v, "a table of dotted config keys "
                    "([tune.params])", None)
    if params is None:
        raise ConfigError("tune.params: missing; give the dotted config keys to search, each {low, high}")
    inline_config = data.get("config", {})
    if not isinstance(inline_config, dict) or not all(isinstance(v, dict) for v in inline_config.values()):
        raise ConfigError("[config]: must hold config sections as tables, e.g. fields = {noise_std = 0.005}")
    inline = [f"{sec}.{k}={_toml_literal(v)}" for sec, vals in inline_config.items() for k, v in vals.items()]
    for s in scenarios:
        bench.refuse_overridden(inline, s, known[s], controller, "[config]")
    settings = inline + bench.CONTROLLERS[controller]
    bounds = {}
    for key, spec in params.items():
        if not isinstance(spec, dict) or not {"low", "high"} <= set(spec) <= {"low", "high", "log"}:
            raise ConfigError(f"tune.params.{key} = {spec!r}: must be {{low, high}} and optionally log = true")
        low, high, log = spec["low"], spec["high"], spec.get("log", False)
        if not (_is_number(low) and _is_number(high) and low < high):
            raise ConfigError(f"tune.params.{key}: low = {low!r}, high = {high!r}: must be numbers with low < high")
        if not isinstance(log, bool) or (log and low <= 0):
            raise ConfigError(f"tune.params.{key}.log = {log!r}: must be true or false, and true only for low > 0")
        for end in (low, high):
            load(None, settings + [f"{key}={float(end)!r}"])  # raises ConfigError naming the key
        bounds[key] = (float(low), float(high), log)
    with open(path) as fh:
        text = fh.read()
    return dict(scenarios={s: known[s] for s in scenarios}, controller=controller, seeds=seeds, duration=duration,
                trials=trials, parallel=parallel, sampler=sampler, sampler_seed=sampler_seed, direction=direction,
                objective=dict(objective), bounds=bounds, settings=settings, text=text)


def starting_point(spec: dict) -> dict | None:
    """The values the controller's config already has for the searched keys, or None
    where one lies outside its bounds."""
    cfg = load(None, spec["settings"])
    point = {}
    for key, (low, high, _) in spec["bounds"].items():
        section, name = key.split(".", 1)
        value = getattr(getattr(cfg, section), name)
        if not (_is_number(value) and low <= value <= high):
            return None
        point[key] = float(value)
    return point


def trial_jobs(spec: dict, number: int, values: dict, out: str, arch: str, precision: str) -> list[dict]:
    """One trial's runs: every scenario x seed, the trial's values last."""
    from .workers import job_key

    sets = [f"{k}={v!r}" for k, v in values.items()]
    jobs = []
    for name, sc in spec["scenarios"].items():
        length = spec["duration"] or float(sc["scenario"].get("duration", 20.0))
        for seed in spec["seeds"]:
            job = dict(scenario=name, controller=spec["controller"], seed=seed, duration=length, arch=arch,
                       precision=precision, rule=sc["rule"], trial=number,
                       overrides=bench.seed_sets(seed) + spec["settings"] + bench.overrides_of(sc, spec["controller"])
                       + [bench.NOISE] + sets,
                       mcap=os.path.join(out, "runs", f"t{number}_{name}_s{seed}.mcap"))
            job["key"] = job_key(job)
            jobs.append(job)
    return jobs


def score(spec: dict, rows: list[dict]) -> tuple[float, dict, str]:
    """A trial's score from its runs' rows: each objective metric averaged over each
    scenario's seeds, then over the scenarios, weighted and summed; with each
    scenario's means ("scenario:metric") and the first error ("" when none; the score
    is then NaN)."""
    errors = [r["error"] for r in rows if r["error"]]
    per = {}
    for name in spec["scenarios"]:
        mine = [r for r in rows if r["scenario"] == name]
        for m in spec["objective"]:
            vals = [float(r[m]) for r in mine]
            per[f"{name}:{m}"] = statistics.fmean(vals)
    total = sum(w * statistics.fmean(per[f"{s}:{m}"] for s in spec["scenarios"]) for m, w in spec["objective"].items())
    if errors or not math.isfinite(total):
        return float("nan"), per, errors[0] if errors else "a metric is not a number"
    return total, per, ""


def _sampler(spec: dict, resumed_at: int = 0):
    """The named sampler, seeded with ``sampler_seed`` and the number of trials already
    in the journal: a resumed search draws on, rather than redrawing its first values."""
    import optuna

    seed = spec["sampler_seed"] + 7919 * resumed_at
    if spec["sampler"] == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed)
    if spec["sampler"] == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed)


def _changes(old_text: str, new_text: str) -> list[str]:
    old, new = _flat(tomllib.loads(old_text)), _flat(tomllib.loads(new_text))
    return [f"{k}: {old.get(k, '(none)')!r} -> {new.get(k, '(none)')!r}" for k in sorted(set(old) | set(new))
            if k not in BUDGET_KEYS and old.get(k) != new.get(k)]


def _open_study(spec: dict, out: str, force: bool, progress):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    from .appended import drop_torn_tail

    journal, stored = os.path.join(out, "study.journal"), os.path.join(out, "tune.toml")
    if os.path.exists(journal) and os.path.exists(stored):
        changed = _changes(open(stored).read(), spec["text"])
        if changed and not force:
            raise ConfigError(f"{out}: the search changed since its trials were run ({', '.join(changed)}); give "
                              f"--force to start it again (the old journal and table are kept beside), or another --out")
        if changed:
            stamp = time.strftime("%Y%m%d-%H%M%S")
            for name in ("study.journal", "trials.csv"):
                if os.path.exists(os.path.join(out, name)):
                    os.replace(os.path.join(out, name), os.path.join(out, f"{name}.before-{stamp}"))
            progress(f"the search changed ({', '.join(changed)}); the old journal and table are kept beside")
    os.makedirs(out, exist_ok=True)
    with open(stored, "w") as fh:
        fh.write(spec["text"])
    # a stop during the journal's append leaves its last line torn: Optuna reads past it,
    # but glues the next line onto it and then cannot read the journal at all; dropped,
    # the operation it held is undone (a trial told complete is again interrupted, and runs again)
    drop_torn_tail(journal, progress)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(study_name="tune", storage=JournalStorage(JournalFileBackend(journal)),
                                sampler=_sampler(spec), direction=spec["direction"], load_if_exists=True)
    study.sampler = _sampler(spec, len(study.trials))
    if not study.trials and (start := starting_point(spec)) is not None:
        study.enqueue_trial(start, user_attrs={"start": True})
    rerun = reruns(study)
    for t in study.trials:
        # interrupted by a stop, or a worker that failed (killed, timed out; not the run's
        # own failure): those values again, once per rerun of the command
        interrupted = t.state == optuna.trial.TrialState.RUNNING
        if interrupted:
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)
        if t.number not in rerun and (interrupted or worker_failed(t.user_attrs.get("error", ""))):
            study.enqueue_trial(t.params, user_attrs={"start": bool(t.user_attrs.get("start")), "rerun_of": t.number})
    return study


def reruns(study) -> dict:
    """{trial number: the number of the trial that runs its values again}."""
    return {t.user_attrs["rerun_of"]: t.number for t in study.trials if "rerun_of" in t.user_attrs}


def evaluated(study) -> list:
    """The trials that ran to an end and count toward the budget: complete, or failed by
    their runs; not those run again (a stop interrupted them, or their worker failed)."""
    import optuna

    rerun = reruns(study)
    return [t for t in study.trials if t.number not in rerun and (
        t.state == optuna.trial.TrialState.COMPLETE
        or (t.state == optuna.trial.TrialState.FAIL and "error" in t.user_attrs))]


def write_trials(spec: dict, study, out: str) -> None:
    """``DIR/trials.csv``, rewritten whole from the journal, atomically."""
    per_keys = [f"{s}:{m}" for s in spec["scenarios"] for m in spec["objective"]]
    fields = ["trial", "state", "score", *spec["bounds"], *per_keys, "start", "error"]
    tmp = os.path.join(out, "trials.csv.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        rerun_as = reruns(study)
        for t in study.trials:
            error = t.user_attrs.get("error", "")
            if t.number in rerun_as:
                why = error or "interrupted by a stop"
                error = f"{why}; run again as trial {rerun_as[t.number]}"
            row = dict(trial=t.number, state=t.state.name.lower(), score="" if t.value is None else t.value,
                       start=bool(t.user_attrs.get("start")), error=error, **t.params)
            row.update(t.user_attrs.get("per", {}))
            w.writerow(row)
    os.replace(tmp, os.path.join(out, "trials.csv"))


def write_best(spec: dict, best, out: str) -> str:
    from ..config import to_toml

    path = os.path.join(out, "best.toml")
    sets = spec["settings"] + [f"{k}={v!r}" for k, v in best.params.items()]
    with open(path, "w") as fh:
        fh.write(f"# wormfield tune: trial {best.number}, score {best.value:.6g} ({spec['direction']})\n")
        fh.write(f"# trained on seeds {spec['seeds']} of {', '.join(spec['scenarios'])} (tune.toml beside it; "
                 "`wormfield bench --trained-on` this folder reports them beside the held-out seeds)\n")
        fh.write(to_toml(load(None, sets)))
    return path


def run_tune(spec: dict, out: str, workers: int = 2, batch: int = 8, backend: str = "local",
             address: str | None = None, timeout_s: float | None = None, force: bool = False,
             arch: str = "cpu", precision: str = "f32", progress=print) -> dict:
    """Run trials until ``spec["trials"]`` have run to an end (``evaluated``), ``parallel``
    at a time; returns {"best": FrozenTrial or None, "trials": how many ran to an end}."""
    import optuna

    from .workers import UNIT_TIMEOUT_S, check_ray_address, run_jobs

    if backend == "ray" and address:
        check_ray_address(address)  # before the folder is touched
    with folder_lock(out, "wormfield tune"):  # one command at a time in a folder
        study = _open_study(spec, out, force, progress)
        finished = lambda: len(evaluated(study))
        write_trials(spec, study, out)
        progress(f"{finished()} of {spec['trials']} trials done")
        while finished() < spec["trials"]:
            asked = []
            for _ in range(min(spec["parallel"], spec["trials"] - finished())):
                trial = study.ask({k: optuna.distributions.FloatDistribution(lo, hi, log=log)
                                   for k, (lo, hi, log) in spec["bounds"].items()})
                asked.append((trial, trial_jobs(spec, trial.number, trial.params, out, arch, precision)))
            rows = {}

            def on_row(job, res):
                rows[job["key"]] = res
                if os.path.exists(res["mcap"]):
                    os.remove(res["mcap"])  # the trials are judged by their rows

            run_jobs([j for _, jobs in asked for j in jobs], backend=backend, workers=workers, batch=batch,
                     address=address, timeout_s=timeout_s or UNIT_TIMEOUT_S, progress=progress, on_result=on_row)
            for trial, jobs in asked:
                value, per, error = score(spec, [rows[j["key"]] for j in jobs])
                trial.set_user_attr("per", per)
                if error:
                    trial.set_user_attr("error", error)
                    study.tell(trial, state=optuna.trial.TrialState.FAIL)
                else:
                    study.tell(trial, value)
                progress(f"trial {trial.number}: " + (f"score {value:.4g}" if not error else f"failed: {error}")
                         + "  " + " ".join(f"{k}={v:.4g}" for k, v in trial.params.items()))
            write_trials(spec, study, out)
        complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
        best = study.best_trial if complete else None
        if best is not None:
            write_best(spec, best, out)
        return dict(best=best, trials=finished())
