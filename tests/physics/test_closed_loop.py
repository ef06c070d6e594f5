"""The coupled simulation: determinism, feedback plumbing, crawling and
turning in the neural mode, the prescribed baseline. CPU f64, short runs."""

import math

import numpy as np
import pytest

from wormfield import config
from wormfield.run import simulate, simulate_batch
from wormfield.simulation import Simulation
from wormfield.mechanics.geometry import build
from wormfield.sensors.params import GAINS


def cfg(*overrides, duration=6.0):
    return config.load(None, [f"simulation.duration={duration}", *overrides])


_RUNS = {}  # config (as TOML) -> (final positions, metrics): a run shared by tests is simulated once


def final_positions(c):
    key = config.to_toml(c)
    if key not in _RUNS:
        sim, metrics, _, error = simulate(c)
        assert error is None
        _RUNS[key] = sim.body.positions(), metrics
        sim.close()  # its parts to the next run's simulation (Simulation.close)
    return _RUNS[key]


# The open-loop runs of 12 s that the crawling and turning tests read, as the worms of one
# batched simulation (worm b computes what a single run computes, bit for bit:
# test_a_batched_simulation_equals_single_runs): one build of the kernels instead of
# eight. Keyed by (w_iae, w_ipe, turn).
# The first is the shipped default's drive; the others keep the drive the turning and slip
# figures were measured at.
SHIPPED = (config.Config().descending.w_iae, config.Config().descending.w_ipe, 0.0)
CRAWLS = [SHIPPED, (1.25, 0.55, 0.0), (0.55, 1.25, 0.0), (1.25, 0.55, 0.45), (1.25, 0.55, 0.9),
          (1.25, 0.55, -0.45), (1.25, 0.55, -0.9)]


@pytest.fixture(scope="module")
def crawls():
    """{(w_iae, w_ipe, turn): (metrics, positions, normal force per ring at each record)},
    12 s each."""
    cfgs = [cfg(f"descending.w_iae={a}", f"descending.w_ipe={p}", f"descending.turn={t}", duration=12.0)
            for a, p, t in CRAWLS]
    positions, normal = [[] for _ in CRAWLS], [[] for _ in CRAWLS]

    def record(sim, b):
        obs = sim.last_observation
        positions[b].append(obs.positions[b].copy())
        normal[b].append(obs.f_normal[b][:, 2].reshape(sim.geometry.grid[0], -1).sum(axis=1))

    records = [lambda sim, row, b=b: record(sim, b) for b in range(len(CRAWLS))]
    sim, metrics, _, errors = simulate_batch(cfgs, records)
    assert errors == [None] * len(CRAWLS)
    return {key: (m, np.array(x), np.array(n)) for key, m, x, n in zip(CRAWLS, metrics, positions, normal)}


def test_same_config_and_seed_give_the_same_run():
    c = cfg("sensors.feedback=true", "sensors.contact_Ia=0.3", "sensors.noise=0.01", duration=2.0)
    a, _ = final_positions(c)
    b, _ = final_positions(c)
    assert np.array_equal(a, b)


def test_coupled_control_step_equals_the_three_launches():
    """The coupled control step's launch (each worm's field steps with E -> commands,
    then its body substeps, in one task: ``FieldToBody.advance``) computes what
    field.step, apply and body.step compute one after the other, bit for bit."""
    c = cfg("sensors.feedback=true", "sensors.strain_Ip=-1.0", duration=1.0)
    one, three = Simulation(c), Simulation(c)
    assert one.field.schedule == "fused"
    for _ in range(50):
        one.control_step()
        three._neural_commands()
        three.body.step(three.substeps_per_step)
    assert one.field.n_steps == three.field.n_steps and one.body.time == three.body.time
    assert np.array_equal(one.body.positions(), three.body.positions())
    assert np.array_equal(one.field.read_all(), three.field.read_all())
    assert np.abs(one.body.positions() - one.start_positions).max() > 1e-4  # it moved


