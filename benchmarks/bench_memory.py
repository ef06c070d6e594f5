"""Memory of a long run with logging: the resident set size (RSS) of this process, sampled
every simulated minute of the default run recorded to MCAP.

    python benchmarks/bench_memory.py [--minutes 30] [--out benchmarks/results/memory.json] [--trace N]

The goal: constant memory after the first simulated minute. The JSON holds the
samples (simulated s, wall s, RSS MiB, MCAP size MiB), the growth from minute 1 to the
end and the trend (a line fitted to the samples from minute 1, MiB per simulated hour). The run's MCAP goes to a temporary folder and is deleted. ``--trace N`` also follows the
Python heap (tracemalloc: a run about 4x slower, whose RSS then includes tracemalloc's
own records) and prints the N allocation sites that grew most from minute 1 to the end:
what of the growth is Python's, and where.
"""

import argparse
import json
import os
import sys
import tempfile
import time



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
    ap.add_argument("--trace", type=int, default=0, metavar="N",
                    help="follow the Python heap and print its N fastest-growing allocation sites")
    a = ap.parse_args()
    if a.trace:
        import tracemalloc

        tracemalloc.start(8)
    snapshots = []

    from wormfield import config, runtime
    from wormfield.run import Recording, simulate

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
                if a.trace:  # keep the minute-1 snapshot and the latest only (each holds every trace)
                    snap = tracemalloc.take_snapshot()
                    if len(samples) <= 2:  # minute 0, then minute 1
                        snapshots[:] = [snap]
                    else:
                        snapshots[1:] = [snap]
                    samples[-1]["python_heap_mib"] = tracemalloc.get_traced_memory()[0] / 2 ** 20
                print(f"t {sim.t:7.0f} s  wall {samples[-1]['wall_s']:6.0f} s  RSS {samples[-1]['rss_mib']:7.1f} MiB  "
                      f"MCAP {size:6.1f} MiB", flush=True)

        sim, metrics, wall, error = simulate(cfg, record=record)
        rec.close(sim, error)
    after_first = [s for s in samples if s["sim_s"] >= 60.0]
    growth = after_first[-1]["rss_mib"] - after_first[0]["rss_mib"] if after_first else float("nan")
    # the trend: a least-squares line through the samples from minute 1 (the RSS moves by
    # a MiB or two from sample to sample as the allocators take and return pages)
    trend = float("nan")
    if len(after_first) >= 3:
        import numpy as np

        minutes = np.array([s["sim_s"] for s in after_first]) / 60.0
        trend = float(np.polyfit(minutes, [s["rss_mib"] for s in after_first], 1)[0]) * 60.0
    result = dict(command="python benchmarks/bench_memory.py " + " ".join(sys.argv[1:]), minutes=a.minutes,
                  precision=a.precision, error=error, wall_s=wall, samples=samples,
                  rss_growth_after_first_minute_mib=growth, rss_trend_mib_per_hour=trend)
    print(f"RSS growth from minute 1 to the end: {growth:+.1f} MiB, trend {trend:+.2f} MiB per simulated hour "
          f"({'unstable: ' + error if error else 'stable run'})")
    if a.trace and len(snapshots) == 2:
        heap = [s["python_heap_mib"] for s in after_first]
        result["python_heap_growth_after_first_minute_mib"] = heap[-1] - heap[0]
        print(f"Python heap growth from minute 1 to the end: {heap[-1] - heap[0]:+.2f} MiB; the sites that grew most:")
        # each allocation charged to the innermost frame in this repository's code
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        growth_at = {}
        for stat in snapshots[1].compare_to(snapshots[0], "traceback"):
            ours = [f for f in stat.traceback if f.filename.startswith(root) and "/site-packages/" not in f.filename]
            frame = (ours or list(stat.traceback))[-1]  # frames run from the oldest to the innermost
            key = f"{os.path.relpath(frame.filename, root)}:{frame.lineno}"
            size, count = growth_at.get(key, (0, 0))
            growth_at[key] = (size + stat.size_diff, count + stat.count_diff)
        for key, (size, count) in sorted(growth_at.items(), key=lambda kv: -kv[1][0])[:a.trace]:
            print(f"  {size / 2 ** 20:+8.3f} MiB {count:+8d} blocks  {key}")
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(result, fh, indent=1)
    return 0 if error is None else 1


if __name__ == "__main__":
    raise SystemExit(main())
