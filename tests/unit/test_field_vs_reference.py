"""The Taichi field against the NumPy/SciPy reference (f64 tight, f32 in a subprocess),
the reference's two forms against each other, and the field's own consistency."""

import json
import subprocess
import sys

import numpy as np
import pytest

from wormfield.fields import FieldParams, NeuralField
from wormfield.fields.reference import ReferenceField
from tests.tolerances import TOL

CASES = [
    dict(),  # the seed's 1-D field, soft boundary
    dict(n_axial=64, n_circ=8, boundary="mirror"),  # 64 rows: the padded column stride
    dict(n_axial=60, n_circ=5, boundary="circular", integrator="heun"),
    dict(n_axial=60, n_circ=3, boundary="zero", noise_std=0.05),
]


def drive(f, p, batch):
    rng = np.random.default_rng(1)
    # per group: the turn sets the two groups' weights apart (wormfield/descending.py)
    f.set_descending(rng.uniform(0.6, 1.4, (2, batch, p.n_circ)), rng.uniform(0.6, 1.4, (2, batch, p.n_circ)))
    f.inject("circumferential", "Ia", 0.1 * rng.normal(size=(batch, p.n_axial, p.n_circ)))
    f.inject("longitudinal", "Ip", 0.1 * rng.normal(size=(batch, p.n_axial, p.n_circ)))


@pytest.mark.parametrize("schedule", ["fused", "wide"])
@pytest.mark.parametrize("case", CASES, ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()) or "seed")
def test_taichi_equals_reference_f64(case, schedule):
    p, batch = FieldParams(**case), 2
    f, r = NeuralField(p, batch=batch, schedule=schedule), ReferenceField(p, batch=batch)
    f.reset(seed=[3, 4]), r.reset(seed=[3, 4])  # a noise seed per worm
    drive(f, p, batch), drive(r, p, batch)
    f.step(500), r.step(500)
    assert np.abs(r.X).max() > 0.5  # a live pattern, not a trivial agreement at zero
    assert np.abs(f.read_all() - r.X).max() < TOL["field_vs_reference_f64"]


F32_SCRIPT = r"""
import json, sys, numpy as np
from wormfield import runtime
runtime.init("cpu", "f32")
from wormfield.fields import FieldParams, NeuralField
from wormfield.fields.reference import ReferenceField
out = {}
for name, case in (("1d", {}), ("2d", dict(n_axial=60, n_circ=8))):
    p = FieldParams(**case)
    f, r = NeuralField(p), ReferenceField(p)
    for x in (f, r):
        x.set_descending(1.3, 0.7)
    f.step(500); r.step(500)
    out[name] = float(np.abs(f.read_all().astype(np.float64) - r.X).max())
print(json.dumps(out))
"""


def test_taichi_equals_reference_f32():
    res = subprocess.run([sys.executable, "-c", F32_SCRIPT], capture_output=True, text=True, check=True)
    err = json.loads(res.stdout.strip().splitlines()[-1])
    for name, e in err.items():
        assert e < TOL["field_vs_reference_f32"], (name, e)


@pytest.mark.parametrize("case", CASES[:3])
def test_reference_literal_equals_shortcut(case):
    p = FieldParams(**case)
    a, b = ReferenceField(p, literal=True), ReferenceField(p)
    for x in (a, b):
        drive(x, p, 1)
        x.step(200)
    assert np.abs(a.X - b.X).max() < TOL["literal_vs_shortcut"]


@pytest.mark.parametrize("schedule", ["fused", "wide"])
def test_loop_form_of_the_taps_equals_reference(schedule, monkeypatch):
    """Kernels wider than UNROLL_MAX_TAPS use a loop over a weight field instead of the
    unrolled taps: the same arithmetic."""
    import wormfield.fields.field as F

    monkeypatch.setattr(F, "UNROLL_MAX_TAPS", 0)
    p = FieldParams(**CASES[1])
    f, r = NeuralField(p, batch=2, schedule=schedule), ReferenceField(p, batch=2)
    assert not f.unrolled
    drive(f, p, 2), drive(r, p, 2)
    f.step(300), r.step(300)
    assert np.abs(f.read_all() - r.X).max() < TOL["field_vs_reference_f64"]


