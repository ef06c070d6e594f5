"""How the neural crawl's touching nodes move, substep by substep.

    python studies/body/probe_touch_motion.py [--substep 0.001] [--set body.KEY=VALUE ...]

The default neural crawl of the closed-loop test (drive 1.25 / 0.55, f64, 10 s) is run
once at the default substep to take its actuator commands (every 10 ms control step);
they are then replayed on a bare body of the given substep and ``--set``, one substep a
launch, so that every substep's contact can be read. Over the last 6 s, for the nodes of
the rings between the end rings that carry weight at both ends of a control step (as
``probe_substep_fidelity.touching_slip``, weighted by the lesser normal force): their
axial velocity, split into what they moved in the substeps they touched the ground
(``Body.contact_share`` > 0) and in those they did not, and the share of their substeps
without a touch; beside it the rings between's axial velocity weighted by each ring's
normal force (``probe_slip``'s "rings between"). A touching node that moves while it
touches is not lifting and setting down (its contact chattering): it moves within the
hold, or slides.
"""

from __future__ import annotations

import argparse

import numpy as np

SECONDS, WARMUP, CONTROL_DT = 10.0, 4.0, 0.01


def commands(sets: list[str]) -> tuple:
    """The default run's (field's) commands at each control step, its geometry's start
    positions and its ground."""
    from wormfield import config
    from wormfield.simulation import Simulation

    sim = Simulation(config.load(None, [f"simulation.duration={SECONDS}", *sets]))
    out = []
    while sim.t < SECONDS - 1e-9:
        sim.control_step()
        s = sim.body.snapshot()
        out.append((s["cmd_c"], s["cmd_l"]))  # what the body's substeps of that step took
    return out, sim.start_positions, sim.ground


def replay(cmds, start, ground, cfg) -> dict:
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build

    g = build(cfg.body)
    dt = cfg.simulation.substep
    body = Body(g, cfg.contact, ground, dt=dt)
    body.reset(start)
    rings, sectors = g.grid
    ring = np.arange(rings * sectors) // sectors
    between = (ring > 0) & (ring < rings - 1)
    per = int(round(CONTROL_DT / dt))
    sums = dict(weight=0.0, moved=0.0, touched=0.0, untouched=0.0, n_on=0, n_off=0, ring_load=0.0, ring_moved=0.0)
    x_last = f_last = None
    for k, (c, lo) in enumerate(cmds):
        body.set_activation(c, lo)
        xs, shares, loads = [], [], []
        for _ in range(per):
            body.step(1)
            s = body.snapshot()
            xs.append(s["x"][0][:, 0]), shares.append(s["contact_share"][0]), loads.append(s["f_normal"][0][:, 2])
        if k * CONTROL_DT >= WARMUP and x_last is not None:
            x = np.array([x_last] + xs)
            sel = between & (f_last > 0) & (loads[-1] > 0)
            w = np.minimum(f_last, loads[-1])[sel]
            dx = np.diff(x[:, sel], axis=0)
            on = np.array(shares)[:, sel] > 0
            sums["weight"] += w.sum()
            sums["moved"] += (w * (x[-1, sel] - x[0, sel])).sum()
            sums["touched"] += (dx * on * w).sum()
            sums["untouched"] += (dx * ~on * w).sum()
            sums["n_on"] += on.sum()
            sums["n_off"] += (~on).sum()
            ring_load = np.mean(loads, axis=0).reshape(rings, sectors).sum(axis=1)[1:-1]
            ring_dx = (x[-1] - x[0]).reshape(rings, sectors).mean(axis=1)[1:-1]
            sums["ring_load"] += ring_load.sum()
            sums["ring_moved"] += (ring_load * ring_dx).sum()
        x_last, f_last = xs[-1], loads[-1]
    mm_s = 1e3 / (sums["weight"] * CONTROL_DT)
    return dict(moved=sums["moved"] * mm_s, touched=sums["touched"] * mm_s, untouched=sums["untouched"] * mm_s,
                off_share=sums["n_off"] / (sums["n_on"] + sums["n_off"]),
                rings=1e3 * sums["ring_moved"] / (sums["ring_load"] * CONTROL_DT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--substep", type=float, help="s (default: the solver's)")
    ap.add_argument("--set", action="append", default=[], metavar="body.KEY=VALUE")
    args = ap.parse_args(argv)
    from wormfield import config, runtime

    runtime.init("cpu", "f64")
    drive = ["descending.w_iae=1.25", "descending.w_ipe=0.55"]
    cmds, start, ground = commands(drive)
    sets = [*drive, *args.set] + ([f"simulation.substep={args.substep}"] if args.substep else [])
    cfg = config.load(None, sets)
    r = replay(cmds, start, ground, cfg)
    print(f"substep {1e3 * cfg.simulation.substep:g} ms {' '.join(args.set) or '(the default body)'}: "
          f"touching nodes {r['moved']:+.2f} mm/s, of it {r['touched']:+.2f} while touching and "
          f"{r['untouched']:+.2f} not; substeps without a touch {100 * r['off_share']:.1f} %; "
          f"rings between {r['rings']:+.2f} mm/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
