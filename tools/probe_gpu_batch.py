"""Does a batch of B default worms launch on a device, and do its worms agree? One control
step of the whole simulation (field, readout, body, sensors), then every observed array
finite and the first and last worms identical (their inputs are). Not a timing (that is
``wormfield perf``): a check of the device's launch limits and memory at a batch size.

    python tools/probe_gpu_batch.py [--batch 4096] [--arch vulkan] [--steps 1]

On Vulkan a launch may be refused past the device's work-group count
(``runtime.VULKAN_BLOCK_DIM``); lavapipe allows the standard's minimum, so a batch that
launches there launches on any Vulkan device.
"""

import argparse
import time

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--arch", default="vulkan")
    ap.add_argument("--steps", type=int, default=1, help="control steps (10 ms each)")
    args = ap.parse_args()

    import wormfield

    rt = wormfield.init(arch=args.arch, precision="f32")
    import taichi as ti

    from wormfield import config
    from wormfield.simulation import Simulation

    cfg = config.load(None, ['simulation.precision="f32"', f'simulation.arch="{rt.arch}"'])
    t0 = time.perf_counter()
    sim = Simulation(cfg, batch=args.batch)
    sim.advance(args.steps)
    ti.sync()
    obs = sim.observe()
    print(f"{args.batch} default worms on {rt.device}, schedules {sim.field.schedule} / {sim.body.schedule}: "
          f"{args.steps} control step(s) in {time.perf_counter() - t0:.0f} s wall, compiling included")
    ok = True
    for name, a in vars(obs).items():
        if isinstance(a, np.ndarray) and a.dtype.kind == "f" and a.shape[:1] == (args.batch,):
            finite, same = bool(np.isfinite(a).all()), bool(np.array_equal(a[0], a[-1]))
            ok &= finite and same
            print(f"  {name:14s} {str(a.shape):18s} {'finite' if finite else 'NOT FINITE'}, "
                  f"first and last worm {'identical' if same else 'DIFFER'}")
    print("launched, finite, worms agree" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
