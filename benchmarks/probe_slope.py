"""Why the neural worm slides back on a slope up: two probes of the suite's scenario.

    python benchmarks/probe_slope.py [--scenario slope_up_20] [--duration 20]

1. The longitudinal group's share: the open-loop neural run with its longitudinal
   commands scaled by 1, 0.5 and 0 (field and body otherwise as in the suite), on flat
   ground and on the slope; prints the centre of mass's displacement along +x (uphill).
2. How much of the body is contracted and touching: for the neural open loop and the
   prescribed sine wave, the fraction of body cells commanded above 0.5 (circumferential
   group), the mean command and the fraction of nodes in contact, after the first 3 s.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="slope_up_20")
    ap.add_argument("--duration", type=float, default=20.0)
    a = ap.parse_args()

    import numpy as np

    from experiments import config, runtime
    from experiments.bench import load_scenarios, overrides_of
    from experiments.simulation import Simulation

    runtime.init("cpu", "f32")
    scenarios = load_scenarios("terrain")
    if a.scenario not in scenarios:
        ap.error(f"--scenario {a.scenario!r}: the terrain scenarios are {', '.join(sorted(scenarios))}")
    same = ['simulation.precision="f32"', f"simulation.duration={a.duration}"]

    def sim_of(name, controller):
        return Simulation(config.load(None, overrides_of(scenarios[name], controller) + same))

    print("1. longitudinal commands scaled (neural open loop): displacement along +x, m")
    for name in ("flat", a.scenario):
        for scale in (1.0, 0.5, 0.0):
            sim = sim_of(name, "open_loop")
            x0 = sim.body.positions()[0].mean(axis=0)
            for _ in range(int(round(a.duration / sim.cfg.simulation.control_dt))):
                sim._neural_commands()  # field steps and E -> commands, then scale them
                if scale != 1.0:
                    cmd = sim.body.cmd_l.to_numpy()
                    sim.body.cmd_l.from_numpy((cmd * scale).astype(cmd.dtype))
                sim.body.step(sim.substeps)
            dx = sim.body.positions()[0].mean(axis=0)[0] - x0[0]
            print(f"   {name:>14}  longitudinal x {scale:3.1f}: {dx:+.4f}")

    print(f"2. contracted and touching on {a.scenario} (after 3 s)")
    for controller in ("open_loop", "sine"):
        sim = sim_of(a.scenario, controller)
        above, mean, contact = [], [], []
        for k in range(int(round(a.duration / sim.cfg.simulation.control_dt))):
            sim.control_step()
            if sim.t > 3.0 and k % 10 == 0:
                s = sim.body.snapshot()
                c = s["cmd_c"][0] if sim.neural else sim.act_c[0]
                above.append((c > 0.5).mean()), mean.append(c.mean()), contact.append(s["in_contact"][0].mean())
        print(f"   {controller:>9}: cells above 0.5 {np.mean(above):.3f}, mean command {np.mean(mean):.3f}, "
              f"nodes in contact {np.mean(contact):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
