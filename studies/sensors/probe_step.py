"""The head at the step: where the head ring is, how high its lowest node is and the
pitch in force, every half second of the suite's step scenario with feedback.

    python studies/sensors/probe_step.py [--duration 20] [--seed 0] [--precision f32] [--set KEY=VALUE ...]

The suite's step (5 cm high, its face at x = 0.75 m, 5 cm ahead of the head), the
feedback controller and the suite's field noise. Each line: the time; the head
ring's mean x (m) and its lowest node's height (m, the node's centre: its surface is
``body.node_radius`` lower); the descending pitch in force (the head's reflex's, with
``sensors.head_pitch``); the centre of mass's x. A head that stays behind x = 0.75
while its lowest node rises to the step's height and falls back each wave is pressed
against the face; one that passes 0.75 with its lowest node above 0.05 is on the step.
The last two columns: the highest the lowest node rose within the half second (read
every control step) and the head ring's x then; the last line, the run's highest.
"""

import argparse


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    from wormfield import config, runtime, simulation

    runtime.init("cpu", a.precision)
    c = config.load(None, [f'simulation.precision="{a.precision}"', 'terrain.kind="step"', "terrain.height=0.05",
                           "terrain.at_x=0.75", "sensors.feedback=true", "fields.noise_std=0.005", f"simulation.seed={a.seed}", *a.set])
    sim = simulation.Simulation(c)
    n, every = sim.geometry.grid[1], round(0.5 / c.simulation.control_dt)
    print(f"{'t s':>6} {'head x m':>9} {'lowest m':>9} {'pitch':>6} {'centre x m':>10} {'highest m':>9} {'at x m':>7}")
    top = (-1.0, 0.0, 0.0)  # the run's highest lowest node: height, time, head x
    while sim.t < a.duration - 1e-9:
        high = (-1.0, 0.0)
        for _ in range(every):
            sim.advance(1)
            x = sim.body.positions()[0]
            high = max(high, (x[:n, 2].min(), x[:n, 0].mean()))
        top = max(top, (high[0], sim.t, high[1]))
        print(f"{sim.t:6.1f} {x[:n, 0].mean():9.4f} {x[:n, 2].min():9.4f} {sim.observe().descending[0]['pitch']:6.2f} "
              f"{x[:, 0].mean():10.4f} {high[0]:9.4f} {high[1]:7.3f}")
    print(f"the head ring's lowest node at its highest: {top[0]:.4f} m, in the half second to {top[1]:.1f} s, "
          f"the head ring at x = {top[2]:.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
