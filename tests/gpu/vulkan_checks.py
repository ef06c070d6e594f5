"""The GPU code path's checks, run in a process of their own on ``sys.argv[1]`` (an
arch of ``wormfield.runtime``), f32; writes its arrays to the npz ``sys.argv[2]``.
``tests/gpu/test_vulkan.py`` runs it on Vulkan, and on the CPU with ``body`` as
``sys.argv[3]``: the one check whose reference is the CPU's run (the field's is the
NumPy reference, the batch's its own single runs)."""

import sys

import numpy as np

from wormfield import runtime

arch, out = sys.argv[1], sys.argv[2]
body_only = sys.argv[3:] == ["body"]
rt = runtime.init(arch=arch, precision="f32")

from wormfield import config  # noqa: E402  (Taichi first: it fixes the arch per process)
from wormfield.fields import FieldParams, NeuralField  # noqa: E402
from wormfield.fields.reference import ReferenceField  # noqa: E402
from wormfield.mechanics import prescribed, terrain  # noqa: E402
from wormfield.mechanics.body import Body  # noqa: E402
from wormfield.mechanics.geometry import build, placed  # noqa: E402
from wormfield.mechanics.params import SOLVER_PASSES, SOLVER_SUBSTEP, BodyParams  # noqa: E402
from wormfield.simulation import Simulation  # noqa: E402

result = {"device": np.array(rt.device)}

# the field, both schedules, three identical worms, against the NumPy reference
for grid in () if body_only else ((150, 1), (60, 8)):
    p = FieldParams(n_axial=grid[0], n_circ=grid[1])
    ref = ReferenceField(p)
    ref.set_descending(1.4, 0.6)
    ref.step(200)
    result[f"field_ref_{grid[0]}x{grid[1]}"] = ref.X
    for schedule in ("fused", "wide"):
        f = NeuralField(p, batch=3, schedule=schedule)
        f.set_descending(1.4, 0.6)
        f.step(200)  # one call: the fused schedule's steps as it launches them
        result[f"field_{schedule}_{grid[0]}x{grid[1]}"] = f.read_all()

# a field with more elements than 65,535 work groups of Taichi's default 128 threads take
# (a launch a Vulkan device may refuse: wormfield/runtime.py, VULKAN_BLOCK_DIM): 1,024
# default worms, their first and last against one worm alone
if not body_only:
    fields = {B: NeuralField(config.load(None).fields, batch=B) for B in (1, 1024)}
    for f in fields.values():
        f.set_descending(1.4, 0.6)
        f.step(4)
    X = fields[1024].read_all()
    result["large_batch_elements"] = np.array(X.size)
    result["large_batch_ends"] = X[:, :, [0, -1]]
    result["large_batch_single"] = fields[1].read_all()[:, :, 0]
    del fields, X

# the body alone: two identical worms under the prescribed wave for 1 s, under each
# schedule (on the CPU the fused one, the reference); the default solver, the
# ring-matching one and xpbd (its sweeps as a config gives them; the wide schedule only,
# the one a GPU runs: its serial sweeps in a thread per worm are slow on lavapipe), each
# at its substep
ground = terrain.flat()
for solver in ("jacobi", "shape", "xpbd"):
    g = build(BodyParams(solver=solver, soft_passes=SOLVER_PASSES[solver]))
    rings, sectors = g.grid
    name = "" if solver == "jacobi" else f"_{solver}"
    for schedule in ("fused",) if body_only else ("wide",) if solver == "xpbd" else ("fused", "wide"):
        body = Body(g, terrain=ground, batch=2, schedule=schedule, dt=SOLVER_SUBSTEP[solver])
        body.reset(placed(g, ground))
        for k in range(100):
            c, l_ = prescribed.wave(rings, sectors, 0.01 * k, 1.0, 0.67, 0.5, 0.0)
            body.set_activation(c, l_)
            body.step(int(round(0.01 / body.dt)))
        result[f"body_x{name}_{schedule}"] = body.positions()
        result[f"body_work{name}_{schedule}"] = body.actuator_work()

if body_only:
    np.savez(out, **result)
    sys.exit(0)

# the coupled simulation: a batch of two configs against each of them alone, 0.3 s
a = config.load(None, ["simulation.duration=0.3", 'simulation.precision="f32"'])
b = config.load(None, ["simulation.duration=0.3", 'simulation.precision="f32"', "descending.turn=0.6",
                       "simulation.seed=1"])
batch = Simulation(a, worms=[a, b])
batch.advance(30)
result["batch_x"] = batch.observe().positions
for name, cfg in (("single_a_x", a), ("single_b_x", b)):
    sim = Simulation(cfg)
    sim.advance(30)
    result[name] = sim.observe().positions[0]
# the last single run's parts, closed, under a new simulation of its config (Simulation.close)
parts = (sim.body, sim.field, sim.coupling)
sim.close()
with Simulation(b) as reused:
    result["reused_parts"] = np.array((reused.body, reused.field, reused.coupling) == parts)
    reused.advance(30)
    result["reused_b_x"] = reused.observe().positions[0]

# the schedules a simulation picks by itself ("auto": wide off the CPU)
result["auto_schedules"] = np.array([batch.field.schedule, batch.body.schedule])
np.savez(out, **result)
