"""Tests run on the CPU in f64 unless a test says otherwise (f32 runs in a subprocess,
since Taichi's precision is fixed once per process)."""

import os


def pytest_configure(config):
    """Taichi set up once for the test process, before any test builds a field."""
    from wormfield import runtime

    runtime.init(arch="cpu", precision="f64")


# the repository's root: where the tests find files of the checkout (never put on sys.path)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
