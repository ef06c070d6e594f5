"""Profile the default coupled run: Taichi's kernel profiler and the host's cProfile.

    python benchmarks/profile_run.py [--duration 10] [--precision f32] [--top 20]

Runs the embedded default (after one control step to compile), prints the kernels' time
per call and in all, then the host functions by their own time; the wall time per control
step less the kernels' time is the host's share.
"""

import argparse
import cProfile
import os
import pstats
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--top", type=int, default=20)
    a = ap.parse_args()

    import taichi as ti

    from experiments import config, runtime
    from experiments.run import simulate
    from experiments.simulation import Simulation

    runtime.init("cpu", a.precision, kernel_profiler=True)
    cfg = config.load(None, [f"simulation.duration={a.duration}", f'simulation.precision="{a.precision}"'])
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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
