"""The body's wide schedule (a GPU's: mechanics/body_wide.py) against its fused one (the
CPU's), both run here on the CPU in f64: the same stages in the same order, a node
gathering its springs' corrections where the fused schedule scatters them, the fibers
swept colour by colour."""

import numpy as np
import pytest

from wormfield.mechanics import prescribed, terrain
from wormfield.mechanics.body import Body
from wormfield.mechanics.body_wide import node_springs
from wormfield.mechanics.geometry import FIBER, build, fiber_colours, placed
from wormfield.mechanics.params import SOLVER_SUBSTEP, BodyParams

G = build(BodyParams(solver="jacobi"))  # the Jacobi body here; the xpbd sweeps: their own test below


def _crawl(schedule: str, seconds: float, g=G, dt=SOLVER_SUBSTEP["jacobi"], uneven=False) -> Body:
    """Two worms under prescribed waves of different phase and amplitude (so that a stage
    that mixed up the worms would show), on flat ground; ``uneven``: the second worm's
    squeeze weakened toward -y, to none at its middle (the turn's uneven squeeze)."""
    ground = terrain.flat()
    body = Body(g, terrain=ground, batch=2, schedule=schedule, dt=dt)
    body.reset(placed(G, ground))
    rings, sectors = G.grid
    around = 0.5 * (1 + np.cos(2 * np.pi * (np.arange(sectors) + 0.5) / sectors)) if uneven else np.ones(sectors)
    for k in range(int(round(seconds / 0.01))):
        waves = [prescribed.wave(rings, sectors, 0.01 * k + phase, amp, 0.67, 0.5, 0.0)
                 for phase, amp in ((0.0, 1.0), (0.4, 0.8))]
        body.set_activation(np.stack([waves[0][0], waves[1][0] * around]), np.stack([w[1] for w in waves]))
        body.step(int(round(0.01 / body.dt)))
    return body


def test_the_wide_schedule_computes_what_the_fused_one_does():
    """0.5 s of crawling (2,000 substeps). The two schedules add the same terms in the
    same order; the compiler rounds the two codes differently (1e-16 m after one
    substep), and stick and slip at the contacts grow that to 7e-11 m in the positions,
    2e-8 m/s in the velocities, 3e-7 N in the contact forces (of 6 N) and 6e-10 of the
    actuators' work at the end (measured), so the bounds below, a hundred times those;
    a stage out of order or a correction lost parts them by millimetres (the fibers in
    the geometry's order before it was sorted by colour: 0.15 mm after 1 s)."""
    fused, wide = _crawl("fused", 0.5), _crawl("wide", 0.5)
    assert wide.schedule == "wide" and fused.schedule == "fused"
    moved = np.abs(fused.positions()[:, :, 0].mean(axis=1) - placed(G, terrain.flat())[:, 0].mean())
    assert moved.min() > 5e-3  # both worms crawled
    assert np.abs(wide.positions() - fused.positions()).max() < 1e-8
    assert np.abs(wide.velocities() - fused.velocities()).max() < 2e-6
    np.testing.assert_allclose(wide.actuator_work(), fused.actuator_work(), rtol=1e-7)
    (touch_w, *forces_w), (touch_f, *forces_f) = wide.contacts(), fused.contacts()
    # where a ring touches half-way between two nodes, the rounding gives the touch to
    # one or the other (the nearer-node reading; two rings of worm 1 at the end,
    # measured): the same rings touch, and as many nodes of each
    rings, sectors = G.grid
    per_ring_w, per_ring_f = (t.reshape(2, rings, sectors).sum(axis=2) for t in (touch_w, touch_f))
    assert np.array_equal(per_ring_w, per_ring_f) and touch_f.any()
    assert (touch_w != touch_f).sum() <= 4
    for a, b in zip(forces_w, forces_f):
        assert np.abs(a - b).max() < 3e-5


