"""The memory a config's simulation needs, estimated from its sizes before anything is
allocated, and checked against what the machine has (``wormfield check`` and ``run``
refuse a config that cannot fit, naming the sizes that make it large).

The estimate counts the arrays that grow with the config, per worm: the field's
populations and their work arrays (about 60 values a cell, ``fields/field.py`` and the
coupling's copy, 72 with Heun's two stages) and the host's float64 copies of them (12 a
cell: the observation and the logged maps); the body's nodes (30 values: positions,
velocities, forces) and springs (12: ends, rest lengths, corrections, weights); and the
float64 maps between the body's rings and the field's cells (2 per ring and cell, shared);
and a bend's heightfield, which covers the square of its arc (``terrain.bend_extent``:
51 million cells at the largest radius), with the NumPy arrays that build it (about ten
float64 values a cell).
Taichi's own runtime (a few hundred MB whatever the config) is not counted. Checked by
``tests/unit/test_memory.py`` against a process's measured resident memory.
"""

from __future__ import annotations

import os

VALUES_PER_CELL = 60  # device values per field cell (Euler)
HEUN_EXTRA = 12  # Heun's saved state and first slope
HOST_PER_CELL = 12  # float64 host copies per field cell
VALUES_PER_NODE = 30
VALUES_PER_SPRING = 12
SPRINGS_PER_NODE = 7  # a braided mesh's springs per crossing (fibers, rings, bending, longitudinal)
BUILD_PER_GROUND_CELL = 10  # float64 arrays alive at the peak of building a bend (tracemalloc: 82 bytes a cell)
GROUND_SPACING = 0.02  # m, the heightfields' cell (mechanics/terrain.py's builders)


def estimate_bytes(cfg, worms: int = 1) -> int:
    """Bytes the config's arrays need for ``worms`` worms (a batch)."""
    f = 4 if cfg.simulation.precision == "f32" else 8
    fp, bp = cfg.fields, cfg.body
    cells = fp.n_axial * fp.n_circ
    per_cell = (VALUES_PER_CELL + (HEUN_EXTRA if fp.integrator == "heun" else 0)) * f + HOST_PER_CELL * 8
    nodes = bp.rings * bp.strands
    per_worm = cells * per_cell + nodes * (VALUES_PER_NODE + SPRINGS_PER_NODE * VALUES_PER_SPRING) * f
    return worms * per_worm + 2 * 8 * fp.n_axial * bp.rings + 8 * BUILD_PER_GROUND_CELL * ground_cells(cfg.terrain)


def ground_cells(t) -> int:
    """Cells of a bend's heightfield (``config.Terrain`` ``t``); 0 for the other kinds,
    whose grids span a few metres."""
    if t.kind != "bend":
        return 0
    from wormfield.mechanics.terrain import bend_extent

    (x0, x1), (y0, y1) = bend_extent(t.radius, t.at_x)
    return int((x1 - x0) / GROUND_SPACING + 1) * int((y1 - y0) / GROUND_SPACING + 1)


def available_bytes() -> int | None:
    """Memory the machine has free now (Linux: MemAvailable), else its physical memory;
    None where neither can be read."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def _gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB"


def check_fits(cfg, worms: int = 1, available: int | None = None) -> str | None:
    """None if the config fits in ``available`` bytes (default: ``available_bytes()``),
    else the reason, naming the sizes."""
    need = estimate_bytes(cfg, worms)
    have = available_bytes() if available is None else available
    if have is None or need <= have:
        return None
    fp, bp = cfg.fields, cfg.body
    ground = ground_cells(cfg.terrain)
    return (f"needs about {_gib(need)} of memory and this machine has {_gib(have)} free: fields.n_axial = "
            f"{fp.n_axial} x fields.n_circ = {fp.n_circ} field cells, body.rings = {bp.rings} x body.strands = "
            f"{bp.strands} nodes" + (f", {worms} worms" if worms > 1 else "")
            + (f", a bend's ground of {ground:,} cells (terrain.radius = {cfg.terrain.radius:g})" if ground else "")
            + "; make them smaller")
