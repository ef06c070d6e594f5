"""The fused body's speed with its fibers in colour order (``geometry.build``, what both
schedules sweep) against the lattice's order (ring by ring, the order before), side by
side in one process:

    python studies/body/bench_fiber_order.py [--precision f32|f64] [--seconds 6]

The default body under the prescribed wave, substeps per second, the best of five
timings of each taken in turn (``experiments.perf.rates``)."""

import argparse

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--precision", default="f32", choices=["f32", "f64"])
    ap.add_argument("--seconds", type=float, default=6.0)
    a = ap.parse_args()

    from wormfield import runtime
    runtime.init(arch="cpu", precision=a.precision)
    import taichi as ti

    from wormfield.experiments.perf import rates
    from wormfield.mechanics import geometry, prescribed
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.params import BodyParams

    p = BodyParams()
    by_colour = geometry.build(p)
    colours = geometry.fiber_colours
    geometry.fiber_colours = lambda fibers, n: np.zeros(len(fibers), np.int32)  # one colour: the lattice's order kept
    try:
        lattice = geometry.build(p)
    finally:
        geometry.fiber_colours = colours
    bodies = []
    for g in (by_colour, lattice):
        b = Body(g, schedule="fused")
        b.set_activation(*prescribed.wave(p.rings, p.strands, 0.0, 1.0, 0.67, 0.5))
        b.step(1)
        ti.sync()
        bodies.append(b)
    colour_rate, lattice_rate = rates([b.step for b in bodies], [10, 10], a.seconds)
    print(f"fused body, {a.precision}: colour order {colour_rate:,.0f} substeps/s, lattice order "
          f"{lattice_rate:,.0f} substeps/s, ratio {colour_rate / lattice_rate:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