def counted_launches(sim) -> list:
    """The (body_count, field_count) of each of ``sim``'s run-ahead launches from now on."""
    launches, run_ahead = [], sim.coupling.run_ahead

    def counted(body_count, field_count, field_steps, substeps):
        launches.append((body_count, field_count))
        run_ahead(body_count, field_count, field_steps, substeps)

    sim.coupling.run_ahead = counted
    return launches


@pytest.mark.slow
def test_the_field_running_ahead_equals_one_control_step_at_a_time():
    """Open loop the field runs a block of control steps ahead of the body
    (``Simulation.advance``): bit for bit the field, commands and body stepped one control
    step at a time with three launches each, across a switch of the signals (at 0.255 s,
    mid-run), with the field's noise (which counts the field's steps), and with calls
    of uneven counts (a call that asks fewer steps than ran ahead drops and reruns them).
    The record reads the field at the body's time (``held``)."""
    schedule = "descending.schedule=[{t = 0.0, w_iae = 1.25, w_ipe = 0.55}, {t = 0.255, w_iae = 1.0, w_ipe = 0.8}]"
    c = cfg(schedule, "fields.noise_std=0.01", duration=1.0)
    ahead, single = Simulation(c), Simulation(c)
    launches = counted_launches(ahead)
    counts = (10, 10, 10, 7, 13, 3)
    for n in counts:
        ahead.advance(n)
    for _ in range(sum(counts)):
        single._neural_commands()
        single.body.step(single.substeps_per_step)
        single.steps += 1
        single.t = single.steps * c.simulation.control_dt
    # the prologue, then body and field together; the switch: control step 26 is the first
    # to start after 0.255 s, so the field's block from 20 stops there; 7 < 10 queued: rerun
    assert launches[:5] == [(0, 10), (10, 10), (10, 6), (6, 4), (4, 10)], launches
    assert (0, 7) in launches and all(b > 0 and f > 0 for b, f in launches[1:3])
    assert ahead.t == single.t and ahead.body.time == single.body.time
    assert ahead.coupling.ahead > 0  # the last block ran ahead
    assert np.array_equal(ahead.body.positions(), single.body.positions())
    assert np.array_equal(ahead.coupling.field_state(), single.field.read_all())
    assert np.array_equal(ahead.body.actuator_work(), single.body.actuator_work())
    assert [s["w_iae"] for s in ahead._signals] == [s["w_iae"] for s in single._signals]
    ahead.coupling.rewind()
    assert ahead.field.n_steps == single.field.n_steps
    assert np.array_equal(ahead.field.read_all(), single.field.read_all())


def rolled_start(sim, degrees):
    """Start ``sim`` from its start positions ((batch, N, 3)) rolled rigidly about each
    body's axis, right-handed about tail -> head (+x), the lowest node still on the ground."""
    x = sim.start_positions
    a = np.radians(degrees)
    centre = x.mean(axis=1, keepdims=True)
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    y = (x - centre) @ rx.T + centre
    y[..., 2] += x[..., 2].min(axis=1, keepdims=True) - y[..., 2].min(axis=1, keepdims=True)
    sim.start_positions = y
    sim.reset()


@pytest.mark.slow
def test_a_ground_frame_turn_running_ahead_equals_one_control_step_at_a_time():
    """descending.turn_frame = "ground": the contacts' roll is read every FRAME_EVERY
    control steps and the field's block after the next takes it, so running ahead
    (blocks cut where a reading is due, calls of uneven counts) is bit for bit one
    control step at a time; the body starts rolled by 40 degrees, so the turn is
    rotated (its payload swings it back through upright: -25 degrees read at 0.4 s)."""
    from wormfield.simulation import FRAME_EVERY

    c = cfg('descending.turn_frame="ground"', "descending.turn=0.9", duration=1.0)
    ahead, single = Simulation(c), Simulation(c)
    for sim in (ahead, single):
        rolled_start(sim, 40.0)
    launches = counted_launches(ahead)
    counts = (10, 7, 13, 10, 3, 12)
    for n in counts:
        ahead.advance(n)
    sent = []
    for _ in range(sum(counts)):
        single._sense_roll()
        single._neural_commands()
        sent.append(single._descending_sent)
        single.body.step(single.substeps_per_step)
        single.steps += 1
        single.t = single.steps * c.simulation.control_dt
    assert all(f <= FRAME_EVERY for _, f in launches) and (7, 3) in launches, launches  # from 17: 3 to the reading at 20
    assert np.array_equal(ahead.body.positions(), single.body.positions())
    assert np.array_equal(ahead.coupling.field_state(), single.field.read_all())
    roll = single._rolls[max(single._rolls)][0]
    assert abs(np.degrees(roll)) > 10.0, np.degrees(roll)  # a roll was read, not the upright start
    assert len(set(sent)) >= 2  # the command was sent rotated (unrolled at step 0's block, then by the reading)


