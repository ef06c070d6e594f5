"""Hostile input, by family: what a careless or hostile user gives the command line, and
what must come back: exit 2 with one line naming the thing and what is allowed, no
traceback, nothing written. Each case runs ``wormfield.cli.main`` in this process (none
starts Taichi); a bug found by a fresh hostile sweep becomes a case here. The exit codes
met are the README's. The last family is the Python API's (``API_CASES``): what a script
gives the library, refused as an ``InputError`` naming the argument."""

import os
import re

import numpy as np
import pytest

from tests.conftest import ROOT

FILES = {
    "outdir.toml": '[log]\nout = "adir"\n',
    "outexisting.toml": '[log]\nout = "existing.mcap"\n',
    "badtype.toml": '[simulation]\nduration = "long"\n',
    "infinite.toml": "[simulation]\nduration = 1e400\n",
    "badsection.toml": "[nosuch]\nx = 1\n",
    "garbage.toml": "garbage =\n",
    "badsweep.toml": '[sweep]\nduration = 1\n[sweep.axes]\n"body.nosuch" = [1, 2]\n',
    "hugesweep.toml": '[sweep]\n[sweep.axes]\n"descending.turn" = {start = 0, stop = 1, num = 1000000}\n',
    "twicesweep.toml": '[sweep]\n[sweep.axes]\n"descending.turn" = [0.1, 0.2, 0.1]\n',
    "seedsweep.toml": '[sweep]\nseeds = [3, 3]\n[sweep.axes]\n"descending.turn" = [0.1]\n',
    "badtune.toml": '[tune]\nscenarios = ["step"]\n',
    "clashtune.toml": ('[tune]\nscenarios = ["step@0.05"]\n[tune.objective]\nspeed_bl_min = 1.0\n'
                       '[tune.params]\n"sensors.contact_Ip" = {low = 0.0, high = 2.0}\n[config]\nterrain = {height = 0.1}\n'),
}

