"""Spreading a short parallel loop over the CPU's threads.

Taichi 1.7.4's CPU backend cuts the outermost range-for of a kernel into tasks of 512
consecutive iterations, whatever ``ti.loop_config(block_dim=...)`` asks for, and hands
whole tasks to its threads: a loop over 64 worms is one task, run on one thread
(measured: ``python benchmarks/bench_cpu_spread.py``). A kernel that loops over
``count * stride()`` iterations and works only at the multiples of the stride puts one
item (a worm) in each task, so the threads share the items; the idle iterations cost
about a nanosecond each. On a GPU the stride is 1 (every iteration is a thread).

Used by the body, and by both field schedules (worms; rows of the wide schedule, four to a
task); ``mechanics``, a pure-numerics sibling, imports it from here.
"""

import taichi as ti

CPU_TASK_ITERATIONS = 512


def stride(items_per_task: int = 1) -> int:
    """Iterations per item of a spread parallel loop, for the arch Taichi runs on:
    ``items_per_task`` items share one CPU task (small items: fewer, larger tasks)."""
    arch = ti.lang.impl.current_cfg().arch
    return max(1, CPU_TASK_ITERATIONS // items_per_task) if arch in (ti.x64, ti.arm64) else 1
