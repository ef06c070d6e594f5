"""Spreading a short parallel loop over the CPU's threads.

Taichi 1.7.4's CPU backend cuts the outermost range-for of a kernel into tasks of 512
consecutive iterations, whatever ``ti.loop_config(block_dim=...)`` asks for, and hands
whole tasks to its threads: a loop over 64 worms is one task, run on one thread
(measured: ``python benchmarks/bench_cpu_spread.py``). A kernel that loops over
``count * stride()`` iterations and works only at the multiples of the stride puts one
item (a worm) in each task, so the threads share the items; the idle iterations cost
about a nanosecond each. On a GPU the stride is 1 (every iteration is a thread).

A small copy is the other way round: each top-level parallel loop costs the CPU backend
0.1 to 0.2 ms to hand out to its threads, against 0.03 to 0.04 ms for a whole launch
with a serial loop (measured: ``python benchmarks/bench_launch.py``), so the copies a record
makes run serially on the CPU (``serial_copies``).

``stride`` spreads the worms of the body's and the fused field's kernels; ``Runs`` shares
out the many rows and chunks of the wide field schedule's stages. ``mechanics``, a
pure-numerics sibling, imports this from here.
"""

import numpy as np
import taichi as ti

CPU_TASK_ITERATIONS = 512


def on_cpu() -> bool:
    """Whether Taichi runs on the CPU."""
    return ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)


def stride(items_per_task: int = 1) -> int:
    """Iterations per item of a spread parallel loop, for the arch Taichi runs on:
    ``items_per_task`` items share one CPU task (small items: fewer, larger tasks)."""
    return max(1, CPU_TASK_ITERATIONS // items_per_task) if on_cpu() else 1


def serial_copies() -> bool:
    """Whether the small copy kernels (a record's reads) run their loops serially: on
    the CPU, where a parallel loop's dispatch costs more than the copy; not on a GPU."""
    return on_cpu()


def read(src) -> np.ndarray:
    """A Taichi field's values as a new NumPy array, in one launch whose copy loop is
    serial on the CPU (``serial_copies``; Taichi's own ``to_numpy`` runs a parallel one)."""
    out = np.empty(src.shape, dtype=ti.lang.util.to_numpy_type(src.dtype))
    _read_into(src, out)
    return out


@ti.kernel
def _read_into(src: ti.template(), out: ti.types.ndarray()):
    ti.loop_config(serialize=ti.static(serial_copies()))
    for I in ti.grouped(ti.ndrange(*src.shape)):
        out[I] = src[I]


@ti.data_oriented
class Runs:
    """Many items (rows, chunks) shared out in equal runs of consecutive items, one run per
    CPU thread, in a loop of ``iterations(count)`` iterations:

        for t in range(ti.static(runs.iterations(count))):
            lo, hi = runs.run(t, count)
            for k in range(lo, hi): ...

    Spreading every item to its own task (``stride``) costs an idle iteration per
    512-iteration task share, about 1 ns each: 0.1 to 0.5 ms a stage for the thousands of
    items of a large field. On a GPU each item is its own thread."""

    def __init__(self):
        self.cpu = on_cpu()
        self.threads = max(1, int(ti.lang.impl.current_cfg().cpu_max_num_threads)) if self.cpu else 1

    def iterations(self, count: int) -> int:
        return self.threads * CPU_TASK_ITERATIONS if self.cpu else count

    @ti.func
    def run(self, t, count: ti.template()):
        """Items [lo, hi) of iteration t: a thread's run on the CPU (empty for the idle
        iterations), item t on a GPU."""
        lo, hi = 0, 0
        if ti.static(self.cpu):
            if t % CPU_TASK_ITERATIONS == 0:
                per = (count + self.threads - 1) // self.threads
                lo = t // CPU_TASK_ITERATIONS * per
                hi = ti.min(lo + per, count)
        else:
            lo, hi = t, t + 1
        return lo, hi
