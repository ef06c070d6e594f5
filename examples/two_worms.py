"""Two worms in one batch, one of them turned after a second; worm 1 recorded to
``two_worms.mcap``. The README's API example, as it stands there.

    python examples/two_worms.py
"""

import wormfield

wormfield.init(arch="cpu", precision="f64")
cfg = wormfield.load_config(overrides=["simulation.duration=3"])
sim = wormfield.Simulation(cfg, batch=2)          # two worms, one kernel launch a step
metrics = [wormfield.Metrics(sim, worm=b) for b in range(sim.batch)]
recording = wormfield.Recording(cfg, "two_worms.mcap", worm=1, force=True)
while True:
    obs = sim.observe()                           # host copies of the whole batch
    rows = [m.add(obs) for m in metrics]          # t, centre of mass, heading, speed, ...
    recording.record(sim, rows[1], obs)
    if sim.t >= cfg.simulation.duration - 1e-9:
        break
    if sim.steps == 100:                          # at t = 1 s
        sim.set_descending(1, turn=0.8)           # worm 1 turns left from now on
    sim.advance(cfg.log.every)                    # control steps of 10 ms
recording.close(sim)
print(obs.positions.shape)                        # (2, 336, 3): worm, node, xyz in m, z up
pops, sensors = sim.logged_maps(obs, worm=1)      # field grid maps, (229, 8), row 0 at the head
print([m.summary()["heading_change_deg"] for m in metrics])