CASES = {
    "config": [
        (["check", "badtype.toml"], "simulation.duration = 'long': must be a finite number"),
        (["check", "infinite.toml"], "simulation.duration = inf: must be a finite number"),
        (["check", "badsection.toml"], "[nosuch]: not a known section; allowed: simulation"),
        (["check", "garbage.toml"], "not valid TOML"),
        (["check", "binary.toml"], "not a text file"),
        (["check", "--set", "simulation.duration"], "must be section.key=value"),
        (["check", "--set", "simulation.duration=1", "simulation.seed=2"],
         "config file 'simulation.seed=2': not found (a setting? each takes its own --set: --set simulation.seed=2)"),
        (["check", "--set", "simulation.seed=1.5"], "simulation.seed = 1.5: must be an integer"),
        (["check", "--set", 'sensors.feedback="yes"'], "sensors.feedback = 'yes': must be true or false"),
        (["check", "--set", 'terrain.kind="lava"'], "terrain.kind = 'lava': must be one of"),
        (["check", "--set", "body.rings=3"], "body.rings = 3: must be an integer >= 8"),
        (["check", "--set", "control.field_margin_head=1000"], "control.field_margin_head = 1000 and"),
        (["check", "--set", "simulation.control_dt=0.0033"], "must be a whole number of simulation.substep"),
        (["check", "--set", "world.start_jitter_m=5"], "world.start_jitter_m = 5.0: must be >= 0 and <= 0.1"),
        (["check", "--set", 'terrain.kind="bend"', "--set", "terrain.angle_deg=0"], "a bend must turn"),
        (["check", "--set", 'terrain.kind="channel"', "--set", "terrain.width=0.2"],
         "the channel must be wider than the body"),
        (["check", "--set", "descending.schedule=[{t=0,turn=2}]"], "descending.schedule[0].turn = 2"),
        (["check", "--set", 'body.solver="gauss_seidel"', "--set", 'simulation.kernel_schedule="wide"'],
         "runs in the fused schedule only"),
        (["check", "--scenario", "lava"], "--scenario 'lava': not a scenario of the suite; allowed:"),
        (["check", "--scenario", "step"], "--scenario 'step': is a ladder; give one of its rungs: step@0.05"),
        (["check", "--controller", "feedback"], "--controller needs --scenario NAME"),
        (["check", "--scenario", "flat", "--duration", "-1"], "simulation.duration = -1.0: must be"),
        (["run", "--seed", "-5"], "simulation.seed = -5: must be >= 0"),
        (["run", "--duration", "nan"], "simulation.duration = nan: must be a finite number"),
        (["run", "--duration", "1e-9"], "simulation.duration = 1e-09: must be at least one control step"),
    ],
    "paths": [
        (["check", "adir"], "is a directory; give a TOML file"),
        (["check", "fifo.toml"], "not a regular file (a pipe or a device)"),
        (["check", "nonexist.toml"], "not found"),
        (["run", "--out", "/nonexist/dir/x.mcap"], "the directory '/nonexist/dir' does not exist"),
        (["run", "--out", "adir"], "is a directory; give the path of a file"),
        (["run", "--out", "existing.mcap"], "exists"),
        (["run", "outdir.toml"], "log.out = 'adir': is a directory; give the path of a file"),
        (["run", "outexisting.toml"], "log.out = 'existing.mcap': the file exists; give --force"),
        (["perf", "--json", "adir"], "is a directory; give the path of a file"),
        (["perf", "--history", "existing.mcap"], "not a folder; give the folder that keeps one JSON a run"),
        (["perf", "--history", "/proc/x"], "--history '/proc/x': cannot be made in '/proc'"),
        (["sweep", "adir"], "is a directory; give a TOML file"),
        (["bench", "--quick", "--out", "/proc/x"], "--out '/proc/x': cannot be made in '/proc'"),
        (["sweep", "badsweep.toml", "--out", "/proc/x"], "--out '/proc/x': cannot be made in '/proc'"),
        (["tune", "badtune.toml", "--out", "existing.mcap"], "--out 'existing.mcap': is a file; give a folder"),
        # written beside and renamed into place: a rename onto a device replaces the device
        (["replay", "badtype.toml", "--save", "/dev/null", "--force"], "'/dev/null': not a regular file (a device)"),
    ],
    "recordings": [
        (["info", "nonexist.mcap"], "no such file"),
        (["info", "badtype.toml"], "not an MCAP file"),
        (["info", "empty.mcap"], "not an MCAP file"),
        (["info", "adir"], "is a directory; give a run's .mcap file"),
        (["info", "fifo.toml"], "a FIFO (named pipe)"),
        (["replay", "badtype.toml", "--save", "out.rrd"], "not an MCAP file"),
        (["figure", "run", "nonexist.mcap"], "no such file"),
    ],
    "suite": [
        (["run", "--scenario", "nosuch"], "not a scenario of the suite"),
        (["run", "--scenario", "step"], "is a ladder; give one of its rungs: step@0.05"),
        (["run", "--controller", "feedback"], "--controller needs --scenario NAME"),
        (["bench", "--scenario", "nosuch", "--out", "b"], "not a scenario or ladder of the suite"),
        (["bench", "--seeds", "0", "--out", "b"], "--seeds: '0': must be an integer >= 1"),
        (["bench", "--duration", "0", "--out", "b"], "--duration: '0': must be a number of seconds > 0"),
        (["bench", "--report", "adir"], "results.json: no such file"),
        (["bench", "--report", "tornresults"], "not the results of a suite"),
        (["bench", "--report", "tornresults", "--out", "b"], "--out does not apply"),
        (["bench", "--trained-on", "adir", "--out", "b"], "holds no tune.toml"),
        # what a scenario or controller sets itself would override the --set without a word
        (["bench", "--set", "sensors.feedback=false", "--out", "b"],
         "--set sensors.feedback: scenario 'bend' with controller 'feedback' sets it itself"),
        (["bench", "--set", "terrain.height=0.03", "--scenario", "bumps", "--out", "b"],
         "--set terrain.height: scenario 'bumps@0.01' with controller 'open_loop' sets it itself"),
        (["tune", "clashtune.toml", "--out", "tu"], "[config] terrain.height: scenario 'step@0.05'"),
        (["sweep", "badsweep.toml", "--out", "sw"], "body.nosuch: not a known key"),
        (["tune", "badtune.toml", "--out", "tu"], "tune.scenarios: 'step' is not a scenario"),
        (["sweep", "hugesweep.toml", "--out", "sw"], "sweep: 1,000,000 runs (1000000 values x 1 seeds): more than"),
        (["sweep", "twicesweep.toml", "--out", "sw"], "sweep.axes.descending.turn: 0.1 is given twice"),
        (["sweep", "seedsweep.toml", "--out", "sw"], "sweep.seeds = [3, 3]: must be a non-empty list of distinct"),
    ],
}


@pytest.fixture
def hostile_dir(tmp_path, monkeypatch):
    for name, text in FILES.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00")
    (tmp_path / "empty.mcap").write_bytes(b"")
    (tmp_path / "existing.mcap").write_text("a user's file")
    (tmp_path / "adir").mkdir()
    (tmp_path / "tornresults").mkdir()
    (tmp_path / "tornresults" / "results.json").write_text('{"table": [')
    os.mkfifo(tmp_path / "fifo.toml")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("family, argv, needle", [(f, a, n) for f, cases in CASES.items() for a, n in cases],
                         ids=[f"{f}:{' '.join(a)}" for f, cases in CASES.items() for a, _ in cases])