@pytest.mark.slow
def test_feedback_with_zero_gains_equals_the_open_loop_run():
    """Reading the sensors and injecting zeros must not change anything; the config
    says so."""
    open_loop, _ = final_positions(cfg(duration=2.0))
    zeros = cfg("sensors.feedback=true", *(f"sensors.{g}=0.0" for g in GAINS), duration=2.0)
    assert any("nothing is injected" in w for w in zeros.warnings())
    zero_gain, _ = final_positions(zeros)
    assert np.array_equal(open_loop, zero_gain)


def test_feedback_on_alone_injects_the_calibrated_gains():
    c = cfg("sensors.feedback=true", duration=1.0)
    assert c.sensors.injects and not c.warnings()
    assert (c.sensors.contact_Ip, c.sensors.strain_Ia) == (1.83, -0.40)  # sensors/CALIBRATION.md


@pytest.mark.slow
def test_the_head_pitch_reflex_gets_the_feedback_worm_onto_the_10_cm_step():
    """The 10 cm step (half the body's diameter) 5 cm ahead of the head, the feedback
    worm for 5 s. Without the reflex the head stays pressed to the face (x = 0.733 to
    0.745 m over 16 s, the face at 0.75; at a gain of 1, 0.722 to 0.742); with
    it the pitch is 1 within a second and the head rides onto the step (0.872 m at 5 s:
    studies/sensors/results/probe_step_10cm_reflex.txt): the bound is half-way. On level
    ground nothing faces back, so the run is the run without the reflex, bit for bit."""
    step = ('terrain.kind="step"', "terrain.height=0.1", "terrain.at_x=0.75", "sensors.feedback=true")
    heads, pitches = [], []
    for extra in ((), ("sensors.head_pitch=0.0",)):
        seen = []
        sim, _, _, error = simulate(cfg(*step, *extra, duration=5.0), lambda sim, row: seen.append(sim.last_observation.descending[0]["pitch"]))
        assert error is None
        heads.append(sim.body.positions()[0, :sim.geometry.grid[1], 0].mean())
        pitches.append(max(seen))
        sim.close()
    assert heads[0] > 0.80 and heads[1] < 0.75, heads  # with the reflex, without
    assert pitches[0] == 1.0 and pitches[1] == 0.0, pitches
    flat, _ = final_positions(cfg("sensors.feedback=true", duration=2.0))
    flat_without, _ = final_positions(cfg("sensors.feedback=true", "sensors.head_pitch=0.0", duration=2.0))
    assert np.array_equal(flat, flat_without)


@pytest.mark.slow
def test_a_batched_simulation_equals_single_runs():
    """Runs that differ in descending signals and seed, batched into one simulation
    (the sweep's local backend), give each single run's state and metrics bit for bit:
    feedback with sensor noise and field noise on, so that the seeds matter."""
    shared = ["sensors.feedback=true", "sensors.strain_Ia=0.5", "sensors.noise=0.01", "fields.noise_std=0.005"]
    runs = [cfg(*shared, "simulation.seed=1", duration=0.5),
            cfg(*shared, "simulation.seed=2", "descending.w_iae=1.3", "descending.turn=0.6", duration=0.5),
            cfg(*shared, "simulation.seed=1", "descending.w_ipe=0.6", duration=0.5)]
    sim, metrics, _, errors = simulate_batch(runs)
    assert errors == [None] * 3
    x = sim.body.positions()
    for b, c in enumerate(runs):
        one, m = final_positions(c)
        assert np.array_equal(one[0], x[b])
        assert same_summary(m.summary(), metrics[b].summary())
    assert not np.array_equal(x[0], x[2])