def test_the_xpbd_sweeps_run_colour_by_colour_as_the_fused_schedule_runs_them():
    """The xpbd solver (its sweeps a parallel loop a colour in the wide schedule), 0.5 s
    at its 1 ms, with the ring bending springs on their ring's circle (``ring_bend_rest =
    "circle"``, a thread a ring for the circle) and the second worm squeezed unevenly:
    within the bounds of the test above (the same terms in the same order)."""
    g = build(BodyParams(solver="xpbd", soft_passes=4, ring_bend_rest="circle"))
    fused, wide = (_crawl(s, 0.5, g, SOLVER_SUBSTEP["xpbd"], uneven=True) for s in ("fused", "wide"))
    assert np.abs(fused.positions()[:, :, 0].mean(axis=1) - placed(g, terrain.flat())[:, 0].mean()).min() > 5e-3
    assert np.abs(wide.positions() - fused.positions()).max() < 1e-8
    assert np.abs(wide.velocities() - fused.velocities()).max() < 2e-6
    np.testing.assert_allclose(wide.actuator_work(), fused.actuator_work(), rtol=1e-7)


def test_no_two_fibers_of_a_colour_share_a_node_and_the_geometry_sweeps_by_colour():
    """The colouring the wide schedule's parallel fiber loops rest on: within a colour (and
    within its mirror image, the mirrored sweep's) no node is touched twice; the braid
    takes four colours (four fibers meet at a node); the geometry's fibers are in colour
    order, so the fused schedule's serial sweep is the wide one's."""
    first = int(np.sum(G.kinds != FIBER))
    fibers = G.springs[first:]
    colours = fiber_colours(fibers, G.n_nodes)
    assert colours.max() + 1 == 4 and np.all(np.diff(colours) >= 0)
    for k in range(4):
        for members in (fibers[colours == k], fibers[G.fiber_mirror[colours == k]]):
            assert len(np.unique(members)) == members.size, k


def test_each_node_lists_its_springs_in_their_order():
    """The gather table against the springs: node i's entries are exactly the springs with
    an end at i, in increasing order, each marked with the end it is."""
    start, spring, end0 = node_springs(G.springs, G.n_nodes)
    for i in (0, 5, G.n_nodes // 2, G.n_nodes - 1):
        mine = spring[start[i]:start[i + 1]]
        expect = np.nonzero((G.springs == i).any(axis=1))[0]
        assert np.array_equal(mine, expect)
        assert np.array_equal(end0[start[i]:start[i + 1]] == 1, G.springs[expect, 0] == i)


def test_a_schedule_not_known_is_refused():
    with pytest.raises(ValueError, match="schedule = 'gpu': must be one of 'auto', 'fused', 'wide'"):
        Body(G, schedule="gpu")


def test_a_simulation_under_the_wide_schedules_follows_the_fused_one():
    """``simulation.kernel_schedule = "wide"`` on the CPU: the field's stages and the
    body's parallel over worms x items, the control step in three launches (field,
    readout, body) instead of one. 0.3 s of the closed loop, two worms of different
    seeds (field noise on): both schedules' worms end within the rounding bound above
    (measured 3e-14 m after this shorter run), and the worms differ from each other
    (0.4 mm)."""
    from wormfield import config
    from wormfield.simulation import Simulation

    ends = {}
    for schedule in ("fused", "wide"):
        cfgs = [config.load(None, ["sensors.feedback=true", f'simulation.kernel_schedule="{schedule}"',
                                   f"simulation.seed={seed}", "fields.noise_std=0.01"]) for seed in (0, 1)]
        sim = Simulation(cfgs[0], worms=cfgs)
        assert (sim.field.schedule, sim.body.schedule) == (schedule, schedule)
        sim.advance(30)
        ends[schedule] = sim.observe().positions
    assert np.abs(ends["wide"] - ends["fused"]).max() < 1e-8
    assert np.abs(ends["fused"][0] - ends["fused"][1]).max() > 1e-6
