"""The one place that sets Taichi up: arch and precision, once per process.

    from wormfield import runtime
    runtime.init(arch="cpu", precision="f64")

A second call with the same arguments is a no-op; with different ones it raises, since
Taichi fields already allocated would silently keep the old precision. ``arch="gpu"``
falls back to the CPU with a warning when no GPU backend can start.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

ARCHES = ("cpu", "gpu")
PRECISIONS = ("f32", "f64")


@dataclass(frozen=True)
class Runtime:
    arch: str  # what was asked for: "cpu" or "gpu"
    precision: str  # "f32" or "f64"
    device: str  # what runs the kernels, e.g. "x64", "cuda"


_current: Runtime | None = None


def init(arch: str = "cpu", precision: str = "f64", debug: bool = False, kernel_profiler: bool = False) -> Runtime:
    """Initialise Taichi once; returns what is running. ``kernel_profiler``: Taichi's
    per-kernel timing (benchmarks/profile_run.py)."""
    global _current
    if arch not in ARCHES:
        raise ValueError(f"arch = {arch!r}: must be one of {', '.join(ARCHES)}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision = {precision!r}: must be one of {', '.join(PRECISIONS)}")
    if _current is not None:
        if (_current.arch, _current.precision) != (arch, precision):
            raise RuntimeError(
                f"Taichi is already set up with arch={_current.arch}, precision={_current.precision}; "
                f"cannot switch to arch={arch}, precision={precision} in the same process")
        return _current

    import taichi as ti

    fp = ti.f64 if precision == "f64" else ti.f32
    common = dict(default_fp=fp, default_ip=ti.i32, debug=debug, log_level=ti.WARN,
                  offline_cache=True, random_seed=0, kernel_profiler=kernel_profiler)
    device = "x64"
    if arch == "gpu":
        ti.init(arch=ti.gpu, **common)
        device = str(ti.lang.impl.current_cfg().arch).split(".")[-1]
        if device in ("x64", "arm64"):
            warnings.warn("arch='gpu' asked for, but no GPU backend is available: running on the CPU",
                          RuntimeWarning, stacklevel=2)
    else:
        ti.init(arch=ti.cpu, **common)
        device = str(ti.lang.impl.current_cfg().arch).split(".")[-1]
    _current = Runtime(arch=arch, precision=precision, device=device)
    return _current


def current() -> Runtime | None:
    """What ``init`` set up, or None before it."""
    return _current
