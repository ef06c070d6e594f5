"""The tests compile their kernels without Taichi's advanced optimizations, as runs do
by default (``wormfield/runtime.py``; ``python studies/device/bench_compile.py`` times both
builds): the optimised build, which ``TI_ADVANCED_OPTIMIZATION=1`` asks for, must compute
the same physics."""

import os
import subprocess
import sys

import numpy as np

import wormfield
from wormfield import config

ARGS = ["sensors.feedback=true", 'terrain.kind="rough"', "terrain.rms=0.02", "simulation.duration=1.0"]
SCRIPT = f"""
import sys, numpy as np, wormfield
from wormfield import config
wormfield.init(arch="cpu", precision="f64")
sim = wormfield.Simulation(config.load(None, {ARGS!r}))
sim.advance(100)
np.save(sys.argv[1], sim.body.positions())
"""


def test_the_optimised_build_runs_the_tests_closed_loop_to_rounding(tmp_path):
    """1 s of the feedback worm on 2 cm rough ground, f64, the optimised build in a
    subprocess against this process's. The two round differently (operations reordered
    or fused), and the stick/slip switches amplify rounding: worms nudged by 1e-15 to
    1e-12 m end within 3e-12 m of each other after this second (the mirrored-ground test
    of tests/physics/test_closed_loop.py), and the two builds end 1.5e-13 m apart here.
    Bound: 1e-9 m, some hundreds of times the nudges'; a kernel compiled wrong (a sign,
    a dropped term) moves the body by millimetres."""
    out = tmp_path / "optimised.npy"
    env = dict(os.environ, TI_ADVANCED_OPTIMIZATION="1")
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(out)], env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    sim = wormfield.Simulation(config.load(None, ARGS))
    sim.advance(100)
    here, optimised = sim.body.positions(), np.load(out)
    assert np.abs(here - optimised).max() < 1e-9, np.abs(here - optimised).max()
