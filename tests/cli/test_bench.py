"""The benchmark suite end to end on one scenario, short runs."""

import json
import math

import numpy as np
import pytest

from wormfield import config
from wormfield.experiments import bench, workers
from wormfield.mechanics.terrain import bend_point
from wormfield.metrics import along_path, judge_path, succeeded
from wormfield.simulation import make_terrain


def test_scenarios_load_and_bad_suite_is_named():
    every = bench.load_scenarios("all")
    assert {"flat", "bend", "turn_left_09", "step@0.05", "step@0.1", "bumps@0.02", "slope_up@25",
            "bend_radius_right@0.28"} <= set(every)
    assert all(s["scenario"]["suite"] == "turning" for s in bench.load_scenarios("turning").values())
    assert set(bench.load_scenarios("ladders")) == {n for n, s in every.items() if "ladder" in s}
    with pytest.raises(ValueError, match="suite = 'swimming'"):
        bench.load_scenarios("swimming")


def test_a_ladder_is_its_rungs_in_order_each_a_scenario_with_the_key_set():
    rungs = {n: s for n, s in bench.load_scenarios("ladders").items() if s["ladder"]["name"] == "step"}
    assert list(rungs) == ["step@0.05", "step@0.075", "step@0.1"]
    assert [s["config"]["terrain"]["height"] for s in rungs.values()] == [0.05, 0.075, 0.10]
    assert [s["ladder"]["index"] for s in rungs.values()] == [0, 1, 2]


@pytest.mark.slow
@pytest.mark.parametrize("text, message", [
    ("seeds = 0\n[scenario.success]\nrule = 'forward'\ndistance_m = 1", "scenario.seeds = 0: must be a whole number"),
    ("seeds = 2.5\n[scenario.success]\nrule = 'forward'\ndistance_m = 1", "scenario.seeds = 2.5: must be a whole"),
    ("seed = 3\n[scenario.success]\nrule = 'forward'\ndistance_m = 1", "scenario.seed is not a known key; allowed: "),
    ("seeds = 2", r"\[scenario.success\] is missing: every scenario states its rule"),
    ("[scenario.success]\nrule = 'forward'\ndistance_m = 1\nwithin_s = 0", "success.within_s = 0: must be a number"),
    ("[scenario.success]\nrule = 'forward'", "distance_m = None: a 'forward' rule needs a distance"),
    ("[scenario.success]\nrule = 'past'", "terrain.kind = 'flat' has no feature to pass"),
    ("[scenario.success]\nrule = 'uphill'", "success.rule = 'uphill': must be 'past', 'forward' or 'heading'"),
    ("[scenario.success]\nrule = 'heading'\nturn = 1", "scenario.success.turn is not a known key")])
def test_a_bad_scenario_key_rule_or_seed_count_is_named(tmp_path, monkeypatch, text, message):
    (tmp_path / "odd.toml").write_text(f'[scenario]\nsuite = "terrain"\n{text}\n')
    monkeypatch.setattr(bench, "scenario_dir", lambda: str(tmp_path))
    with pytest.raises(ValueError, match=message):
        bench.load_scenarios("all")


def test_the_rules_judge_a_path_exactly():
    """A tail ring moving at 0.05 m/s along +x from x = 0: past x = 0.75 at 15 s, 0.7 m
    forward at 14 s; a heading turning at 2 deg/s: 30 deg at 15 s; the margin at the end
    (20 s) is 1.0 - 0.75 m, 1.0 - 0.7 m, 40 - 30 deg."""
    t = np.linspace(0.0, 20.0, 2001)
    tail = np.stack([0.05 * t, np.zeros_like(t)], axis=1)
    heading = np.radians(2.0 * t)
    step = bench.rule_of({"scenario": {"success": {"rule": "past", "within_s": 40.0}},
                          "config": {"terrain": {"kind": "step", "at_x": 0.75}}})
    v = judge_path(t, tail, heading, step)
    assert v["passed"] and v["time_to_pass_s"] == pytest.approx(15.0, abs=0.011) and v["margin"] == pytest.approx(0.25)
    v = judge_path(t, tail, np.zeros_like(t), dict(kind="forward", distance_m=0.7, within_s=10.0))
    assert not v["passed"] and v["time_to_pass_s"] == pytest.approx(14.0, abs=0.011)  # late: not within 10 s
    v = judge_path(t, tail, heading, dict(kind="heading", heading_deg=30.0))
    assert v["time_to_pass_s"] == pytest.approx(15.0, abs=0.011) and v["margin"] == pytest.approx(10.0)
    v = judge_path(t, tail, heading, dict(kind="heading", heading_deg=-30.0))  # the other way: never
    assert math.isnan(v["time_to_pass_s"]) and not v["passed"] and v["margin"] == pytest.approx(-70.0)
    assert not succeeded(True, False, False) and not succeeded(True, True, True) and succeeded(True, False, True)


