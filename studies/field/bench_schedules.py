"""The field's two schedules side by side, one worm on all CPU threads: steps per second.

    python studies/field/bench_schedules.py [--grids 512x64 1024x64 512x128] [--precision f32] [--update-lanes N]

For each grid (n_axial x n_circ): the fused schedule (one launch, the worm's grid on one
thread) and the wide one (a launch per stage, each stage shared out over the threads),
with the convolutions' multiply-adds per step (``fields.kernels.convolution_macs``), the
measure by which ``NeuralField`` picks between them (``FUSED_MAX_MACS``). Best of five
timings of at least 0.15 s each. ``--update-lanes`` sets ``fields.field.UPDATE_LANES``
(cells per update chunk) for the comparison that chose it.
"""

import argparse
import time



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", nargs="+", default=["150x32", "512x64", "1024x64", "512x128", "1024x128"])
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--update-lanes", type=int, default=None, help="cells per update chunk (default: UPDATE_LANES)")
    a = ap.parse_args()

    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f32 if a.precision == "f32" else ti.f64, log_level=ti.ERROR,
            unrolling_limit=0)  # wide kernels around the body unroll many taps: no warning
    from wormfield.fields import field as field_module
    from wormfield.fields import FieldParams, NeuralField
    from wormfield.fields import kernels as K

    if a.update_lanes is not None:
        field_module.UPDATE_LANES = a.update_lanes  # read when a field is built

    def best_rate(f):
        f.step(2)
        ti.sync()
        n = 2
        while True:  # steps per timing: at least 0.15 s
            t0 = time.perf_counter()
            f.step(n)
            ti.sync()
            if time.perf_counter() - t0 > 0.15:
                break
            n *= 2
        best = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            f.step(n)
            ti.sync()
            best = min(best, time.perf_counter() - t0)
        return n / best

    print(f"one worm, {a.precision}, {ti.lang.impl.current_cfg().cpu_max_num_threads} threads: steps/s")
    print("| grid | MACs/step | fused | wide |\n|---|---|---|---|")
    for grid in a.grids:
        n_axial, n_circ = (int(v) for v in grid.split("x"))
        p = FieldParams(n_axial=n_axial, n_circ=n_circ)
        rates = [best_rate(NeuralField(p, schedule=s)) for s in ("fused", "wide")]
        print(f"| {grid} | {K.convolution_macs(p) / 1e6:.1f} M | {rates[0]:,.0f} | {rates[1]:,.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
