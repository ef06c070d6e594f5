"""wormfield sweep, local backend: same metrics as single runs, failures in their row,
resume without rerunning, bad files rejected before any run."""

import csv
import re

import pytest

from wormfield.experiments import sweep
from wormfield.config import ConfigError
from tests.cli.test_cli import summary_of, wormfield

SWEEP = """
[sweep]
duration = 0.5
seeds = [0]
metrics = ["speed_bl_min", "heading_change_deg", "stable"]
[sweep.axes]
"descending.w_iae" = [1.25, 1.35]
"body.jacobi_omega" = [0.25, 1.9]
[config]
body = {solver = "jacobi"}  # whose passes a relaxation of 1.9 blows up
"""


def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_sweep_runs_the_grid_reports_failures_and_resumes(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(SWEEP)
    out = tmp_path / "out"
    r = wormfield("sweep", str(f), "--out", str(out))
    assert r.returncode == 0, r.stderr
    rows = rows_of(out / "results.csv")
    assert len(rows) == 4
    bad = [x for x in rows if x["body.jacobi_omega"] == "1.9"]
    assert all(x["error"] and x["stable"] == "False" for x in bad)  # unstable runs, in their rows
    good = [x for x in rows if x["body.jacobi_omega"] == "0.25"]
    assert all(not x["error"] for x in good)
    # the same as wormfield run with that config
    one = wormfield("run", "--quiet", "--duration", "0.5", "--set", "descending.w_iae=1.35", "--set", 'body.solver="jacobi"',
                    "--set", 'simulation.precision="f32"', "--out", str(tmp_path / "one.mcap"))
    s = summary_of(one.stdout)
    row = next(x for x in good if x["descending.w_iae"] == "1.35")
    assert float(row["heading_change_deg"]) == pytest.approx(s["heading_change_deg"], abs=1e-9)
    # resume: nothing left to do
    again = wormfield("sweep", str(f), "--out", str(out))
    assert "4 already done, 0 to run" in again.stdout
    assert len(rows_of(out / "results.csv")) == 4


AXIS = '[sweep.axes]\n"descending.w_iae" = [1.0]\n'


@pytest.mark.slow
@pytest.mark.parametrize("text,needle", [
    ("[sweep]\nseeds = [0]\n", "sweep.axes: no axis"),
    ('[sweep.axes]\n"descending.w_iae" = []\n', "empty axis"),
    ('[sweep]\nrepeats = 2\n[sweep.axes]\n"descending.w_iae" = [1.0]\n', "sweep.repeats: not a known key"),
    ('[sweep.axes]\n"descending.w_iea" = [1.0]\n', "descending.w_iea: not a known key"),
    # each key of the sweep table checked for its type
    ('[sweep]\naxes = 3\n', "sweep.axes = 3: must be a table"),
    ('[sweep]\nkeep_mcap = "no"\n' + AXIS, "sweep.keep_mcap = 'no': must be true or false"),
    ('[sweep]\nmetrics = "slip"\n' + AXIS, "sweep.metrics = 'slip': must be a non-empty list"),
    ('[sweep]\nseeds = [1.5]\n' + AXIS, "sweep.seeds = [1.5]: must be a non-empty list of distinct integers"),
    ('[sweep]\nduration = "5"\n' + AXIS, "sweep.duration = '5': must be a number of seconds > 0"),
    ('[sweep]\nbase = 3\n' + AXIS, "sweep.base = 3: must be the path of a config file"),
    ('[sweep.axes]\n"descending.w_iae" = {start = "a", stop = 1, num = 2}\n', "start = 'a': must be a number"),
    ('[sweep.axes]\n"descending.w_iae" = [[1.0]]\n', "[1.0] is not a value"),
    ('config = 3\n' + AXIS, "[config]: must hold config sections as tables"),
])
def test_bad_sweep_files_are_errors_before_any_run(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(needle)):
        sweep.read_sweep(str(f))
    r = wormfield("sweep", str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and needle in r.stderr and not (tmp_path / "o").exists()


SWEEP_2x2x2 = """
[sweep]
duration = 0.5
seeds = [0, 1]
metrics = ["speed_bl_min", "forward_m", "heading_change_deg", "slip", "stable"]
[sweep.axes]
"descending.w_iae" = [1.25, 1.35]
"body.jacobi_omega" = [0.25, 1.9]
[config]
fields = {noise_std = 0.005}
body = {solver = "jacobi"}  # whose passes a relaxation of 1.9 blows up
"""


def test_ray_backend_gives_the_local_metrics(tmp_path):
    """2 x 2 values x 2 seeds through local processes and through Ray tasks on a local
    Ray instance: the same rows (the unstable runs included), metric for metric."""
    ray = pytest.importorskip("ray")
    f = tmp_path / "s.toml"
    f.write_text(SWEEP_2x2x2)
    r = wormfield("sweep", str(f), "--out", str(tmp_path / "local"))
    assert r.returncode == 0, r.stderr
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        sweep.run_sweep(sweep.read_sweep(str(f)), str(tmp_path / "ray"), backend="ray", progress=lambda m: None)
    finally:
        ray.shutdown()
    local = {x["key"]: x for x in rows_of(tmp_path / "local" / "results.csv")}
    remote = {x["key"]: x for x in rows_of(tmp_path / "ray" / "results.csv")}
    assert len(local) == 8 and set(local) == set(remote)
    metrics = ["speed_bl_min", "forward_m", "heading_change_deg", "slip", "stable", "error"]
    for key, row in local.items():
        assert [row[m] for m in metrics] == [remote[key][m] for m in metrics]  # same digits
    assert sum(x["stable"] == "False" for x in local.values()) == 4  # jacobi_omega 1.9 blows up
    seeds = {x["seed"]: x["forward_m"] for x in local.values() if x["stable"] == "True" and x["descending.w_iae"] == "1.25"}
    assert seeds["0"] != seeds["1"]  # the seeds matter (field noise)


def test_the_base_config_of_a_sweep_file_is_used(tmp_path):
    (tmp_path / "base.toml").write_text('[descending]\nw_ipe = 0.6\n[simulation]\nprecision = "f32"\n')
    f = tmp_path / "s.toml"
    f.write_text('[sweep]\nbase = "base.toml"\nduration = 0.5\n[sweep.axes]\n"descending.w_iae" = [1.35]\n')
    assert wormfield("sweep", str(f), "--out", str(tmp_path / "out")).returncode == 0
    (row,) = rows_of(tmp_path / "out" / "results.csv")
    one = wormfield("run", str(tmp_path / "base.toml"), "--quiet", "--duration", "0.5", "--set",
                    "descending.w_iae=1.35", "--out", str(tmp_path / "one.mcap"))
    s = summary_of(one.stdout)
    assert float(row["heading_change_deg"]) == pytest.approx(s["heading_change_deg"], abs=1e-9)
    default = wormfield("run", "--quiet", "--duration", "0.5", "--set", "descending.w_iae=1.35", "--set",
                        'simulation.precision="f32"', "--out", str(tmp_path / "two.mcap"))
    assert summary_of(default.stdout)["heading_change_deg"] != s["heading_change_deg"]  # the base mattered


def test_the_committed_sweep_files_are_valid_and_their_results_match_their_grids():
    """studies/sensors/sweeps/*.toml (the slope and turning studies): each parses with
    every combination's config valid, and the results.csv its header comment names
    holds one row per run of its grid."""
    import glob
    import os
    import re

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    files = sorted(glob.glob(os.path.join(root, "studies", "sensors", "sweeps", "*.toml")))
    assert len(files) >= 6
    for path in files:
        spec = sweep.read_sweep(path)
        out = re.search(r"--out (\S+)", open(path).read()).group(1)
        rows = rows_of(os.path.join(root, out, "results.csv"))
        assert len(rows) == len(spec["runs"]), path
        assert all(r["error"] == "" for r in rows), path
