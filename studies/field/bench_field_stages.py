"""Where a fused field step's time goes, stage by stage, on one CPU thread.

    python studies/field/bench_field_stages.py [--n-axial 150] [--n-circ 8] [--precision f32]
        [--repeats 7] [--lanes N] [--update-lanes N]

Times each stage of ``NeuralField``'s fused schedule (padding, the convolutions along
and around the body, the halo copy, the per-cell update and its two passes) in a kernel
of its own that repeats it, and the whole step, all for one worm on one thread (so that
the threads' start-up does not blur small stages): microseconds per field step, the
best of ``--repeats`` timings, each from a live pattern; and the first compile of the
whole step (Taichi's offline cache off). ``--lanes`` and ``--update-lanes`` set
``fields.field.LANES`` (outputs per convolution chunk) and ``UPDATE_LANES`` (cells per
update chunk) for the comparisons that chose them. On the 2-core development VM the
whole step's figure moved by a third from run to run; ``wormfield perf`` and
``studies/field/bench_schedules.py`` time the step steadier.
"""

import argparse
import time



def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-axial", type=int, default=150)
    ap.add_argument("--n-circ", type=int, default=8)
    ap.add_argument("--precision", choices=["f32", "f64"], default="f32")
    ap.add_argument("--repeats", type=int, default=7, help="timings of 100 steps; the best is printed")
    ap.add_argument("--lanes", type=int, default=None, help="outputs per convolution chunk (default: LANES)")
    ap.add_argument("--update-lanes", type=int, default=None, help="cells per update chunk (default: UPDATE_LANES)")
    a = ap.parse_args()

    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f32 if a.precision == "f32" else ti.f64, cpu_max_num_threads=1,
            log_level=ti.WARN, offline_cache=False)
    from wormfield.fields import field as field_module
    from wormfield.fields import FieldParams, NeuralField

    if a.lanes is not None:
        field_module.LANES = a.lanes  # read when the field is built and its kernels compiled
    if a.update_lanes is not None:
        field_module.UPDATE_LANES = a.update_lanes

    f = NeuralField(FieldParams(n_axial=a.n_axial, n_circ=a.n_circ), schedule="fused")
    f.set_descending(1.3, 0.7)
    t0 = time.perf_counter()
    f.step(1)
    ti.sync()
    compile_s = time.perf_counter() - t0
    f.step(10)

    def repeated(stage, *args):
        """A kernel that runs ``stage(0, *args)`` (worm 0) n times."""
        @ti.kernel
        def kernel(n: ti.i32):
            for _ in range(1):
                for _s in range(n):
                    stage(0, *args)
        return kernel

    def update(b):
        f.begin_worm(b)
        f.update_worm(b, 0)

    stages = [("pad", repeated(f.pad_worm)), ("along the body", repeated(f.along_worm))]
    if f.M > 1:
        stages += [("halo copy", repeated(f.halo_worm)), ("around the body", repeated(f.around_worm))]
    stages += [("per-cell update", repeated(ti.func(update))), ("  the arguments", repeated(f.drives_worm)),
               ("  the sigmoids", repeated(f.chunks_worm, 0)), ("whole step", f.step)]
    print(f"field {f.N} x {f.M}, {a.precision}, {field_module.LANES} lanes, {f.UL} per update chunk: first compile of the step "
          f"{compile_s:.2f} s; one worm, one thread: us per step")
    for name, k in stages:
        k(1)
        ti.sync()
        best = float("inf")
        for _ in range(a.repeats):  # the best of several: the machine's neighbours only slow it
            # from a live pattern each time: a stage repeated on its own drifts the state,
            # and values decaying into denormals slowed the next timings by half
            f.reset()
            f.step(10)
            ti.sync()
            n, t0 = 100, time.perf_counter()
            k(n)
            ti.sync()
            best = min(best, (time.perf_counter() - t0) / n)
        print(f"  {name:>16} {1e6 * best:8.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
