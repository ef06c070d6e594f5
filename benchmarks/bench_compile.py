"""What compiling costs a simulation, with and without Taichi's advanced optimizations:

    python benchmarks/bench_compile.py [--steps 100]

Each setting runs in a fresh process with an empty offline cache (Taichi's arch and
options are fixed per process, and a cached kernel would not be compiled): building the
default config's simulation, its first control step (which compiles the kernels), and
``--steps`` more. Then a second simulation in the same process: its kernels are bound to
its own fields, so they compile again. The tests compile without the optimizations
(``tests/conftest.py``).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = """
import json, sys, time
import wormfield
from wormfield import config
from wormfield.simulation import Simulation
wormfield.init(arch="cpu", precision="f64")
out = []
for _ in range(2):
    t0 = time.perf_counter()
    sim = Simulation(config.load(None))
    t1 = time.perf_counter()
    sim.advance(1)
    t2 = time.perf_counter()
    sim.advance(int(sys.argv[1]))
    t3 = time.perf_counter()
    out.append(dict(build_s=t1 - t0, first_step_s=t2 - t1, steps_s=t3 - t2))
print(json.dumps(out))
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    a = ap.parse_args()
    print(f"default config, f64, CPU; {a.steps} control steps after the first")
    print("advanced optimization  simulation  build (s)  first step (s)  steps (s)")
    for flag in ("1", "0"):
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, TI_ADVANCED_OPTIMIZATION=flag, TI_OFFLINE_CACHE_FILE_PATH=cache)
            r = subprocess.run([sys.executable, "-c", CHILD, str(a.steps)], env=env, capture_output=True, text=True)
        if r.returncode:
            print(r.stderr[-2000:])
            return 1
        for k, t in enumerate(json.loads(r.stdout.strip().splitlines()[-1])):
            print(f"{'on' if flag == '1' else 'off':21s}  {k + 1:10d}  {t['build_s']:9.2f}  {t['first_step_s']:14.2f}  "
                  f"{t['steps_s']:9.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
