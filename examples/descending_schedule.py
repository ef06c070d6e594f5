"""A batch of three worms, each with its own descending schedule (the commands from the
brain, changed at given times): straight on, a left turn from 2 s, and a right turn
from 2 s that ends at 6 s. One simulation, one kernel launch a step for all three.

    python examples/descending_schedule.py [--duration 10]
"""

import argparse

import wormfield

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
args = ap.parse_args()

wormfield.init(arch="cpu", precision="f32")
base = wormfield.load_config(overrides=[f"simulation.duration={args.duration}", 'simulation.precision="f32"']).to_dict()
schedules = {
    "straight": [],
    "left from 2 s": [{"t": 2.0, "turn": 0.8}],
    "right 2-6 s": [{"t": 2.0, "turn": -0.8}, {"t": 6.0, "turn": 0.0}],
}
worms = []
for schedule in schedules.values():
    d = {**base, "descending": {**base["descending"], "schedule": schedule}}
    worms.append(wormfield.config_from_dict(d))
sim, metrics, wall, errors = wormfield.simulate_batch(worms)
for (name, _), m, error in zip(schedules.items(), metrics, errors):
    s = m.summary()
    print(f"{name:>14}: heading {s['heading_change_deg']:+6.1f} deg, {s['distance_m']:.3f} m"
          + (f" ({error})" if error else ""))
print(f"{len(worms)} worms x {args.duration:g} s in {wall:.1f} s of wall time")