def test_a_bend_is_passed_along_its_channel_not_across_a_line():
    """A 135 deg bend: its exit line, extended, has the start on its far side; measured
    along the centreline the start is 2.98 m short of the exit, and a point on the last
    straight 0.1 m beyond the arc's end is 0.1 m past it."""
    sc = bench.load_scenarios("ladders")["bend_angle_left@135"]
    rule = bench.rule_of(sc)
    path = np.asarray(rule["path"])
    end, direction = path[-2], (path[-1] - path[-2]) / np.linalg.norm(path[-1] - path[-2])
    beyond = end + 0.1 * direction
    s = along_path(path, np.array([[0.0, 0.0], beyond]))
    assert s - rule["distance_m"] == pytest.approx([-(0.8 + 0.5 * math.radians(135)), 0.1], abs=2e-3)
    assert np.dot(np.array([0.0, 0.0]) - end, direction) > 0  # the half-plane test would call the start past


def test_features_lie_under_the_path():
    """Each feature scenario's ground along the course (y = 0, or a bend's centreline) has
    the stated height: the bumps' crests and troughs, the step's top, the bend's floor
    with walls half a width and more aside; the slope rises at its angle."""
    every = bench.load_scenarios("all")

    def ground(name):
        return make_terrain(workers.job_config(bench.plan("all", False, "/tmp", 1, 1.0, only=[name])[0]).terrain)

    x = np.linspace(-0.5, 1.0, 601)
    for name, height in (("bumps@0.01", 0.01), ("bumps@0.02", 0.02), ("bumps@0.04", 0.04)):
        h = ground(name).height(x, np.zeros_like(x))
        assert h.max() == pytest.approx(height, rel=0.01) and h.min() == pytest.approx(0.0, abs=1e-9)
        assert ground(name).height(1.2, 0.0) == 0.0  # flat past its end
    for name, height in (("step@0.1", 0.1), ("step_down@-0.05", -0.05)):
        assert ground(name).height(0.8, 0.0) == pytest.approx(height) and ground(name).height(0.7, 0.0) == 0.0
    for name in ("bend_radius_left@0.28", "bend_radius_right@0.28"):
        t = workers.job_config(bench.plan("all", False, "/tmp", 1, 1.0, only=[name])[0]).terrain
        g = make_terrain(t)
        sign = 1 if t.angle_deg > 0 else -1
        for a in (0.0, 45.0, 90.0):
            px, py = bend_point(t.radius, t.at_x, sign * a)
            assert g.height(px, py) == 0.0
        assert g.height(0.3, sign * 0.25) == pytest.approx(t.height)  # the first straight's wall on the bend's side
    # under the body's width (0.2 m) up to where the fade starts: about a hundred
    # correlation cells, so the sample rms is within 40 % of the stated 2 cm
    X, Y = np.meshgrid(np.linspace(-0.5, 0.85, 136), np.linspace(-0.1, 0.1, 21), indexing="ij")
    r = ground("rough@0.02").height(X, Y)
    assert 0.012 < r.std() < 0.028 and ground("rough@0.02").height(1.05, 0.0) == 0.0
    assert ground("slope_up@25").height(1.0, 0.0) == pytest.approx(math.tan(math.radians(25)))
    assert set(every) >= {"bumps@0.02", "rough@0.02", "step@0.1"}