def test_hostile_input_is_exit_2_naming_it_and_writes_nothing(hostile_dir, capsys, family, argv, needle):
    from wormfield import cli

    before = sorted(os.listdir(hostile_dir))
    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse's own refusal of an option's value
        code = e.code
    err = capsys.readouterr().err
    assert code == 2 and needle in err and "Traceback" not in err, err
    assert sorted(os.listdir(hostile_dir)) == before  # nothing written, nothing replaced
    assert (hostile_dir / "existing.mcap").read_text() == "a user's file"


def test_the_readmes_exit_codes_are_the_command_lines():
    """The README's exit-code paragraph names exactly the codes ``cli.main`` documents
    (and the hostile cases above expect one of them)."""
    from wormfield import cli

    with open(os.path.join(ROOT, "README.md")) as fh:
        readme = fh.read()
    paragraph = readme[readme.index("Exit codes:"):].split("\n\n")[0]
    in_readme = {int(c) for c in re.findall(r"(?<![\w.])(\d{1,3})(?= (?:done|the simulation|bad input|an "
                                            r"internal|/ 143|/ 129|stopped))", paragraph)}
    in_main = {int(c) for c in re.findall(r"\b(\d{1,3})\b", cli.main.__doc__)}
    assert in_readme == in_main == {0, 1, 2, 3, 129, 130, 143}


# The Python API's family: what a script gives the library, and what must come back: an
# ``InputError`` (``ConfigError`` for a config's key) whose message names the argument or
# ``section.key`` as a config file would, raised before anything is run or written. Each
# case is (what it does, a function of the shared simulation and a folder, the needle).
API_CASES = [
    ("FieldParams(n_axial=0)", lambda sim, d: _section("fields", n_axial=0), "fields.n_axial = 0"),
    ("BodyParams(strands=True)", lambda sim, d: _section("body", strands=True), "body.strands = True"),
    ("ContactParams(mu_kinetic > mu_static)", lambda sim, d: _section("contact", mu_static=0.5, mu_kinetic=0.9),
     "contact.mu_kinetic = 0.9: must be <= mu_static"),
    ("SensorParams(around='x')", lambda sim, d: _section("sensors", around="x"), "sensors.around = 'x'"),
    ("SensorParams(feedback='no') in a Config", lambda sim, d: _config(sensors=("feedback", "no")),
     "sensors.feedback = 'no': must be true or false"),
    ("load_config(overrides='...')", lambda sim, d: _load(overrides="simulation.duration=1"),
     "must be a list of 'section.key=value' strings"),
    ("load_config(overrides=[1])", lambda sim, d: _load(overrides=[1]), "overrides[0] = 1"),
    ("load_config(a folder)", lambda sim, d: _load(str(d)), "is a directory; give a TOML file"),
    ("Simulation(batch=0)", lambda sim, d: _simulation(batch=0), "batch = 0: must be an integer >= 1"),
    ("Simulation(batch=2.0)", lambda sim, d: _simulation(batch=2.0), "batch = 2.0: must be an integer >= 1"),
    ("Simulation(worms=[])", lambda sim, d: _simulation(worms=[]), "worms = []: must hold at least one config"),
    ("advance(-1)", lambda sim, d: sim.advance(-1), "count = -1"),
    ("advance(1.5)", lambda sim, d: sim.advance(1.5), "count = 1.5"),
    ("set_descending(worm=True)", lambda sim, d: sim.set_descending(True, turn=0.5), "worm = True"),
    ("set_descending(worm=5)", lambda sim, d: sim.set_descending(5, turn=0.5), "worm = 5"),
    ("set_descending(turn=nan)", lambda sim, d: sim.set_descending(0, turn=float("nan")), "turn = nan"),
    ("set_descending(0) with no signal", lambda sim, d: sim.set_descending(0), "set_descending: no signal given"),
    ("set_descending(nosuch=1)", lambda sim, d: sim.set_descending(0, nosuch=1.0), "'nosuch' is not a descending"),
    ("terrain.heightfield(NaN heights)", lambda sim, d: _terrain().heightfield(np.full((4, 4), np.nan)),
     "heightfield heights: 16 of 16 are not finite"),
    ("terrain.slope(81)", lambda sim, d: _terrain().slope(81.0), "slope angle_deg = 81.0: must be a number in [-80, 80]"),
    ("terrain.step(height=nan)", lambda sim, d: _terrain().step(height=float("nan")), "step heights:"),
    ("terrain.heightfield(spacing='a')", lambda sim, d: _terrain().heightfield(np.zeros((4, 4)), spacing="a"),
     "spacing = 'a': must be a number > 0"),
    ("logged_maps(None)", lambda sim, d: sim.logged_maps(None), "obs = NoneType: must be an Observation"),
    ("logged_maps(worm=5)", lambda sim, d: sim.logged_maps(sim.observe(), 5), "worm = 5: must be an integer in [0, 0]"),
    ("problems(a flat array)", lambda sim, d: sim.problems(np.zeros(3)), "x has shape (3,): must be (batch,"),
    ("Simulation(a start across a wall)",
     lambda sim, d: wormfield_simulation(['terrain.kind="bend"', "world.start_jitter_deg=30"], batch=4),
     "lays the body across the bend's wall or edge"),
    ("Simulation(a step under the body)", lambda sim, d: wormfield_simulation(['terrain.kind="step"', "terrain.at_x=0.5"]),
     "the start of seed 0 (tail at (0.000, 0.000) m, heading 0.0 deg;"),
    ("Simulation(batch=2, worms=[3 configs])", lambda sim, d: _simulation(batch=2, worms=[sim.cfg] * 3),
     "batch = 2 with worms of 3 configs"),
    ("Metrics(sim, worm=3) of one worm", lambda sim, d: _api("Metrics")(sim, worm=3), "worm = 3: must be an integer"),
    ("simulate_batch([])", lambda sim, d: _api("simulate_batch")([]), "cfgs = []: must hold at least one config"),
    ("simulate(a step's config, sim=a flat run's)",
     lambda sim, d: _api("simulate")(_load(overrides=['terrain.kind="step"', "simulation.duration=0.1"]), sim=sim),
     "sim: was built from other configs than these"),
    ("simulate(another seed, sim=...)",
     lambda sim, d: _api("simulate")(_load(overrides=["simulation.seed=7", "simulation.duration=0.1"]), sim=sim),
     "sim: was built from other configs than these"),
    ("Recording(worm=-1)", lambda sim, d: _recording(d, worm=-1), "worm = -1: must be an integer >= 0"),
    ("Recording(worm=3) of one worm", lambda sim, d: _recording(d, worm=3).record(sim, None, sim.observe()),
     "worm = 3: the simulation has 1 worm(s)"),
]


