"""Tests run on the CPU in f64 unless a test says otherwise (f32 runs in a subprocess,
since Taichi's precision is fixed once per process)."""

import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu_f64():
    from experiments import runtime
    return runtime.init(arch="cpu", precision="f64")
