"""Performance table, every row measured side by side in one process:

    wormfield perf [--quick] [--json FILE] [--arch cpu|gpu] [--precision f32|f64]
    python benchmarks/bench_field.py       (the same table)

- field: steps per second of ``fields.NeuralField`` against the NumPy/SciPy reference
  (``fields/reference.py``, the same arithmetic: the shared K_c convolutions, truncated
  kernels), compile time apart from steady state, and the convolution multiply-add rate
  reached, against this machine's BLAS multiply-add rate (an upper bound of what the
  cores can do, measured here with a matrix product);
- body: substeps per second and simulated seconds per wall second, the solver the body
  was calibrated on (jacobi, 0.25 ms) against the default (xpbd, 1 ms) and the
  ring-matching one (shape), each at its substep, and on a 4x finer mesh;
  nanoseconds per spring- and node-substep, and the fraction reached of a bound timed
  beside (one serial pass over the springs);
- coupled: the default run with and without logging (overhead, log size), and with the
  Jacobi and the ring-matching solvers;
- first run: ``wormfield run --duration 2`` from an empty kernel cache, then warm;
- batch: worm-seconds per wall second of B worms against B = 1, and state per worm; on a
  GPU up to 4,096 worms, the wide schedule and the fused one side by side.

The field's and the body's rates are the best of five timings, the field's two sides
timed in turn (``rates``); the coupled and batch rows time whole runs once.
"""


import time

import numpy as np
import taichi as ti

from wormfield.fields import FieldParams
from wormfield.fields import kernels as K

from .. import config

_DEFAULT = config.load().fields  # the default run's field (with its margins beyond the body)
FIELD_CASES = [("1-D 150", dict(n_axial=150, n_circ=1)),
               (f"2-D {_DEFAULT.n_axial}x{_DEFAULT.n_circ} (default run)",
                dict(n_axial=_DEFAULT.n_axial, n_circ=_DEFAULT.n_circ)),
               ("2-D 150x32", dict(n_axial=150, n_circ=32)),
               ("2-D 512x64", dict(n_axial=512, n_circ=64))]


def versions() -> dict:
    """The package versions and the machine a table was measured with."""
    import importlib.metadata
    import os
    import platform

    names = ("wormfield", "taichi", "numpy", "scipy")
    return dict({n: importlib.metadata.version(n) for n in names}, python=platform.python_version(),
                machine=platform.machine(), processor=platform.processor(), cores=os.cpu_count())


def machine_mac_rate(precision: str, seconds: float = 0.5) -> float:
    """Multiply-adds per second of a BLAS matrix product on all cores."""
    dtype = np.float64 if precision == "f64" else np.float32
    a = np.random.default_rng(0).random((1024, 1024)).astype(dtype)
    a @ a
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        a @ a
        n += 1
    return n * 1024 ** 3 / (time.perf_counter() - t0)


def _timed(step, n: int) -> float:

    t0 = time.perf_counter()
    step(n)
    ti.sync()
    return time.perf_counter() - t0


def _count(step, n_min: int, seconds: float) -> int:
    """Steps of ``step`` that take at least ``seconds``."""
    n = n_min
    while _timed(step, n) < seconds:
        n *= 2
    return n


def rates(steps, n_mins, seconds: float, windows: int = 5) -> list[float]:
    """Steps per second of each of ``steps`` (callables ``step(n)``): the best of
    ``windows`` timings of each, taken in turn (a, b, a, b, ...) so that the two sides of
    a ratio see the same spells of the machine, all together about ``seconds`` a side.
    The best, not the mean: this machine's neighbours only ever slow a timing, by up to
    half for seconds at a time."""
    counts = [_count(step, n_min, seconds / windows) for step, n_min in zip(steps, n_mins)]
    best = [float("inf")] * len(steps)
    for _ in range(windows):
        for k, (step, n) in enumerate(zip(steps, counts)):
            best[k] = min(best[k], _timed(step, n))
    return [n / t for n, t in zip(counts, best)]


def rate(step, n_min: int, seconds: float) -> float:
    """Steps per second of ``step`` alone (``rates``'s way; studies time with it too)."""
    return rates([step], [n_min], seconds)[0]


