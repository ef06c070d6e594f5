"""What the numerical packages share about the device Taichi runs on: the float type,
allocation in one SNode tree (``FieldGroup``), and loops spread over the CPU's threads.

Allocation. Taichi's CPU and CUDA backends hold at most 512 SNode trees per process, and
``ti.field(dtype, shape=...)`` makes a tree per field: a process that built a dozen
simulations (some 50 fields each) crashed inside Taichi. A ``FieldGroup`` places all of
an object's fields in one tree and fills the constant ones once the tree exists: a
simulation (field, body, coupling) takes three trees, so a process can build about 170.
Trees are not freed: in Taichi 1.7.4, a field declared after ``SNodeTree.destroy()``
came out with members of different shapes. They are used again instead: ``renew`` puts
every field of a group back as ``finalize`` left it, ``remember`` and ``restore`` keep and
put back an object's attributes, so that an object (a body, a field) can stand in for a
new one of the same arguments, its kernels compiled (``Simulation.close``; a Taichi
kernel of a data-oriented object is compiled for that object alone).

Spreading a short parallel loop over the CPU's threads. Taichi 1.7.4's CPU backend cuts
the outermost range-for of a kernel into tasks of 512 consecutive iterations, whatever
``ti.loop_config(block_dim=...)`` asks for, and hands whole tasks to its threads: a loop
over 64 worms is one task, run on one thread (``python studies/device/bench_cpu_spread.py``).
A kernel that loops over ``count * stride()`` iterations and works only at the multiples
of the stride puts one item (a worm) in each task, so the threads share the items; the
idle iterations cost about a nanosecond each. On a GPU the stride is 1 (every iteration
is a thread).

A small copy is the other way round: each top-level parallel loop costs the CPU backend
more to hand out to its threads than a whole launch with a serial loop
(``python studies/device/bench_launch.py``), so the copies a record makes run serially on the
CPU (``serial_copies``).

Setting fields from the host. Taichi's ``from_numpy`` and ``fill`` compile a kernel per
field they are called on (the field is the kernel's template argument; some 35 ms each
here), and a simulation sets some fifty fields while it is built and reset. A ``Writer``
sets a fixed list of fields in one kernel, compiled once: a simulation compiles seven
(``python studies/device/bench_compile.py`` lists the kernels a simulation compiles and
their time).
"""

import numpy as np
import taichi as ti

CPU_TASK_ITERATIONS = 512


def on_cpu() -> bool:
    """Whether Taichi runs on the CPU."""
    return ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)


