"""Taichi holds at most 512 SNode trees per process: objects must not use them up."""

import subprocess
import sys

LOOP = """
from wormfield import runtime
runtime.init(arch="cpu", precision="f32")
from wormfield.fields import FieldParams, NeuralField
from wormfield.mechanics.body import Body
from wormfield.mechanics.geometry import build
from wormfield.mechanics.params import BodyParams

g = build(BodyParams())
kept = [(NeuralField(FieldParams(n_axial=30, n_circ=2)), Body(g)) for _ in range(12)]
print("done")
"""


def test_objects_use_one_snode_tree_each():
    """12 fields and bodies alive at once: with one tree per Taichi field (some 45 per
    pair) they would need 540 trees, over the 512. Run in a subprocess: running out of trees
    crashes Taichi."""
    r = subprocess.run([sys.executable, "-c", LOOP], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and "done" in r.stdout, r.stderr[-2000:]