def field_rows(quick: bool = False) -> list[dict]:

    from wormfield.fields import NeuralField
    from wormfield.fields.reference import ReferenceField

    seconds = 0.3 if quick else 1.5
    rows = []
    for name, case in FIELD_CASES:
        p = FieldParams(**case)
        t0 = time.perf_counter()
        f = NeuralField(p)
        f.set_descending(1.3, 0.7)
        f.step(1)
        ti.sync()
        compile_s = time.perf_counter() - t0
        r = ReferenceField(p)
        r.set_descending(1.3, 0.7)
        taichi_rate, ref_rate = rates([f.step, r.step], [8, 1], seconds)
        rows.append(dict(case=name, schedule=f.schedule, compile_s=compile_s,
                         taichi_steps_s=taichi_rate, reference_steps_s=ref_rate,
                         ratio=taichi_rate / ref_rate,
                         gmac_s=taichi_rate * K.convolution_macs(p) / 1e9))
    return rows


def format_field_rows(rows, machine_gmac: float) -> str:
    out = ["| field | schedule | compile (s) | Taichi steps/s | reference steps/s | ratio | conv GMAC/s | of machine |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['case']} | {r['schedule']} | {r['compile_s']:.2f} | {r['taichi_steps_s']:,.0f} | "
                   f"{r['reference_steps_s']:,.0f} | {r['ratio']:.1f}x | {r['gmac_s']:.2f} | "
                   f"{100 * r['gmac_s'] / machine_gmac:.1f} % |")
    return "\n".join(out)


# the body's rows: the solver the body was calibrated on (the ratios' baseline), the
# ring-matching one and the default, xpbd, each with its passes and at its substep
# (mechanics.params.SOLVER_PASSES, SOLVER_SUBSTEP), the ring-matching one at 0.5 ms too
# (its fidelity at both: mechanics/CALIBRATION.md, "The solver") and on a 4x finer mesh;
# each (name, BodyParams keys, substep or None for the solver's)
BODY_CASES = [("12 x 28, jacobi", dict(solver="jacobi"), None), ("12 x 28, shape", dict(solver="shape"), None),
              ("12 x 28, xpbd (the default)", dict(solver="xpbd"), None),
              ("12 x 28, xpbd, 4 sweeps", dict(solver="xpbd", soft_passes=4), None),
              ("12 x 28, shape at 0.5 ms", dict(solver="shape"), 5e-4),
              ("4x finer 24 x 56, shape", dict(solver="shape", strands=24, rings=56), None)]


@ti.kernel
def _stream_springs(x: ti.template(), ends: ti.template(), n: ti.i32):
    """The body rows' bound: a serial loop over the springs, one thread as a fused worm
    runs, ``n`` times: each spring's two ends read, its length taken and both ends
    written, the least one pass of any solver does."""
    for _ in range(1):
        for t in range(n):
            for c in range(ends.shape[0]):
                i, j = ends[c][0], ends[c][1]
                d = x[0, i] - x[0, j]
                step = 1e-9 / (d.norm() + 1e-12) * d
                x[0, i] = x[0, i] - step
                x[0, j] = x[0, j] + step


def body_rows(quick: bool = False) -> list[dict]:
    """Substeps per second of the braided-mesh body crawling under a prescribed wave on
    flat ground, per solver at its calibrated substep: simulated seconds per wall second,
    nanoseconds per spring-substep and per node-substep, and the fraction of the bound (one
    serial pass over the springs, ``_stream_springs``) a substep reaches. Every case and
    its bound timed in turn in one ``rates`` call, so that the ratios between the cases
    see the same spells of the machine as each case and its bound do."""

    from wormfield.mechanics import prescribed
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import build
    from wormfield.mechanics.params import SOLVER_SUBSTEP, BodyParams

    seconds = 0.5 if quick else 2.0
    built = []
    for name, case, dt in BODY_CASES:
        p = BodyParams(**case)
        t0 = time.perf_counter()
        body = Body(build(p), dt=dt or SOLVER_SUBSTEP[p.solver])
        body.set_activation(*prescribed.wave(p.rings, p.strands, 0.0, 1.0, 0.67, 0.5))
        body.step(1)
        ti.sync()
        compile_s = time.perf_counter() - t0
        bound = Body(build(p), dt=body.dt)  # its own positions: the bound's writes touch no timed body

        def one_pass(n, bound=bound):
            _stream_springs(bound.x, bound.ends, n)

        one_pass(1)
        built.append((name, p, body, compile_s, one_pass))
    steps = [f for _, _, body, _, one_pass in built for f in (body.step, one_pass)]
    per_second = rates(steps, [10] * len(steps), seconds)  # substeps (or passes) a second
    rows = []
    for k, (name, p, body, compile_s, _) in enumerate(built):
        per_s, bound_per_s = per_second[2 * k], per_second[2 * k + 1]
        rows.append(dict(case=name, solver=p.solver, nodes=p.rings * p.strands, springs=body.S, dt=body.dt,
                         compile_s=compile_s, substeps_s=per_s, realtime=per_s * body.dt,
                         ns_spring_substep=1e9 / (per_s * body.S), ns_node_substep=1e9 / (per_s * body.N),
                         bound_ns_spring=1e9 / (bound_per_s * body.S), of_bound=per_s / bound_per_s,
                         state_bytes=body.state_bytes))
    jacobi = rows[0]
    for r in rows:
        r["vs_jacobi"] = r["realtime"] / jacobi["realtime"]
    return rows


