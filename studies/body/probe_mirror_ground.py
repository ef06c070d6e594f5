"""Where a run and its mirror image part: the closed loop on rough ground and on the same
ground mirrored (y -> -y), stepped side by side.

    python studies/body/probe_mirror_ground.py [--steps 100] [--set KEY=VALUE ...]

The case of tests/physics/test_closed_loop.py::test_on_mirrored_rough_ground_the_closed_loop_runs_as_the_mirror_image
(feedback on, contact read as shares, 2 cm rough ground of seed 4, f64, Taichi's
advanced optimisations off as in the tests). After each control step, the largest
distance of a node from its image's mirror image; at the first step where it jumps
(above 1e-9 m and 100 times the step before), the worst node and where the two runs'
contacts differ. A run that keeps to its image prints only its final distance.
"""

import argparse
import os


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    os.environ.setdefault("TI_ADVANCED_OPTIMIZATION", "0")
    import dataclasses

    import numpy as np

    from wormfield import config, runtime, simulation

    runtime.init("cpu", "f64")
    from wormfield.mechanics.geometry import build

    c = config.load(None, ["sensors.feedback=true", 'sensors.contact_reading="share"', 'terrain.kind="rough"',
                           "terrain.rms=0.02", "terrain.seed=4", *a.set])
    run = simulation.Simulation(c)
    make = simulation.make_terrain

    def mirrored(t):
        g = make(t)
        return dataclasses.replace(g, heights=g.heights[:, ::-1].copy())

    simulation.make_terrain = mirrored
    image = simulation.Simulation(c)
    mirror, flip = build(c.body).mirror_nodes, np.array([1.0, -1.0, 1.0])
    n = run.geometry.grid[1]
    before, error = 0.0, 0.0
    for step in range(1, a.steps + 1):
        run.advance(1)
        image.advance(1)
        x, y = run.body.positions()[0], image.body.positions()[0][mirror] * flip
        error = np.abs(x - y).max()
        if error > 1e-9 and error > 100 * max(before, 1e-14):
            worst = int(np.abs(x - y).max(axis=1).argmax())
            share = run.body.contact_share.to_numpy()[0] - image.body.contact_share.to_numpy()[0][mirror]
            touch = np.nonzero(run.body.in_contact.to_numpy()[0] != image.body.in_contact.to_numpy()[0][mirror])[0]
            print(f"control step {step} (t = {run.t:.2f} s): {error:.3e} m apart (the step before: {before:.3e}); "
                  f"worst node {worst} (ring {worst // n}, j {worst % n}); contact shares differ by up to "
                  f"{np.abs(share).max():.3e} (node {int(np.abs(share).argmax())}); touching differently: "
                  f"{touch.tolist() or 'none'}")
            return 0
        before = error
    print(f"after {a.steps} control steps: {error:.3e} m apart")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