@pytest.mark.slow
def test_the_ground_under_the_touching_nodes_has_the_stated_height(tmp_path):
    """3 s on each feature that lies under the body from the start (bumps, 2 cm rough
    ground): the ground under the nodes that touch it spans at least 90 % of the bumps'
    height (the old egg-crate gave 2.2 mm of 2 cm), and on rough ground its spread is
    that of the ground (1 to 3 cm for 2 cm rms)."""
    from wormfield import runtime
    from wormfield.simulation import Simulation

    runtime.init(arch="cpu", precision="f64")
    for name, check in (("bumps@0.02", lambda h: np.ptp(h) > 0.9 * 0.02),
                        ("bumps@0.04", lambda h: np.ptp(h) > 0.9 * 0.04),
                        ("rough@0.02", lambda h: 0.01 < h.std() < 0.03)):
        job = bench.plan("all", False, str(tmp_path), 1, 1.0, only=[name], controllers=["open_loop"])[0]
        cfg = config.load(None, job["overrides"] + ['simulation.precision="f64"', "simulation.duration=3.0"])
        with Simulation(cfg) as sim:
            sim.reset()
            under = []
            for _ in range(60):  # 3 s: a squeeze wave and more along the body
                sim.advance(5)
                obs = sim.observe()
                p = obs.positions[0][obs.in_contact[0]]
                under.append(sim.ground.height(p[:, 0], p[:, 1]))
        h = np.concatenate(under)
        assert len(h) > 50 and check(h), (name, np.ptp(h), h.std())


def test_seeds_sample_the_start_the_ground_and_the_noise(tmp_path):
    jobs = bench.plan("all", quick=False, out=str(tmp_path), seeds=None, duration=1.0, only=["rough@0.02", "flat"])
    rough = [j for j in jobs if j["scenario"] == "rough@0.02" and j["controller"] == "sine"]
    assert len(rough) == 6 and [j["seed"] for j in rough] == bench.seeds_of(6)
    flat = [j for j in jobs if j["scenario"] == "flat" and j["controller"] == "sine"]
    assert len(flat) == bench.SEEDS
    grounds = [workers.job_config(j).terrain for j in rough[:2]]
    assert [g.seed for g in grounds] == [bench.HELD_OUT_SEED, bench.HELD_OUT_SEED + 1]
    a, b = (make_terrain(g).heights for g in grounds)
    assert a.shape == b.shape and abs(a - b).max() > 0.01  # other ground, not other noise only
    assert len(workers.units(flat, batch=8)) == 1  # the seed's jitter and terrain.seed do not split flat ground
    assert len(workers.units(rough, batch=8)) == len(rough)  # other ground: a simulation each
    fixed = bench.plan("terrain", quick=False, out=str(tmp_path), seeds=2, duration=1.0, sets=["terrain.seed=5"])
    assert {workers.job_config(j).terrain.seed for j in fixed} == {5}  # --set holds the ground
    with pytest.raises(ValueError, match="seeds = 0: must be at least 1"):
        bench.plan("terrain", quick=False, out=str(tmp_path), seeds=0, duration=1.0)


def test_a_seed_draws_the_start_within_the_jitter():
    from wormfield.mechanics.geometry import build
    from wormfield.mechanics.observe import heading, ring_centres
    from wormfield.simulation import start_positions

    cfg = config.load(None, bench.seed_sets(0))
    g = build(cfg.body)
    x = start_positions(g, make_terrain(cfg.terrain), cfg.world, list(range(40)))
    tail = ring_centres(g, x)[:, -1, :2]
    h = np.degrees(heading(g, x))
    assert np.ptp(h) > bench.JITTER_DEG and np.abs(h).max() <= bench.JITTER_DEG + 1e-9
    assert np.abs(tail - tail.mean(axis=0)).max() < 2 * bench.JITTER_M + 0.01 and np.ptp(tail[:, 1]) > bench.JITTER_M
    same = start_positions(g, make_terrain(cfg.terrain), cfg.world, [7, 7])
    assert np.array_equal(same[0], same[1])  # a seed's start is its own, every time
    still = config.load(None)  # without jitter every seed starts alike
    x0 = start_positions(g, make_terrain(still.terrain), still.world, [0, 1])
    assert np.array_equal(x0[0], x0[1])


