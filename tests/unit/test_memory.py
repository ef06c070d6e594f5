"""The memory estimate against a process's measured resident memory, and the refusal it gives."""

import subprocess
import sys

import pytest

from wormfield import config, memory
from tests.cli.test_cli import wormfield
from tests.conftest import ROOT

RESIDENT = """
import sys
from wormfield import config, runtime
from wormfield.run import simulate
cfg = config.load(None, sys.argv[1:])
runtime.init(arch="cpu", precision=cfg.simulation.precision)
kept = simulate(cfg)  # the simulation still alive, its arrays resident
print([int(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith("VmRSS")][0])
"""


def resident_bytes(*sets) -> int:
    """The resident memory of a process that ran the config, with the simulation still
    alive; the second such process, after the first has put the kernels into Taichi's
    offline cache. Not the peak: loading a large offline cache peaks the same in every
    process and hides the arrays."""
    for _ in range(2):
        r = subprocess.run([sys.executable, "-c", RESIDENT, "simulation.duration=0.05", *sets], capture_output=True,
                           text=True, cwd=ROOT, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
    return int(r.stdout.split()[-1])


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/status")
def test_the_estimate_is_within_a_factor_of_two_of_the_measured_growth():
    """A field 400 times the default's (84,000 x 8 cells): the resident memory's growth over
    the default run's, against the estimate's growth. Taichi's runtime, the same for
    both, cancels; a factor of two is what an estimate of array counts can promise, and
    enough to refuse a config 10 times too big for the machine."""
    small, big = [], ["fields.n_axial=84000"]
    measured = resident_bytes(*big) - resident_bytes(*small)
    estimated = memory.estimate_bytes(config.load(None, big)) - memory.estimate_bytes(config.load(None, small))
    assert 0.5 < estimated / measured < 2.0, (estimated, measured)


def test_a_config_too_big_for_the_machine_is_refused_by_check_and_run_naming_its_sizes():
    cfg = config.load(None, ["fields.n_axial=1000000"])
    assert memory.check_fits(cfg, available=2**40) is None
    reason = memory.check_fits(cfg, available=2**30)
    assert "fields.n_axial = 1000000" in reason and "1.0 GiB free" in reason
    e = [memory.estimate_bytes(cfg, worms=w) for w in (1, 2, 4)]
    assert e[2] - e[0] == 3 * (e[1] - e[0]) > 0  # a worm's arrays per worm, the maps shared
    for command in ("check", "run"):
        r = wormfield(command, "--set", "fields.n_axial=1000000000", timeout=60)
        assert r.returncode == 2 and "needs about" in r.stderr and "fields.n_axial = 1000000000" in r.stderr
        assert "Traceback" not in r.stderr


def test_a_bends_ground_is_counted_by_its_cells_and_the_memory_that_builds_it():
    """A bend's heightfield spans the square of its arc: the estimate counts its cells
    exactly (those of the grid the builder makes), and the build's peak within a factor
    of 1.5 (NumPy's allocations traced while a 5 m bend is built); the largest radius
    allowed is refused on a small machine, naming terrain.radius."""
    import tracemalloc

    from wormfield.simulation import make_terrain

    cfg = config.load(None, ['terrain.kind="bend"', "terrain.radius=5"])
    tracemalloc.start()
    ground = make_terrain(cfg.terrain)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    cells = memory.ground_cells(cfg.terrain)
    assert cells == ground.heights.size
    counted = 8 * memory.BUILD_PER_GROUND_CELL * cells
    assert peak / 1.5 < counted < 1.5 * peak
    big = config.load(None, ['terrain.kind="bend"', "terrain.radius=100"])
    assert "terrain.radius = 100" in memory.check_fits(big, available=2 * 2**30)
    assert memory.ground_cells(config.load().terrain) == 0  # flat ground: nothing counted
