"""Calibrate the sensor feedback gains with the benchmark machinery:

    python studies/sensors/calibrate_feedback.py [--duration S] [--gains KEY=V[,KEY=V]]
        [--terrains flat,bumps,...] [--seeds N] [--first-seed K] [--set KEY=VALUE ...]
        [--out FILE.json]

Runs the neural controller on flat ground, bumps and 1 cm rough ground (or the named
terrain scenarios of the suite, the first taken as the reference) for a grid of
contact and strain gains into Ia (and the open loop), two processes at a time, and
prints the forward speed (body lengths per minute, negative: backward; the mean over
``--seeds`` seeds, K to K + N - 1, K = ``--first-seed``, default 0; a seed draws the
rough ground too, as in the suite) per terrain, the ratio of the worst other terrain's
speed to the first's, and on how many terrains the set is faster than the open loop.
``--set``: config overrides for every run (a variant of the controller, e.g.
``control.readout_blur=0``). The gains chosen for ``bench``'s "feedback" controller
come from here (see the issue notes and README for the table this printed).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import tempfile

from wormfield import config
from wormfield.sensors.params import GAINS
from wormfield.experiments.bench import load_scenarios, overrides_of, seed_sets
from wormfield.experiments.workers import execute

TERRAINS = ("flat", "bumps@0.02", "rough@0.01")
CONTACT_IA = (0.0, 0.3, 0.6)
STRAIN_IA = (0.0, 0.5)


def gain_sets(specs: list[str]) -> list[dict]:
    """The gain sets to try: the open loop first, then each ``--gains`` set
    ("strain_Ip=0.3,contact_Ia=0.2"), or by default the grid CONTACT_IA x STRAIN_IA."""
    sets = [dict(contact_Ia=c, strain_Ia=s) for c in CONTACT_IA for s in STRAIN_IA if c or s]
    if specs:
        sets = [{k: float(v) for k, v in (item.split("=") for item in spec.split(","))} for spec in specs]
    return [{}] + sets


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--gains", action="append", default=[], metavar="KEY=V[,KEY=V]",
                    help="a set of sensors.* gains to try (repeatable; default: the contact_Ia x strain_Ia grid)")
    ap.add_argument("--terrains", default=",".join(TERRAINS),
                    help="comma-separated terrain scenarios (the first is the reference for 'worst/first')")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override for every run, before the scenario's (repeatable)")
    ap.add_argument("--seeds", type=int, default=1, help="seeds per run, K to K + N - 1 (speeds: their mean)")
    ap.add_argument("--first-seed", type=int, default=0, metavar="K",
                    help="the first seed (seeds the suite's committed results did not use, to check a choice)")
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    if args.seeds < 1:
        ap.error(f"--seeds = {args.seeds}: must be at least 1")
    if args.first_seed < 0:
        ap.error(f"--first-seed = {args.first_seed}: must be at least 0")
    try:
        config.load(None, args.set)
    except config.ConfigError as e:
        ap.error(f"--set: {e}")
    scenarios = load_scenarios("all")
    terrains = tuple(t.strip() for t in args.terrains.split(",") if t.strip())
    unknown = [t for t in terrains if t not in scenarios]
    if unknown or not terrains:
        ap.error(f"--terrains: unknown {', '.join(map(repr, unknown)) or 'none given'}; "
                 f"the terrain scenarios are {', '.join(sorted(scenarios))}")
    tmp = tempfile.mkdtemp()
    jobs = []
    runs = itertools.product(gain_sets(args.gains), terrains, range(args.first_seed, args.first_seed + args.seeds))
    for k, (gains, terrain, seed) in enumerate(runs):
        # a gain the set leaves out is 0, not the calibrated default
        sets = ["sensors.feedback=true"] + [f"sensors.{g}={gains.get(g, 0.0)}" for g in GAINS] if gains else []
        jobs.append(dict(scenario=terrain, controller="open_loop", seed=seed, duration=args.duration, arch="cpu",
                         precision="f32",
                         overrides=seed_sets(seed) + args.set + overrides_of(scenarios[terrain], "open_loop") + sets
                         + ["fields.noise_std=0.005"],
                         mcap=os.path.join(tmp, f"run{k}.mcap"), gains=gains))
    results = execute(jobs, workers=2, progress=lambda m: None)
    table = {}
    for job, r in zip(jobs, results):
        name = ",".join(f"{k}={v}" for k, v in job["gains"].items()) or "open loop"
        table.setdefault(name, {}).setdefault(job["scenario"], []).append(r["speed_bl_min"])
    table = {name: {t: sum(v) / len(v) for t, v in speeds.items()} for name, speeds in table.items()}
    ref, base = terrains[0], table["open loop"]
    print(f"{'gains':>30} " + " ".join(f"{t:>14}" for t in terrains) + f"  worst/{ref}  beats open loop")
    for name, speeds in table.items():
        rest = [speeds[t] for t in terrains[1:]] or [speeds[ref]]
        worst = min(rest) / speeds[ref] if speeds[ref] > 0 else float("nan")
        beats = sum(speeds[t] > base[t] for t in terrains)
        print(f"{name:>30} " + " ".join(f"{speeds[t]:14.2f}" for t in terrains) + f"  {worst:10.2f}  "
              f"{beats} of {len(terrains)}")
    if args.out:  # the means above, and every run's speed, heading change and flip
        runs = [dict(gains=job["gains"], terrain=job["scenario"], seed=job["seed"], speed_bl_min=r["speed_bl_min"],
                     heading_change_deg=r["heading_change_deg"], flipped=r["flipped"]) for job, r in zip(jobs, results)]
        with open(args.out, "w") as fh:
            json.dump(dict(speeds=table, runs=runs), fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
