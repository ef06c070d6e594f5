"""Whether the open-loop run's field runs beside its body on the second core.

    python studies/device/bench_overlap.py [--precision f64] [--records 40]

The default run's loop, record by record (``log.every`` control steps a launch, then the
record's observation, checks, metrics and MCAP record), and a twin simulation's body and
field halves of a record launched alone, taken in turn in one process: the medians (and
quartiles) of the milliseconds per record. Where the field is hidden, a record's launch
takes the body's time, not the sum; the host's work comes on top, on the main thread.
"""

import argparse
import os
import tempfile
import time

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--precision", choices=["f32", "f64"], default="f64")
    ap.add_argument("--records", type=int, default=40)
    a = ap.parse_args()

    from wormfield import runtime

    runtime.init("cpu", a.precision)
    record_loop(a)
    return 0


def record_loop(a) -> None:
    import taichi as ti

    from wormfield import config
    from wormfield.metrics import Metrics
    from wormfield.run import Recording
    from wormfield.simulation import Simulation

    cfg = config.load(None, ["simulation.duration=1000", f'simulation.precision="{a.precision}"'])
    sim, halves = Simulation(cfg), Simulation(cfg)  # the run, and a twin whose halves are launched alone
    for s in (sim, halves):
        s.advance(cfg.log.every)
    ti.sync()
    halves.coupling.rewind()  # its field at its body's time, for field.step
    metrics, every = Metrics(sim), cfg.log.every
    parts = {"a record's launch (body and field)": [], "the record's host work": [],
             "the body's substeps alone": [], "the field's steps alone": []}
    with tempfile.TemporaryDirectory() as tmp:
        rec = Recording(cfg, os.path.join(tmp, "overlap.mcap"))
        for _ in range(a.records):
            t0 = time.perf_counter()
            sim.advance(every)
            ti.sync()
            t1 = time.perf_counter()
            obs = sim.observe()
            sim.problems(obs.positions)
            rec.record(sim, metrics.add(obs))
            t2 = time.perf_counter()
            halves.body.step(every * halves.substeps_per_step)  # under the commands it holds: a crawl's cost
            ti.sync()
            t3 = time.perf_counter()
            halves.field.step(every * halves.field_steps_per_step)
            ti.sync()
            t4 = time.perf_counter()
            for key, d in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
                parts[key].append(1e3 * d)
        rec.close(sim)
    print(f"the default run's loop, {a.precision}, medians over {a.records} records of {every} control steps, ms:")
    for key, v in parts.items():
        print(f"  {key:36s} {np.median(v):6.2f}  (p25 {np.percentile(v, 25):.2f}, p75 {np.percentile(v, 75):.2f})")


if __name__ == "__main__":
    raise SystemExit(main())
