"""Runs per hour of a 64-run sweep (8 w_iae x 4 turn commands x 2 seeds, the default
worm, ``--duration`` simulated seconds each), measured one after the other in one
invocation: local unbatched (one run per process, two processes at a time), local batched
(units of ``--batch`` runs, two processes at a time), and Ray on this machine (a local
Ray instance of 2 CPUs, the same units). The rows of the three must agree.

    python benchmarks/bench_sweep.py [--duration 2] [--batch 8] [--out benchmarks/results/sweep.json]

Needs Ray for its last row (pip install 'wormfield[ray]'); without it that row is skipped.
"""

import argparse
import csv
import json
import os
import shutil
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SWEEP = """
[sweep]
duration = {duration}
seeds = [0, 1]
metrics = ["speed_bl_min", "forward_m", "heading_change_deg"]
[sweep.axes]
"descending.w_iae" = {{start = 1.15, stop = 1.40, num = 8}}
"descending.turn" = [0.0, 0.3, 0.6, 0.9]
[config]
fields = {{noise_std = 0.005}}
"""


def rows_of(path):
    with open(path, newline="") as fh:
        return {r["key"]: r for r in csv.DictReader(fh)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--out", help="write the table as JSON here")
    a = ap.parse_args()

    from wormfield.experiments import sweep

    tmp = tempfile.mkdtemp()
    try:
        path = os.path.join(tmp, "s.toml")
        with open(path, "w") as fh:
            fh.write(SWEEP.format(duration=a.duration))
        spec = sweep.read_sweep(path)
        cases = [("local, unbatched", dict(backend="local", batch=1)),
                 (f"local, batches of {a.batch}", dict(backend="local", batch=a.batch))]
        try:
            import ray  # noqa: F401
            cases.append((f"ray (local instance, 2 CPUs), batches of {a.batch}", dict(backend="ray", batch=a.batch)))
        except ImportError:
            print("ray not installed: its row is skipped")
        table, tables = [], []
        for name, kw in cases:
            out = os.path.join(tmp, kw["backend"] + str(kw["batch"]))
            t0 = time.perf_counter()
            sweep.run_sweep(spec, out, workers=2, progress=lambda m: None, **kw)
            wall = time.perf_counter() - t0
            rows = rows_of(os.path.join(out, "results.csv"))
            failed = sum(1 for r in rows.values() if r["error"])
            tables.append(rows)
            table.append(dict(case=name, runs=len(rows), failed=failed, wall_s=wall, runs_per_hour=len(rows) / wall * 3600))
            print(f"{name:45s} {len(rows)} runs ({failed} failed) in {wall:6.1f} s: "
                  f"{table[-1]['runs_per_hour']:7.0f} runs / hour", flush=True)
        same = all(t == tables[0] for t in tables[1:])
        for r in table:
            r["vs_unbatched"] = r["runs_per_hour"] / table[0]["runs_per_hour"]
        print(f"rows identical across the cases: {same}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result = dict(command="python benchmarks/bench_sweep.py " + " ".join(sys.argv[1:]), duration_s=a.duration,
                  batch=a.batch, rows_identical=same, table=table)
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(result, fh, indent=1)
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
