"""Memory of a long run with logging: the resident set size (RSS) of this process, sampled
every simulated minute of the default run recorded to MCAP.

    python benchmarks/bench_memory.py [--minutes 30] [--out benchmarks/results/memory.json]

The goal (issue 7): constant memory after the first simulated minute. The JSON holds the
samples (simulated s, wall s, RSS MiB, MCAP size MiB) and the growth from minute 1 to the
end. The run's MCAP goes to a temporary folder and is deleted.
"""

import argparse
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def rss_mib() -> float:
    """Current resident set size (not the peak), from /proc."""
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--out", default=None, help="write the samples as JSON here")
    a = ap.parse_args()

    from experiments import config, runtime
    from experiments.run import Recording, simulate

    runtime.init(arch="cpu", precision=a.precision)
    duration = a.minutes * 60.0
    cfg = config.load(None, [f"simulation.duration={duration}", f'simulation.precision="{a.precision}"'])
    samples = []
    with tempfile.TemporaryDirectory() as tmp:
        mcap = os.path.join(tmp, "long.mcap")
        rec = Recording(cfg, mcap)
        t0 = time.perf_counter()
        next_sample = [0.0]

        def record(sim, row):
            rec.record(sim, row)
            if sim.t >= next_sample[0]:
                next_sample[0] += 60.0
                size = os.path.getsize(mcap) / 2 ** 20 if os.path.exists(mcap) else 0.0
                samples.append(dict(sim_s=sim.t, wall_s=time.perf_counter() - t0, rss_mib=rss_mib(), mcap_mib=size))
                print(f"t {sim.t:7.0f} s  wall {samples[-1]['wall_s']:6.0f} s  RSS {samples[-1]['rss_mib']:7.1f} MiB  "
                      f"MCAP {size:6.1f} MiB", flush=True)

        sim, metrics, wall, error = simulate(cfg, record=record)
        rec.close(sim, error)
    after_first = [s for s in samples if s["sim_s"] >= 60.0]
    growth = after_first[-1]["rss_mib"] - after_first[0]["rss_mib"] if after_first else float("nan")
    result = dict(command="python benchmarks/bench_memory.py " + " ".join(sys.argv[1:]), minutes=a.minutes,
                  precision=a.precision, error=error, wall_s=wall, samples=samples,
                  rss_growth_after_first_minute_mib=growth)
    print(f"RSS growth from minute 1 to the end: {growth:+.1f} MiB ({'unstable: ' + error if error else 'stable run'})")
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(result, fh, indent=1)
    return 0 if error is None else 1


if __name__ == "__main__":
    raise SystemExit(main())