def wormfield_simulation(overrides, **kw):
    import wormfield

    cfg = wormfield.load_config(overrides=overrides)
    worms = [wormfield.load_config(overrides=overrides + [f"simulation.seed={b}"]) for b in range(kw.pop("batch", 1))]
    return wormfield.Simulation(cfg, worms=worms)


def _api(name):
    import wormfield

    return getattr(wormfield, name)


def _terrain():
    from wormfield.mechanics import terrain

    return terrain


def _section(name, **kw):
    from wormfield.config import Config

    return type(getattr(Config(), name))(**kw)


def _config(sensors):
    import dataclasses

    import wormfield

    return wormfield.Config(sensors=dataclasses.replace(wormfield.Config().sensors, **{sensors[0]: sensors[1]}))


def _load(path=None, overrides=()):
    import wormfield

    return wormfield.load_config(path, overrides)


def _simulation(**kw):
    import wormfield

    return wormfield.Simulation(wormfield.load_config(), **kw)


def _recording(folder, worm):
    import wormfield

    return wormfield.Recording(wormfield.load_config(), str(folder / "run.mcap"), worm=worm)


@pytest.fixture(scope="module")
def api_sim():
    import wormfield

    wormfield.init()
    return wormfield.Simulation(wormfield.load_config(overrides=["simulation.duration=0.1"]))


@pytest.mark.parametrize("what, call, needle", API_CASES, ids=[c[0] for c in API_CASES])
def test_hostile_python_api_calls_are_input_errors_naming_the_argument(api_sim, tmp_path, what, call, needle):
    from wormfield.errors import InputError

    with pytest.raises(InputError) as e:
        call(api_sim, tmp_path)
    assert needle in str(e.value), str(e.value)
    assert list(tmp_path.iterdir()) == []  # nothing written