def same_summary(a: dict, b: dict) -> bool:
    """Equal, a NaN (a measure not yet defined, such as the slip of a short run) equal to a NaN."""
    def same(u, v):
        return u == v or (isinstance(u, float) and isinstance(v, float) and np.isnan(u) and np.isnan(v))

    return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)


@pytest.mark.slow
def test_on_mirrored_rough_ground_the_closed_loop_runs_as_the_mirror_image(monkeypatch):
    """Body, field, sensors and the contact are symmetric under y -> -y, so the feedback
    worm (the suite's gains) on rough ground and on the same ground mirrored must move
    as mirror images: node (k, j) <-> (k, n/2 - j - k mod 2), y negated, as in
    test_body's left and right turns. Not a still case: the ground slides the tube
    sideways by centimetres within the second. The runs differ by rounding only, which
    the stick/slip switches amplify; the bound is measured here: four more worms of the
    same batch, their nodes started off by random 1e-15 to 1e-12 m (from a few tens of
    roundings of a coordinate up), end as far as 3e-12 m from the first; the mirror
    image must stay within ten times the farthest (9e-14 m measured). The Ia
    injection's sign flipped gave 1.1e-4 m, a sensor readout turned by a tenth of a
    sector 3e-3 m. The contact read as shares (``sensors.contact_reading = "share"``):
    with the default reading, the nearer node of a touching arc, the image jumped to
    1.3e-9 m between 0.5 and 0.6 s, since the symmetric tube's lowest point lies half-way
    between two nodes and rounding gives it to one node in the run and to the other's
    image in the mirror (test_mechanics_units: the nearer-node reading of the symmetric
    tube is one-sided)."""
    import dataclasses

    from wormfield import simulation

    make_terrain = simulation.make_terrain
    c = cfg("sensors.feedback=true", 'sensors.contact_reading="share"', 'terrain.kind="rough"', "terrain.rms=0.02",
            "terrain.seed=4", duration=1.0)
    scales = (1e-15, 1e-14, 1e-13, 1e-12)
    sim = Simulation(c, batch=1 + len(scales))
    x0, rng = sim.start_positions[0], np.random.default_rng(0)  # worm 0's start
    sim.body.reset(np.stack([x0] + [x0 + rng.normal(0.0, s, x0.shape) for s in scales]))
    sim.advance(100)
    plain, *nudged = sim.body.positions()
    divergence = max(np.abs(plain - x).max() for x in nudged)

    def mirrored(t):
        g = make_terrain(t)
        assert abs(2 * g.origin[1] + g.spacing * (g.heights.shape[1] - 1)) < 1e-9  # its grid: symmetric about y = 0
        return dataclasses.replace(g, heights=g.heights[:, ::-1].copy())

    monkeypatch.setattr(simulation, "make_terrain", mirrored)
    image_sim = Simulation(c)
    image_sim.advance(100)
    image_run = image_sim.body.positions()[0]
    image = build(c.body).mirror_nodes
    assert abs(plain[:, 1].mean()) > 0.01  # it went sideways
    error = np.abs(plain - image_run[image] * np.array([1.0, -1.0, 1.0])).max()
    assert 0 < divergence < 1e-5 and error < 10 * divergence, (error, divergence)


def test_a_batch_refuses_configs_of_different_layouts():
    with pytest.raises(ValueError, match="worm 1: its config differs"):
        Simulation(cfg(), worms=[cfg(), cfg("terrain.kind=\"bumps\"")])


@pytest.mark.slow
def test_feedback_changes_the_run():
    open_loop, _ = final_positions(cfg(duration=2.0))
    closed, _ = final_positions(cfg("sensors.feedback=true", "sensors.contact_Ip=0.5", duration=2.0))
    assert not np.allclose(open_loop, closed)


