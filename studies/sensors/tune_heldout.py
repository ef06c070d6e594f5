"""A finished search's starting point and best trial on seeds the search never saw:

    python studies/sensors/tune_heldout.py DIR --seeds 3 4 5 [--workers 2] [--arch cpu] [--precision f32]

DIR is a ``wormfield tune`` folder (its ``tune.toml`` and ``trials.csv``). Both value sets
run every scenario of the search on the given seeds (and, for rough ground, the grounds
those seeds draw), on the sweeps' machinery; printed: each scenario's mean of each
objective metric and the score, as the search scores a trial.
"""

import argparse
import csv
import os
import shutil
import tempfile


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--seeds", type=int, nargs="+", required=True)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--precision", default="f32")
    a = ap.parse_args()

    from wormfield.experiments import tune
    from wormfield.experiments.workers import run_jobs

    spec = tune.read_tune(os.path.join(a.folder, "tune.toml"))
    with open(os.path.join(a.folder, "trials.csv"), newline="") as fh:
        trials = [r for r in csv.DictReader(fh) if r["state"] == "complete"]
    start = next(r for r in trials if r["start"] == "True")
    best = max(trials, key=lambda r: float(r["score"]))
    tuned = spec["seeds"]
    spec["seeds"] = a.seeds
    if set(a.seeds) & set(tuned):
        print(f"note: seeds {sorted(set(a.seeds) & set(tuned))} were in the search")
    scratch = tempfile.mkdtemp(prefix="tune_heldout_")  # the runs' MCAP files: judged by their rows
    runs = {}
    for name, row in (("start", start), ("best", best)):
        values = {k: float(row[k]) for k in spec["bounds"]}
        runs[name] = (row, tune.trial_jobs(spec, int(row["trial"]), values, scratch, a.arch, a.precision))
    rows = {}

    def on_row(job, res):
        rows[job["key"]] = res
        if os.path.exists(res["mcap"]):
            os.remove(res["mcap"])

    run_jobs([j for _, jobs in runs.values() for j in jobs], workers=a.workers, batch=8, on_result=on_row)
    shutil.rmtree(scratch, ignore_errors=True)
    print(f"seeds {a.seeds} (the search's: {tuned})")
    for name, (row, jobs) in runs.items():
        value, per, error = tune.score(spec, [rows[j["key"]] for j in jobs])
        print(f"{name:5s} (trial {row['trial']}, search score {float(row['score']):.3f}): held-out score {value:.3f}  "
              + "  ".join(f"{k} {v:.3f}" for k, v in per.items()) + (f"  error: {error}" if error else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
