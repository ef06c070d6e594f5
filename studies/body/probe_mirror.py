"""Is a right turn the mirror image of a left one?

    python studies/body/probe_mirror.py [--duration 20] [--seconds 3]

The body, the commands and flat ground are symmetric under y -> -y, so a worm given a
turn of -b must move as the mirror image of one given +b. Two checks:
1. the body alone (f64, in one process): the prescribed turn of bias +0.3 and -0.3 for
   ``--seconds`` s, each node's largest distance from its mirror image's (node (k, j) <->
   (k, n/2 - j - k mod 2), y negated) and both centres' sideways offset (the case of
   tests/physics/test_body.py::test_a_right_turn_is_the_mirror_image_of_a_left_turn);
2. the suite's sine controller in the turning scenarios (the bench's runs, f32, the
   default config) at 0.3 and 0.9 for ``--duration`` s: heading change and speed.
An earlier version of the body was not symmetric (mechanics/CALIBRATION.md, "Left and
right").
"""

import argparse
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

BODY_ONLY = """
import numpy as np
from wormfield import runtime
runtime.init(arch="cpu", precision="f64")
from wormfield.mechanics import observe, prescribed, terrain
from wormfield.mechanics.body import Body
from wormfield.mechanics.geometry import build, placed
from wormfield.mechanics.params import BodyParams, ContactParams
P = BodyParams(); G = build(P); n = P.strands
image = G.mirror_nodes
b = Body(G, ContactParams(mu_static=1.0, mu_kinetic=0.8), batch=2)
start = placed(G, terrain.flat())
b.reset(np.stack([start, start]))
for step in range(int(round(SECONDS / 0.01))):
    turns = [prescribed.turn(P.rings, n, 0.01 * step, 1.0, 0.67, 1.0, bias) for bias in (0.3, -0.3)]
    b.set_activation(np.stack([t[0] for t in turns]), np.stack([t[1] for t in turns]))
    b.step(10)
left, right = b.positions()
y0 = start[:, 1].mean()
print(f"body alone, {SECONDS:g} s, bias +0.3 / -0.3: centre sideways {observe.centre_of_mass(left[None])[0][1] - y0:+.4f} / "
      f"{observe.centre_of_mass(right[None])[0][1] - y0:+.4f} m; largest node distance from the mirror image "
      f"{np.abs(left - right[image] * np.array([1.0, -1.0, 1.0])).max():.2e} m")
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="s, the sine's turning runs")
    ap.add_argument("--seconds", type=float, default=3.0, help="s, the body-alone check")
    a = ap.parse_args()
    # in its own process: f64 there, f32 in the bench's runs (Taichi's precision is per process)
    subprocess.run([sys.executable, "-c", f"SECONDS = {a.seconds!r}\n" + BODY_ONLY], cwd=ROOT, check=True)

    from wormfield.experiments.bench import load_scenarios, overrides_of
    from wormfield.experiments.workers import execute

    scenarios = load_scenarios("turning")
    tmp = tempfile.mkdtemp()
    names = ("turn_left_03", "turn_right_03", "turn_left_09", "turn_right_09")
    jobs = [dict(scenario=s, controller="sine", seed=0, duration=a.duration, arch="cpu", precision="f32",
                 overrides=overrides_of(scenarios[s], "sine"), mcap=os.path.join(tmp, s + ".mcap")) for s in names]
    for job, r in zip(jobs, execute(jobs, workers=2, progress=lambda m: None)):
        print(f"sine, {job['scenario']}, {a.duration:g} s: heading {r['heading_change_deg']:+.2f} deg, "
              f"{r['speed_bl_min']:.3f} BL/min")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