def test_sensor_delay_holds_the_injection_back():
    c = cfg("sensors.feedback=true", "sensors.contact_Ia=0.5", "sensors.delay=0.05", duration=0.3)
    sim = Simulation(c)
    for _ in range(4):  # 4 control steps of 10 ms: still inside the 50 ms delay line
        sim.control_step()
        assert "injected_Ia" not in sim.logged_maps(sim.observe())[1]
    for _ in range(3):
        sim.control_step()
    assert "injected_Ia" in sim.logged_maps(sim.observe())[1]


@pytest.mark.slow
def test_neural_default_crawls_forward(crawls):
    """The shipped default's descending drive (``Config().descending``), open loop."""
    m = crawls[SHIPPED][0]
    s = m.summary()
    assert s["forward_m"] > 0.05  # several centimetres forward in 12 s
    assert s["wave_speed_m_s"] > 0  # the waves run to the tail, the body the other way
    assert abs(s["heading_change_deg"]) < 0.5  # the default's drift, noise off: -0.06 degrees


@pytest.mark.slow
def test_reversed_signals_crawl_backward(crawls):
    m = crawls[(0.55, 1.25, 0.0)][0]
    s = m.summary()
    assert s["wave_speed_m_s"] < 0 and s["forward_m"] < -0.01


@pytest.mark.slow
def test_the_neural_crawl_outruns_eq_3_where_its_end_rings_slide_forward_under_load(crawls):
    """The default drive's last 8 s. Its wave is about as long as the body, so for part
    of each period the body stands on its end rings while the wave stretches it between
    them, and they slide forward under load: it goes faster than eq. 3 from its own
    sections' strain and measured wave speed (``Metrics.slip``'s measure), while the
    rings between stand still. ``python studies/body/probe_slip.py --neural --set
    descending.w_iae=1.25 --set descending.w_ipe=0.55`` (the same run, f64): 1.25 x eq. 3;
    the rings' velocity weighted by their share of the weight +6.5 mm/s, of which the
    head ring +3.6 and the tail ring +2.8, the rings between +0.2 mm/s; the end rings
    move at +35 and +58 mm/s while they carry more than 5 % of it. That was on the
    field's margins of 30 cells at each end; on the default 45 and 34, which squeeze the
    end rings as fully as the rest, the rings between creep: the same command, 1.20 x
    eq. 3, the head ring +2.1, the tail ring +2.7 and the rings between +1.5 mm/s (-0.15
    on 30 and 30; sensors/CALIBRATION.md, "The field's margin beyond the body").
    Asserted: at least 10 % faster than eq. 3, each end ring forward at more than 10 mm/s
    while loaded, and the rings between within 2.5 mm/s of standing still (5 % of the
    speed; 1.8 in this run)."""
    from wormfield.mechanics import observe, theory

    m, x, normal = crawls[(1.25, 0.55, 0.0)]
    assert len(x) == len(m.trajectory_times())  # a position per record
    geometry = build(config.Config().body)
    t = m.trajectory_times()
    later = t >= 4.0 - 1e-9
    x, normal, t = x[later], normal[later], t[later]
    assert abs(m.initial_heading) < 1e-6  # it crawls along +x: the axial velocity is x's
    speed = (x[-1, :, 0].mean() - x[0, :, 0].mean()) / (t[-1] - t[0])
    predicted = theory.predicted_speed(observe.section_strain(geometry, x), m.wave_speed())
    assert predicted > 0 and speed > 1.1 * predicted, (speed, predicted)
    velocity = np.gradient(observe.ring_centres(geometry, x)[:, :, 0], t, axis=0)
    share = normal / normal.sum(axis=1, keepdims=True)
    for end in (0, -1):
        loaded = share[:, end] > 0.05
        assert loaded.mean() > 0.1 and velocity[loaded, end].mean() > 0.01
    between = (share[:, 1:-1] * velocity[:, 1:-1]).sum(axis=1).mean()
    assert abs(between) < 2.5e-3, between