def test_chunked_run_equals_one_run():
    p = FieldParams(noise_std=0.02)
    a, b = NeuralField(p), NeuralField(p)
    a.set_descending(1.3, 0.7), b.set_descending(1.3, 0.7)
    a.step(500)
    for n in (1, 99, 150, 250):
        b.step(n)
    assert np.array_equal(a.read_all(), b.read_all())  # bit for bit, noise included


@pytest.mark.parametrize("schedule", ["fused", "wide"])
def test_worm_of_a_batch_equals_a_single_field_with_its_seed(schedule):
    """Worm b of a batch depends on its own seed and inputs only: the batched sweep's
    runs equal single runs bit for bit."""
    p = FieldParams(n_axial=60, n_circ=4, noise_std=0.05)
    batch = NeuralField(p, batch=3, schedule=schedule)
    batch.reset(seed=[7, 8, 9])
    w = np.array([1.1, 1.25, 1.4])[:, None] * np.ones((3, p.n_circ))
    batch.set_descending(w, 0.6)
    batch.step(300)
    one = NeuralField(p, schedule=schedule)  # reset in place per seed: one build of its kernels
    for b, seed in enumerate([7, 8, 9]):
        one.reset(seed=seed)
        one.set_descending(w[b:b + 1], 0.6)
        one.step(300)
        assert np.array_equal(one.read_all()[:, :, 0], batch.read_all()[:, :, b])
    with pytest.raises(ValueError, match="one integer per worm"):
        batch.reset(seed=[1, 2])


def test_reset_in_place_reproduces_the_run():
    f = NeuralField(FieldParams(noise_std=0.02))
    f.set_descending(1.3, 0.7)
    f.step(300)
    first = f.read_all()
    f.reset(seed=0)
    f.step(300)
    assert np.array_equal(first, f.read_all())
    f.reset(seed=1)
    f.step(300)
    assert not np.array_equal(first, f.read_all())  # another seed, other noise


def test_2d_with_uniform_signals_equals_1d_in_every_column():
    p1, p2 = FieldParams(), FieldParams(n_circ=8)
    f1, f2 = NeuralField(p1), NeuralField(p2, schedule="wide")
    for f in (f1, f2):
        f.set_descending(1.3, 0.7)
        f.step(500)
    e1, e2 = f1.read("circumferential", "E"), f2.read("circumferential", "E")
    # the circumferential kernel sums to one, so uniform columns stay uniform
    assert np.abs(e2 - e1).max() < 1e-12


def test_rotating_the_inputs_rotates_the_output():
    p = FieldParams(n_axial=60, n_circ=8)
    rng = np.random.default_rng(0)
    wa = rng.uniform(0.8, 1.4, (1, 8))
    u = 0.2 * rng.normal(size=(1, 60, 8))
    out = []
    for shift in (0, 3):
        f = NeuralField(p)
        f.set_descending(np.roll(wa, shift, axis=1), 0.8)
        f.inject("circumferential", "Ia", np.roll(u, shift, axis=2))
        f.step(400)
        out.append(f.read("circumferential", "E"))
    assert np.abs(out[1]).max() > 0.5
    assert np.abs(np.roll(out[0], 3, axis=2) - out[1]).max() < 1e-12


def test_bad_arguments_are_named():
    f = NeuralField(FieldParams())
    with pytest.raises(ValueError, match="group = 'radial'"):
        f.read("radial", "E")
    with pytest.raises(ValueError, match="population"):
        f.inject("circumferential", "E", 0.0)
    with pytest.raises(ValueError, match=r"w_iae has shape \(3,\)"):
        f.set_descending(np.ones(3), 1.0)
    with pytest.raises(ValueError, match="batch = 0"):
        NeuralField(FieldParams(), batch=0)


def test_inject_inhibitory_equals_four_injects():
    p = FieldParams(n_axial=60, n_circ=3)
    rng = np.random.default_rng(2)
    ia, ip = rng.normal(size=(2, p.n_axial, p.n_circ)), rng.normal(size=(2, p.n_axial, p.n_circ))
    one, four = NeuralField(p, batch=2), NeuralField(p, batch=2)
    one.inject_inhibitory(ia, ip)
    for group in ("circumferential", "longitudinal"):
        four.inject(group, "Ia", ia)
        four.inject(group, "Ip", ip)
    assert np.array_equal(one.U.to_numpy(), four.U.to_numpy()) and np.abs(one.U.to_numpy()).max() > 1
