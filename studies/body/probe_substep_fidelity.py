"""What the substep and the solver move in the crawl: the figures that keep the
ring-matching solver from being the default, per solver and substep.

    python studies/body/probe_substep_fidelity.py [--only N ...]
    python studies/body/probe_substep_fidelity.py --turn-stiffness K [K ...] [--substep 0.0005]

For each variant of ``VARIANTS`` (a solver, its settings, a substep; f64):
- the neural crawl of the closed-loop test (drive 1.25 / 0.55, the last 8 s of 12,
  ``probe_slip.neural_record``): its speed over eq. 3 from its sections' strain, and the
  rings between the end rings' axial velocity weighted by their share of the weight
  (``tests/physics/test_closed_loop.py`` bounds it at 1 mm/s: the rings that stand on
  the ground stand still), and the same rings' touching nodes' axial velocity weighted
  by their load (``touching_slip``: what of the rings' motion is their contacts' own,
  the rest their centres moving over a contact that holds);
- the prescribed crawl (``probe_slip``'s, 6 s): its speed over eq. 3 from the strain it
  stands on (the test's bound: within 1 %) and the loaded rings' velocity;
- the prescribed turn of the closed-loop test (bias 0.9 on the head's third, 10 s): the
  heading it turns (the test's bound: more than 12 degrees);
- the prescribed crawl at a 5 cm step (``tests/physics/test_body.py``'s, 8 s): how far
  the head gets (the step's face at 0.75 m; the test's bound: beyond 0.8 m).
The table in mechanics/CALIBRATION.md ("The solver") is this command's output
(``studies/body/results/probe_substep_fidelity.txt``). With ``--turn-stiffness``, the
prescribed turn of the ring-matching body alone, at each ``ring_shape_stiffness``
(1/s^2) given.
"""

from __future__ import annotations

import argparse

from calibrate_body import crawl_record
from compare_solvers import describe, variant_sets
from probe_slip import decompose, neural_record

# (the body's parameters that differ from the default's, substep s)
VARIANTS = [
    (dict(solver="jacobi"), 2.5e-4),
    (dict(solver="jacobi"), 5e-4),
    (dict(solver="jacobi", soft_passes=4), 1e-3),
    (dict(solver="shape"), 2.5e-4),
    (dict(solver="shape"), 5e-4),
    (dict(solver="shape"), 1e-3),
    (dict(solver="gauss_seidel"), 5e-4),
    (dict(solver="gauss_seidel"), 1e-3),
    (dict(solver="gauss_seidel", soft_passes=2), 1e-3),
    (dict(solver="xpbd", soft_passes=4), 2.5e-4),
    (dict(solver="xpbd", soft_passes=4), 5e-4),
    (dict(solver="xpbd", soft_passes=2), 1e-3),
    (dict(solver="xpbd", soft_passes=4), 1e-3),
    (dict(solver="xpbd", soft_passes=6), 1e-3),
    (dict(solver="xpbd", soft_passes=4), 2e-3),
    (dict(solver="xpbd", soft_passes=6), 2e-3),
    (dict(solver="xpbd", soft_passes=8), 2e-3),
    (dict(solver="xpbd", soft_passes=3), 1e-3),
    (dict(solver="xpbd", soft_passes=3), 1.25e-3),
    (dict(solver="xpbd", soft_passes=4), 1.25e-3),
    (dict(solver="xpbd", soft_passes=5), 1.25e-3),
]


