"""A ground of your own: a heightfield of furrows across the path (2 cm deep, every
12 cm, starting under the body's middle) through ``Simulation(ground=...)``, crawled
for ``--duration`` s with the embedded default controller, recorded to ``--out``
(the ground goes into the recording: ``wormfield replay furrows.mcap`` draws it).

    python examples/custom_terrain.py [--duration 10] [--out furrows.mcap]
"""

import argparse

import numpy as np

import wormfield
from wormfield.mechanics import terrain

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
ap.add_argument("--out", default="furrows.mcap", help="the recording")
args = ap.parse_args()

# the grid: x from -1 to 4 m, y from -1 to 1 m, a point every 1 cm
spacing = 0.01
x = np.arange(-1.0, 4.0 + spacing / 2, spacing)
y = np.arange(-1.0, 1.0 + spacing / 2, spacing)
depth, period = 0.02, 0.12
furrows = np.where(x > 0.1, -depth * 0.5 * (1 - np.cos(2 * np.pi * (x - 0.1) / period)), 0.0)
ground = terrain.heightfield(np.repeat(furrows[:, None], len(y), axis=1), origin=(x[0], y[0]), spacing=spacing,
                             kind="furrows")

wormfield.init(arch="cpu", precision="f32")
cfg = wormfield.load_config(overrides=[f"simulation.duration={args.duration}", 'simulation.precision="f32"'])
sim = wormfield.Simulation(cfg, ground=ground)
metrics = wormfield.Metrics(sim)
recording = wormfield.Recording(cfg, args.out, force=True)  # a second run writes over its own file
while True:
    obs = sim.observe()
    recording.record(sim, metrics.add(obs), obs)
    if sim.t >= cfg.simulation.duration - 1e-9:
        break
    sim.advance(cfg.log.every)
recording.close(sim)
s = metrics.summary()
print(f"over the furrows: {s['distance_m']:.3f} m in {s['simulated_s']:.1f} s, "
      f"{s['speed_body_lengths_per_min']:.2f} body lengths a minute; recorded to {args.out}")