def format_body_rows(rows) -> str:
    out = ["| body, solver | nodes | springs | compile (s) | substeps/s | dt (ms) | simulated s / wall s | vs jacobi "
           "| ns per spring-substep | ns per node-substep | bound: ns per spring-pass | of the bound |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['case']} | {r['nodes']} | {r['springs']} | {r['compile_s']:.2f} | "
                   f"{r['substeps_s']:,.0f} | {1000 * r['dt']:.2f} | {r['realtime']:.1f} | {r['vs_jacobi']:.2f}x | "
                   f"{r['ns_spring_substep']:.1f} | {r['ns_node_substep']:.0f} | {r['bound_ns_spring']:.1f} | "
                   f"{100 * r['of_bound']:.0f} % |")
    out.append("\n(the bound: one serial pass over the springs, each read, measured and both ends written, "
               "the least a substep does; 'of the bound' its time over a substep's)")
    return "\n".join(out)


def coupled_rows(quick: bool = False) -> list[dict]:
    """The default run, with and without logging, side by side: simulated seconds per
    wall second, the logging overhead, and the file size per simulated second; and the
    default run with four sweeps a substep (the default's three and one more), with the
    solver the body was calibrated on (``body.solver = "jacobi"``)
    and with the ring-matching one (``"shape"``), each at its substep, logging on."""
    import os
    import tempfile

    from .. import config, runtime
    from ..run import Recording, simulate
    from ..simulation import Simulation

    duration = 3.0 if quick else 10.0
    rt = runtime.current()
    same = [f'simulation.precision="{rt.precision}"', f'simulation.arch="{rt.arch}"']
    rows = []
    for name, logging, sets in (("default run, logging off", False, []), ("default run, logging on", True, []),
                                ("4 sweeps, logging on", True, ["body.soft_passes=4"]),
                                ("jacobi solver, logging on", True, ['body.solver="jacobi"']),
                                ("ring-matching solver, logging on", True, ['body.solver="shape"'])):
        cfg = config.load(None, [f"simulation.duration={duration}", *same, *sets])
        sim = Simulation(cfg)
        sim.control_step()  # compile outside the timings
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "perf.mcap")
            recording = Recording(cfg, path) if logging else None
            t0 = time.perf_counter()
            sim, _, _, _ = simulate(cfg, record=recording.record if logging else None, sim=sim)
            if logging:
                recording.close(sim)
            wall = time.perf_counter() - t0
            size = os.path.getsize(path) if logging else 0
        sim.close()
        rows.append(dict(case=f"{name} ({cfg.body.solver}, {1e3 * cfg.simulation.substep:g} ms)",
                         simulated_s=duration, wall_s=wall, realtime=duration / wall,
                         bytes_per_sim_s=size / duration))
    rows[1]["overhead"] = rows[1]["wall_s"] / rows[0]["wall_s"] - 1
    for r in rows[2:]:
        r["vs_default"] = r["realtime"] / rows[1]["realtime"]
    return rows


def first_run_rows(precision: str) -> list[dict]:
    """``wormfield run --duration 2`` in a process of its own, from an empty kernel cache
    (Taichi's offline cache in a new folder) and then again with that cache warm: wall
    times, and the compile's share of the first (cold - warm over cold)."""
    import os
    import subprocess
    import sys
    import tempfile

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=os.path.join(tmp, "cache"))
        for cache in ("empty", "warm"):
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "wormfield.cli", "run", "--duration", "2", "--quiet",
                                "--precision", precision, "--out", os.path.join(tmp, f"{cache}.mcap")],
                               capture_output=True, text=True, env=env)
            wall = time.perf_counter() - t0
            if r.returncode != 0:
                raise RuntimeError(f"wormfield run failed: {r.stderr[-1000:]}")
            rows.append(dict(case=f"wormfield run --duration 2, kernel cache {cache}", wall_s=wall))
    rows[0]["compile_share"] = 1 - rows[1]["wall_s"] / rows[0]["wall_s"]
    return rows