@pytest.mark.slow
@pytest.mark.parametrize("turn", [0.9, -0.9])
def test_turn_command_turns_toward_the_named_side_and_keeps_crawling(crawls, turn):
    """The body turns toward the named side, and keeps more than half its straight speed:
    the excitation wider than the inhibition around the body (fields/CALIBRATION.md)
    keeps each ring's squeeze coherent; the other way round an uneven drive broke the
    rings into static stripes along the body and the worm stopped. In 12 s: 22.6 and
    -22.6 degrees, against a drift straight under 0.01 (noise off); the bound, 15, is
    two thirds of the turn and many times the drift."""
    m = crawls[(1.25, 0.55, turn)][0]
    straight = crawls[(1.25, 0.55, 0.0)][0]
    change = m.summary()["heading_change_deg"]
    assert np.sign(change) == np.sign(turn) and abs(change) > 15.0, change
    assert m.summary()["distance_m"] > 0.5 * straight.summary()["distance_m"]


def test_the_turn_grows_with_the_command_on_both_sides(crawls):
    """The turn's calibration (descending.turn_gain 0.35, the squeeze 1 within 0.34 body
    lengths of the head and -0.9 behind, with the blurred readout and the field margin;
    studies/sensors/sweeps/turning_reach_circle.toml): a command of 0.9 turns the worm further
    than 0.45, to the left and to the right (in 12 s, noise off, 6.9 and 23.6 degrees). Body,
    field and readout are mirror-symmetric, so without noise a right turn is a left
    one's mirror image: the headings' sum is rounding (f64; mechanics/CALIBRATION.md,
    "Left and right"), which the contacts' stick and slip over the run's 12,000 substeps
    can grow by jumps: 7.8e-13 and 1.5e-12 degrees here, up to 6.8e-3 with the squeeze
    over the whole body (turn_reach 1); bound 0.03, 4 times that and 0.5 % of the smaller turn (the
    asymmetries of mechanics/CALIBRATION.md's "Left and right" were degrees)."""
    change = {t: crawls[(1.25, 0.55, t)][0].summary()["heading_change_deg"] for t in (0.45, 0.9, -0.45, -0.9)}
    assert 0 < change[0.45] < change[0.9] - 1.0, change
    assert abs(change[0.45] + change[-0.45]) < 0.03 and abs(change[0.9] + change[-0.9]) < 0.03, change


@pytest.mark.slow
def test_an_uneven_squeeze_ahead_of_the_first_anchor_turns_the_body_and_behind_it_turns_it_back():
    """The prescribed turn (bias 0.9: the left side squeezed a tenth as far), 10 s. On
    the head's third alone (``control.bias_reach`` 0.34, about half the wave's length)
    the left side elongating less swings the head to the left; over the whole body the
    same bias behind the first anchor swings the tail and turns the body back, and the
    two nearly cancel: 15.4 degrees against 0.2 (f64; 18.2 against 1.0 with the ring
    bending springs' local rule, ``body.ring_bend_rest = "local"``). This is why the readout's squeeze
    steers with the turn's side near the head only (``descending.turn_reach``). Bounds:
    12 degrees (two thirds) and 4 times the whole body's turn."""
    front, whole = (final_positions(cfg('control.mode="prescribed"', 'control.pattern="turn"', "control.bias=0.9",
                                        f"control.bias_reach={reach}", duration=10.0))[1].summary()
                    for reach in (0.34, 1.0))
    assert front["heading_change_deg"] > 12.0, front
    assert abs(whole["heading_change_deg"]) < 0.25 * front["heading_change_deg"], whole


