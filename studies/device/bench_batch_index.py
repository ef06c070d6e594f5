"""The fused schedule's worm index, opaque to the compiler (``Body.worm``) or a constant
for a batch of one (as it was): whether a worm in a batch ends where the same worm alone
ends, and what each costs.

    python studies/device/bench_batch_index.py [--precision f32] [--solver xpbd] [--blocks 10]

The bare body under the prescribed wave at three squeezes: 300 substeps as a batch of
three and the third worm alone, the largest distance between the two, m (0 is bit for
bit); then one worm of each kind timed in alternated blocks of 200 substeps in this
process, microseconds a substep (the best block, and the median).
"""

import argparse
import statistics
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--solver", default="xpbd")
    ap.add_argument("--blocks", type=int, default=10)
    a = ap.parse_args()

    from wormfield import runtime

    runtime.init("cpu", a.precision)
    import numpy as np
    import taichi as ti

    from wormfield.mechanics import prescribed, terrain
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build, placed
    from wormfield.mechanics.params import BodyParams

    @ti.data_oriented
    class ConstantIndex(Body):
        @ti.func
        def _substeps(self, n, dt, mu_s, mu_k, fwd, bwd, side):
            for t in range(self.batch * self.stride):
                if t % self.stride == 0:
                    for b in range(self.batch):
                        if b == t // self.stride:
                            self.advance_worm(b, n, dt, mu_s, mu_k, fwd, bwd, side)

    p = BodyParams(solver=a.solver)
    g = build(p)
    waves = [prescribed.wave(p.rings, p.strands, 0.0, s, 0.35, 1.0, 0.3) for s in (0.2, 0.6, 1.0)]

    def started(cls, worms):
        body = cls(g, batch=len(worms))
        body.reset(placed(g, terrain.flat()))
        body.set_activation(np.stack([w[0] for w in worms]), np.stack([w[1] for w in worms]))
        return body

    kinds = {"opaque (Body.worm)": Body, "constant (as it was)": ConstantIndex}
    apart, alone = {}, {}
    for name, cls in kinds.items():
        batch, one = started(cls, waves), started(cls, waves[2:])
        batch.step(300)
        one.step(300)
        apart[name] = float(np.abs(one.positions()[0] - batch.positions()[2]).max())
        alone[name] = one
    times = {name: [] for name in kinds}
    for _ in range(a.blocks):
        for name, one in alone.items():
            t = time.perf_counter()
            one.step(200)
            times[name].append(1e6 * (time.perf_counter() - t) / 200)
    print(f"the fused schedule's worm index, {a.precision}, {a.solver} body, {a.blocks} blocks of 200 substeps each")
    print(f"{'index':>22} | batch of 3 vs alone, m | us a substep: best, median")
    for name in kinds:
        print(f"{name:>22} | {apart[name]:22.2e} | {min(times[name]):.1f}, {statistics.median(times[name]):.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
