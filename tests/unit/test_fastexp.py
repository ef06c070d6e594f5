"""The field's polynomial exp (fields/fastexp.py) against NumPy's, in f64 and in f32, each
in a subprocess (Taichi's precision is fixed once per process)."""

import json
import subprocess
import sys

SCRIPT = r"""
import json, sys
import numpy as np
from wormfield import runtime
runtime.init("cpu", sys.argv[1])
import taichi as ti
from wormfield.fields import fastexp

dtype = np.float64 if sys.argv[1] == "f64" else np.float32
clamp = fastexp.CLAMP_F64 if sys.argv[1] == "f64" else fastexp.CLAMP_F32
x = np.concatenate([np.linspace(-3, 3, 20001), np.linspace(-clamp, clamp, 200001)]).astype(dtype)


@ti.kernel
def apply(a: ti.types.ndarray(), out: ti.types.ndarray()):
    for i in range(a.shape[0]):
        out[i] = fastexp.exp(a[i])


out = np.empty_like(x)
apply(x, out)
far = np.array([-10 * clamp, 10 * clamp], dtype)
out_far = np.empty_like(far)
apply(far, out_far)
eps, xd = float(np.finfo(dtype).eps), x.astype(np.float64)
rel = np.abs(out.astype(np.float64) / np.exp(xd) - 1)
n = np.floor(xd / np.log(2) + 0.5)
# a few ulps from the polynomial and the rounding of r, plus what Taichi's fast math costs
# by folding the two parts of ln 2 into one: n ulp(ln 2) in the reduced argument
bound = 4 * eps + 1.5 * np.abs(n) * eps * np.log(2)
print(json.dumps(dict(worst_vs_bound=float((rel / bound).max()), near_zero_ulps=float(rel[:20001].max() / eps),
                      far=(out_far / np.exp(np.array([-clamp, clamp]))).tolist(),
                      monotone=bool(np.all(np.diff(out[20001:]) >= 0)))))
"""


def _run(precision, tmp_path):
    script = tmp_path / "fastexp_check.py"  # a file: Taichi reads a kernel's source
    script.write_text(SCRIPT)
    res = subprocess.run([sys.executable, str(script), precision], capture_output=True, text=True, check=True)
    r = json.loads(res.stdout.strip().splitlines()[-1])
    assert r["worst_vs_bound"] <= 1.0, r
    assert r["near_zero_ulps"] < 4  # |x| <= 3 (n <= 4): a few ulps
    assert r["monotone"]
    # beyond the clamp: the value at the clamp (finite, normal), not inf or a denormal
    assert all(abs(v - 1) < 1e-4 for v in r["far"]), r


def test_polynomial_exp_f64(tmp_path):
    _run("f64", tmp_path)


def test_polynomial_exp_f32(tmp_path):
    _run("f32", tmp_path)
