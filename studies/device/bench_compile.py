"""What compiling costs a simulation: with and without Taichi's advanced optimizations,
and without wormfield's cache of Taichi's source excerpts (wormfield/source_excerpts.py):

    python studies/device/bench_compile.py [--steps 100]

Each setting runs in a fresh process with an empty offline cache (Taichi's arch and
options are fixed per process, and a cached kernel would not be compiled): building the
default config's simulation, its first control step (which compiles the kernels), and
``--steps`` more. Then a second simulation in the same process: its kernels are bound to
its own fields, so they compile again; and a third, built once the second is closed, on
its parts (``Simulation.close``), which compiles nothing but the kernels that put the
parts back as built. The tests compile without the optimizations (``tests/conftest.py``).

Then, for the first simulation of the tests' setting, each kernel launched while it is
built and takes its first step: how many kernels of that name, the seconds of their
launches (a first launch compiles), and the source excerpts Taichi's front end asked
for against the distinct ones.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = """
import collections, json, sys, time
import wormfield
from taichi.lang import kernel_impl
from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext
from wormfield import config
from wormfield.simulation import Simulation
wormfield.init(arch="cpu", precision="f64")
cached = ASTTransformerContext.get_pos_info
if sys.argv[2] == "uncached":
    ASTTransformerContext.get_pos_info = cached.original
launch = kernel_impl.Kernel.launch_kernel
kernels = collections.defaultdict(lambda: [0, 0.0])
excerpts = []
def timed(self, *a, **k):
    t = time.perf_counter()
    try:
        return launch(self, *a, **k)
    finally:
        kernels[self.func.__qualname__][0] += 1
        kernels[self.func.__qualname__][1] += time.perf_counter() - t
def counted(ctx, node):
    text = ASTTransformerContext.counted_inner(ctx, node)
    excerpts.append(text)
    return text
ASTTransformerContext.counted_inner = ASTTransformerContext.get_pos_info
ASTTransformerContext.get_pos_info = counted
kernel_impl.Kernel.launch_kernel = timed
out = []
for k in range(3):
    if k == 2:
        sim.close()  # the third takes the second's parts
    t0 = time.perf_counter()
    sim = Simulation(config.load(None))
    t1 = time.perf_counter()
    sim.advance(1)
    t2 = time.perf_counter()
    if k == 0:
        first = dict(kernels=sorted(((n, list(v)) for n, v in kernels.items()), key=lambda kv: -kv[1][1]),
                     excerpts=len(excerpts),
                     distinct=len(set(excerpts)))
    sim.advance(int(sys.argv[1]))
    t3 = time.perf_counter()
    out.append(dict(build_s=t1 - t0, first_step_s=t2 - t1, steps_s=t3 - t2))
print(json.dumps(dict(times=out, first=first)))
"""

SETTINGS = (("1", "cached", "on"), ("0", "cached", "off"), ("0", "uncached", "off, excerpts uncached"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    a = ap.parse_args()
    print(f"default config, f64, CPU; {a.steps} control steps after the first")
    print("advanced optimization    simulation  build (s)  first step (s)  steps (s)")
    breakdown = None
    for flag, excerpts, label in SETTINGS:
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, TI_ADVANCED_OPTIMIZATION=flag, TI_OFFLINE_CACHE_FILE_PATH=cache)
            r = subprocess.run([sys.executable, "-c", CHILD, str(a.steps), excerpts], env=env,
                               capture_output=True, text=True)
        if r.returncode:
            print(r.stderr[-2000:])
            return 1
        result = json.loads(r.stdout.strip().splitlines()[-1])
        for k, t in enumerate(result["times"]):
            which = f"{k + 1}" if k < 2 else "3, on 2's"
            print(f"{label:23s}  {which:>10s}  {t['build_s']:9.2f}  {t['first_step_s']:14.2f}  {t['steps_s']:9.2f}")
        if (flag, excerpts) == ("0", "cached"):
            breakdown = result["first"]
    print("\nthe first simulation, advanced optimization off: kernels launched in its build and first step")
    print("kernels  launches (s)  name")
    for name, (count, seconds) in breakdown["kernels"]:
        print(f"{count:7d}  {seconds:12.3f}  {name}")
    print(f"source excerpts asked for {breakdown['excerpts']:,}, distinct {breakdown['distinct']:,}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
