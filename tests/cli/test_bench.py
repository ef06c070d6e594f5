"""The benchmark suite end to end on one scenario, short runs."""

import json
import math

import pytest

from wormfield.experiments import bench, workers
from wormfield.simulation import make_terrain


def test_scenarios_load_and_bad_suite_is_named():
    assert {"flat", "bumps", "step", "turn_left_09"} <= set(bench.load_scenarios("all"))
    assert all(s["scenario"]["suite"] == "turning" for s in bench.load_scenarios("turning").values())
    with pytest.raises(ValueError, match="suite = 'swimming'"):
        bench.load_scenarios("swimming")


@pytest.mark.slow
@pytest.mark.parametrize("line, message", [("seeds = 0", "scenario.seeds = 0: must be a whole number of at least 1"),
                                           ("seeds = 2.5", "scenario.seeds = 2.5: must be a whole number"),
                                           ("seed = 3", "scenario.seed is not a known key; allowed: suite, "),
                                           ("goal_within_s = 0", "scenario.goal_within_s = 0: must be a number of seconds")])
def test_a_bad_scenario_key_or_seed_count_is_named(tmp_path, monkeypatch, line, message):
    (tmp_path / "odd.toml").write_text(f'[scenario]\nsuite = "terrain"\n{line}\n')
    monkeypatch.setattr(bench, "scenario_dir", lambda: str(tmp_path))
    with pytest.raises(ValueError, match=message):
        bench.load_scenarios("all")


def test_a_goal_with_a_time_limit_counts_a_late_arrival_as_reached_but_not_succeeded():
    from wormfield.metrics import succeeded

    goal = bench.goal_of({"scenario": {"goal_xy": [2.2, 1.4], "goal_within_s": 60}})
    assert goal == {"xy": [2.2, 1.4], "radius": 0.2, "within_s": 60.0}
    assert succeeded(True, False, False, 59.9, goal["within_s"])
    assert not succeeded(True, False, False, 60.1, goal["within_s"]) and succeeded(True, False, False, 60.1)
    assert not succeeded(True, False, False, math.nan) and not succeeded(True, True, False, 10.0)
    bend = bench.load_scenarios("terrain")["bend"]["scenario"]
    assert bend["goal_within_s"] < bend["duration"]  # a late exit is still timed


def test_bench_runs_three_controllers_and_writes_its_results(tmp_path):
    jobs = [j for j in bench.plan("terrain", quick=True, out=str(tmp_path), seeds=1, duration=1.0)
            if j["scenario"] == "flat"]
    assert [j["controller"] for j in jobs] == ["open_loop", "feedback", "sine"]
    results = workers.execute(jobs, workers=2, progress=lambda m: None)
    assert all(r["stable"] for r in results), [r["error"] for r in results]
    written = bench.write(results, str(tmp_path), "test")
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["runs"]) == 3 and (tmp_path / "results.csv").exists()
    assert (tmp_path / "trajectories.png").stat().st_size > 0 and (tmp_path / "speed.png").exists()
    assert "| flat | sine |" in written["table"]
    sine = next(r for r in results if r["controller"] == "sine")
    assert sine["speed_bl_min"] > 0 and not math.isnan(sine["slip"])
    for r in results:  # every run left its recording
        assert (tmp_path / "runs" / f"flat__{r['controller']}__s0.mcap").stat().st_size > 0


def test_bench_sets_change_every_run_before_the_scenario_and_a_bad_one_is_named(tmp_path):
    sets = ["control.readout_blur=8", "terrain.height=0.07"]
    jobs = bench.plan("terrain", quick=True, out=str(tmp_path), seeds=1, duration=1.0, sets=sets)
    assert {j["scenario"] for j in jobs} == {"flat", "bumps"}
    assert all(j["overrides"][1:3] == sets for j in jobs)  # after the seed's own
    cfgs = {(j["scenario"], j["controller"]): workers.job_config(j) for j in jobs}
    assert all(c.control.readout_blur == 8 for c in cfgs.values())
    assert cfgs["flat", "open_loop"].terrain.height == 0.07  # the variant's, where the scenario is silent
    assert cfgs["bumps", "open_loop"].terrain.height == 0.02  # the scenario's own wins
    assert cfgs["flat", "sine"].control.mode == "prescribed"  # and the controller's
    with pytest.raises(ValueError, match="control.readout_blurr: not a known key"):
        bench.plan("terrain", quick=True, out=str(tmp_path), seeds=1, duration=1.0, sets=["control.readout_blurr=8"])


def test_a_seed_draws_the_rough_ground_and_a_scenario_sets_its_seeds(tmp_path):
    jobs = bench.plan("terrain", quick=False, out=str(tmp_path), seeds=None, duration=1.0)
    rough = [j for j in jobs if j["scenario"] == "rough_2cm" and j["controller"] == "sine"]
    assert len(rough) == bench.load_scenarios("terrain")["rough_2cm"]["scenario"]["seeds"] > bench.SEEDS
    flat = [j for j in jobs if j["scenario"] == "flat" and j["controller"] == "sine"]
    assert len(flat) == bench.SEEDS
    grounds = [workers.job_config(j).terrain for j in rough[:2]]
    assert [g.seed for g in grounds] == [0, 1]
    a, b = (make_terrain(g).heights for g in grounds)
    assert a.shape == b.shape and abs(a - b).max() > 0.01  # other ground, not other noise only
    assert len(workers.units(flat, batch=8)) == 1  # the seed's terrain.seed does not split flat ground
    assert len(workers.units(rough, batch=8)) == len(rough)  # other ground: a simulation each
    fixed = bench.plan("terrain", quick=False, out=str(tmp_path), seeds=2, duration=1.0, sets=["terrain.seed=5"])
    assert {workers.job_config(j).terrain.seed for j in fixed} == {5}  # --set holds the ground
    with pytest.raises(ValueError, match="seeds = 0: must be at least 1"):
        bench.plan("terrain", quick=False, out=str(tmp_path), seeds=0, duration=1.0)


def test_a_crashing_run_becomes_a_failed_row(tmp_path):
    job = bench.plan("terrain", quick=True, out=str(tmp_path), seeds=1, duration=1.0)[0]
    job["overrides"] = job["overrides"] + ["body.jacobi_omega=1.9"]  # blows up
    (r,) = workers.execute([job], workers=1, progress=lambda m: None)
    assert not r["stable"] and "t = " in r["error"] and not r["success"]


def test_a_unit_whose_rows_outgrow_a_pipe_comes_back(tmp_path):
    """Six seeds batched into one unit, a record every control step: the unit's rows are
    more than a pipe buffer (64 KiB) of JSON, which once blocked the worker forever."""
    (job,) = [j for j in bench.plan("terrain", quick=True, out=str(tmp_path), seeds=1, duration=2.5)
              if j["scenario"] == "flat" and j["controller"] == "open_loop"]
    jobs = [dict(job, seed=s, overrides=job["overrides"] + ["log.every=1"], mcap=str(tmp_path / f"s{s}.mcap"))
            for s in range(6)]
    assert len(workers.units(jobs, batch=8)) == 1
    results = workers.execute(jobs, workers=1, batch=8, progress=lambda m: None)
    assert len(json.dumps(results)) > 65536
    assert all(r["stable"] for r in results) and [r["seed"] for r in results] == list(range(6))
