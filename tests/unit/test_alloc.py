"""Taichi holds at most 512 SNode trees per process: objects must not use them up."""

import subprocess
import sys

LOOP = """
import taichi as ti
from wormfield import runtime
runtime.init(arch="cpu", precision="f32")
from wormfield.fields import FieldParams, NeuralField
from wormfield.mechanics.body import Body
from wormfield.mechanics.geometry import build
from wormfield.mechanics.params import BodyParams

prog = ti.lang.impl.get_runtime().prog
g = build(BodyParams())
kept = [(NeuralField(FieldParams(n_axial=30, n_circ=2)), Body(g))]  # and the process's one-off trees
before = prog.get_snode_tree_size()
kept += [(NeuralField(FieldParams(n_axial=30, n_circ=2)), Body(g)) for _ in range(3)]
print("trees per pair", (prog.get_snode_tree_size() - before) / 3)
"""


def test_a_field_and_a_body_take_one_snode_tree_each():
    """3 fields and bodies built after a first pair: Taichi's count of SNode trees grows
    by 2 a pair (each object's fields in one tree, ``device.FieldGroup``). A field
    allocated on its own (``ti.field(shape=...)``, a tree each) would add one per field,
    some 45 a pair, and a dozen simulations would crash Taichi past its 512. Run in a
    subprocess, so that the trees are not the test process's."""
    r = subprocess.run([sys.executable, "-c", LOOP], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "trees per pair 2.0" in r.stdout, r.stdout[-500:]
