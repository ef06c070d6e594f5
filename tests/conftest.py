"""Tests run on the CPU in f64 unless a test says otherwise (f32 runs in a subprocess,
since Taichi's precision is fixed once per process).

Their kernels are compiled without Taichi's advanced optimizations (the environment
variable ``TI_ADVANCED_OPTIMIZATION=0``, which the test's subprocesses inherit; set it
to 1 to test the optimised build). Each simulation compiles its kernels anew (they are
bound to its fields) and compiling dominated the suite: the default config's first
control step, which compiles, takes 21.7 s with them and 4.1 s without, the next 100
steps 0.65 and 0.66 s (``python studies/device/bench_compile.py``). The two builds round
differently; ``tests/unit/test_optimised_build.py`` bounds the difference on a
closed-loop run.

A test's simulations are closed when it ends (``pytest_runtest_call``), so that a later
test of the same parts takes them as built instead of compiling them again
(``Simulation.close``; ``tests/api/test_public_api.py`` holds such a simulation to a new
one, bit for bit)."""

import os

import pytest

os.environ.setdefault("TI_ADVANCED_OPTIMIZATION", "0")


def pytest_configure(config):
    """Taichi set up once for the test process, before any test builds a field."""
    from wormfield import runtime

    runtime.init(arch="cpu", precision="f64")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    """The simulations a test builds (not its fixtures'), closed when it ends."""
    from wormfield.simulation import Simulation

    built, init = [], Simulation.__init__

    def recorded(self, *args, **kwargs):
        init(self, *args, **kwargs)
        built.append(self)

    Simulation.__init__ = recorded
    try:
        yield
    finally:
        Simulation.__init__ = init
        for sim in built:
            sim.close()


# the repository's root: where the tests find files of the checkout (never put on sys.path)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
