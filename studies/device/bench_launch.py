"""What a small kernel launch costs the host on this machine (Taichi 1.7.4, CPU):

    python studies/device/bench_launch.py [--repeats 2000]

An empty kernel; a copy of a default body's 336 contact flags into a NumPy array, with
one serial loop and with one parallel loop; the same with three parallel loops (a
record's copy before ``fields/device.serial_copies``). The parallel loop's hand-out to
the CPU backend's threads, not the copy, is what costs: the reason the record's copies
run serially on the CPU.
"""

import argparse
import time



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2000)
    a = ap.parse_args()

    import numpy as np
    import taichi as ti

    from wormfield import runtime

    runtime.init("cpu", "f32")
    n = 336  # nodes of the default body
    src = ti.field(ti.i32, n)
    out = np.zeros(n, np.int32)

    @ti.kernel
    def empty():
        pass

    @ti.kernel
    def serial(o: ti.types.ndarray(dtype=ti.i32, ndim=1)):
        ti.loop_config(serialize=True)
        for i in range(n):
            o[i] = src[i]

    @ti.kernel
    def parallel(o: ti.types.ndarray(dtype=ti.i32, ndim=1)):
        for i in range(n):
            o[i] = src[i]

    @ti.kernel
    def three_parallel(o: ti.types.ndarray(dtype=ti.i32, ndim=1)):
        for i in range(n):
            o[i] = src[i]
        for i in range(n):
            o[i] += src[i]
        for i in range(n):
            o[i] += src[i]

    def us(call):
        call()
        ti.sync()
        t0 = time.perf_counter()
        for _ in range(a.repeats):
            call()
        ti.sync()
        return 1e6 * (time.perf_counter() - t0) / a.repeats

    rows = [("empty kernel", us(empty)), ("copy, one serial loop", us(lambda: serial(out))),
            ("copy, one parallel loop", us(lambda: parallel(out))),
            ("copy, three parallel loops", us(lambda: three_parallel(out)))]
    for name, v in rows:
        print(f"{name:28s} {v:7.1f} us a launch")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
