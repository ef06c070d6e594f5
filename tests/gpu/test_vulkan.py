"""The GPU code path on a Vulkan device (Mesa's lavapipe where there is no GPU: Taichi's
GPU code generation, loop semantics and memory model on the CPU, slowly). Skipped with
the reason where no Vulkan device starts; CI installs lavapipe, so it runs there.

The checks run in two processes (Taichi's arch is fixed per process): the same script
(``vulkan_checks.py``) on the CPU and on Vulkan, both f32, compared here; and the
default run, 2 s, through the command line on both. ``WORMFIELD_GPU_ARCH=cuda`` runs
them on CUDA instead (``tools/gpu_check.sh``), and ``WORMFIELD_GPU_REQUIRED=1``
makes a device that does not start a failure rather than a skip (a device check that
skipped every test has checked nothing)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tests.tolerances import TOL

pytestmark = [pytest.mark.gpu, pytest.mark.slow]
HERE = os.path.dirname(os.path.abspath(__file__))
ARCH = os.environ.get("WORMFIELD_GPU_ARCH", "vulkan")  # "vulkan" or "cuda"
REQUIRED = os.environ.get("WORMFIELD_GPU_REQUIRED") == "1"

PROBE = (f"import taichi as ti; ti.init(arch=ti.{ARCH}, log_level=ti.ERROR); "
         "print('ARCH', ti.lang.impl.current_cfg().arch)")


@pytest.fixture(scope="module")
def vulkan():
    r = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=300)
    if f"ARCH Arch.{ARCH}" not in r.stdout:
        why = f"no {ARCH} device starts here" + (" (for Vulkan without a GPU: apt-get install "
                                                 "mesa-vulkan-drivers libvulkan1, Mesa's lavapipe)"
                                                 if ARCH == "vulkan" else "")
        if REQUIRED:
            pytest.fail(f"{why}; WORMFIELD_GPU_REQUIRED=1 asks for one. Taichi said:\n{(r.stdout + r.stderr)[-2000:]}")
        pytest.skip(why)


def _checks(arch: str, tmp: str, *only: str) -> dict:
    out = os.path.join(tmp, f"{arch}.npz")
    r = subprocess.run([sys.executable, os.path.join(HERE, "vulkan_checks.py"), arch, out, *only],
                       capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    return dict(np.load(out))


@pytest.fixture(scope="module")
def runs(vulkan, tmp_path_factory):
    tmp = str(tmp_path_factory.mktemp("gpu"))
    return {"cpu": _checks("cpu", tmp, "body"), "vulkan": _checks(ARCH, tmp)}


def test_the_checks_ran_on_a_vulkan_device(runs):
    assert str(runs["vulkan"]["device"]) == ARCH and str(runs["cpu"]["device"]) in ("x64", "arm64")


@pytest.mark.parametrize("schedule", ["fused", "wide"])
@pytest.mark.parametrize("grid", ["150x1", "60x8"])
def test_the_field_equals_the_reference_under_both_schedules(runs, schedule, grid):
    """200 steps of three identical worms: each against the NumPy reference (the f32
    tolerance of the CPU's own test), and the worms identical to the bit (a GPU thread
    per worm must not see another's memory)."""
    X, ref = runs["vulkan"][f"field_{schedule}_{grid}"], runs["vulkan"][f"field_ref_{grid}"]
    assert np.abs(ref).max() > 0.5  # a live pattern
    for b in range(X.shape[2]):
        assert np.abs(X[:, :, b].astype(np.float64) - ref[:, :, 0]).max() < TOL["field_vs_reference_f32"], b
    assert np.array_equal(X[:, :, 0], X[:, :, 1]) and np.array_equal(X[:, :, 0], X[:, :, 2])


@pytest.mark.parametrize("solver, schedule", [("", "fused"), ("", "wide"), ("_shape", "fused"), ("_shape", "wide"),
                                              ("_xpbd", "wide")])
def test_the_body_under_a_prescribed_wave_follows_the_cpu(runs, schedule, solver):
    """1 s of the prescribed wave, two identical worms, under each schedule (a thread per
    worm; a thread per item, mechanics/body_wide.py) and each solver (the default, the
    ring-matching one: a thread per ring in the wide schedule, and xpbd in the wide
    schedule alone: a thread per item of a colour): identical to each other,
    finite, and within the CPU's f32 run (fused) by TOL["body_gpu_vs_cpu_f32"] (the CPU's
    worm crawls centimetres in that time); the actuators' work within 1 %."""
    x, x_cpu = runs["vulkan"][f"body_x{solver}_{schedule}"], runs["cpu"][f"body_x{solver}_fused"]
    assert np.isfinite(x).all() and np.array_equal(x[0], x[1])
    assert np.abs(x - x_cpu).max() < TOL["body_gpu_vs_cpu_f32"]
    work = runs["vulkan"][f"body_work{solver}_{schedule}"][0] / runs["cpu"][f"body_work{solver}_fused"][0]
    assert abs(work - 1) < 0.01


def test_off_the_cpu_a_simulation_runs_the_wide_schedules(runs):
    assert list(runs["vulkan"]["auto_schedules"]) == ["wide", "wide"]


def test_a_batch_equals_its_single_runs(runs):
    """Two configs batched against each alone, 0.3 s of the coupled simulation: the same
    arithmetic per worm, so equal to the bit."""
    v = runs["vulkan"]
    assert np.array_equal(v["batch_x"][0], v["single_a_x"])
    assert np.array_equal(v["batch_x"][1], v["single_b_x"])


def test_a_closed_simulations_parts_start_the_next_as_a_new_one(runs):
    """The second single run's body, field and coupling, closed and renewed under a new
    simulation of its config (wide schedules, the work's f64 tree of its own): 0.3 s
    equal to the bit to that run's, as on the CPU (tests/api/test_public_api.py)."""
    v = runs["vulkan"]
    assert bool(v["reused_parts"]) and np.array_equal(v["reused_b_x"], v["single_b_x"])


def test_a_field_too_large_for_taichis_default_work_groups_runs_and_its_worms_agree(runs):
    """1,024 default worms' field, more elements than 65,535 groups of 128 threads (a
    Vulkan device may refuse such a launch: wormfield/runtime.py, VULKAN_BLOCK_DIM): it
    launches, and its first and last worms equal one worm alone to the bit after 4 steps."""
    from wormfield import runtime

    v = runs["vulkan"]
    assert int(v["large_batch_elements"]) > runtime.VULKAN_MIN_GROUPS * 128  # Taichi's default group
    single = v["large_batch_single"]
    assert np.abs(single).max() > 0.1  # the pattern has started
    for end in (0, 1):
        assert np.array_equal(v["large_batch_ends"][:, :, end], single)


def _run(arch: str, out: str) -> dict:
    r = subprocess.run([sys.executable, "-m", "wormfield.cli", "run", "--arch", arch, "--precision", "f32",
                        "--duration", "2", "--json", "--quiet", "--out", out],
                       capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout)


@pytest.fixture(scope="module")
def cpu_run(vulkan, tmp_path_factory):
    """The default run, 2 s, f32, on the CPU: the reference of the command-line tests."""
    return _run("cpu", str(tmp_path_factory.mktemp("cpu") / "cpu.mcap"))


def test_the_default_run_goes_the_cpus_distance_and_is_recorded(cpu_run, tmp_path):
    """``wormfield run --arch vulkan --duration 2`` against the same on the CPU, f32:
    the distance within 2 % (rounding grown by stick and slip; a wrong kernel gives a
    worm that does not move), and the recording names the device."""
    from wormfield.logs.reader import read_run

    gpu = _run(ARCH, str(tmp_path / "gpu.mcap"))
    assert gpu["device"] == ARCH and cpu_run["distance_m"] > 0.05
    assert abs(gpu["distance_m"] / cpu_run["distance_m"] - 1) < 0.02
    run = read_run(str(tmp_path / "gpu.mcap"))
    assert run.metadata["run"]["device"] == ARCH
    assert len(run.messages["/body/nodes"]) == 21 and abs(run.duration - 2.0) < 1e-9


@pytest.mark.skipif(ARCH != "vulkan", reason="CUDA runs f64")
def test_f64_on_vulkan_is_refused_before_anything_is_written(vulkan, tmp_path):
    """``wormfield run --arch gpu`` in the default precision (f64) on a Vulkan device:
    exit 2 naming the fix, no recording left behind (Taichi's SPIR-V has no f64 atan2)."""
    out = tmp_path / "f64.mcap"
    r = subprocess.run([sys.executable, "-m", "wormfield.cli", "run", "--arch", "gpu", "--duration", "0.1",
                        "--quiet", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 2, r.stderr[-3000:]
    assert "--precision f32" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


def test_a_sweep_runs_its_rows_on_the_gpu(vulkan, tmp_path):
    """``wormfield sweep --arch vulkan``, one row of 0.3 s with its MCAP kept: the row's
    worker ran on the device (the recording's metadata names it), and the arch is part
    of the row's key, so that a CPU sweep in the same folder does not take it for its
    own. What a GPU computes is the tests' above: the default run against the CPU's, a
    batch against its single runs; on the CPU a sweep's row equals ``wormfield run`` of
    its config (tests/cli/test_sweep.py)."""
    import csv

    from wormfield import config
    from wormfield.experiments import sweep
    from wormfield.logs.reader import read_run

    w_iae = config.load(None).descending.w_iae
    f = tmp_path / "s.toml"
    f.write_text(f'[sweep]\nduration = 0.3\nkeep_mcap = true\nmetrics = ["forward_m"]\n'
                 f'[sweep.axes]\n"descending.w_iae" = [{w_iae!r}]\n[config]\nsimulation = {{precision = "f32"}}\n')
    r = subprocess.run([sys.executable, "-m", "wormfield.cli", "sweep", str(f), "--arch", ARCH,
                        "--out", str(tmp_path / "gpu")], capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(tmp_path / "gpu" / "results.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["error"] == "" and np.isfinite(float(row["forward_m"]))
    assert read_run(row["mcap"]).metadata["run"]["device"] == ARCH
    (cpu_job,) = sweep._jobs(sweep.read_sweep(str(f)), str(tmp_path / "cpu"), "cpu", "f32")
    assert row["key"] != cpu_job["key"]