def many_steps_per_launch() -> bool:
    """Whether a kernel may run many dependent steps (field steps, body substeps) in a
    loop inside one launch. On the CPU it does, to save launches. Off the CPU each step
    is a launch of its own: on Vulkan (lavapipe) a worm's thread looping over steps in
    one launch diverged from the same steps launched one by one after a few of them
    (the field after 8 steps, the body within 10 substeps; ``tests/gpu``), while one
    step a launch equals the CPU's results."""
    return on_cpu()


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
    512-iteration task share, which adds up over the thousands of items of a large field.
    On a GPU each item is its own thread."""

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


def np_float():
    """The NumPy float type of Taichi's default float (``wormfield.runtime.init``'s precision)."""
    return np.float64 if ti.lang.impl.get_runtime().default_fp == ti.f64 else np.float32


class Writer:
    """Sets ``fields`` (scalar or vector fields of one or more axes, any type) from the host in
    one launch of one kernel: ``writer(a, b, ...)``, one value per field, each either a
    number (every element) or an array broadcast to the field's shape (a vector field's
    with its components last). The values travel as f64 and are cast to each field's
    type, as ``from_numpy`` casts: exact for integers to 2**53 and for floats of the
    field's precision. A kernel is compiled at the first call with each pattern of
    numbers and arrays (a number costs the host no array of the field's size)."""

    def __init__(self, *fields):
        self.fields = fields
        self.shapes = tuple(tuple(f.shape) for f in fields)
        if not all(self.shapes):
            raise ValueError("a Writer sets fields of one or more axes (a 0-d field: assign f[None])")
        self.components = tuple(f.n if isinstance(f, ti.MatrixField) else 1 for f in fields)
        self._kernels = {}

    def __call__(self, *values) -> None:
        if len(values) != len(self.fields):
            raise TypeError(f"{len(values)} values for {len(self.fields)} fields")
        arrays = [np.asarray(v, np.float64) for v in values]
        pattern = tuple(a.ndim > 0 for a in arrays)
        parts = [np.broadcast_to(a, shape + ((c,) if c > 1 else ())).ravel() if whole else a.reshape(1)
                 for a, whole, shape, c in zip(arrays, pattern, self.shapes, self.components)]
        if pattern not in self._kernels:  # the pattern fixes every part's size, so its offset
            self._kernels[pattern] = self._compile(pattern, [p.size for p in parts])
        self._kernels[pattern](np.concatenate(parts))

    def _compile(self, pattern, sizes):
        fields, shapes, components = self.fields, self.shapes, self.components
        offsets = [int(o) for o in np.cumsum([0] + sizes[:-1])]

        @ti.kernel
        def write(flat: ti.types.ndarray(dtype=ti.f64, ndim=1)):
            for k in ti.static(range(len(fields))):
                f = ti.static(fields[k])
                shape = ti.static(shapes[k])
                for I in ti.grouped(ti.ndrange(*shape)):
                    at = offsets[k]
                    if ti.static(pattern[k]):  # an array: this element's place in it
                        cell = 0
                        for d in ti.static(range(len(shape))):
                            cell = cell * shape[d] + I[d]
                        at += cell * components[k]
                    if ti.static(isinstance(f, ti.MatrixField)):
                        for c in ti.static(range(components[k])):
                            f[I][c] = ti.cast(flat[at + (c if ti.static(pattern[k]) else 0)], f.dtype)
                    else:
                        f[I] = ti.cast(flat[at], f.dtype)

        return write


class FieldGroup:
    def __init__(self):
        self._builder = ti.FieldsBuilder()
        self._fields = []
        self._fills = {}  # id(field) -> its constant values
        self._renew = None
        self.tree = None

    def field(self, dtype, shape, n: int | None = None, fill: np.ndarray | None = None):
        """A scalar field (a vector field of ``n`` components when given) of ``shape``;
        ``fill``: its values, copied in at ``finalize``."""
        f = ti.field(dtype) if n is None else ti.Vector.field(n, dtype)
        shape = tuple(shape) if isinstance(shape, (tuple, list)) else (int(shape),)
        if shape:
            self._builder.dense(ti.axes(*range(len(shape))), shape).place(f)
        else:
            self._builder.place(f)
        self._fields.append(f)
        if fill is not None:
            self._fills[id(f)] = fill
        return f

    def finalize(self) -> None:
        """Allocate the tree (the fields are usable from here on) and fill the constants."""
        self.tree = self._builder.finalize()
        filled = [f for f in self._fields if id(f) in self._fills]
        if filled:
            Writer(*filled)(*[self._fills[id(f)] for f in filled])

    def renew(self) -> None:
        """Every field back to what ``finalize`` left: the constants filled, the rest zero
        (as Taichi allocates them): a launch per 32 fields, an assignment per 0-d field."""
        if self._renew is None:  # Taichi warns of static unrolls over 32 items: 32 fields a kernel
            arrays = [f for f in self._fields if f.shape]
            self._renew = [Writer(*arrays[k:k + 32]) for k in range(0, len(arrays), 32)]
        for writer in self._renew:
            writer(*[self._fills.get(id(f), 0) for f in writer.fields])
        for f in self._fields:
            if not f.shape:
                f[None] = [0] * f.n if isinstance(f, ti.MatrixField) else 0


def remember(obj) -> None:
    """Keep ``obj``'s attributes as its constructor left them, for ``restore``."""
    obj._as_built = dict(vars(obj))


def restore(obj) -> None:
    """``obj``'s attributes back to what ``remember`` kept: those set since dropped, those
    rebound put back (a method replaced on the instance, a counter)."""
    as_built = obj._as_built
    vars(obj).clear()
    vars(obj).update(as_built)
    obj._as_built = as_built