def test_held_out_seeds_by_default_and_the_training_seeds_beside_them(tmp_path):
    from wormfield.sensors.params import TRAINED_ON

    jobs = bench.plan("all", quick=False, out=str(tmp_path), seeds=None, duration=1.0)
    held = [j for j in jobs if j["seed_set"] == bench.HELD_OUT]
    assert min(j["seed"] for j in held) == bench.HELD_OUT_SEED
    train = [j for j in jobs if j["seed_set"] == bench.TRAINING]
    assert {j["controller"] for j in train} == {"feedback"}
    assert {j["scenario"] for j in train} == set(TRAINED_ON["scenarios"])
    assert {j["seed"] for j in train} == set(TRAINED_ON["seeds"])
    rows = bench.aggregate([dict(_row(j), success=True) for j in jobs if j["scenario"] == "step@0.05"])
    kinds = {(r["controller"], r["seed_set"]) for r in rows}
    assert ("feedback", bench.TRAINING) in kinds and ("feedback", bench.HELD_OUT) in kinds
    assert "training 0, 1" in bench.markdown(rows) and "held-out 100-105" in bench.markdown(rows)


def _row(job, **values):
    row = dict(scenario=job["scenario"], controller=job["controller"], seed=job["seed"], seed_set=job["seed_set"],
               success=False, time_to_pass_s=math.nan, rule_text="", margin_unit="m")
    row.update({k: 1.0 for k in bench.STATS})
    row.update(values)
    return row


def test_a_ladders_headline_is_its_hardest_rung_passed_by_five_of_six_with_every_easier_one():
    scenarios = bench.load_scenarios("all")
    jobs = bench.plan("all", False, "/tmp", None, 1.0, only=["step"], controllers=["open_loop"])
    passing = {"step@0.05": 6, "step@0.075": 5, "step@0.1": 4}
    results = []
    for name, wins in passing.items():
        mine = [j for j in jobs if j["scenario"] == name]
        results += [_row(j, success=k < wins, rule_margin=-0.1 * (k >= wins)) for k, j in enumerate(mine)]
    (item,) = bench.ladders(bench.aggregate(results), scenarios)
    assert item["hardest"] == 0.075 and item["first_failed"][0] == 0.1
    assert item["first_failed"][1] == pytest.approx(-0.1 * 2 / 6)  # the rung's mean margin
    results = [dict(r, success=True) if r["scenario"] == "step@0.1" else dict(r, success=r["scenario"] != "step@0.05")
               for r in results]
    (item,) = bench.ladders(bench.aggregate(results), scenarios)
    assert item["hardest"] is None  # the easiest failed: the harder ones passing do not count


def test_quick_plan_is_two_scenarios_one_seed_short_runs(tmp_path):
    jobs = bench.plan("all", quick=True, out=str(tmp_path), seeds=None, duration=None)
    assert {j["scenario"] for j in jobs} == set(bench.QUICK_SCENARIOS)
    assert len(jobs) == len(bench.QUICK_SCENARIOS) * len(bench.CONTROLLERS)  # one seed each, no training seeds
    assert {j["duration"] for j in jobs} == {bench.QUICK_DURATION}


def test_bench_runs_three_controllers_and_writes_its_results(tmp_path):
    jobs = [j for j in bench.plan("all", quick=True, out=str(tmp_path), seeds=1, duration=1.0)
            if j["scenario"] == "flat"]
    assert [j["controller"] for j in jobs] == ["open_loop", "feedback", "sine"]
    results = workers.execute(jobs, workers=2, progress=lambda m: None)
    assert all(r["stable"] for r in results), [r["error"] for r in results]
    written = bench.write(results, str(tmp_path), "test")
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["runs"]) == 3 and (tmp_path / "results.csv").exists()
    assert (tmp_path / "trajectories.png").stat().st_size > 0 and (tmp_path / "speed.png").exists()
    assert "| flat | sine |" in written["table"] and data["commit"] and len(data["config_hash"]) == 12
    (tmp_path / "results.md").unlink()
    again = bench.report(str(tmp_path))  # the table made again from results.json alone
    assert again["table"] == written["table"] and (tmp_path / "results.md").exists()
    sine = next(r for r in results if r["controller"] == "sine")
    assert sine["speed_bl_min"] > 0 and not math.isnan(sine["slip"])
    for r in results:  # every run left its recording
        assert (tmp_path / "runs" / f"flat__{r['controller']}__s{bench.HELD_OUT_SEED}.mcap").stat().st_size > 0


