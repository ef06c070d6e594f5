"""A run watched as it runs: the simulation's records streamed to a rerun viewer (the
body, the field's maps, the sensors, the metrics) through ``logs.live.LiveView``, the
same mapping as ``wormfield replay``. Without ``--connect`` a viewer window is started
here (listening on 127.0.0.1 only); with it, the records go to the viewer at URL.

    python examples/live_view.py [--duration 20] [--connect rerun+http://127.0.0.1:9876/proxy]
"""

import argparse

import wormfield
from wormfield.logs.live import LiveView, Viewer

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
ap.add_argument("--connect", metavar="URL", help="a rerun viewer already running")
args = ap.parse_args()

wormfield.init(arch="cpu", precision="f32")
cfg = wormfield.load_config(overrides=[f"simulation.duration={args.duration}", "descending.turn=0.5",
                                       'simulation.precision="f32"'])
viewer = Viewer(url=args.connect)
view = LiveView(cfg, viewer)  # a view that fails says so and stops; the run goes on
sim, metrics, wall, error = wormfield.simulate(cfg, record=view.record)
view.close()
print(f"streamed {sim.t:.1f} s to {viewer.url}: heading {metrics.summary()['heading_change_deg']:+.1f} deg")
