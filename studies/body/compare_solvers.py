"""The body's solvers side by side: speed and fidelity at each substep.

    python studies/body/compare_solvers.py [--precision f32] [--duration 20] [--only N ...]

For each variant of ``VARIANTS`` (a solver and its settings, a substep), on the default
body otherwise:
- body alone: simulated seconds per wall second of the prescribed wave (one worm, kernels
  compiled first, then 2 s timed);
- chaos: two worms, one nudged by 1e-7 m, the prescribed wave for 1 s; their nodes'
  largest distance (``probe_substep.separation``): rounding-sized where the solver holds
  the mesh, centimetres where its motion is chaotic;
- the prescribed crawl against eq. 3 (``calibrate_body.crawl``): speed over the theory's
  no-slip speed;
- the default coupled run (``wormfield run``'s embedded default, f32 unless
  ``--precision``) for ``--duration`` s: simulated seconds per wall second (the run
  again, compiled), speed in body lengths a minute, slip (``Metrics.slip``), the largest
  roll; over its second half the fully squeezed middle rings' height / width (min and
  5th percentile) and their largest dent (``probe_body_shape.crawl``).
The table in mechanics/CALIBRATION.md ("The solver") is this command's output.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

# (the body's parameters that differ from the default's, substep s)
VARIANTS = [
    (dict(solver="jacobi"), 2.5e-4),
    (dict(solver="jacobi"), 5e-4),
    (dict(solver="jacobi"), 1e-3),
    (dict(solver="jacobi", soft_passes=4), 1e-3),
    (dict(solver="jacobi", soft_passes=4, chebyshev_rho=0.9), 1e-3),
    (dict(solver="jacobi", soft_passes=8, chebyshev_rho=0.95), 1e-3),
    (dict(solver="gauss_seidel"), 1e-3),
    (dict(solver="gauss_seidel", soft_passes=2, sor_omega=1.5), 1e-3),
    (dict(solver="shape"), 5e-4),
    (dict(solver="shape"), 1e-3),
    (dict(solver="shape"), 2e-3),
    (dict(solver="shape", ring_shape_stiffness=5e5), 1e-3),
    (dict(solver="shape", ring_shape_stiffness=1e7), 1e-3),
    (dict(solver="xpbd", soft_passes=4), 1e-3),
    (dict(solver="xpbd", soft_passes=4), 2.5e-4),
    (dict(solver="xpbd", soft_passes=3), 1e-3),
]


def body_params(**kw):
    from wormfield.mechanics.params import BodyParams

    return BodyParams(**kw)


def describe(kw: dict) -> str:
    """A variant in a few words: its solver and what else differs from the default."""
    rest = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in kw.items() if k != "solver")
    return kw["solver"] + (f" ({rest})" if rest else "")


def variant_sets(kw: dict, dt: float) -> list[str]:
    """A variant as ``--set`` overrides of the run's config: its body keys and its substep."""
    sets = [f"body.{k}={v!r}" if not isinstance(v, str) else f'body.{k}="{v}"' for k, v in kw.items()]
    return sets + [f"simulation.substep={dt!r}"]


def body_rate(params, dt) -> float:
    """Simulated seconds per wall second of the body alone (the prescribed wave)."""
    import taichi as ti

    from wormfield.mechanics import prescribed, terrain
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build, placed

    g = build(params)
    ground = terrain.flat()
    body = Body(g, terrain=ground, dt=dt)
    body.reset(placed(g, ground))
    rings, sectors = g.grid
    n = int(round(0.01 / dt))
    body.set_activation(*prescribed.wave(rings, sectors, 0.0, 1.0, 0.67, 0.5))
    body.step(n)  # compiles
    ti.sync()
    t0 = time.perf_counter()
    for k in range(200):
        body.set_activation(*prescribed.wave(rings, sectors, 0.01 * k, 1.0, 0.67, 0.5))
        body.step(n)
    ti.sync()
    return 2.0 / (time.perf_counter() - t0)


def coupled(sets: list[str], duration: float, precision: str) -> dict:
    """The default run: its summary and its rate with the kernels compiled."""
    from wormfield import config
    from wormfield.run import simulate

    cfg = config.load(None, [f'simulation.precision="{precision}"', f"simulation.duration={duration}", *sets])
    sim, metrics, _, _ = simulate(cfg)
    s = metrics.summary()
    cfg_short = config.load(None, [f'simulation.precision="{precision}"', "simulation.duration=5.0", *sets])
    _, _, wall, _ = simulate(cfg_short, sim=sim)
    s["rate"] = 5.0 / wall
    return s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--precision", default="f32", choices=["f32", "f64"])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--only", type=int, nargs="*", help="the variants' indices to run (default all)")
    a = ap.parse_args()
    from wormfield import runtime

    runtime.init("cpu", a.precision)
    from calibrate_body import crawl
    from probe_body_shape import crawl as shape_crawl
    from probe_substep import separation

    print(f"{a.precision}; the default body; the coupled run {a.duration:g} s")
    print("| solver | substep ms | body alone x real time | separation after 1 s, m | crawl / eq. 3 "
          "| coupled x real time | BL/min | slip | largest roll deg | h/w min | h/w 5th pct | dent mm |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for index, (kw, dt) in enumerate(VARIANTS):
        if a.only is not None and index not in a.only:
            continue
        p = body_params(**kw)
        rate = body_rate(p, dt)
        sep = separation(dt, p)
        speed, predicted, _ = crawl(p, dt=dt)
        sets = variant_sets(kw, dt)
        s = coupled(sets, a.duration, a.precision)
        shape = shape_crawl(sets, a.duration, a.precision)
        q = np.percentile(shape["ratio"], [0, 5]) if len(shape["ratio"]) else (np.nan, np.nan)
        print(f"| {describe(kw)} | {1e3 * dt:g} | {rate:.1f} | {sep:.1e} | {speed / predicted:.3f} "
              f"| {s['rate']:.1f} | {s['speed_body_lengths_per_min']:.2f} | {s['slip']:.3f} "
              f"| {s['largest_roll_deg']:.2f} | {q[0]:.3f} | {q[1]:.3f} | {1e3 * shape['dent'].max():.1f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
