"""How many kernel launches a control step of the default run makes, by kernel, under a
schedule: on a GPU each launch costs the host a fixed time whatever the batch, so this
count and a throughput goal give the wall time a launch may take on average.

    python studies/device/count_launches.py [--schedule wide|fused|auto] [--arch cpu]
                                        [--batch 2] [--steps 10] [--goal 2000 --goal-batch 4096]

The goal: worm-seconds simulated per wall second by a batch of --goal-batch worms (the
GPU's: 2,000 with 4,096 worms). The count does not depend on the batch, and the wide
schedule's is the same on the CPU and off it (67 on x64 and on lavapipe; the readout is
one kernel on each, ``_apply_by_worm`` on the CPU, ``_apply_by_cell`` off it:
wormfield/coupling.py); the first control steps, which compile, are left out.
"""

import argparse
import collections


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--schedule", default="wide", choices=("wide", "fused", "auto"))
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--batch", type=int, default=2)
    ap.add_argument("--steps", type=int, default=10, help="control steps counted")
    ap.add_argument("--goal", type=float, default=2000.0, help="worm-seconds per wall second")
    ap.add_argument("--goal-batch", type=int, default=4096)
    args = ap.parse_args()

    import wormfield
    from taichi.lang import kernel_impl

    from wormfield import config
    from wormfield.simulation import Simulation

    rt = wormfield.init(arch=args.arch, precision="f32")
    counts = collections.Counter()
    launch = kernel_impl.Kernel.launch_kernel

    def counted(kernel, *a, **k):
        counts[kernel.func.__qualname__] += 1
        return launch(kernel, *a, **k)

    # the config says what runs (as wormfield run writes it): the arch and precision set up above
    cfg = config.load(None, [f'simulation.kernel_schedule="{args.schedule}"', 'simulation.precision="f32"',
                             f'simulation.arch="{rt.arch}"'])
    sim = Simulation(cfg, batch=args.batch)
    sim.advance(3)  # compiled
    kernel_impl.Kernel.launch_kernel = counted
    sim.advance(args.steps)
    kernel_impl.Kernel.launch_kernel = launch

    per_step = sum(counts.values()) / args.steps
    dt = cfg.simulation.control_dt
    print(f"device {rt.device}, schedules: field {sim.field.schedule}, body {sim.body.schedule}; "
          f"{sim.substeps_per_step} body substeps and {sim.field_steps_per_step} field steps a control step of {dt * 1e3:g} ms")
    print(f"launches per control step: {per_step:g}")
    for name, n in counts.most_common():
        print(f"  {n / args.steps:8g}  {name}")
    steps_s = args.goal / args.goal_batch / dt
    print(f"{args.goal:g} worm-s/s with {args.goal_batch} worms: {steps_s:.1f} control steps/s, "
          f"{steps_s * per_step:.0f} launches/s, {1e6 / (steps_s * per_step):.0f} us a launch at most, "
          f"the host's part and the device's together")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