def format_first_run_rows(rows) -> str:
    out = ["| first run | wall s |", "|---|---|"]
    out += [f"| {r['case']} | {r['wall_s']:.1f} |" for r in rows]
    out.append(f"\ncompiling (and loading what it made): {100 * rows[0]['compile_share']:.0f} % of the first run")
    return "\n".join(out)


def format_coupled_rows(rows) -> str:
    out = ["| coupled | simulated s | wall s | simulated s / wall s | log size per simulated s |",
           "|---|---|---|---|---|"]
    for r in rows:
        size = f"{r['bytes_per_sim_s'] / 1024:.0f} KiB" if r["bytes_per_sim_s"] else "-"
        out.append(f"| {r['case']} | {r['simulated_s']:.0f} | {r['wall_s']:.2f} | {r['realtime']:.2f} | {size} |")
    others = "; ".join(f"{r['case'].split(',')[0]} {r['vs_default']:.2f}x" for r in rows[2:])
    out.append(f"\nlogging overhead: {100 * rows[1]['overhead']:.1f} % of the run's wall time; against the "
               f"default run with logging: {others}")
    return "\n".join(out)


def batch_rows(quick: bool = False, sizes=(1, 8, 64), schedules=("auto",)) -> list[dict]:
    """Throughput of B independent default worms advanced together (the batch axis of
    field and body), in worm-seconds simulated per wall second, against B = 1 under the
    same schedule (``simulation.kernel_schedule``), and the wide schedule against the fused one
    at the same B where both are asked for (a GPU's table)."""

    from .. import config, runtime
    from ..simulation import Simulation

    rt = runtime.current()
    seconds = 0.5 if quick else 2.0
    rows = []
    for schedule in schedules:
        cfg = config.load(None, [f'simulation.precision="{rt.precision}"', f'simulation.arch="{rt.arch}"',
                                 f'simulation.kernel_schedule="{schedule}"'])
        for B in sizes:
            sim = Simulation(cfg, batch=B)
            sim.control_step()  # compile
            every = cfg.log.every  # control steps between a run's records: what a run advances at once
            n, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                sim.advance(every)
                n += every
            ti.sync()  # the device's queue done
            wall = time.perf_counter() - t0
            rows.append(dict(batch=B, schedule=f"{sim.field.schedule} / {sim.body.schedule}",
                             worm_seconds_per_s=B * n * cfg.simulation.control_dt / wall,
                             state_bytes=sim.body.state_bytes + sim.field.state_bytes + sim.coupling.state_bytes))
    for r in rows:
        same = [q for q in rows if q["schedule"] == r["schedule"]]
        r["vs_one"] = r["worm_seconds_per_s"] / same[0]["worm_seconds_per_s"]
        fused = [q for q in rows if q["schedule"] == "fused / fused" and q["batch"] == r["batch"]]
        if fused and r is not fused[0]:
            r["vs_fused"] = r["worm_seconds_per_s"] / fused[0]["worm_seconds_per_s"]
    return rows


def format_batch_rows(rows) -> str:
    out = ["| worms B | schedule (field / body) | worm-s per wall s | vs B = 1 | vs fused | state per worm |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        vs_fused = f"{r['vs_fused']:.2f}x" if "vs_fused" in r else "-"
        out.append(f"| {r['batch']} | {r['schedule']} | {r['worm_seconds_per_s']:.2f} | {r['vs_one']:.2f}x | "
                   f"{vs_fused} | {r['state_bytes'] / r['batch'] / 1024:.0f} KiB |")
    return "\n".join(out)


def history_path(folder: str, table: dict) -> str:
    """A new file in ``folder`` (made if missing) for one run's ``table`` (``wormfield perf
    --history``): ``<UTC time>-<commit>-<device>-<precision>.json``, asv's habit of one
    JSON a run, so that a run's figures are never written over and a history is the
    folder's files in their names' order."""
    import os

    os.makedirs(folder, exist_ok=True)
    stamp = table["time"].replace("-", "").replace(":", "")
    commit = table["commit"].replace("+", "-")  # workers.code_version(): version+commit[+changes]
    name = "-".join(part for part in (stamp, commit, table["device"], table["precision"]) if part)
    path, k = os.path.join(folder, name + ".json"), 1
    while os.path.exists(path):
        path, k = os.path.join(folder, f"{name}-{k}.json"), k + 1
    return path
