"""Where a batch's device time goes, task by task: the default simulation of B worms under
Taichi's kernel profiler, for the device check (tools/gpu_check.sh), so that one run
on a GPU says which loops dominate when the throughput falls short.

    python tools/profile_gpu_batch.py [--batch 4096] [--arch cuda] [--steps 20]
                                           [--schedule auto] [--top 25] [--json FILE]

Taichi runs each top-level loop of a kernel as a task of its own (on CUDA a launch, on
Vulkan a dispatch); the profiler times each on the device. Printed: the tasks a control
step runs, their device time per control step and its share, each task's mean and (on
CUDA) its registers a thread, block size and blocks resident a multiprocessor; then the
device time a control step, and the worm-seconds per wall second it would allow were the
device never idle (an upper bound: the host's launches and the profiler's own cost come
on top; ``wormfield perf`` times the batch without a profiler). Task names are Taichi's:
``<kernel>_c<id>_<n>_kernel_<task>_<kind>``, the task's index counting the kernel's
top-level loops in source order (``mechanics/body_wide.py``'s ``_substep`` for the body).
"""

import argparse
import json
import os
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--arch", default="cuda", choices=("cpu", "gpu", "cuda", "vulkan"))
    ap.add_argument("--steps", type=int, default=20, help="control steps profiled (10 ms each)")
    ap.add_argument("--schedule", default="auto", choices=("auto", "wide", "fused"),
                    help="simulation.kernel_schedule (wide: the GPU's, here on the CPU too)")
    ap.add_argument("--top", type=int, default=25, help="tasks printed")
    ap.add_argument("--json", metavar="FILE", help="the table as JSON")
    args = ap.parse_args()
    if args.batch < 1 or args.steps < 1:
        ap.error(f"--batch {args.batch} and --steps {args.steps}: each must be at least 1")

    import wormfield

    try:
        rt = wormfield.init(arch=args.arch, precision="f32", kernel_profiler=True)
    except ValueError as e:  # no such device here
        ap.exit(2, f"profile_gpu_batch.py: {e}\n")
    import taichi as ti
    from taichi.lang import impl

    from wormfield import config
    from wormfield.simulation import Simulation

    cfg = config.load(None, ['simulation.precision="f32"', f'simulation.arch="{rt.arch}"',
                             f'simulation.kernel_schedule="{args.schedule}"'])
    t0 = time.perf_counter()
    sim = Simulation(cfg, batch=args.batch)
    sim.advance(2)  # compiled (or loaded from the offline cache)
    ti.sync()
    print(f"{args.batch} default worms on {rt.device}, schedules {sim.field.schedule} / {sim.body.schedule}: "
          f"built and 2 control steps in {time.perf_counter() - t0:.1f} s", flush=True)

    ti.profiler.clear_kernel_profiler_info()
    t0 = time.perf_counter()
    sim.advance(args.steps)
    ti.sync()
    wall = time.perf_counter() - t0
    prog = impl.get_runtime().prog  # the records, as ti.profiler's own table reads them
    prog.sync_kernel_profiler()
    prog.update_kernel_profiler()
    records = prog.get_kernel_profiler_records()
    sim.close()

    tasks = {}  # task name -> its totals
    for r in records:
        t = tasks.setdefault(r.name, dict(name=r.name, count=0, ms=0.0, regs=r.register_per_thread,
                                          block=r.block_size, grid=r.grid_size,
                                          blocks_per_sm=r.active_blocks_per_multiprocessor))
        t["count"] += 1
        t["ms"] += r.kernel_time
    total_ms = sum(t["ms"] for t in tasks.values())
    if not records or total_ms <= 0:
        print(f"the profiler recorded no device time on {rt.device} ({len(records)} records)")
        return 1
    dt = cfg.simulation.control_dt
    device_ms = total_ms / args.steps
    rows = sorted(tasks.values(), key=lambda t: -t["ms"])
    cuda_attrs = any(t["regs"] > 0 for t in rows)
    print(f"{len(records) / args.steps:g} tasks a control step ({len(tasks)} distinct); device time "
          f"{device_ms:.3f} ms a control step of {dt * 1e3:g} ms; wall {1e3 * wall / args.steps:.3f} ms "
          f"under the profiler")
    head = f"{'ms/step':>9} {'share':>6} {'runs/step':>9} {'mean us':>8}"
    print(head + (f" {'regs':>4} {'block':>5} {'grid':>6} {'blk/SM':>6}" if cuda_attrs else "") + "  task")
    for t in rows[:args.top]:
        line = (f"{t['ms'] / args.steps:9.4f} {t['ms'] / total_ms:6.1%} {t['count'] / args.steps:9g} "
                f"{1e3 * t['ms'] / t['count']:8.2f}")
        if cuda_attrs:
            line += f" {t['regs']:4d} {t['block']:5d} {t['grid']:6d} {t['blocks_per_sm']:6d}"
        print(line + "  " + t["name"])
    bound = args.batch * dt / (device_ms * 1e-3)
    print(f"device-bound throughput: {bound:,.1f} worm-s per wall second ({args.batch} worms, "
          f"the device never idle)")
    if args.json:
        out = dict(command="python tools/profile_gpu_batch.py " + " ".join(
                       f"--{k} {v}" for k, v in (("batch", args.batch), ("arch", args.arch), ("steps", args.steps),
                                              ("schedule", args.schedule))),
                   device=rt.device, batch=args.batch, steps=args.steps, control_dt_s=dt,
                   tasks_per_step=len(records) / args.steps, device_ms_per_step=device_ms,
                   wall_ms_per_step_profiled=1e3 * wall / args.steps,
                   device_bound_worm_s_per_s=bound, tasks=rows)
        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
