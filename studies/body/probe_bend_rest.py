"""The ring bending springs' rest rule (``body.ring_bend_rest``) under an uneven squeeze:

    python studies/body/probe_bend_rest.py [--duration 20] [--turns 0 0.3 0.9] [--precision f64] [--set KEY=VALUE ...]

1. The shape: the body alone, free-floating, no gravity, the command 0.4 (1 + cos theta)
   on every ring (full at +y, none at -y) held for 1 s, under each rule: the ring
   springs' and their bending springs' largest strain against their rest lengths (a
   rest shape the ring can take leaves them near zero), the middle ring's distance from
   the circle fitted through its nodes and its nodes' spread along the body (out of
   its plane).
2. The turn: the default run (open loop, flat ground) for ``--duration`` s at each
   descending turn command, each a ``wormfield run --json`` of its own, under each
   rule (``--set``: overrides for these runs): the heading change, the largest roll, the
   actuators' mean power and the distance.
"""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

RULES = ("local", "circle")


def shape(precision: str) -> None:
    from wormfield import runtime

    runtime.init("cpu", precision)
    from wormfield.mechanics import observe
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import RING, RING_BEND, build
    from wormfield.mechanics.params import BodyParams

    print("1. command 0.4 (1 + cos theta) held 1 s, free-floating")
    print(f"{'rule':8s} {'ring strain':>12s} {'bend strain':>12s} {'off circle (mm)':>16s} {'out of plane (mm)':>18s}")
    for rule in RULES:
        p = BodyParams(ring_bend_rest=rule)
        g = build(p)
        b = Body(g, gravity=(0, 0, 0))
        b.reset(g.rest_positions + np.array([0.0, 0.0, 1.0]))
        theta = 2 * np.pi * (np.arange(p.strands) + 0.5) / p.strands
        b.set_activation(circumferential=0.4 * (1 + np.cos(theta)))
        b.step(int(round(1.0 / b.dt)))
        x = b.positions()
        strain = observe.spring_lengths(g, x)[0] / b.rest_now.to_numpy()[0] - 1
        ring = x[0].reshape(p.rings, p.strands, 3)[p.rings // 2]
        yz = ring[:, 1:]  # the circle through the ring's nodes, least squares
        sol = np.linalg.lstsq(np.c_[2 * yz, np.ones(len(yz))], (yz ** 2).sum(axis=1), rcond=None)[0]
        radius = np.sqrt(sol[2] + sol[:2] @ sol[:2])
        off = np.sqrt(((np.linalg.norm(yz - sol[:2], axis=1) - radius) ** 2).mean())
        print(f"{rule:8s} {np.abs(strain[g.kinds == RING]).max():12.4f} {np.abs(strain[g.kinds == RING_BEND]).max():12.4f} "
              f"{1e3 * off:16.2f} {1e3 * np.ptp(ring[:, 0]):18.2f}", flush=True)


def turns(duration: float, commands: list, precision: str, sets: list) -> int:
    print(f"2. the default run, open loop, flat, {duration:g} s, {precision}, overrides: {sets or 'none'}")
    print(f"{'rule':8s} {'turn':>5s} {'heading (deg)':>14s} {'roll (deg)':>11s} {'power (W)':>10s} "
          f"{'distance (m)':>13s}")
    with tempfile.TemporaryDirectory() as tmp:
        for turn in commands:
            for rule in RULES:
                cmd = [sys.executable, "-m", "wormfield", "run", "--quiet", "--json", "--duration", str(duration),
                       "--precision", precision, "--out", str(Path(tmp) / f"{rule}_{turn}.mcap"),
                       "--set", f'body.ring_bend_rest="{rule}"', "--set", f"descending.turn={turn}",
                       *[x for kv in sets for x in ("--set", kv)]]
                done = subprocess.run(cmd, capture_output=True, text=True)
                if done.returncode != 0:
                    print(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr}", file=sys.stderr)
                    return done.returncode
                s = json.loads(done.stdout)
                print(f"{rule:8s} {turn:5g} {s['heading_change_deg']:14.1f} {s['largest_roll_deg']:11.1f} "
                      f"{s['mean_power_w']:10.2f} {s['distance_m']:13.3f}", flush=True)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--turns", type=float, nargs="+", default=[0.0, 0.3, 0.9])
    ap.add_argument("--precision", default="f64", choices=["f32", "f64"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    code = turns(a.duration, a.turns, a.precision, a.set)
    shape(a.precision)
    return code


if __name__ == "__main__":
    sys.exit(main())
