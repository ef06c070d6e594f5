"""The actuators' mean power against the solver and its substep:

    python studies/body/probe_power.py [--duration 5] [--precision f32] [--set KEY=VALUE ...]

The default worm (its embedded config, flat ground, open loop) for ``--duration``
simulated seconds with each solver and substep below, each a ``wormfield run --json`` of
its own: the mean power (the actuators' positive work over the run, ``Body.spring_work``)
and the forward speed. The xpbd body's springs hold the same stiffness at every substep
(mechanics/CALIBRATION.md, "A whole-body solve at 1 ms"), so a power that follows its
substep is the measure's or the discretisation's, not the body's; the Jacobi body is
calibrated at 0.25 ms and is a stiffer body at 0.125 ms.
"""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

CASES = (("jacobi", 0.00025), ("jacobi", 0.000125), ("xpbd", 0.001), ("xpbd", 0.0005), ("xpbd", 0.00025))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--precision", default="f32", choices=["f32", "f64"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    sets = [x for s in a.set for x in ("--set", s)]
    print(f"{a.duration:g} s, {a.precision}, overrides: {a.set or 'none'}")
    print(f"{'solver':8s} {'substep (ms)':>12s} {'mean power (W)':>15s} {'speed (BL/min)':>15s}")
    with tempfile.TemporaryDirectory() as tmp:
        for solver, dt in CASES:
            cmd = [sys.executable, "-m", "wormfield", "run", "--quiet", "--json", "--duration", str(a.duration),
                   "--precision", a.precision, "--out", str(Path(tmp) / f"{solver}_{dt}.mcap"),
                   "--set", f'body.solver="{solver}"', "--set", f"simulation.substep={dt}", *sets]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode != 0:
                print(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr}", file=sys.stderr)
                return done.returncode
            s = json.loads(done.stdout)
            print(f"{solver:8s} {dt * 1e3:12g} {s['mean_power_w']:15.3f} {s['forward_speed_bl_min']:15.2f}",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
