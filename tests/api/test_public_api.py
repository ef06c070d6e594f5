"""The public API: one import package, a validated config with one set of defaults, a
simulation whose descending signals can be changed while it runs, and the README's
example run as it is written."""

import os
import re
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest

import wormfield
from tests.conftest import ROOT
from wormfield import config


def test_config_defaults_are_the_embedded_default():
    """One source of defaults: what ``Config()`` holds is what ``wormfield run`` runs."""
    assert wormfield.Config() == config.load()
    c = config.Config().control
    assert config.load().fields.n_axial == 229 and (c.field_margin_head, c.field_margin_tail) == (45, 34)


@pytest.mark.slow
@pytest.mark.parametrize("build, key", [
    (lambda: config.Config(simulation=config.Simulation(duration=-5)), "simulation.duration"),
    (lambda: config.Simulation(arch="tpu"), "simulation.arch"),
    (lambda: config.Descending(turn=2.0), "descending.turn"),
    (lambda: config.Log(every=0), "log.every"),
    (lambda: config.Config(control=config.Control(field_margin_tail=200)), "control.field_margin_tail"),
    (lambda: config.Config(simulation=config.Simulation(substep=0.0003)), "simulation.control_dt"),
    (lambda: config.Config(simulation=config.Simulation(substep=0.005)), "simulation.substep"),
])
def test_a_python_built_config_is_checked_and_names_the_key(build, key):
    with pytest.raises(config.ConfigError, match=re.escape(key)):
        build()


def test_a_held_descending_signal_equals_the_same_signal_from_the_config():
    """set_descending(turn=0.6) at t = 0 on worm 1 of a batch: worm 1 then runs as a worm
    whose config says turn = 0.6 (the same arithmetic, so bit for bit), and worm 0, left
    alone, as the straight default."""
    wormfield.init()
    base = config.load(None, ["simulation.duration=0.5"])
    turned = config.load(None, ["simulation.duration=0.5", "descending.turn=0.6"])
    sim = wormfield.Simulation(base, batch=2)
    sim.set_descending(1, turn=0.6)
    sim.advance(50)
    ref = wormfield.Simulation(base, worms=[base, turned])
    ref.advance(50)
    x, x_ref = sim.observe().positions, ref.observe().positions
    assert np.array_equal(x, x_ref)
    assert not np.array_equal(x[0], x[1])  # the turn did something
    with pytest.raises(ValueError, match="turn"):
        sim.set_descending(0, turn=3.0)
    with pytest.raises(ValueError, match="worm"):
        sim.set_descending(2, turn=0.1)


@pytest.mark.parametrize("schedule", ["auto", "wide"])
def test_a_closed_simulations_parts_start_the_next_as_new_ones_would(schedule):
    """A simulation built on a closed one's parts runs as that one did when it was new,
    bit for bit, though the closed one ran on, pushed and patched (its gravity changed,
    a method of its body replaced, a signal set while its field ran ahead): feedback,
    noise and a turn, so that every part's state is read; under the fused and the wide
    schedules."""
    wormfield.init()
    cfg = config.load(None, ["sensors.feedback=true", "sensors.noise=0.01", "fields.noise_std=0.005",
                             "descending.turn=0.5", f'simulation.kernel_schedule="{schedule}"'])
    names = ("positions", "f_normal", "f_friction", "act_c", "act_l", "axial_strain", "work")
    first = wormfield.Simulation(cfg)
    first.advance(30)
    new = first.observe()
    assert np.abs(new.positions - first.start_positions).max() > 1e-4  # it moved
    first.body.set_gravity((0.0, 0.0, -3.0))
    dt, mu_static, mu_kinetic, *multipliers = first.body.friction_args()
    first.body.friction_args = lambda: (dt, 0.2 * mu_static, 0.2 * mu_kinetic, *multipliers)  # slippery
    first.set_descending(0, turn=-0.5)
    first.advance(5)
    parts = (first.body, first.field, first.coupling)
    first.close()
    with pytest.raises(RuntimeError, match="closed"):
        first.advance(1)
    with wormfield.Simulation(cfg) as reused:
        assert (reused.body, reused.field, reused.coupling) == parts
        reused.advance(30)
        again = reused.observe()
        for name in names:
            assert np.array_equal(getattr(again, name), getattr(new, name)), name
    assert reused.body is None  # closed: its parts spare again


