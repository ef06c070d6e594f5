"""wormfield tune: a search's trials scored as single runs score, the starting point
first, resumed after a stop, a changed search refused, bad files rejected before any
run."""

import json
import re

import pytest

from tests.cli.test_cli import wormfield
from tests.cli.test_sweep import rows_of
from wormfield.config import ConfigError, load
from wormfield.experiments import tune

TUNE = """
[tune]
scenarios = ["flat"]
controller = "feedback"
seeds = [0]
duration = 0.3
trials = 3
parallel = 2
sampler = "random"
[tune.objective]
speed_bl_min = 1.0
[tune.params]
"sensors.contact_Ip" = {low = 0.0, high = 2.0}
"""


@pytest.mark.slow
def test_a_search_scores_its_trials_as_single_runs_and_starts_from_the_config(tmp_path):
    f = tmp_path / "t.toml"
    f.write_text(TUNE)
    out = tmp_path / "out"
    r = wormfield("tune", str(f), "--out", str(out))
    assert r.returncode == 0, r.stderr
    rows = rows_of(out / "trials.csv")
    assert [x["state"] for x in rows] == ["complete"] * 3
    # the first trial is the config's own value (the hand-found gain), flagged
    assert rows[0]["start"] == "True" and float(rows[0]["sensors.contact_Ip"]) == load(
        None, ["sensors.feedback=true"]).sensors.contact_Ip
    # the score is the flat run's speed, as `wormfield run` gives it for that trial's
    # config: an independent path (one run, its own process) to the same number
    best = max(rows, key=lambda x: float(x["score"]))
    from wormfield.experiments.bench import NOISE, seed_sets

    sets = [x for item in seed_sets(0) + [NOISE, "simulation.seed=0", 'simulation.precision="f32"']
            for x in ("--set", item)]  # the trial's seed: its start, ground and noise
    one = wormfield("run", str(out / "best.toml"), "--json", "--duration", "0.3", *sets)
    assert one.returncode == 0, one.stderr
    s = json.loads(one.stdout)
    assert float(best["flat:speed_bl_min"]) == pytest.approx(s["forward_m"] / 0.7 / 0.3 * 60, rel=1e-9)
    assert float(best["score"]) == float(best["flat:speed_bl_min"])  # one scenario, weight 1
    cfg = load(str(out / "best.toml"))
    assert cfg.sensors.contact_Ip == pytest.approx(float(best["sensors.contact_Ip"]), rel=1e-12)
    assert cfg.sensors.feedback  # the controller's own settings are in the best config
    # a larger budget goes on from the journal, drawing new values
    more = wormfield("tune", str(f), "--out", str(out), "--trials", "4")
    assert more.returncode == 0, more.stderr and "3 of 4 trials done" in more.stdout
    rows = rows_of(out / "trials.csv")
    assert len(rows) == 4 and rows[3]["sensors.contact_Ip"] not in {x["sensors.contact_Ip"] for x in rows[:3]}


@pytest.mark.slow
def test_a_trial_a_stop_interrupted_or_whose_worker_failed_is_run_again(tmp_path):
    """A journal with a trial still running (the process was stopped in it) and one whose
    worker failed (killed): the rerun marks both, runs their values again as new trials,
    and counts only those toward the budget of 2."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    f = tmp_path / "t.toml"
    f.write_text(TUNE.replace("trials = 3", "trials = 2"))
    out = tmp_path / "out"
    out.mkdir()
    (out / "tune.toml").write_text(f.read_text())
    study = optuna.create_study(study_name="tune", direction="maximize",
                                storage=JournalStorage(JournalFileBackend(str(out / "study.journal"))))
    space = {"sensors.contact_Ip": optuna.distributions.FloatDistribution(0.0, 2.0)}
    running, killed = study.ask(space), study.ask(space)
    killed.set_user_attr("error", "worker failed: killed by signal 9")
    study.tell(killed, state=optuna.trial.TrialState.FAIL)
    r = wormfield("tune", str(f), "--out", str(out))
    assert r.returncode == 0, r.stderr
    rows = rows_of(out / "trials.csv")
    assert [x["state"] for x in rows] == ["fail", "fail", "complete", "complete"]
    assert rows[0]["error"] == "interrupted by a stop; run again as trial 2"
    assert rows[1]["error"] == "worker failed: killed by signal 9; run again as trial 3"
    assert float(rows[2]["sensors.contact_Ip"]) == running.params["sensors.contact_Ip"]
    assert float(rows[3]["sensors.contact_Ip"]) == killed.params["sensors.contact_Ip"]


def test_a_journal_torn_by_a_stop_is_cut_and_its_last_trial_runs_again(tmp_path):
    """The journal's last line torn (a kill while Optuna appended the second trial's
    result): the resume cuts it, saying so; that trial is again an interrupted one, run
    again; and what is appended next reads back (Optuna alone glues it onto the torn line,
    and the journal no longer opens)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    f = tmp_path / "t.toml"
    f.write_text(TUNE)
    out = tmp_path / "out"
    out.mkdir()
    (out / "tune.toml").write_text(TUNE)
    journal = out / "study.journal"
    study = optuna.create_study(study_name="tune", direction="maximize",
                                storage=JournalStorage(JournalFileBackend(str(journal))))
    space = {"sensors.contact_Ip": optuna.distributions.FloatDistribution(0.0, 2.0)}
    for value in (1.0, 2.0):
        study.tell(study.ask(space), value)
    journal.write_bytes(journal.read_bytes()[:-20])
    said = []
    spec = tune.read_tune(str(f))
    study = tune._open_study(spec, str(out), force=False, progress=said.append)
    assert len(said) == 1 and "study.journal: its last line was cut short" in said[0]
    states = [t.state for t in study.trials]
    assert states[:2] == [optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL]
    assert study.trials[2].user_attrs["rerun_of"] == 1  # the torn trial's values, queued again
    study.tell(study.ask(space), 3.0)
    again = tune._open_study(spec, str(out), force=False, progress=said.append)
    assert len(said) == 1 and [t.value for t in again.trials][:1] == [1.0]


