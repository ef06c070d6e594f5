"""Why the neural worm slides back on a slope up: two probes of the suite's scenario.

    python studies/sensors/probe_slope.py [--scenario slope_up@20] [--duration 20] [--set KEY=VALUE ...]

1. The longitudinal group's share: the open-loop neural run with its longitudinal
   commands scaled by 1, 0.5 and 0 (field and body otherwise as in the suite), on flat
   ground and on the slope; prints the centre of mass's displacement along +x (uphill).
2. How much of the body is contracted and touching: for the neural open loop and the
   prescribed sine wave, the fraction of body cells commanded above 0.5 (circumferential
   group), the mean command and the fraction of nodes in contact, after the first 3 s.
3. The neural commands' shape, for the neural open loop on the scenario's ground (after
   5 s): per ring, the fraction of the time commanded above 0.5; the last sample along
   the rings; the wave's count on the body and frequency (``fields.analysis.wave_stats``
   of the per-ring commands).
4. The sine given the neural commands' traits one at a time, on flat ground and on the
   scenario: square pulses instead of the smooth profile (on where the sine's profile
   is above a threshold: 0.5 gives a duty of 50 %, 0.794 one of 30 %), and the
   ``--dead-rings`` rings at each end never squeezed; prints the displacement along +x.
"""

import argparse



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="slope_up@20")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--dead-rings", type=int, default=3, help="part 4: rings at each end left off")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config key for every run, as `wormfield run --set` takes it")
    a = ap.parse_args()

    import numpy as np

    from wormfield import config, runtime
    from wormfield.experiments.bench import load_scenarios, overrides_of
    from wormfield.simulation import Simulation
    from wormfield.fields.analysis import wave_stats
    from wormfield.mechanics import prescribed

    runtime.init("cpu", "f32")
    scenarios = load_scenarios("all")
    if a.scenario not in scenarios:
        ap.error(f"--scenario {a.scenario!r}: the scenarios are {', '.join(sorted(scenarios))}")
    same = ['simulation.precision="f32"', f"simulation.duration={a.duration}", *a.set]

    def sim_of(name, controller, *extra):
        return Simulation(config.load(None, overrides_of(scenarios[name], controller) + same + list(extra)))

    print("1. longitudinal commands scaled (neural open loop): displacement along +x, m")
    contract = config.load(None, []).body.contract_max
    for name in ("flat", a.scenario):
        for scale in (1.0, 0.5, 0.0):
            # the longitudinal springs shorten by contract_max times their command: scaling
            # the one scales what the commands do, exactly (the actuators' lag is linear)
            sim = sim_of(name, "open_loop", f"body.contract_max={scale * contract}")
            x0 = sim.body.positions()[0].mean(axis=0)
            sim.advance(int(round(a.duration / sim.cfg.simulation.control_dt)))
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
                c = s["cmd_c"][0]
                above.append((c > 0.5).mean()), mean.append(c.mean()), contact.append(s["in_contact"][0].mean())
        print(f"   {controller:>9}: cells above 0.5 {np.mean(above):.3f}, mean command {np.mean(mean):.3f}, "
              f"nodes in contact {np.mean(contact):.3f}")

    print(f"3. neural open loop on {a.scenario} (after 5 s): the commands per ring (head first)")
    sim = sim_of(a.scenario, "open_loop")
    every = 10  # control steps between samples
    rings = []
    for k in range(int(round(a.duration / sim.cfg.simulation.control_dt))):
        sim.control_step()
        if sim.t > 5.0 and k % every == 0:
            rings.append(sim.body.snapshot()["cmd_c"][0].mean(axis=1))
    rings = np.array(rings)
    print("   time fraction above 0.5: " + " ".join(f"{f:.2f}" for f in (rings > 0.5).mean(axis=0)))
    print("   the last sample:         " + " ".join(f"{f:.2f}" for f in rings[-1]))
    st = wave_stats(rings, every * sim.cfg.simulation.control_dt, margin=0.05)
    print(f"   the wave: {st.waves_on_body:.2f} waves on the body ({1 / st.waves_on_body:.2f} body lengths), "
          f"{st.temporal_freq:.3f} Hz")

    print(f"4. the sine with the neural commands' traits: displacement along +x in {a.duration:g} s, m")
    variants = [("smooth (the suite's sine)", None, 0), ("square, duty 50 %", 0.5, 0), ("square, duty 30 %", 0.794, 0),
                (f"smooth, {a.dead_rings} end rings off", None, a.dead_rings),
                (f"square 30 %, {a.dead_rings} end rings off", 0.794, a.dead_rings)]
    for label, threshold, dead in variants:
        row = []
        for name in ("flat", a.scenario):
            sim = sim_of(name, "sine")
            c, dt = sim.cfg.control, sim.cfg.simulation.control_dt
            x0 = sim.body.positions()[0].mean(axis=0)
            for k in range(int(round(a.duration / dt))):
                circ, _ = prescribed.wave(*sim.geometry.grid, k * dt, c.amplitude, c.wavelength, c.frequency)
                if threshold is not None:
                    circ = np.where(circ > threshold * c.amplitude, c.amplitude, 0.0)
                if dead:
                    circ[:dead] = circ[-dead:] = 0.0
                sim.body.set_activation(circ, 0.0)
                sim.body.step(sim.substeps_per_step)
            row.append(sim.body.positions()[0].mean(axis=0)[0] - x0[0])
        print(f"   {label:>34}: flat {row[0]:+.4f}, {a.scenario} {row[1]:+.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
