"""The field's sigmoid three ways, on one CPU thread: ns per value.

    python studies/field/bench_sigmoid.py [--precision f32] [--lanes 8] [--repeats 7]

``ti.exp`` one value at a time (a C library call), the polynomial of fields/fastexp.py one
value at a time, and the polynomial over chunks of ``--lanes`` values held in a small
vector (the form ``NeuralField._update_chunk`` uses, which LLVM turns into SIMD
instructions); the best of ``--repeats`` timings of 100 passes over 65,536 values, and the
largest difference from NumPy's sigmoid.
"""

import argparse
import time



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--lanes", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()

    import numpy as np
    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f32 if a.precision == "f32" else ti.f64, cpu_max_num_threads=1,
            log_level=ti.WARN)
    from wormfield.fields import fastexp
    from wormfield.fields import kernels as K
    from wormfield.fields.params import FieldParams

    p, n, lanes = FieldParams(), 65536, a.lanes
    x, y = ti.field(float, n), ti.field(float, n)
    x.from_numpy(np.linspace(-30, 30, n).astype(np.float32 if a.precision == "f32" else np.float64))

    @ti.func
    def S(v, exp: ti.template()):
        return p.sig_gain / (1.0 + p.sig_a * exp(-p.sig_slope * v)) - p.sig_shift

    def one_at_a_time(exp):
        @ti.kernel
        def kernel(reps: ti.i32):
            for _ in range(1):
                for _r in range(reps):
                    for c in range(n):
                        y[c] = S(x[c], exp)
        return kernel

    @ti.kernel
    def polynomial_chunks(reps: ti.i32):
        for _ in range(1):
            for _r in range(reps):
                for c in range(n // lanes):
                    s = ti.Vector([0.0] * lanes)
                    for l in ti.static(range(lanes)):
                        s[l] = S(x[c * lanes + l], fastexp.exp)
                    for l in ti.static(range(lanes)):
                        y[c * lanes + l] = s[l]

    ref = K.sigmoid(x.to_numpy().astype(np.float64), p)
    print(f"sigmoid, {a.precision}, one thread: ns per value (best of {a.repeats}), largest error")
    for name, kernel in (("ti.exp", one_at_a_time(ti.exp)), ("polynomial", one_at_a_time(fastexp.exp)),
                         (f"polynomial, {lanes} lanes", polynomial_chunks)):
        kernel(1)
        ti.sync()
        best = float("inf")
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            kernel(100)
            ti.sync()
            best = min(best, (time.perf_counter() - t0) / 100)
        err = np.abs(y.to_numpy().astype(np.float64) - ref).max()
        print(f"  {name:>22} {1e9 * best / n:6.2f}  {err:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