def test_a_changed_search_is_refused_and_force_starts_it_again(tmp_path):
    f = tmp_path / "t.toml"
    f.write_text(TUNE)
    out = tmp_path / "out"
    out.mkdir()
    (out / "tune.toml").write_text(TUNE.replace("high = 2.0", "high = 3.0"))
    (out / "study.journal").write_text("")
    spec = tune.read_tune(str(f))
    with pytest.raises(ConfigError, match=re.escape("tune.params.sensors.contact_Ip.high: 3.0 -> 2.0")):
        tune.run_tune(spec, str(out))
    # a budget change is not a changed search
    assert tune._changes(TUNE, TUNE.replace("trials = 3", "trials = 9")) == []


@pytest.mark.parametrize("text,needle", [
    ("[tune]\nseeds = [0]\n", "tune.scenarios: missing"),
    ('[tune]\nscenarios = ["flat"]\ntrails = 3\n', "tune.trails: not a known key"),
    ('[tune]\nscenarios = ["flatt"]\n', "tune.scenarios: 'flatt' is not a scenario"),
    ('[tune]\nscenarios = ["flat"]\ncontroller = "pid"\n', "tune.controller = 'pid': must be one of"),
    ('[tune]\nscenarios = ["flat"]\n', "tune.objective: missing"),
    ('[tune]\nscenarios = ["flat"]\n[tune.objective]\nslip = 1.0\n', "tune.objective.slip: not a metric"),
    ('[tune]\nscenarios = ["flat"]\n[tune.objective]\nsuccess = "1"\n', "tune.objective.success = '1': must be a number"),
    ('[tune]\nscenarios = ["flat"]\n[tune.objective]\nsuccess = 1\n', "tune.params: missing"),
    ('[tune]\nscenarios = ["flat"]\n[tune.objective]\nsuccess = 1\n[tune.params]\n"sensors.contact_Ip" = {low = 2, high = 1}\n',
     "tune.params.sensors.contact_Ip: low = 2, high = 1: must be numbers with low < high"),
    ('[tune]\nscenarios = ["flat"]\n[tune.objective]\nsuccess = 1\n[tune.params]\n"sensors.contact_Ipp" = {low = 0, high = 1}\n',
     "sensors.contact_Ipp"),
    ('[tune]\nscenarios = ["flat"]\n[tune.objective]\nsuccess = 1\n[tune.params]\n"sensors.contact_Ip" = {low = 0, high = 1, log = true}\n',
     "log = True: must be true or false, and true only for low > 0"),
    ('[tune]\nscenarios = ["flat"]\nparallel = 0\n', "tune.parallel = 0: must be an integer >= 1"),
    ('[sweep]\n', "[sweep]: not a known table of a tune file"),
])
def test_bad_tune_files_are_errors_before_any_run(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(needle)):
        tune.read_tune(str(f))
    r = wormfield("tune", str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and needle in r.stderr and not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", tune.SAMPLERS)
def test_each_sampler_finds_the_top_of_a_known_bowl(name):
    """The samplers as the tuner builds them, on -(x - 0.3)^2 - (y + 0.5)^2 over
    [-1, 1]^2 (no simulation): after 60 trials the best lies within 0.15 of (0.3, -0.5)
    in both (a random search of 60 points leaves about 0.1; TPE and CMA-ES closer)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=tune._sampler(dict(sampler=name, sampler_seed=0)), direction="maximize")
    study.optimize(lambda t: -(t.suggest_float("x", -1, 1) - 0.3) ** 2 - (t.suggest_float("y", -1, 1) + 0.5) ** 2,
                   n_trials=60)
    assert abs(study.best_params["x"] - 0.3) < 0.15 and abs(study.best_params["y"] + 0.5) < 0.15
