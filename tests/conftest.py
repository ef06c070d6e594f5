"""Tests run on the CPU in f64 unless a test says otherwise (f32 runs in a subprocess,
since Taichi's precision is fixed once per process)."""

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu_f64():
    from wormfield import runtime
    return runtime.init(arch="cpu", precision="f64")


# the repository's root: where the tests find files of the checkout (never put on sys.path)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
