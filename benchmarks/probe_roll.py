"""How far the body rolls about its long axis (turning):

    python benchmarks/probe_roll.py [--duration 40] [--every 5] [--set KEY=VALUE ...]

The default worm straight, turning with commands 0.3 and 0.9, and the prescribed sine
straight (f32, the suite's field noise), each with the ``--set`` overrides: the roll
(``mechanics.observe.roll``, degrees, right-handed about tail -> head, 0 as built) every
``--every`` simulated seconds. The turn's sides are the body's own sectors, so a worm
that rolls by 90 degrees turns a turn command into a pitch command.
"""

import argparse
import math


CASES = {"straight": [], "turn 0.3": ["descending.turn=0.3"], "turn 0.9": ["descending.turn=0.9"],
         "sine straight": ['control.mode="prescribed"']}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--every", type=float, default=5.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()

    from wormfield import config, runtime

    runtime.init("cpu", "f32")
    from wormfield.experiments.bench import NOISE
    from wormfield.simulation import Simulation
    from wormfield.mechanics import observe

    times = [k * a.every for k in range(int(a.duration / a.every) + 1)]
    print("roll (deg) at t (s): " + " ".join(f"{t:6.0f}" for t in times))
    for name, sets in CASES.items():
        cfg = config.load(None, ['simulation.precision="f32"', NOISE, *sets, *a.set])
        sim = Simulation(cfg)
        per_record = int(round(a.every / cfg.simulation.control_dt))
        rolls = []
        for k in range(len(times)):
            if k:
                sim.advance(per_record)
            rolls.append(math.degrees(observe.roll(sim.geometry, sim.body.positions())[0]))
        print(f"{name:20s} " + " ".join(f"{r:6.1f}" for r in rolls))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
