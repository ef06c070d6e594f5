"""How far worms nudged by rounding-sized amounts drift from the worm not nudged:

    python studies/body/probe_nudge.py [--set KEY=VALUE ...]

The closed loop on 2 cm rough ground (ground 4), feedback on, f64, as the mirrored-ground
test of tests/physics/test_closed_loop.py runs it: five worms of one batch, four of them
started with every coordinate nudged by normal noise of 1e-15, 1e-14, 1e-13 and 1e-12 m.
Printed: each nudged worm's largest node distance from the first after 10 ms, 0.1 s and
1 s. Differences of rounding grow with the nudge and stay small; a distance that does
not depend on the nudge's size is a discontinuity in the model (a tie broken by the
rounding), not chaos. ``--set`` overrides (``wormfield run``'s) come after the case's.
"""

from __future__ import annotations

import argparse

import numpy as np

SCALES = (1e-15, 1e-14, 1e-13, 1e-12)
CASE = ["sensors.feedback=true", 'terrain.kind="rough"', "terrain.rms=0.02", "terrain.seed=4",
        "simulation.duration=1.0"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    from wormfield import config, runtime

    runtime.init("cpu", "f64")
    from wormfield.simulation import Simulation

    c = config.load(None, CASE + a.set)
    sim = Simulation(c, batch=1 + len(SCALES))
    x0, rng = sim.start_positions[0], np.random.default_rng(0)  # worm 0's start
    sim.body.reset(np.stack([x0] + [x0 + rng.normal(0.0, s, x0.shape) for s in SCALES]))
    print(f"overrides: {a.set or 'none'}; f64")
    print(f"{'after':>8} " + " ".join(f"{'nudge ' + format(s, '.0e'):>12}" for s in SCALES) + "   (m)")
    done = 0
    for steps in (1, 10, 100):  # control steps of 10 ms: 10 ms, 0.1 s, 1 s
        sim.advance(steps - done)
        done = steps
        plain, *nudged = sim.body.positions()
        print(f"{steps * c.simulation.control_dt:7.2f}s " + " ".join(f"{np.abs(plain - x).max():12.1e}" for x in nudged),
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
