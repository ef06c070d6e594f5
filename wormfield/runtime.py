"""The one place that sets Taichi up: arch and precision, once per process.

    from wormfield import runtime
    runtime.init(arch="cpu", precision="f64")

A second call with the same arguments is a no-op; with different ones it raises, since
Taichi fields already allocated would silently keep the old precision. ``arch="gpu"`` is
the best GPU backend Taichi finds (CUDA, then Vulkan, ...) and falls back to the CPU
with a warning when none can start; ``"cuda"`` and ``"vulkan"`` name one and are an
error where it cannot start. Vulkan runs f32 only: f64 there is refused before anything
is compiled.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

from .errors import InputError

ARCHES = ("cpu", "gpu", "cuda", "vulkan")
# Taichi's advanced optimizations, off unless the environment sets TI_ADVANCED_OPTIMIZATION=1:
# they triple the compile (a first run from an empty kernel cache 22.7 s against 8.3 s,
# `wormfield bench --quick` 55 s against 25 s) for a body 1.1 times and a field 2 times as
# fast, the field hidden open loop behind the body's thread (the coupled run 1.97 against
# 2.07 simulated s a wall second): `wormfield perf` both ways, benchmarks/results/
ADVANCED_OPTIMIZATION = False
PRECISIONS = ("f32", "f64")

# Threads in a work group on Vulkan. Taichi launches a loop over fixed bounds there as one
# thread an element, in groups of this size, and a Vulkan device may allow as few as
# 65,535 groups in a launch (the standard's minimum, and lavapipe's): at Taichi's 128 a
# loop over more than 8.4 million elements, the field of 1,024 default worms, is refused
# at launch. 1,024 a group (lavapipe's limit and the common desktop GPUs'; the standard
# asks for 128) takes loops up to 67 million elements. CUDA is left at Taichi's default:
# it runs such loops grid-stride, and a large block can exceed a kernel's registers. On
# lavapipe the larger groups run one worm at 0.74 of the speed, 64 worms at 1.08
# (studies/device/vulkan_block_dim.py).
VULKAN_BLOCK_DIM = 1024
VULKAN_MIN_GROUPS = 65535  # work groups a launch every Vulkan device allows (the standard's minimum)
LAUNCH_REFUSED = "Dispatch error : RhiResult(not_supported)"  # Taichi's, where a Vulkan launch is too large


@dataclass(frozen=True)
class Runtime:
    arch: str  # what was asked for: one of ARCHES
    precision: str  # "f32" or "f64"
    device: str  # what runs the kernels, e.g. "x64", "cuda"


_current: Runtime | None = None


def init(arch: str = "cpu", precision: str = "f64", debug: bool = False, kernel_profiler: bool = False) -> Runtime:
    """Initialise Taichi once; returns what is running. ``kernel_profiler``: Taichi's
    per-kernel timing (studies/device/profile_run.py)."""
    global _current
    if arch not in ARCHES:
        raise InputError(f"arch = {arch!r}: must be one of {', '.join(ARCHES)}")
    if precision not in PRECISIONS:
        raise InputError(f"precision = {precision!r}: must be one of {', '.join(PRECISIONS)}")
    if _current is not None:
        if (_current.arch, _current.precision) != (arch, precision):
            raise RuntimeError(
                f"Taichi is already set up with arch={_current.arch}, precision={_current.precision}; "
                f"cannot switch to arch={arch}, precision={precision} in the same process")
        return _current

    import taichi as ti

    from wormfield import source_excerpts

    source_excerpts.memoise()  # the same kernels compiled faster (wormfield/source_excerpts.py)
    fp = ti.f64 if precision == "f64" else ti.f32
    common = dict(default_fp=fp, default_ip=ti.i32, debug=debug, log_level=ti.WARN,
                  offline_cache=True, random_seed=0, kernel_profiler=kernel_profiler)
    if not os.environ.get("TI_ADVANCED_OPTIMIZATION"):  # Taichi reads the variable where it is set
        common["advanced_optimization"] = ADVANCED_OPTIMIZATION
    groups = dict(default_gpu_block_dim=VULKAN_BLOCK_DIM) if arch == "vulkan" else {}
    ti.init(arch={"cpu": ti.cpu, "gpu": ti.gpu, "cuda": ti.cuda, "vulkan": ti.vulkan}[arch], **common, **groups)
    device = str(ti.lang.impl.current_cfg().arch).split(".")[-1]
    if device == "vulkan" and not groups:  # "gpu" that found Vulkan: known only now, nothing allocated yet
        ti.reset()
        ti.init(arch=ti.vulkan, default_gpu_block_dim=VULKAN_BLOCK_DIM, **common)
    if device == "vulkan" and precision == "f64":
        # Taichi's SPIR-V code generation takes no 64-bit float in some of the body's
        # operations (atan2): refused here, before anything is compiled or written
        ti.reset()
        raise InputError(f"arch = {arch!r} found a Vulkan device, which runs wormfield in f32 only; "
                         "give precision f32 (--precision f32, or simulation.precision = \"f32\"), "
                         "or use arch 'cuda' or 'cpu' for f64")
    on_cpu = device in ("x64", "arm64")
    if arch == "gpu" and on_cpu:
        warnings.warn("arch='gpu' asked for, but no GPU backend is available: running on the CPU",
                      RuntimeWarning, stacklevel=2)
    elif arch in ("cuda", "vulkan") and on_cpu:
        ti.reset()
        raise InputError(f"arch = {arch!r}: no {arch} device can start here (Taichi fell back to the CPU); "
                         "use arch 'gpu' for whatever GPU there is, or 'cpu'")
    _current = Runtime(arch=arch, precision=precision, device=device)
    return _current


def current() -> Runtime | None:
    """What ``init`` set up, or None before it."""
    return _current
