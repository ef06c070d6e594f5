"""Profile the default coupled run: Taichi's kernel profiler and the host's cProfile,
then where the wall time of a record interval goes, timed without a profiler.

    python studies/device/profile_run.py [--duration 10] [--precision f32] [--top 20] [--set KEY=VALUE ...]

1. Runs the embedded default (after one control step to compile), prints the kernels'
   time per call and in all, then the host functions by their own time; the wall time
   per control step less the kernels' time is the host's share.
2. The default run with logging, record by record (``log.every`` control steps): the
   milliseconds of the launch that advances them (``Simulation.advance``) and of the
   record's parts: copying the state (``observe``), the soundness checks, the metrics,
   the MCAP record. The launch against its body's and field's halves launched alone,
   in turn, is ``bench_overlap.py``'s.
"""

import argparse
import cProfile
import os
import pstats
import time



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--top", type=int, default=20)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="config overrides, as run's")
    a = ap.parse_args()

    import taichi as ti

    from wormfield import config, runtime
    from wormfield.run import simulate
    from wormfield.simulation import Simulation

    runtime.init("cpu", a.precision, kernel_profiler=True)
    cfg = config.load(None, [f"simulation.duration={a.duration}", f'simulation.precision="{a.precision}"', *a.set])
    sim = Simulation(cfg)
    sim.control_step()  # compile outside the profile
    ti.profiler.clear_kernel_profiler_info()
    profile = cProfile.Profile()
    t0 = time.perf_counter()
    profile.enable()
    simulate(cfg, sim=sim)
    profile.disable()
    wall = time.perf_counter() - t0
    steps = int(round(a.duration / cfg.simulation.control_dt))
    print(f"{a.duration:g} simulated s in {wall:.2f} s of wall time (under cProfile): "
          f"{1e3 * wall / steps:.2f} ms per control step")
    ti.profiler.print_kernel_profiler_info()
    pstats.Stats(profile).sort_stats("tottime").print_stats(a.top)
    record_split(cfg, sim)
    return 0


def record_split(cfg, sim) -> None:
    import tempfile

    import taichi as ti

    from wormfield.run import Recording
    from wormfield.metrics import Metrics

    sim.reset()
    metrics = Metrics(sim)
    every = cfg.log.every
    parts = dict(advance=0.0, observe=0.0, checks=0.0, metrics=0.0, logging=0.0)
    records = int(round(cfg.simulation.duration / cfg.simulation.control_dt)) // every
    with tempfile.TemporaryDirectory() as tmp:
        rec = Recording(cfg, os.path.join(tmp, "split.mcap"))
        for _ in range(records):
            t = [time.perf_counter()]
            sim.advance(every)
            ti.sync()
            t.append(time.perf_counter())
            obs = sim.observe()
            t.append(time.perf_counter())
            sim.problems(obs.positions)
            t.append(time.perf_counter())
            row = metrics.add(obs)
            t.append(time.perf_counter())
            rec.record(sim, row)
            t.append(time.perf_counter())
            for key, t0, t1 in zip(parts, t, t[1:]):
                parts[key] += 1e3 * (t1 - t0) / records
        rec.close(sim)
    print(f"per record ({every} control steps), ms: " + ", ".join(f"{k} {v:.2f}" for k, v in parts.items())
          + f"; in all {sum(parts.values()):.2f}")


if __name__ == "__main__":
    raise SystemExit(main())