@pytest.fixture(scope="module")
def rolled_turns():
    """{frame: degrees turned in 12 s}: the two frames' worms of one batched simulation
    started rolled by 90 degrees (worm b computes what its single run computes:
    test_a_batched_simulation_equals_single_runs)."""
    from wormfield.mechanics import observe

    frames = ("ground", "body")
    worms = [cfg("descending.w_iae=1.25", "descending.w_ipe=0.55", "descending.turn=0.9",
                 f'descending.turn_frame="{frame}"', duration=12.0) for frame in frames]
    sim = Simulation(worms[0], worms=worms)
    rolled_start(sim, 90.0)
    before = observe.heading(sim.geometry, sim.body.positions())
    sim.advance(1200)
    after = observe.heading(sim.geometry, sim.body.positions())
    return {f: np.degrees(math.remainder(after[b] - before[b], 2 * math.pi)) for b, f in enumerate(frames)}


@pytest.mark.parametrize("frame", ["ground", "body"])
def test_a_body_put_down_rolled_rights_itself_and_turns_as_told(crawls, rolled_turns, frame):
    """Started rolled by 90 degrees (three strand spacings: the mesh maps onto itself),
    the payload on the belly rolls the body back toward upright within a second (13 and
    10 degrees left at 1 s), so a left turn of 0.9 turns it left in either frame: in 12 s
    25.4 degrees in the ground's frame, 22.9 in the body's (which steers the top while it
    is rolled), against 23.6 unrolled (the crawls' drive, 1.25 / 0.55, the unrolled
    turn's). Bounds: from half the unrolled turn to 1.6 times it."""
    unrolled = crawls[(1.25, 0.55, 0.9)][0].summary()["heading_change_deg"]
    assert 0.5 * unrolled < rolled_turns[frame] < 1.6 * unrolled, (rolled_turns, unrolled)


def test_prescribed_wave_baseline_crawls():
    _, m = final_positions(cfg('control.mode="prescribed"', duration=5.0))
    assert m.summary()["forward_m"] > 0.05


def test_descending_schedule_switches_direction():
    c = config.load(None, ["simulation.duration=0.5"])
    d = config.from_dict({"descending": {"schedule": [{"t": 0.0, "w_iae": 1.25, "w_ipe": 0.55},
                                                      {"t": 0.2, "w_iae": 0.55, "w_ipe": 1.25}]}}).descending
    from wormfield.descending import signals_at
    assert signals_at(d, 0.1)["w_iae"] == 1.25 and signals_at(d, 0.3)["w_iae"] == 0.55
    assert signals_at(d, 0.3)["turn"] == c.descending.turn  # keys left out keep the constant


@pytest.mark.parametrize("n_axial, head, tail", [(150, 0, 0), (210, 30, 30), (229, 45, 34)])
def test_the_field_margin_squeezes_the_end_rings(n_axial, head, tail):
    """With the field's edges on the body's ends (no margin) its ramp and each wave's weak
    birth at the head never command the head ring above 0.5; with 30 cells beyond each
    end, or the default 45 beyond the head and 34 beyond the tail, the head ring is
    squeezed as the waves pass (the readout of the default run, blurred E of the 1-D field
    at the default signals, through the grid map): at most 0.21 without the margin, above
    0.5 for 21 % of the time with 30 (21 % in the coupled run too, sensors/CALIBRATION.md,
    "The field's margin beyond the body"). Bounds: never against more than 10 % of the
    time."""
    from wormfield.coupling import blur_rows
    from wormfield.fields import FieldParams, NeuralField
    from wormfield.sensors import GridMap

    c = config.load(None, [f"fields.n_axial={n_axial}", f"control.field_margin_head={head}",
                           f"control.field_margin_tail={tail}"])
    f = NeuralField(FieldParams(n_axial=n_axial, n_circ=1))
    f.set_descending(c.descending.w_iae, c.descending.w_ipe)
    grid = GridMap(n_axial, 1, 28, 12, margin=head, margin_tail=tail)
    readout = blur_rows(grid.to_body_axial, c.control.readout_blur)
    f.step(2000)  # 400 tau_e: the pattern formed
    head_ring = []
    for _ in range(400):  # 400 samples over 800 tau_e: about four waves past the head
        f.step(10)
        head_ring.append((readout @ f.read("circumferential", "E")[0, :, 0])[0])
    above = np.mean(np.array(head_ring) > 0.5)
    assert (above == 0.0) if head == 0 else (above > 0.1), above
