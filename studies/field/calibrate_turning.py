"""Calibrate the turn mapping (``descending.turn_gain``) with the suite's machinery:

    python studies/field/calibrate_turning.py [--duration S] [--gains 0.05,0.1,0.3] [--set KEY=VALUE] [--out FILE.json]

The neural controller, open loop on flat ground, for each turn gain and the suite's
turn commands (0, +-0.3, +-0.6, +-0.9): forward speed (body lengths per minute), heading
change and turning radius (path length over heading change, body lengths). Runs that
differ only in the descending signals share a layout, so each gain's commands run as one
batched simulation. The goal: the radius shrinks as the command grows, for
both signs, while the worm keeps crawling.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile

from wormfield.experiments.bench import NOISE
from wormfield.experiments.workers import execute

COMMANDS = (0.0, 0.3, 0.6, 0.9, -0.3, -0.6, -0.9)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--gains", default="0.05,0.1,0.3", help="turn gains, comma separated")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override for every run, e.g. fields.sigma_e_circ=0.7 (repeatable)")
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    gains = [float(g) for g in args.gains.split(",")]
    tmp = tempfile.mkdtemp()
    jobs = [dict(scenario=f"gain {g}", controller=f"turn {c:+.1f}", seed=0, duration=args.duration, arch="cpu",
                 precision="f32", overrides=args.set + [f"descending.turn_gain={g}", f"descending.turn={c}", NOISE],
                 mcap=os.path.join(tmp, f"g{g}_t{c}.mcap"), gain=g, command=c)
            for g in gains for c in COMMANDS]
    results = execute(jobs, workers=2, batch=len(COMMANDS), progress=lambda m: None)
    table = []
    print(f"{'turn_gain':>9} {'turn':>6} {'BL/min':>7} {'heading':>8} {'radius BL':>9}")
    for job, r in zip(jobs, results):
        table.append(dict(turn_gain=job["gain"], turn=job["command"], speed_bl_min=r["speed_bl_min"],
                          heading_change_deg=r["heading_change_deg"], turning_radius_bl=r["turning_radius_bl"],
                          error=r["error"]))
        print(f"{job['gain']:9.2f} {job['command']:6.1f} {r['speed_bl_min']:7.2f} {r['heading_change_deg']:8.1f} "
              f"{r['turning_radius_bl']:9.2f}{'  ' + r['error'] if r['error'] else ''}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(table, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
