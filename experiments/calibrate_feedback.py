"""Calibrate the sensor feedback gains with the benchmark machinery:

    python -m experiments.calibrate_feedback [--duration S] [--out FILE.json]

Runs the neural controller on flat ground, bumps and 1 cm rough ground for a grid of
contact and strain gains into Ia (and the open loop), two processes at a time, and
prints the forward speed (body lengths per minute, negative: backward) per terrain and the ratio of the rough terrains'
speed to flat. The gains chosen for ``bench``'s "feedback" controller come from here
(see the issue notes and README for the table this printed).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import tempfile

from .bench import load_scenarios, overrides_of
from .workers import execute

TERRAINS = ("flat", "bumps", "rough_1cm")
CONTACT_IA = (0.0, 0.3, 0.6)
STRAIN_IA = (0.0, 0.5)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    scenarios = load_scenarios("terrain")
    tmp = tempfile.mkdtemp()
    jobs = []
    for (c, s), terrain in itertools.product(itertools.product(CONTACT_IA, STRAIN_IA), TERRAINS):
        gains = [] if c == s == 0 else ["sensors.feedback=true", f"sensors.contact_Ia={c}", f"sensors.strain_Ia={s}"]
        jobs.append(dict(scenario=terrain, controller="open_loop", seed=0, duration=args.duration, arch="cpu",
                         precision="f32", overrides=overrides_of(scenarios[terrain], "open_loop") + gains
                         + ["fields.noise_std=0.005"],
                         mcap=os.path.join(tmp, f"{terrain}_{c}_{s}.mcap"), gains=(c, s)))
    results = execute(jobs, workers=2, progress=lambda m: None)
    table = {}
    for job, r in zip(jobs, results):
        table.setdefault(job["gains"], {})[job["scenario"]] = r["speed_bl_min"]
    print(f"{'contact_Ia':>10} {'strain_Ia':>9} " + " ".join(f"{t:>10}" for t in TERRAINS) + "  worst/flat")
    for (c, s), speeds in table.items():
        worst = min(speeds[t] for t in TERRAINS[1:]) / speeds["flat"] if speeds["flat"] > 0 else float("nan")
        print(f"{c:10.2f} {s:9.2f} " + " ".join(f"{speeds[t]:10.2f}" for t in TERRAINS) + f"  {worst:10.2f}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({f"{c},{s}": v for (c, s), v in table.items()}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
