"""The xpbd body with its soft springs and fibers solved one after the other, as the
other solvers solve them: how much of the neural turn does the split cost at 1 ms?

    python studies/body/probe_split.py [--blocks R] [--block-sweeps L] [--duration 30]
        [--precision f32] [--set KEY=VALUE ...]
    python studies/body/probe_split.py --swept [...]
    python studies/body/probe_split.py --time [--precision f64]

The xpbd body sweeps its fibers with its soft springs, one solve
(``Body.fibers_in_sweeps``). Split, as the other solvers are, a substep solves the
soft springs (``soft_passes`` sweeps and a restart, to backward Euler's solution for
them alone), then the fibers (``fiber_passes`` mirrored Gauss-Seidel passes, plain
position projections), then the contacts: the fibers' pass moves the nodes the soft
springs' solve had placed, and the soft springs never see it within the substep, an
operator split whose error grows with the substep. Here the fibers' pass is followed by
R - 1 more blocks of L xpbd sweeps (the multipliers carried on) and one more fibers'
pass, so that R = 1 is the split and a larger R brings the two solves toward their joint
solution. ``--swept``: the body as it is, the fibers in the sweeps. ``--time``: the bare
body's substep at 1 ms (flat ground, half activation), split (R = 1) and swept, timed
side by side (``experiments.perf.rates``: the best of alternated windows).

The neural turn of ``probe_roll.py`` (command 0.8, the suite's field noise) is run with
the options given; printed every 2.5 s, the heading change and the roll (deg), then the
path's length and the fibers' strain (length against rest, over the samples after the
first 2 s): the fibers are nearly inextensible (``body.fiber_compliance``), so their
strain is the part of the braid's give the solve leaves. The body class is substituted
for the simulation's, as ``probe_bdf2.py`` does: the fused schedule on the CPU only.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import taichi as ti

SAMPLE = 0.5  # s between samples (the strain's)
PRINTED = 5  # samples from one printed to the next


def split_body_class(blocks: int, block_sweeps: int):
    from wormfield.mechanics.body import Body

    @ti.data_oriented
    class SplitBody(Body):
        fibers_in_sweeps = False

        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            if self._wide is not None or not self.xpbd:
                raise ValueError("the split study runs the xpbd solver's fused schedule")

        @ti.func
        def fibers_mirrored(self, b, alpha):
            Body.fibers_mirrored(self, b, alpha)
            for _block in ti.static(range(blocks - 1)):
                for _sweep in range(block_sweeps):
                    for item in range(self.n_items):
                        self.sweep_item(b, item)
                Body.fibers_mirrored(self, b, alpha)

    return SplitBody


def time_substeps(precision: str) -> int:
    """The bare body's substep at 1 ms, split and swept, microseconds side by side."""
    from wormfield.experiments.perf import rates
    from wormfield.mechanics import terrain
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build, placed
    from wormfield.mechanics.params import SOLVER_PASSES, SOLVER_SUBSTEP, BodyParams

    g = build(BodyParams(solver="xpbd", soft_passes=SOLVER_PASSES["xpbd"]))
    steps = []
    for cls in (split_body_class(1, 1), Body):
        body = cls(g, dt=SOLVER_SUBSTEP["xpbd"])
        body.reset(placed(g, terrain.flat()))
        body.set_activation(0.5, 0.3)
        body.step(1)  # compile
        steps.append(body.step)
    split, swept = (1e6 / r for r in rates(steps, [8, 8], 8.0, windows=8))
    print(f"xpbd at 1 ms, {precision}, us a substep: split {split:.1f}, swept {swept:.1f} ({swept / split:.3f}x)")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=1, help="soft-springs-and-fibers blocks a substep (1: the split)")
    ap.add_argument("--block-sweeps", type=int, default=2, help="xpbd sweeps in each block after the first")
    ap.add_argument("--swept", action="store_true", help="the body as it is: the fibers in the xpbd sweeps")
    ap.add_argument("--time", action="store_true", help="time a substep, split and swept, side by side")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--precision", default="f32", choices=["f32", "f64"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    if a.blocks < 1 or a.block_sweeps < 1:
        ap.error("--blocks and --block-sweeps must be >= 1")

    from wormfield import config, runtime

    runtime.init("cpu", a.precision)
    # the blocks are Python constants of the compiled kernels: no cached kernel of another count
    ti.lang.impl.current_cfg().offline_cache = False
    import wormfield.mechanics.body as body_module
    from wormfield.experiments.bench import NOISE
    from wormfield.mechanics import observe
    from wormfield.mechanics.geometry import FIBER
    from wormfield.simulation import Simulation

    if a.time:
        return time_substeps(a.precision)
    if not a.swept:
        body_module.Body = split_body_class(a.blocks, a.block_sweeps)
    sets = ['body.solver="xpbd"', *a.set]
    solve = "the fibers in the sweeps" if a.swept else f"split, blocks {a.blocks} (then {a.block_sweeps} sweeps each)"
    print(f"{solve}; overrides: {sets}; {a.precision}")
    cfg = config.load(None, [f'simulation.precision="{a.precision}"', NOISE, "descending.turn=0.8", *sets,
                             f"simulation.duration={a.duration}"])
    sim = Simulation(cfg)
    g = sim.geometry
    fibers, fiber_rest = g.springs[g.kinds == FIBER], g.rest_lengths[g.kinds == FIBER]
    per_sample = int(round(SAMPLE / cfg.simulation.control_dt))
    headings, rolls, centres, strains = [], [], [], []
    for k in range(int(round(a.duration / SAMPLE)) + 1):
        if k:
            sim.advance(per_sample)
        x = sim.body.positions()
        headings.append(observe.heading(g, x)[0])
        rolls.append(math.degrees(observe.roll(g, x)[0]))
        centres.append(x[0].mean(axis=0)[:2])
        if k * SAMPLE >= 2.0:
            length = np.linalg.norm(x[0][fibers[:, 0]] - x[0][fibers[:, 1]], axis=1)
            strains.append(np.abs(length - fiber_rest) / fiber_rest)
    turned = np.degrees(np.unwrap(headings) - headings[0])
    strain = np.array(strains)
    shown = range(0, len(turned), PRINTED)
    print("t (s):          " + " ".join(f"{k * SAMPLE:5.1f}" for k in shown))
    print("heading (deg):  " + " ".join(f"{turned[k]:5.1f}" for k in shown))
    print("roll (deg):     " + " ".join(f"{rolls[k]:5.1f}" for k in shown))
    path = np.linalg.norm(np.diff(np.array(centres), axis=0), axis=1).sum()
    print(f"path {path:.3f} m; fibers' |strain|: mean {strain.mean():.2e}, 99th percentile "
          f"{np.percentile(strain, 99):.2e}, largest {strain.max():.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
