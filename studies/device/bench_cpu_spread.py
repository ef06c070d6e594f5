"""How Taichi 1.7.4's CPU backend shares the outermost loop of a kernel among its threads,
and the remedy of wormfield/device.py:

    python studies/device/bench_cpu_spread.py

Each row advances ``items`` independent items (the same serial work each, like a worm),
once as ``for b in range(items)`` and once spread as ``for t in range(items * 512)``
with the work at the multiples of 512; printed: wall seconds and CPU seconds per wall
second (threads busy) of each. The plain loop stays on one thread until the loop has
more than 512 iterations: the backend hands out blocks of 512 iterations.
"""

import os
import time


WORK = 40_000_000  # sin evaluations in all, split over the items


def main() -> int:
    import taichi as ti

    from wormfield import runtime
    from wormfield import device

    runtime.init(arch="cpu", precision="f32")
    print(f"threads: {os.cpu_count()}, spread stride {device.stride()}")
    print(f"{'items':>6} {'plain wall s':>12} {'busy':>5} {'spread wall s':>13} {'busy':>5}")
    for items in (2, 8, 64, 256, 1024):
        y = ti.field(float, shape=items)
        stride = device.stride()

        @ti.kernel
        def plain(n: ti.i32):
            for b in range(items):
                acc = 0.0
                for s in range(n):
                    acc = ti.sin(acc + 0.001)
                y[b] = acc

        @ti.kernel
        def spread(n: ti.i32):
            for t in range(items * stride):
                if t % stride == 0:
                    acc = 0.0
                    for s in range(n):
                        acc = ti.sin(acc + 0.001)
                    y[t // stride] = acc

        row = []
        for kernel in (plain, spread):
            kernel(1)
            ti.sync()
            t0, c0 = time.perf_counter(), time.process_time()
            kernel(WORK // items)
            ti.sync()
            wall = time.perf_counter() - t0
            row += [wall, (time.process_time() - c0) / wall]
        print(f"{items:6d} {row[0]:12.3f} {row[1]:5.2f} {row[2]:13.3f} {row[3]:5.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
