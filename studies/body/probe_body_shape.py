"""How round the body's squeezed sections stay, and how far a body at rest rolls:

    python studies/body/probe_body_shape.py [--soft] [--duration 20] [--rest 60]
                                          [--precision f32] [--set KEY=VALUE ...]

Crawling: the default run (``wormfield run`` on its embedded default, with the ``--set``
overrides) for ``--duration`` simulated seconds; over its second half, at every control
step, the cross-sections (``mechanics.observe.ring_sections``) of the middle rings (all
but three at each end) whose squeeze actuators stand at 0.95 or more: their height over
width (1 for a round ring, smaller for an oval flattened by its weight) and their dent
(the largest distance of a node inside the ring's convex hull); the end rings' width
against the rest diameter; the height of the nodes' centroid (about the axis's: the
sag; with a payload the centre of mass lies below it); the roll (``observe.roll``).

At rest: the same body with every actuator off, on flat ground and on a 10 degree slope
(uphill along the body), for ``--rest`` seconds: its roll and how far its centre moved
sideways. ``--rest 0`` leaves these out. ``--soft``: the soft body
(``mechanics.params.SOFT_BODY`` at its substep), before the ``--set`` overrides.
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def crawl(sets: list[str], duration: float, precision: str) -> dict:
    from wormfield import config
    from wormfield.mechanics import observe
    from wormfield.simulation import Simulation

    cfg = config.load(None, [f'simulation.precision="{precision}"', *sets])
    sim = Simulation(cfg)
    g = sim.geometry
    R = g.grid[0]
    middle = np.arange(3, R - 3)
    ratio, dent, end_width, com_z, rolls = [], [], [], [], []
    steps = int(round(duration / cfg.simulation.control_dt))
    for k in range(steps):
        sim.advance(1)
        x = sim.body.positions()
        rolls.append(math.degrees(observe.roll(g, x)[0]))
        if k < steps // 2:
            continue
        h, w, d = (a[0] for a in observe.ring_sections(g, x))
        full = middle[sim.body.act_c.to_numpy()[0][middle].mean(axis=1) >= 0.95]
        ratio.extend(h[full] / w[full])
        dent.extend(d[full])
        end_width.append(max(w[0], w[-1]))
        com_z.append(observe.centre_of_mass(x)[0, 2])
    return dict(ratio=np.array(ratio), dent=np.array(dent), end_width=np.array(end_width),
                com_z=np.array(com_z), roll=np.array(rolls), diameter=2 * cfg.body.radius,
                rest_height=cfg.body.radius + cfg.body.node_radius)


def rest(sets: list[str], duration: float, precision: str, slope_deg: float) -> tuple[float, float, float]:
    """(largest |roll| deg, final roll deg, sideways shift m) of a body left alone."""
    from wormfield import config
    from wormfield.mechanics import observe
    from wormfield.simulation import Simulation

    extra = [f"terrain.slope_deg={slope_deg}", 'terrain.kind="slope"'] if slope_deg else []
    cfg = config.load(None, [f'simulation.precision="{precision}"', 'control.mode="prescribed"',
                             "control.amplitude=0.0", *extra, *sets])
    sim = Simulation(cfg)
    g = sim.geometry
    y0 = observe.centre_of_mass(sim.body.positions())[0, 1]
    largest = 0.0
    for _ in range(int(round(duration))):
        sim.advance(int(round(1.0 / cfg.simulation.control_dt)))
        x = sim.body.positions()
        r = math.degrees(observe.roll(g, x)[0])
        largest = max(largest, abs(r))
    return largest, r, observe.centre_of_mass(x)[0, 1] - y0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rest", type=float, default=60.0)
    ap.add_argument("--precision", default="f32", choices=["f32", "f64"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--soft", action="store_true", help="the soft body (mechanics.params.SOFT_BODY)")
    a = ap.parse_args()
    if a.soft:
        from wormfield.config import soft_body_overrides

        a.set = soft_body_overrides() + a.set

    from wormfield import runtime

    runtime.init("cpu", a.precision)
    print(f"overrides: {a.set or 'none'}; {a.precision}")
    c = crawl(a.set, a.duration, a.precision)
    if len(c["ratio"]):
        q = np.percentile(c["ratio"], [0, 5, 50])
        print(f"crawling {a.duration:g} s, second half, {len(c['ratio'])} fully squeezed middle ring sections:")
        print(f"  height / width   min {q[0]:.3f}  5th percentile {q[1]:.3f}  median {q[2]:.3f}")
        print(f"  dent             largest {1e3 * c['dent'].max():.1f} mm  95th percentile "
              f"{1e3 * np.percentile(c['dent'], 95):.1f} mm")
    else:
        print(f"crawling {a.duration:g} s: no middle ring reached a squeeze of 0.95")
    print(f"  end rings        widest {c['end_width'].max():.5f} m (rest diameter {c['diameter']:.5f} m)")
    print(f"  node centroid    height {c['com_z'].mean():.4f} m (mean), rest {c['rest_height']:.4f} m")
    print(f"  roll             largest |roll| {np.abs(c['roll']).max():.1f} deg, at the end {c['roll'][-1]:.1f} deg")
    if a.rest > 0:
        for slope in (0.0, 10.0):
            largest, last, shift = rest(a.set, a.rest, a.precision, slope)
            print(f"at rest {a.rest:g} s on {'flat ground' if not slope else f'a {slope:g} deg slope':15s} "
                  f"largest |roll| {largest:.2f} deg, at the end {last:+.2f} deg, sideways {1e3 * shift:+.1f} mm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
