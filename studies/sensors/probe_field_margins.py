"""The field's margins beyond the head and beyond the tail, each on its own: the climb
up 25 degrees, level ground and the turn at its largest command, by margin pair.

    python studies/sensors/probe_field_margins.py [--pairs 30:30 38:30 ...] [--seeds 100]
        [--controller feedback] [--set KEY=VALUE ...]

Each pair HEAD:TAIL (or HEAD:TAIL:BEHIND, with ``descending.turn_squeeze_behind`` for
that pair) runs the suite's ``flat``, ``slope_up@25`` and ``turn_left_09`` as ``wormfield
bench`` runs them (its seeds' start jitter and field noise, f32), with
``fields.n_axial`` = 150 + HEAD + TAIL, so that the body keeps its 150 cells. Printed, a
row a pair and seed: level speed, the climb's speed and its share of the level one, the
turn's heading change, radius and largest roll. ``--set`` applies to every run.
"""

import argparse
import os
import tempfile

DEFAULT_PAIRS = ["30:30", "38:38", "38:30", "45:30", "60:30", "30:38", "30:45", "45:34", "45:38", "52:34",
                 "60:38", "45:34:-1.0", "45:36:-1.0", "52:36:-1.0"]
SCENARIOS = ["flat", "slope_up@25", "turn_left_09"]
ON_BODY = 150  # the default field's cells on the body (fields.n_axial 210 less two margins of 30)


def pair_sets(pair: str) -> list[str]:
    parts = pair.split(":")
    if len(parts) not in (2, 3):
        raise SystemExit(f"--pairs {pair!r}: must be HEAD:TAIL or HEAD:TAIL:BEHIND")
    head, tail = int(parts[0]), int(parts[1])
    sets = [f"fields.n_axial={ON_BODY + head + tail}", f"control.field_margin_head={head}",
            f"control.field_margin_tail={tail}"]
    if len(parts) == 3:
        sets.append(f"descending.turn_squeeze_behind={float(parts[2])}")
    return sets


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", nargs="+", default=DEFAULT_PAIRS)
    ap.add_argument("--seeds", nargs="+", type=int, default=[100])
    ap.add_argument("--controller", default="feedback", choices=["open_loop", "feedback"])
    ap.add_argument("--set", dest="sets", action="append", default=[])
    a = ap.parse_args()

    from wormfield.experiments import bench, workers

    with tempfile.TemporaryDirectory() as tmp:
        jobs = []
        for pair in a.pairs:
            out = os.path.join(tmp, pair.replace(":", "_"))
            for job in bench.plan("all", False, out, 1, None, sets=pair_sets(pair) + a.sets, only=SCENARIOS,
                                  controllers=[a.controller]):
                if job["seed_set"] != bench.HELD_OUT:
                    continue
                for seed in a.seeds:  # the planned seed's start and ground swapped for each seed's
                    own = bench.seed_sets(seed) + job["overrides"][len(bench.seed_sets(job["seed"])):]
                    jobs.append(dict(job, seed=seed, overrides=own, pair=pair,
                                     mcap=job["mcap"].replace(f"s{job['seed']}.mcap", f"s{seed}.mcap")))
        rows = workers.execute(jobs, workers=2, progress=lambda line: None)
    by = {(j["pair"], j["seed"], j["scenario"]): r for j, r in zip(jobs, rows)}
    print(f"{a.controller}, f32, 40 s runs; the climb's share of level speed; the turn at 0.9 left")
    print(f"{'head:tail[:behind]':>18s} {'seed':>4s} {'level BL/min':>12s} {'up 25 BL/min':>12s} {'share':>6s} "
          f"{'turn deg':>8s} {'radius BL':>9s} {'roll deg':>8s}")
    for pair in a.pairs:
        for seed in a.seeds:
            flat, up, turn = (by[(pair, seed, s)] for s in SCENARIOS)
            failed = [r["scenario"] for r in (flat, up, turn) if not r["stable"]]
            if failed:
                print(f"{pair:>18s} {seed:4d}  failed: {', '.join(failed)}")
                continue
            print(f"{pair:>18s} {seed:4d} {flat['speed_bl_min']:12.3f} {up['speed_bl_min']:12.3f} "
                  f"{up['speed_bl_min'] / flat['speed_bl_min']:6.1%} {turn['heading_change_deg']:8.1f} "
                  f"{turn['turning_radius_bl']:9.2f} {turn['largest_roll_deg']:8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