# Not a value out of range but a thing of the wrong kind: a TypeError, as Python's own
# functions raise, naming the argument and what it must be
API_TYPE_CASES = [
    ("Simulation(worms=[cfg, 'x'])", lambda sim, d: _simulation(worms=[_load(), "x"]),
     "worms[1] = str: must be a wormfield.Config"),
    ("Recording('x', ...)", lambda sim, d: _api("Recording")("x", str(d / "run.mcap")), "cfg = str: must be"),
    ("simulate(cfg, record=5)", lambda sim, d: _api("simulate")(sim.cfg, record=5), "record = int: must be a callable"),
    ("simulate(cfg, stop=5)", lambda sim, d: _api("simulate")(sim.cfg, stop=5), "stop = int: must be a callable"),
    ("simulate(cfg, progress=5)", lambda sim, d: _api("simulate")(sim.cfg, progress=5), "progress = int: must be"),
    ("Metrics.add(None)", lambda sim, d: _api("Metrics")(sim).add(None), "obs = NoneType: must be an Observation"),
]


@pytest.mark.parametrize("what, call, needle", API_TYPE_CASES, ids=[c[0] for c in API_TYPE_CASES])
def test_python_api_calls_of_the_wrong_kind_are_type_errors_naming_the_argument(api_sim, tmp_path, what, call,
                                                                                needle):
    with pytest.raises(TypeError) as e:
        call(api_sim, tmp_path)
    assert needle in str(e.value), str(e.value)
    assert list(tmp_path.iterdir()) == []


def test_a_png_that_cannot_be_written_says_so():
    """Matplotlib's own savefig to /dev/full (every write fails: a full disk) returns
    without an error; write_png raises one naming the file."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    import errno

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wormfield.experiments.png import write_png

    fig = plt.figure()
    with pytest.raises(OSError) as e:
        write_png(fig, "/dev/full", dpi=50)
    plt.close(fig)
    assert e.value.errno == errno.ENOSPC and e.value.filename == "/dev/full"


def test_a_refused_write_is_exit_2_naming_the_file(monkeypatch, capsys):
    """A full disk (or a read-only file system) under any command's output is the user's
    to fix: exit 2 with the file and the reason, no traceback."""
    import errno

    from wormfield import cli

    def full(args):
        raise OSError(errno.ENOSPC, "No space left on device", "out.png")

    monkeypatch.setattr(cli, "cmd_check", full)
    code = cli.main(["check"])
    err = capsys.readouterr().err
    assert code == 2 and "writing out.png: No space left on device" in err and "Traceback" not in err


def test_a_run_where_its_default_folder_cannot_be_made_is_exit_2(monkeypatch, capsys):
    """``wormfield run`` without --out writes runs/<time>.mcap under the current folder;
    where that folder cannot be made (played by /proc, where nothing can be, even by
    root) the run is refused before it starts, naming the folder and the fix."""
    if not os.path.isdir("/proc/self"):
        pytest.skip("no /proc here")
    from wormfield import cli

    monkeypatch.chdir("/proc")
    code = cli.main(["run", "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 2 and "the default output folder '/proc/runs' cannot be made here" in err and "--out" in err


def test_a_weightless_worm_runs_to_its_summary():
    """world.gravity = 0, the end of its range, runs to the end (a cost of transport
    divided by a weight of 0 was a traceback after the run): the cost is NaN. (The
    steepest slope, the other end that failed, is among the range ends below: it failed
    in the terrain's builder.)"""
    import math

    import wormfield

    wormfield.init()
    cfg = wormfield.load_config(overrides=["world.gravity=0", "simulation.duration=0.2"])
    result = wormfield.simulate(cfg)
    summary = result.metrics.summary()
    assert result.error is None and summary["simulated_s"] == pytest.approx(0.2)
    # work / (weight x distance): the body moves (under a millimetre in the air), so the NaN is the weight's
    assert summary["distance_m"] > 0.0 and math.isnan(summary["cost_of_transport"])
    result.sim.close()


def _at_the_ends():
    """tools/range_ends.py's cases: every numeric key at each closed end of its range."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("range_ends", os.path.join(ROOT, "tools", "range_ends.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.cases()


@pytest.mark.parametrize("overrides", _at_the_ends(), ids=lambda o: o[0])
def test_each_key_at_the_ends_of_its_range_builds_its_world_or_is_refused_by_name(overrides):
    """A value a config allows builds the body, the ground and the start (no Taichi:
    geometry, terrain and placement are NumPy), or is refused as an InputError naming
    why (a combination the ranges alone cannot rule out); never another exception
    (``python tools/range_ends.py`` runs each case too)."""
    from wormfield import config
    from wormfield.errors import InputError
    from wormfield.mechanics.geometry import build
    from wormfield.simulation import make_terrain, start_positions

    try:
        cfg = config.load(None, overrides)
        start_positions(build(cfg.body), make_terrain(cfg.terrain), cfg.world, [0])
    except InputError:
        pass
