"""Where a fused field step's time goes, stage by stage, on one CPU thread.

    python benchmarks/bench_field_stages.py [--n-axial 150] [--n-circ 8] [--precision f32]

Times each stage of ``NeuralField``'s fused schedule (padding, the convolutions along
and around the body, the halo copy, the per-cell update) in a kernel of its own that
repeats it, and the whole step, all for one worm on one thread (so that the threads'
start-up does not blur small stages): microseconds per field step.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-axial", type=int, default=150)
    ap.add_argument("--n-circ", type=int, default=8)
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    a = ap.parse_args()

    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f32 if a.precision == "f32" else ti.f64, cpu_max_num_threads=1,
            log_level=ti.WARN)
    from fields import FieldParams, NeuralField
    from fields.field import LANES

    f = NeuralField(FieldParams(n_axial=a.n_axial, n_circ=a.n_circ), schedule="fused")
    f.set_descending(1.3, 0.7)
    f.step(10)
    two_d = f.M > 1

    @ti.kernel
    def pad(n: ti.i32):
        for _ in range(1):
            for _s in range(n):
                for g, q in ti.ndrange(2, 3):
                    for r in range(f.NP):
                        for j in range(f.M):
                            f._pad_cell(g, q, 0, r, j)

    @ti.kernel
    def axial(n: ti.i32):
        for _ in range(1):
            for _s in range(n):
                for g in range(2):
                    for c in range(f.SOE // LANES):
                        f._axial_e_chunk(g, 0, c)
                    for q in range(2):
                        for c in range(f.SOI // LANES):
                            f._axial_i_chunk(g, q, 0, c)

    @ti.kernel
    def halo(n: ti.i32):
        for _ in range(1):
            for _s in range(n):
                if ti.static(two_d):
                    for g in range(2):
                        for i in range(f.N):
                            f._halo_e_row(g, 0, i)
                        for q in range(2):
                            for e in range(f.NE):
                                f._halo_i_row(g, q, 0, e)

    @ti.kernel
    def around(n: ti.i32):
        for _ in range(1):
            for _s in range(n):
                if ti.static(two_d):
                    for g in range(2):
                        for c in range(f.SCE // LANES):
                            f._circ_e_chunk(g, 0, c)
                        for q in range(2):
                            for c in range(f.SCI // LANES):
                                f._circ_i_chunk(g, q, 0, c)

    @ti.kernel
    def cells(n: ti.i32):
        for _ in range(1):
            for _s in range(n):
                f._cells_worm(0, 0)
                f._cells_worm(0, 1, 0)

    stages = [("pad", pad), ("along the body", axial), ("halo copy", halo), ("around the body", around),
              ("per-cell update", cells), ("whole step", lambda n: f._advance_fused(n, 0))]
    print(f"field {f.N} x {f.M}, {a.precision}, one worm, one thread: us per step")
    for name, k in stages:
        k(1)
        ti.sync()
        n, t0 = 200, time.perf_counter()
        k(n)
        ti.sync()
        print(f"  {name:>16} {1e6 * (time.perf_counter() - t0) / n:8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
