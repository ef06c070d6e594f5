"""Whether a Taichi kernel launch lets other Python threads run (releases the GIL).

    python studies/device/probe_gil.py [--seconds 1]

A Python thread counts in a loop while the main thread runs one serial CPU kernel of
about ``--seconds``; printed: its count during the kernel against its count in as long
after. Close counts: the launch releases the GIL, and work such as encoding a record
could overlap the kernels on a thread; a count near zero during the kernel: it holds
the GIL, and only another process could.
"""

import argparse
import threading
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0)
    a = ap.parse_args(argv)
    import taichi as ti

    ti.init(arch=ti.cpu, cpu_max_num_threads=1)
    out = ti.field(ti.f64, shape=())

    @ti.kernel
    def busy(n: ti.i64):
        s = 0.0
        for _ in range(1):  # the outermost loop serial: one thread
            for i in range(n):
                s += ti.sin(ti.cast(i, ti.f64))
        out[None] = s

    n = 1_000_000
    busy(n)  # compile
    t0 = time.perf_counter()
    busy(n)
    n = int(n * a.seconds / (time.perf_counter() - t0))
    count, stop = [0], [False]

    def spin():
        while not stop[0]:
            count[0] += 1

    thread = threading.Thread(target=spin)
    thread.start()
    time.sleep(0.2)
    before, t0 = count[0], time.perf_counter()
    busy(n)
    ti.sync()
    kernel_s = time.perf_counter() - t0
    during = count[0] - before
    time.sleep(kernel_s)
    after = count[0] - before - during
    stop[0] = True
    thread.join()
    print(f"Taichi {'.'.join(map(str, ti.__version__))}: a {kernel_s:.2f} s kernel; the other thread counted "
          f"{during:,} during it and {after:,} in as long after")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
