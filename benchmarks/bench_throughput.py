"""Worm-seconds per wall second of B default worms, with config overrides, for side by
side comparisons of two trees or two settings:

    python benchmarks/bench_throughput.py [--batches 1,64] [--seconds 3] [--set KEY=VALUE ...]
    /tmp/base/.venv/bin/python /tmp/base/benchmarks/bench_throughput.py ...   # another tree, installed in its own venv

f32 on the CPU, each batch advanced a record interval (10 control steps) at a time, as a
run advances, for ``--seconds`` of wall time after a first control step that compiles.
``wormfield perf``'s batch rows measure the same with the defaults only.
"""

import argparse
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", default="1,64", help="batch sizes, comma separated")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()

    from wormfield import config, runtime

    runtime.init("cpu", "f32")
    from wormfield.simulation import Simulation

    cfg = config.load(None, ['simulation.precision="f32"', *a.set])
    every = cfg.log.every
    for B in (int(b) for b in a.batches.split(",")):
        sim = Simulation(cfg, batch=B)
        sim.control_step()  # compile outside the timing
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < a.seconds:
            sim.advance(every)
            n += every
        wall = time.perf_counter() - t0
        print(f"B = {B:4d}: {B * n * cfg.simulation.control_dt / wall:7.2f} worm-s per wall s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