def test_bench_sets_change_every_run_but_not_what_a_scenario_is_and_a_bad_one_is_named(tmp_path):
    sets = ["control.readout_blur=8", "fields.noise_std=0.0"]
    jobs = bench.plan("all", quick=True, out=str(tmp_path), seeds=1, duration=1.0, sets=sets)
    assert {j["scenario"] for j in jobs} == {"flat", "bumps@0.02"}
    n = len(bench.seed_sets(0)) + 1
    assert all(j["overrides"][n:n + 2] == sets for j in jobs)  # after the seed's own and the suite's noise
    cfgs = {(j["scenario"], j["controller"]): workers.job_config(j) for j in jobs}
    assert all(c.control.readout_blur == 8 and c.fields.noise_std == 0.0 for c in cfgs.values())
    assert cfgs["bumps@0.02", "open_loop"].terrain.height == 0.02  # the scenario's own
    assert cfgs["flat", "sine"].control.mode == "prescribed"  # and the controller's
    # a key the scenario sets would be overridden by it: refused, naming it
    with pytest.raises(ValueError, match="--set terrain.height: scenario 'bumps@0.02' with controller 'open_loop'"):
        bench.plan("all", quick=True, out=str(tmp_path), seeds=1, duration=1.0, sets=["terrain.height=0.07"])
    with pytest.raises(ValueError, match="control.readout_blurr: not a known key"):
        bench.plan("all", quick=True, out=str(tmp_path), seeds=1, duration=1.0, sets=["control.readout_blurr=8"])


def test_a_crashing_run_becomes_a_failed_row(tmp_path):
    job = bench.plan("all", quick=True, out=str(tmp_path), seeds=1, duration=1.0)[0]
    job["overrides"] = job["overrides"] + ['body.solver="jacobi"', "body.jacobi_omega=1.9"]  # blows up
    (r,) = workers.execute([job], workers=1, progress=lambda m: None)
    assert not r["stable"] and "t = " in r["error"] and not r["success"]


def test_a_unit_whose_rows_outgrow_a_pipe_comes_back(tmp_path):
    """Six seeds batched into one unit, a record every control step: the unit's rows are
    more than a pipe buffer (64 KiB) of JSON, which once blocked the worker forever."""
    (job,) = [j for j in bench.plan("all", quick=True, out=str(tmp_path), seeds=1, duration=2.5)
              if j["scenario"] == "flat" and j["controller"] == "open_loop"]
    jobs = [dict(job, seed=s, overrides=job["overrides"] + ["log.every=1"], mcap=str(tmp_path / f"s{s}.mcap"))
            for s in range(6)]
    assert len(workers.units(jobs, batch=8)) == 1
    results = workers.execute(jobs, workers=1, batch=8, progress=lambda m: None)
    assert len(json.dumps(results)) > 65536
    assert all(r["stable"] for r in results) and [r["seed"] for r in results] == list(range(6))


@pytest.mark.parametrize("line", ['{"key": "b", "row": 5}', '{"key": "b"}', "[1, 2]", "not json"])
def test_a_hand_edited_rows_file_is_refused_naming_its_line(tmp_path, line):
    from wormfield.errors import InputError

    (tmp_path / "rows.jsonl").write_text('{"key": "a", "row": {"error": ""}}\n' + line + "\n")
    with pytest.raises(InputError, match="rows.jsonl, line 2: not a row of the suite"):
        bench.RowLog(str(tmp_path), resume=True)


def test_no_run_of_the_suite_sets_what_it_never_reads():
    """Every scenario with every controller, as the suite runs it: no setting its run
    never reads (``Config.warnings``): a scenario's turn is the sine wave's bias, not
    descending signals it would ignore."""
    said = {}
    for name, sc in bench.load_scenarios("all").items():
        for ctrl in bench.CONTROLLERS:
            cfg = config.load(None, bench.seed_sets(bench.HELD_OUT_SEED) + bench.overrides_of(sc, ctrl) + [bench.NOISE])
            if cfg.warnings():
                said[name, ctrl] = cfg.warnings()
    assert not said, said
