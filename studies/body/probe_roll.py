"""How far the body rolls about its long axis, straight and turning:

    python studies/body/probe_roll.py [--soft] [--duration 40] [--every 5] [--precision f32]
                                    [--set KEY=VALUE ...]

The default worm straight; turning with commands 0.3, 0.8 and 0.9; turning with 0.8 and
the readout's one-sided squeeze off (``descending.turn_squeeze = 0``: the turn through
the field's longitudinal inhibition alone); the prescribed sine straight and with one
side's squeeze weakened (the ``turn`` pattern, bias 0.6). Each with the ``--set``
overrides (after ``--soft``'s, the soft body of ``mechanics.params.SOFT_BODY``), the
suite's field noise: the roll (``mechanics.observe.roll``, degrees, right-handed about
tail -> head, 0 as built) every ``--every`` simulated seconds, then the largest roll and
the heading's change at the end (degrees, counter-clockwise seen from above). The
turn's sides are the body's own sectors, so a worm that rolls by 90 degrees turns a
turn command into a pitch command.
"""

import argparse
import math

import numpy as np

CASES = {"straight": [], "turn 0.3": ["descending.turn=0.3"], "turn 0.8": ["descending.turn=0.8"],
         "turn 0.9": ["descending.turn=0.9"],
         "turn 0.8, no squeeze": ["descending.turn=0.8", "descending.turn_squeeze=0.0"],
         "sine straight": ['control.mode="prescribed"'],
         "sine, bias 0.6": ['control.mode="prescribed"', 'control.pattern="turn"', "control.bias=0.6"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=40.0)
    ap.add_argument("--every", type=float, default=5.0)
    ap.add_argument("--precision", default="f32", choices=["f32", "f64"])
    ap.add_argument("--soft", action="store_true", help="the soft body (mechanics.params.SOFT_BODY)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--only", action="append", choices=list(CASES), help="run these cases (default: all)")
    a = ap.parse_args()

    from wormfield import config, runtime

    runtime.init("cpu", a.precision)
    from wormfield.experiments.bench import NOISE
    from wormfield.mechanics import observe
    from wormfield.simulation import Simulation

    sets = (config.soft_body_overrides() if a.soft else []) + a.set
    print(f"overrides: {sets or 'none'}; {a.precision}")
    times = [k * a.every for k in range(int(a.duration / a.every) + 1)]
    print(f"{'roll (deg) at t (s):':22s} " + " ".join(f"{t:6g}" for t in times) + "   largest  heading")
    for name in a.only or CASES:
        cfg = config.load(None, [f'simulation.precision="{a.precision}"', NOISE, *CASES[name], *sets,
                                 f"simulation.duration={a.duration}"])
        sim = Simulation(cfg)
        per_record, per_every = 10, int(round(a.every / cfg.simulation.control_dt))
        rolls, largest, headings = [], 0.0, [observe.heading(sim.geometry, sim.body.positions())[0]]
        for k in range(int(round(a.duration / cfg.simulation.control_dt)) // per_record + 1):
            if k:
                sim.advance(per_record)
            r = math.degrees(observe.roll(sim.geometry, sim.body.positions())[0])
            largest = max(largest, abs(r))
            headings.append(observe.heading(sim.geometry, sim.body.positions())[0])
            if (k * per_record) % per_every == 0:
                rolls.append(r)
        turned = math.degrees(np.unwrap(headings)[-1] - headings[0])
        print(f"{name:22s} " + " ".join(f"{r:6.1f}" for r in rolls) + f"   {largest:7.1f}  {turned:+7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
