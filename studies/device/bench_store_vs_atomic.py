"""Why the kernels write ``a[i] = a[i] + d`` and never ``a[i] += d``: Taichi compiles
``+=`` on a field to an atomic add, even inside a serial loop. A Gauss-Seidel sweep of
distance corrections over 2,256 random node pairs, both ways, side by side:

    python studies/device/bench_store_vs_atomic.py
"""

import time

import numpy as np
import taichi as ti

ti.init(arch=ti.cpu, default_fp=ti.f32, log_level=ti.WARN)
N, S = 336, 2256  # the default body's nodes and springs
rng = np.random.default_rng(0)
ends = rng.integers(0, N, size=(S, 2)).astype(np.int32)
x = ti.Vector.field(3, float, shape=N)
ea, eb = ti.field(ti.i32, shape=S), ti.field(ti.i32, shape=S)
ea.from_numpy(ends[:, 0].copy())
eb.from_numpy(ends[:, 1].copy())


@ti.kernel
def sweep_atomic(n: ti.i32):
    for _ in range(1):
        for s in range(n):
            for c in range(S):
                i, j = ea[c], eb[c]
                d = x[i] - x[j]
                corr = (0.25 * (0.3 - d.norm()) / (d.norm() + 1e-12)) * d
                x[i] += corr
                x[j] -= corr


@ti.kernel
def sweep_store(n: ti.i32):
    for _ in range(1):
        for s in range(n):
            for c in range(S):
                i, j = ea[c], eb[c]
                xi, xj = x[i], x[j]
                d = xi - xj
                corr = (0.25 * (0.3 - d.norm()) / (d.norm() + 1e-12)) * d
                x[i] = xi + corr
                x[j] = xj - corr


def ns_per_spring(kernel) -> float:
    x.from_numpy(rng.random((N, 3)).astype(np.float32))
    kernel(1)
    ti.sync()
    t0 = time.perf_counter()
    kernel(1000)
    ti.sync()
    return (time.perf_counter() - t0) / 1000 / S * 1e9


if __name__ == "__main__":
    a, s = ns_per_spring(sweep_atomic), ns_per_spring(sweep_store)
    print(f"x[i] += d        : {a:5.1f} ns per spring")
    print(f"x[i] = x[i] + d  : {s:5.1f} ns per spring   ({a / s:.1f}x faster)")