def test_parts_are_handed_on_only_to_the_same_ground_and_body():
    """The key of a simulation's parts is made of what they are built from, not of the
    config that names it: the same rough ground mirrored (another ground under the same
    config, as tests/physics/test_closed_loop.py makes it), or a body of other rings,
    takes other parts."""
    import dataclasses

    from wormfield.mechanics.geometry import build
    from wormfield.simulation import _parts_key, make_terrain

    cfg = config.load(None, ['terrain.kind="rough"'])
    ground = make_terrain(cfg.terrain)
    mirrored = dataclasses.replace(ground, heights=ground.heights[:, ::-1].copy())
    shorter = build(dataclasses.replace(cfg.body, rings=cfg.body.rings - 2))
    key = _parts_key(build(cfg.body), ground, 1)
    assert key == _parts_key(build(cfg.body), make_terrain(cfg.terrain), 1)
    assert key != _parts_key(build(cfg.body), mirrored, 1)
    assert key != _parts_key(shorter, ground, 1) and key != _parts_key(build(cfg.body), ground, 2)


def test_a_signal_changed_mid_run_reruns_what_the_field_ran_ahead():
    """Open loop the field runs ahead of the body under the signals it had: a change
    between two ``advance`` calls must apply from there on. Against a schedule that
    makes the same change at the same time."""
    wormfield.init()
    sets = ["simulation.duration=0.4"]
    scheduled = config.load(None, sets + ["descending.schedule=[{t = 0.0}, {t = 0.2, w_iae = 0.7}]"])
    a = wormfield.Simulation(config.load(None, sets))
    a.advance(10)  # the field has run ahead past step 20 by now
    a.advance(10)
    a.set_descending(w_iae=0.7)
    a.advance(20)
    b = wormfield.Simulation(scheduled)
    for _ in range(4):
        b.advance(10)
    assert np.array_equal(a.observe().positions, b.observe().positions)


def test_the_readme_example_runs(tmp_path):
    """The README's Python example, as written, in a fresh process in a scratch folder."""
    readme = open(os.path.join(ROOT, "README.md")).read()
    code = re.search(r"```python\n(import wormfield\n.*?)```", readme, re.S).group(1)
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    from wormfield.logs.reader import read_run
    run = read_run(str(tmp_path / "two_worms.mcap"))
    assert abs(run.duration - 3.0) < 1e-9


def test_import_works_beside_a_users_own_modules_of_the_same_names(tmp_path):
    """A notebook's folder with its own fields.py, sensors.py, logs.py, mechanics.py and
    experiments.py (each would break an import that reached it) does not disturb wormfield."""
    for name in ("fields", "sensors", "logs", "mechanics", "experiments"):
        (tmp_path / f"{name}.py").write_text(f"raise ImportError('the user\\'s own {name}.py was imported')\n")
    code = ("import wormfield, wormfield.simulation, wormfield.cli, wormfield.experiments.bench, "
            "wormfield.logs.replay; print(wormfield.__version__)")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().endswith(wormfield.__version__)


def test_the_wheel_holds_one_top_level_package(tmp_path):
    """Built from the checkout: every module of the wheel lies under wormfield/."""
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(tmp_path), ROOT],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = [p for p in os.listdir(tmp_path) if p.endswith(".whl")]
    names = zipfile.ZipFile(tmp_path / wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"wormfield"}
    for sub in ("fields", "mechanics", "sensors", "logs", "experiments"):
        assert f"wormfield/{sub}/__init__.py" in names
    assert "wormfield/experiments/scenarios/flat.toml" in names


