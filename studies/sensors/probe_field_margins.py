"""The field's margins beyond the head and beyond the tail, each on its own: the climb
up 25 degrees, level ground and the turn at its largest command, by margin pair.

    python studies/sensors/probe_field_margins.py [--pairs 30:30:-0.9 38:30 ...] [--seeds 1]
        [--controller feedback] [--set KEY=VALUE ...]

Each pair HEAD:TAIL (or HEAD:TAIL:BEHIND, with ``descending.turn_squeeze_behind`` for
that pair) runs the suite's ``flat``, ``slope_up@25`` and ``turn_left_09`` as ``wormfield
bench`` runs them (its held-out seeds from 100, their start jitter and field noise,
f32), with ``fields.n_axial`` set so that the body keeps the default field's 150 cells
on it. Printed, a row a pair and seed: level speed, the climb's speed and its share of
the level one, the turn's heading change, radius and largest roll. ``--set`` applies
to every run.
"""

import argparse
import os
import tempfile

# the pairs of studies/sensors/results/probe_field_margins.txt, each with its own behind
DEFAULT_PAIRS = ["30:30:-0.9", "38:38:-0.9", "38:30:-0.9", "45:30:-0.9", "30:38:-0.9", "30:45:-0.9",
                 "45:34:-0.9", "45:38:-0.9", "45:34:-1.0"]
SCENARIOS = ["flat", "slope_up@25", "turn_left_09"]


def pair_sets(pair: str) -> list[str]:
    from wormfield import config

    parts = pair.split(":")
    if len(parts) not in (2, 3):
        raise SystemExit(f"--pairs {pair!r}: must be HEAD:TAIL or HEAD:TAIL:BEHIND")
    head, tail = int(parts[0]), int(parts[1])
    c = config.Config()
    on_body = c.fields.n_axial - c.control.field_margin_head - c.control.field_margin_tail
    sets = [f"fields.n_axial={on_body + head + tail}", f"control.field_margin_head={head}",
            f"control.field_margin_tail={tail}"]
    if len(parts) == 3:
        sets.append(f"descending.turn_squeeze_behind={float(parts[2])}")
    return sets


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", nargs="+", default=DEFAULT_PAIRS)
    ap.add_argument("--seeds", type=int, default=1, help="held-out seeds, from 100 as the suite's")
    ap.add_argument("--controller", default="feedback", choices=["open_loop", "feedback"])
    ap.add_argument("--set", dest="sets", action="append", default=[])
    a = ap.parse_args()

    from wormfield.experiments import bench, workers

    with tempfile.TemporaryDirectory() as tmp:
        jobs = []
        for pair in a.pairs:
            out = os.path.join(tmp, pair.replace(":", "_"))
            jobs += [dict(job, pair=pair)
                     for job in bench.plan("all", False, out, a.seeds, None, sets=pair_sets(pair) + a.sets,
                                           only=SCENARIOS, controllers=[a.controller])
                     if job["seed_set"] == bench.HELD_OUT]
        rows = workers.execute(jobs, workers=2, progress=lambda line: None)
    by = {(j["pair"], j["seed"], j["scenario"]): r for j, r in zip(jobs, rows)}
    print(f"{a.controller}, f32, 40 s runs; the climb's share of level speed; the turn at 0.9 left")
    print(f"{'head:tail[:behind]':>18s} {'seed':>4s} {'level BL/min':>12s} {'up 25 BL/min':>12s} {'share':>6s} "
          f"{'turn deg':>8s} {'radius BL':>9s} {'roll deg':>8s}")
    for pair in a.pairs:
        for seed in bench.seeds_of(a.seeds):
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
