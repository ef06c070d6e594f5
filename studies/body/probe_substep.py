"""How the body's motion depends on the substep: its sensitivity to a nudge.

    python studies/body/probe_substep.py [--precision f32]

Two worms of one batch, the second nudged by normal noise of 1e-7 m per coordinate, the
prescribed wave (0.67 body lengths, 0.5 Hz, full squeeze) for 1 s on flat ground, at
each substep: the largest distance between their nodes at the end. Rounding-sized
differences stay small where the solver holds the stiff mesh; they grow to centimetres
where its motion is chaotic. The body is the default ``BodyParams()``.
"""

from __future__ import annotations

import argparse

import numpy as np

SUBSTEPS = (2.5e-4, 5e-4, 1e-3, 2e-3)


def separation(dt: float, params=None) -> float:
    """The nudged pair's largest node distance after 1 s, on ``params`` (a ``BodyParams``;
    the default body when None)."""
    from wormfield.mechanics import prescribed, terrain
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build, placed
    from wormfield.mechanics.params import BodyParams

    g = build(params or BodyParams())
    ground = terrain.flat()
    body = Body(g, terrain=ground, batch=2, dt=dt)
    x0 = placed(g, ground)
    body.reset(np.stack([x0, x0 + np.random.default_rng(0).normal(0.0, 1e-7, x0.shape)]))
    rings, sectors = g.grid
    for k in range(100):
        body.set_activation(*prescribed.wave(rings, sectors, 0.01 * k, 1.0, 0.67, 0.5))
        body.step(int(round(0.01 / dt)))
    x = body.positions()
    return float(np.abs(x[0] - x[1]).max())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--precision", default="f32", choices=["f32", "f64"])
    a = ap.parse_args()
    from wormfield import runtime
    runtime.init("cpu", a.precision)
    print(f"{a.precision}; the default body")
    print(f"{'substep s':>10} {'separation after 1 s, m':>24}")
    for dt in SUBSTEPS:
        print(f"{dt:10.2e} {separation(dt):24.2e}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