def test_the_source_tree_runs_uninstalled_once_its_subpackages_are_linked(tmp_path):
    """The device check's way on a machine that cannot install
    (``tools/link_subpackages.py``): a copy of the tree, its subpackages linked
    inside wormfield/, imports every ``wormfield.*`` from the copy. (This process's
    editable install would find them in the checkout instead: the paths tell which.)"""
    sys.path.insert(0, os.path.join(ROOT, "tools"))
    try:
        from link_subpackages import link_subpackages
    finally:
        sys.path.pop(0)
    shutil.copytree(os.path.join(ROOT, "wormfield"), tmp_path / "wormfield",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(os.path.join(ROOT, "pyproject.toml"), tmp_path)
    subs = ("fields", "mechanics", "sensors", "logs", "experiments")
    for sub in subs:
        os.symlink(os.path.join(ROOT, sub), tmp_path / sub)
    assert sorted(link_subpackages(str(tmp_path))) == sorted(os.path.join("wormfield", s) for s in subs)
    assert link_subpackages(str(tmp_path)) == []  # a second time: nothing to do
    code = ("import wormfield.fields, wormfield.mechanics.body, wormfield.sensors, wormfield.logs.reader, "
            "wormfield.experiments.perf, sys; print(*('FILE ' + m.__file__ for n, m in sys.modules.items() "
            "if n.startswith('wormfield')), sep='\\n')")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    files = [line[5:] for line in r.stdout.splitlines() if line.startswith("FILE ")]  # not Taichi's banner
    assert len(files) > 10 and all(f.startswith(str(tmp_path)) for f in files), files


@pytest.mark.parametrize("override, key", [("simulation.seed=-1", "simulation.seed"),
                                           ("terrain.seed=-3", "terrain.seed")])
def test_a_seed_numpy_would_refuse_is_a_config_error_naming_its_key(override, key):
    with pytest.raises(wormfield.ConfigError, match=f"{key} = -"):
        wormfield.load_config(overrides=[override])


def test_a_config_file_with_a_byte_order_mark_is_read(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf[simulation]\nduration = 2.5\n")
    assert wormfield.load_config(str(path)).simulation.duration == 2.5


def test_the_substep_follows_the_solver_unless_given():
    from wormfield.mechanics.params import SOLVER_SUBSTEP

    assert wormfield.load_config().simulation.substep == SOLVER_SUBSTEP["xpbd"]
    jacobi = wormfield.load_config(overrides=['body.solver="jacobi"'])
    assert jacobi.simulation.substep == SOLVER_SUBSTEP["jacobi"] < SOLVER_SUBSTEP["xpbd"] and not jacobi.warnings()
    shape = wormfield.load_config(overrides=['body.solver="shape"'])
    assert shape.simulation.substep == SOLVER_SUBSTEP["shape"] and not shape.warnings()
    given = wormfield.load_config(overrides=['body.solver="jacobi"', "simulation.substep=0.001"])
    assert given.simulation.substep == 0.001 and "softer than calibrated" in given.warnings()[0]


def test_the_soft_springs_passes_follow_the_solver_unless_given():
    from wormfield.mechanics.params import SOLVER_PASSES, BodyParams

    assert wormfield.load_config().body.soft_passes == SOLVER_PASSES["xpbd"] > 1
    jacobi = wormfield.load_config(overrides=['body.solver="jacobi"'])
    assert jacobi.body.soft_passes == 1 and not jacobi.warnings()
    xpbd = wormfield.load_config(overrides=['body.solver="xpbd"'])
    assert xpbd.body.soft_passes == SOLVER_PASSES["xpbd"] and not xpbd.warnings()
    # the Python API alike: a body's passes follow its solver, and a copy with another solver
    # takes that solver's unless they were given
    assert BodyParams(solver="jacobi").soft_passes == 1 and BodyParams().soft_passes == SOLVER_PASSES["xpbd"]
    assert BodyParams().replace(solver="jacobi").soft_passes == 1
    assert BodyParams(soft_passes=8).replace(solver="jacobi").soft_passes == 8
    given = wormfield.load_config(overrides=['body.solver="xpbd"', "body.soft_passes=2"])
    assert given.body.soft_passes == 2 and "creep" in given.warnings()[0]
    again = wormfield.load_config(overrides=['body.solver="jacobi"', "body.soft_passes=4"])
    assert again.body.soft_passes == 4 and not again.warnings()
    with pytest.raises(wormfield.ConfigError, match=r"body.soft_passes = 16: must be an integer in \[1, 8\] with"):
        wormfield.load_config(overrides=['body.solver="jacobi"', "body.soft_passes=16"])  # unrolled when compiled
    assert wormfield.load_config(overrides=["body.soft_passes=16"]).body.soft_passes == 16
    (w,) = wormfield.load_config(overrides=['body.solver="xpbd"', "body.fiber_passes=4"]).warnings()
    assert w.startswith("body.fiber_passes = 4 set, but body.solver = 'xpbd' sweeps the fibers")


def test_settings_the_control_mode_never_reads_are_warned_and_a_channel_narrower_than_the_body_refused():
    import wormfield

    assert not wormfield.load_config().warnings()
    neural = wormfield.load_config(overrides=['control.pattern="turn"', "control.bias=0.5"])
    (w,) = neural.warnings()
    assert "control.pattern, control.bias set, but control.mode = 'neural' reads none" in w
    sine = wormfield.load_config(overrides=['control.mode="prescribed"', "sensors.feedback=true",
                                            "descending.turn=0.4"])
    assert any("descending.turn, sensors.feedback set, but control.mode = 'prescribed'" in x for x in sine.warnings())
    assert not wormfield.load_config(overrides=['control.mode="prescribed"', 'control.pattern="turn"']).warnings()
    (w,) = wormfield.load_config(overrides=["terrain.height=0.1"]).warnings()  # the step's height on flat ground
    assert "terrain.height set, but terrain.kind = 'flat' reads none of them" in w
    (w,) = wormfield.load_config(overrides=['terrain.kind="bumps"', "terrain.at_x=2", "terrain.height=0.03"]).warnings()
    assert "terrain.at_x set, but terrain.kind = 'bumps' reads none of them (it reads height, wavelength, end_x" in w
    (w,) = wormfield.load_config(overrides=["sensors.delay=0.05", "sensors.contact_Ip=1"]).warnings()
    assert "sensors.contact_Ip, sensors.delay set, but sensors.feedback = false: nothing is injected" in w
    assert not wormfield.load_config(overrides=["sensors.feedback=true", "sensors.delay=0.05"]).warnings()
    with pytest.raises(wormfield.ConfigError, match=r"terrain.width = 0.18: the channel must be wider than the body"):
        wormfield.load_config(overrides=['terrain.kind="bend"', "terrain.width=0.18"])


def test_sections_built_in_python_are_held_to_what_toml_allows():
    """A Config checks its numerics sections by TOML's rules (types, ranges, choices),
    naming section.key: what a config file refuses, Python does too."""
    from wormfield.sensors.params import SensorParams

    with pytest.raises(wormfield.ConfigError, match="sensors.head_pitch = "):
        wormfield.Config(sensors=SensorParams(head_pitch=-1e9))
    with pytest.raises(wormfield.ConfigError, match="sensors.feedback = 'no': must be true or false"):
        wormfield.Config(sensors=SensorParams(feedback="no"))


def test_the_simulations_methods_refuse_what_they_cannot_do():
    wormfield.init()
    sim = wormfield.Simulation(wormfield.load_config(overrides=["simulation.duration=0.1"]))
    with pytest.raises(ValueError, match="count = -1"):
        sim.advance(-1)
    with pytest.raises(ValueError, match="worm = True"):
        sim.set_descending(True, turn=0.5)
    with pytest.raises(TypeError, match="must be a wormfield.Config"):
        wormfield.Simulation({"simulation": {}})


def test_a_recording_writes_over_nothing_and_into_no_missing_folder(tmp_path):
    cfg = wormfield.load_config()
    (tmp_path / "old.mcap").write_bytes(b"mine")
    with pytest.raises(FileExistsError, match="force=True"):
        wormfield.Recording(cfg, str(tmp_path / "old.mcap"))
    with pytest.raises(FileNotFoundError, match="does not exist"):
        wormfield.Recording(cfg, str(tmp_path / "missing" / "run.mcap"))
    assert (tmp_path / "old.mcap").read_bytes() == b"mine"
    wormfield.Recording(cfg, str(tmp_path / "old.mcap"), force=True)  # asked for


def test_a_simulation_before_init_says_to_call_init():
    r = subprocess.run([sys.executable, "-c", "import wormfield; wormfield.Simulation(wormfield.load_config())"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "call wormfield.init(arch, precision) first" in r.stderr


def test_simulate_gives_a_named_result_that_unpacks_as_before():
    import wormfield

    wormfield.init(arch="cpu", precision="f64")
    cfg = wormfield.load_config(overrides=["simulation.duration=0.1"])
    result = wormfield.simulate(cfg)
    assert isinstance(result, wormfield.RunResult) and result.error is None and result.wall_s > 0
    assert result.metrics.summary()["simulated_s"] == pytest.approx(0.1)
    sim, metrics, wall, error = result  # a tuple still
    assert sim is result.sim and metrics is result.metrics
    result.sim.close()


def test_a_simulations_public_names_are_the_documented_ones():
    """The narrow API: a Simulation's public attributes are the ones its docstring
    documents, no more (the rest are the class's own, with a leading underscore), and
    each is there before the first ``observe`` (``last_observation`` None)."""
    wormfield.init()
    sim = wormfield.Simulation(config.load(None, ['control.mode="prescribed"', "simulation.duration=0.1"]))
    public = {n for n in vars(sim) if not n.startswith("_")} | {
        n for n, v in vars(wormfield.Simulation).items() if not n.startswith("_") and isinstance(v, property)}
    assert public == {"cfg", "batch", "geometry", "ground", "start_positions", "grid", "body", "field", "coupling",
                      "sensors", "t", "steps", "last_observation", "substeps_per_step", "field_steps_per_step",
                      "worms"}
    doc = wormfield.Simulation.__doc__
    assert all(f"``{n}``" in doc for n in public), [n for n in public if f"``{n}``" not in doc]
    assert sim.last_observation is None and sim.substeps_per_step == 10 and sim.field_steps_per_step == 4
    sim.advance(2)
    obs = sim.observe()
    assert sim.last_observation is obs and obs.t == sim.t == 0.02 and sim.steps == 2
    n = sim.geometry.n_nodes
    assert obs.positions.shape == (1, n, 3) and obs.act_c.shape == (1, *sim.geometry.grid)