def touching_slip(sets: list[str], seconds: float = 12.0, warmup: float = 4.0) -> float:
    """The neural crawl's (as ``neural_record``'s) nodes of the rings between the end
    rings that carry weight in two control steps running: their axial velocity over the
    step, weighted by the lesser of their two normal forces, m/s."""
    import numpy as np

    from wormfield import config
    from wormfield.simulation import Simulation

    sim = Simulation(config.load(None, [f"simulation.duration={seconds}", "descending.w_iae=1.25",
                                        "descending.w_ipe=0.55", *sets]))
    rings, sectors = sim.geometry.grid
    between = (np.arange(rings * sectors) // sectors > 0) & (np.arange(rings * sectors) // sectors < rings - 1)
    moved, weight, before = 0.0, 0.0, None
    while sim.t < seconds - 1e-9:
        sim.control_step()
        o = sim.observe()
        x, load = o.positions[0][:, 0], o.f_normal[0][:, 2]
        if before is not None and sim.t >= warmup - 1e-9:
            w = np.where(between & (load > 0) & (before[1] > 0), np.minimum(load, before[1]), 0.0)
            moved += (w * (x - before[0])).sum() / sim.cfg.simulation.control_dt
            weight += w.sum()
        before = (x.copy(), load.copy())
    return moved / weight


def turn_heading(sets: list[str]) -> float:
    """Degrees the prescribed turn (bias 0.9, reach 0.34) turns in 10 s."""
    from wormfield import config
    from wormfield.run import simulate

    cfg = config.load(None, ['control.mode="prescribed"', 'control.pattern="turn"', "control.bias=0.9",
                             "control.bias_reach=0.34", "simulation.duration=10.0", *sets])
    return simulate(cfg).metrics.summary()["heading_change_deg"]


def step_head(params, dt: float) -> float:
    """The head's farthest x after 8 s of the prescribed wave toward a 5 cm step at
    0.75 m (mu 1), m."""
    from wormfield.mechanics import prescribed, terrain
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build, placed
    from wormfield.mechanics.params import ContactParams

    g = build(params)
    step = terrain.step(height=params.radius / 2, at_x=0.75)
    b = Body(g, ContactParams(mu_static=1.0, mu_kinetic=0.8), step, dt=dt)
    b.reset(placed(g, step, x=0.0))
    per_10ms = int(round(0.01 / dt))
    for k in range(800):
        b.set_activation(*prescribed.wave(params.rings, params.strands, 0.01 * k, 1.0, 0.67, 1.0))
        b.step(per_10ms)
    return float(b.positions()[0][:, 0].max())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", type=int, nargs="*", help="indices into VARIANTS")
    ap.add_argument("--turn-stiffness", type=float, nargs="+", metavar="K",
                    help="the prescribed turn alone, ring matching at these ring_shape_stiffness values")
    ap.add_argument("--substep", type=float, default=5e-4, help="s, with --turn-stiffness")
    args = ap.parse_args(argv)
    from wormfield import config, runtime

    runtime.init("cpu", "f64")
    if args.turn_stiffness:
        print(f"the prescribed turn (bias 0.9, reach 0.34, 10 s), ring matching at {1e3 * args.substep:g} ms")
        for k in args.turn_stiffness:
            sets = variant_sets(dict(solver="shape", ring_shape_stiffness=k), args.substep)
            print(f"  ring_shape_stiffness {k:g}: {turn_heading(sets):.1f} deg", flush=True)
        return 0
    print("| solver | substep ms | neural: speed / eq. 3 | neural: rings between, mm/s | their touching nodes, "
          "mm/s | prescribed: speed / eq. 3 from the standing strain | prescribed: loaded rings, mm/s | "
          "prescribed turn, deg | head at the 5 cm step, m |")
    print("|---|---|---|---|---|---|---|---|---|")
    for k, (kw, dt) in enumerate(VARIANTS):
        if args.only and k not in args.only:
            continue
        sets = variant_sets(kw, dt)
        neural = decompose(neural_record(["descending.w_iae=1.25", "descending.w_ipe=0.55", *sets]))
        body = config.load(None, sets).body
        crawl = decompose(crawl_record(body, dt=dt))
        print(f"| {describe(kw)} | {1e3 * dt:g} | {neural['speed'] / neural['predicted']:.3f} | "
              f"{1e3 * neural['drift_parts'][2]:+.2f} | {1e3 * touching_slip(sets):+.2f} | "
              f"{crawl['speed'] / crawl['from_standing']:.3f} | "
              f"{1e3 * crawl['anchor_velocity']:+.2f} | {turn_heading(sets):.1f} | {step_head(body, dt):.3f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
