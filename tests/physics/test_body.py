"""The braided-mesh body against analytical cases and invariants.
CPU, f64; the body's default substep (``mechanics.params.SUBSTEP``) unless a test says
otherwise."""

import functools
import math

import numpy as np
import pytest

from wormfield.mechanics import observe, prescribed, terrain, theory
from wormfield.mechanics.body import DT_MAX, Body
from wormfield.mechanics.geometry import FIBER, FIBER_BEND, RING, RING_BEND, block, build, placed
from wormfield.mechanics.params import SOLVER_PASSES, SOLVER_SUBSTEP, SUBSTEP, BodyParams, ContactParams

P = BodyParams()
G = build(P)
ALOFT = G.rest_positions + np.array([0.0, 0.0, 1.0])  # a metre above the ground: no contact
PER_10MS = int(round(0.01 / SUBSTEP))  # substeps per 10 ms, the commands' interval


def settle(body, seconds):
    body.step(int(round(seconds / body.dt)))


def test_braid_kinematics_uniform_squeeze_keeps_fiber_length():
    """Gravity off, full uniform squeeze: length and diameter obey the discrete
    constant-fiber relation dz^2 + (2 r sin(pi/2n))^2 = b^2 per segment, within 2 %."""
    b = Body(G, gravity=(0, 0, 0))
    b.reset(ALOFT)
    b.set_activation(circumferential=1.0)
    settle(b, 4.0)
    x = b.positions()
    rings = x[0].reshape(P.rings, P.strands, 3)
    centres = rings.mean(axis=1)
    radius = np.linalg.norm(rings - centres[:, None], axis=2).mean(axis=1)
    assert radius.mean() < 0.7 * P.radius  # really squeezed
    seg = math.hypot(P.ring_spacing, 2 * P.radius * math.sin(math.pi / (2 * P.strands)))
    r_mid = 0.5 * (radius[1:] + radius[:-1])
    predicted = np.sqrt(seg ** 2 - (2 * r_mid * math.sin(math.pi / (2 * P.strands))) ** 2).sum()
    length = observe.body_length(G, x)[0]
    assert length > 1.15 * P.length  # the squeeze lengthened the body
    assert abs(length / predicted - 1) < 0.02
    strain = observe.spring_lengths(G, x)[0] / G.rest_lengths - 1
    assert np.abs(strain[G.kinds == FIBER]).max() < 0.01


def test_resting_on_flat_ground_carries_its_weight_without_drift():
    b = Body(G)
    # the tube flattens a little under its weight first; its payload holds it upright
    # (the soft body, its mass shared equally and touching at its nodes only, rolls by
    # 8.7 degrees here onto its polygon's side: mechanics/CALIBRATION.md, "Roll")
    settle(b, 10.0)
    start = observe.centre_of_mass(b.positions())[0]
    settle(b, 10.0)
    _, fn, ft = b.contacts()
    weight = b.total_mass * 9.81
    assert abs(fn[0, :, 2].sum() / weight - 1) < 0.01
    # the flattened contact patch is held from spreading by static friction: the forces
    # cancel, and each stays inside its friction cone
    assert np.abs(ft[0].sum(axis=0)).max() < 1e-3 * weight
    mu = ContactParams().mu_static
    assert np.all(np.linalg.norm(ft[0], axis=1) <= mu * np.linalg.norm(fn[0], axis=1) + 1e-9)
    drift = observe.centre_of_mass(b.positions())[0] - start
    assert np.abs(drift[:2]).max() < 1e-3
    assert abs(roll_deg(b)) < 0.1  # upright after 20 s: nothing breaks the symmetry


UNIFORM = P.replace(payload_share=0.0)  # the body's mass shared equally: the round tube's roll alone


def tilted(degrees):
    """The rest positions rolled about the tube's axis by ``degrees`` (right-handed about
    tail -> head, as observe.roll), the lowest point still touching."""
    a = math.radians(degrees)
    c = np.array([0.0, 0.0, P.radius + P.node_radius])
    rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    return (G.rest_positions - c) @ rot.T + c


def roll_deg(b):
    return math.degrees(observe.roll(G, b.positions())[0])


def test_a_tube_touching_at_its_crossings_alone_rolls_off_the_line_it_stands_on():
    """Why the contact includes the rings' arcs. Touching at its crossings only, the
    tube's section is the polygon of its two rings' nodes, 2n corners, which stands on a
    corner: every other ring's lowest node, the others' two lowest ones higher by
    R (1 - cos(pi / n)) = 3.4 mm. Nudged by 0.5 degrees the round body without its arcs'
    contact rolls onto the polygon's side, half a corner on: 180 / (2 n) = 7.5 degrees
    (within 0.5: the ring's own give)."""
    g = build(UNIFORM.replace(arc_contact=False))
    b = Body(g, dt=SUBSTEP)
    b.reset(tilted(0.5))
    settle(b, 6.0)
    assert abs(roll_deg(b)) == pytest.approx(180 / (2 * P.strands), abs=0.5)


def test_a_round_tube_at_rest_stays_at_the_roll_it_is_put_down_at():
    """On its rings' arcs the round body is round, so on level ground and with its mass
    shared equally no roll is preferred: put down upright it stays upright (to 0.01
    degrees: rounding only), put down rolled by 2 degrees it stays rolled by 2 (within
    0.3, what the settling under its weight turns; a polygon would roll to 7.5, the test
    above; with the payload it rights itself, the weeble test below)."""
    for start, tolerance in ((0.0, 0.01), (2.0, 0.3)):
        b = Body(build(UNIFORM), dt=SUBSTEP)
        b.reset(tilted(start))
        settle(b, 6.0)
        assert roll_deg(b) == pytest.approx(start, abs=tolerance)


def test_a_round_tube_pushed_sideways_rolls_as_a_hoop_instead_of_sliding():
    """Where the turning round body's roll comes from: a round tube has no roll
    stiffness, so a sideways load rolls it like a wheel rather than sliding it. A
    sideways gravity g_y = 0.5 m/s^2 (a 2.9 degree cross-slope; friction holds up to
    mu g = 9.8) on the round body, drag off: a hoop of radius R (the nodes) rolling on
    R_c = R + node radius without slipping accelerates at g_y R_c^2 / (R_c^2 + R^2), and
    moves R_c sideways per radian rolled. After 0.6 s: the sideways move per radian
    within 10 % of R_c (the mesh's give); the acceleration at least 0.7 of the hoop's
    and not above it (the contact point, moved between two nodes each substep, takes
    about a sixth: 0.84 measured)."""
    p = UNIFORM.replace(drag=0.0)
    g = build(p)
    b = Body(g, dt=SUBSTEP)
    settle(b, 1.0)
    y0, roll0 = observe.centre_of_mass(b.positions())[0][1], observe.roll(g, b.positions())[0]
    gy, t = 0.5, 0.6
    b.set_gravity((0.0, gy, -9.81))
    settle(b, t)
    y = observe.centre_of_mass(b.positions())[0][1] - y0
    rolled = observe.roll(g, b.positions())[0] - roll0
    r_c = p.radius + p.node_radius
    hoop = 0.5 * gy * r_c ** 2 / (r_c ** 2 + p.radius ** 2) * t ** 2
    assert rolled < 0  # toward +y: the top leads (right-handed about +x)
    assert y / -rolled == pytest.approx(r_c, rel=0.1)
    assert 0.7 * hoop < y <= hoop


@pytest.mark.parametrize("share", [0.3, 0.5])
def test_a_payload_on_the_belly_gives_the_round_tube_the_roll_stiffness_of_a_weeble(share):
    """The round body with ``share`` of its mass along its belly: its centre of mass
    lies d below the axis, so it rights itself (put down rolled by 10 degrees, it rolls
    back to within 1 degree of upright in 6 s, where the slight flattening of its rings
    under the weight holds it: 0.05 and 0.02 degrees measured for shares 0.3 and 0.5, 0.2
    on the Jacobi body), and a sideways gravity g_y rolls it only to where the centre
    of mass is over the contact along the tilted gravity: a hoop rolling on a radius
    R_r over a cross-slope alpha = atan(g_y / g) rests at phi = alpha - asin(R_r sin(alpha)
    / d), counted from where it settled (d measured there). R_r is measured too, as the
    axis's sideways move per radian rolled: the mesh gives under the load, 0.93 of the
    contact radius R_c measured for both shares (the hoop-rolling test above: within 10 %);
    with R_c itself the formula overstates the roll by 14 %, the difference of two
    angles (0.05 and 0.14 rad) magnifying the radius's 7 %. With R_r: 1.055 and 0.956 of
    the formula measured for shares 0.3 and 0.5 (the Jacobi body at 0.25 ms: 0.97 and
    1.00; the magnification turns the 1 ms body's unconverged statics into these
    percent); bound 7 %."""
    p = P.replace(payload_share=share)
    g = build(p)
    b = Body(g, dt=SUBSTEP)
    b.reset(tilted(10.0))
    settle(b, 6.0)
    x = b.positions()
    roll0 = observe.roll(g, x)[0]
    assert abs(math.degrees(roll0)) < 1.0
    axis0 = observe.ring_centres(g, x)[0].mean(axis=0)
    d = axis0[2] - observe.centre_of_mass(x, g.node_mass)[0][2]
    assert d > 0.02  # a real offset: 2 cm or more below the axis
    gy = 0.5
    b.set_gravity((0.0, gy, -9.81))
    settle(b, 4.0)
    x = b.positions()
    rolled = observe.roll(g, x)[0] - roll0
    r_rolling = (observe.ring_centres(g, x)[0].mean(axis=0)[1] - axis0[1]) / -rolled
    assert r_rolling == pytest.approx(p.radius + p.node_radius, rel=0.1)
    alpha = math.atan2(gy, 9.81)
    weeble = alpha - math.asin(r_rolling * math.sin(alpha) / d)
    assert rolled == pytest.approx(weeble, rel=0.07)


def test_squeezed_sections_stay_round_under_the_weight():
    """The body's middle 12 rings fully squeezed (45 % narrower), 3 s: the mesh's
    hoop and bending stiffness hold them round against the body's weight; the rings of
    the wide ends keep the rest diameter. Bounds: height / width >= 0.9 (the soft body,
    ``SOFT_BODY``: 0.93 here, 0.47 crawling; mechanics/CALIBRATION.md), no node more than 1 mm
    inside its ring's convex hull, the end rings as wide as at rest to 0.2 % (the head's
    12-gon spans the diameter, the tail's, turned by half a node, 0.966 of it; with the
    disc caps both within 0.005 % measured, f64; 0.999 height / width)."""
    b = Body(G)
    circ = np.zeros((P.rings, P.strands))
    circ[8:20] = 1.0
    b.set_activation(circumferential=circ)
    settle(b, 3.0)
    height, width, dent = (a[0] for a in observe.ring_sections(G, b.positions()))
    middle = slice(10, 18)
    assert width[middle].max() < 0.6 * 2 * P.radius  # really squeezed
    assert (height[middle] / width[middle]).min() > 0.9
    assert dent[middle].max() < 1e-3
    rest_width = observe.ring_sections(G, G.rest_positions[None])[1][0]
    for end in (0, -1):
        assert abs(width[end] / rest_width[end] - 1) < 2e-3, (end, width[end], rest_width[end])


def test_the_end_rings_keep_their_rest_width_while_crawling():
    """The prescribed wave, 4 s: as an end ring touches down under its share of the
    weight its caps, stiff discs, hold it at its rest width: 0.04 % wider measured (f64),
    0.08 mm; bound 0.2 %, five times that (the caps over a quarter turn only: 1.8 %,
    mechanics/CALIBRATION.md, "End caps, one touch a ring, the actuators' lag")."""
    b = Body(G, ContactParams(mu_static=1.0, mu_kinetic=0.8))
    rest_width = observe.ring_sections(G, G.rest_positions[None])[1][0]
    widest = 0.0
    for k in range(400):
        b.set_activation(*prescribed.wave(P.rings, P.strands, 0.01 * k, 1.0, 0.67, 0.5))
        b.step(PER_10MS)
        width = observe.ring_sections(G, b.positions())[1][0]
        widest = max(widest, width[0] / rest_width[0], width[-1] / rest_width[-1])
    assert widest < 1.002, widest


def test_holds_still_on_a_slope_below_the_static_friction_angle():
    contact = ContactParams(mu_static=0.6, mu_kinetic=0.5)  # static angle 31 deg
    ground = terrain.slope(25.0)
    b = Body(G, contact, ground)
    b.reset(placed(G, ground, lift=0.0))
    settle(b, 4.0)  # the tube settles onto the slope (flattens under its weight) first
    start = b.positions()
    settle(b, 10.0)
    assert np.linalg.norm(b.positions() - start, axis=-1).max() < 1e-3


@pytest.mark.parametrize("angle,mu_s,mu_k,scale", [
    (35.0, 0.6, 0.4, 1.0), (50.0, 0.6, 0.4, 1.0),  # kinetic angle 21.8 deg
    # mu_s 0.8 would hold it (35 deg is under 38.7): on a patch of a quarter of that
    # friction it slides with mu_k 0.15, the per-place friction of the terrain
    (35.0, 0.8, 0.6, 0.25)])
def test_rigid_block_slides_with_the_coulomb_acceleration(angle, mu_s, mu_k, scale):
    contact = ContactParams(mu_static=mu_s, mu_kinetic=mu_k)
    ground = terrain.slope(angle)
    if scale != 1.0:  # the patch covers x in [-3, 1] m, where the block slides
        ground = terrain.Terrain(slope_x=ground.slope_x, heights=np.zeros((201, 101)), origin=(-3.0, -1.0),
                                 spacing=0.02, friction=np.full((201, 101), scale), kind="patch")
    g = block(P.replace(drag=0.0))  # the analytical case has no air drag
    b = Body(g, contact, ground)
    b.reset(placed(g, ground))
    settle(b, 0.05)
    t0, x0 = b.time, b.positions()[0].mean(axis=0)
    v0 = b.velocities()[0].mean(axis=0)
    settle(b, 0.5)
    t1, x1 = b.time, b.positions()[0].mean(axis=0)
    a = math.radians(angle)
    expected = 9.81 * (math.sin(a) - scale * mu_k * math.cos(a))
    downhill = np.array([-math.cos(a), 0.0, -math.sin(a)])
    travelled = float(np.dot(x1 - x0, downhill))
    measured = 2 * (travelled - float(np.dot(v0, downhill)) * (t1 - t0)) / (t1 - t0) ** 2
    assert measured == pytest.approx(expected, rel=0.05)


def momentum(b, g):
    return (g.node_mass[:, None] * b.velocities()[0]).sum(axis=0)


@pytest.mark.parametrize("payload_share", [0.0, 0.5])
def test_momentum_is_conserved_without_gravity_and_contact(payload_share):
    """Internal forces only (springs, actuators, damping): the total momentum is kept to
    rounding, with equal node masses and with half the mass on the belly's nodes (every
    projection and damping impulse weighted by its ends' inverse masses)."""
    g = build(P.replace(drag=0.0, payload_share=payload_share))  # air drag is an external force: off
    b = Body(g, gravity=(0, 0, 0))
    b.reset(ALOFT)
    rng = np.random.default_rng(0)
    b.set_velocities(0.05 * rng.normal(size=(1, g.n_nodes, 3)))
    p0 = momentum(b, g)
    circ, long = prescribed.wave(P.rings, P.strands, 0.0, 1.0, 0.67, 1.0)
    b.set_activation(circ, long)  # actuated, too: internal forces only
    settle(b, 1.0)
    assert np.abs(momentum(b, g) - p0).max() < 1e-10


def elastic_energy(b, g, x, squeeze=0.0, rest=None):
    """Potential energy of the springs as the integrator sees them: one XPBD projection
    per substep acts as a spring of stiffness omega / (alpha + (w_i + w_j) dt^2) (omega the
    Jacobi relaxation of the soft springs, 1 for the fibers' Gauss-Seidel); the xpbd
    solver's soft springs hold that stiffness at the Jacobi solver's substep whatever
    its own (mechanics/CALIBRATION.md, "A whole-body solve at 1 ms"). Its fibers, swept
    with them and far from converged (their stretch at 1 / compliance would count a
    thousand times the tension the sweeps apply), hold the energy of the tension their
    multipliers carry, compliance (lambda / dt^2)^2 / 2, the tension ``Body.spring_work``
    reads. Rest lengths under a uniform circumferential activation ``squeeze``, or
    ``rest`` (S,) as given."""
    p = g.params
    if rest is None:
        rest = g.rest_lengths.copy()
        rings = (g.kinds == RING) | (g.kinds == RING_BEND)
        rest[rings] *= 1 - p.squeeze_max * squeeze
        rho = 1 - p.squeeze_max * squeeze  # the fiber bending springs follow the braid's shape
        dz = math.sqrt(max(b.fiber_len ** 2 - (rho * b.fiber_chord) ** 2, 0.0))
        rest[g.kinds == FIBER_BEND] = math.sqrt(4 * dz * dz + (rho * b.bend_chord) ** 2)
    stretch = observe.spring_lengths(g, x)[0] - rest
    comp = np.array([p.fiber_compliance, p.fiber_bending_compliance, p.ring_compliance,
                     p.ring_bending_compliance, p.longitudinal_compliance])[g.kinds]
    comp[g.cap_chords] = p.end_cap_compliance
    fiber = g.kinds == FIBER
    omega = np.where(fiber, 1.0, p.jacobi_omega)
    dt = np.where(fiber | (p.solver != "xpbd"), b.dt, SOLVER_SUBSTEP["jacobi"])
    w = 1.0 / g.node_mass
    k = omega / (comp + (w[g.springs[:, 0]] + w[g.springs[:, 1]]) * dt ** 2)
    energy = 0.5 * k * stretch ** 2
    if b.fibers_swept:
        energy[fiber] = 0.5 * comp[fiber] * (b.lam.to_numpy()[0][fiber] / b.dt ** 2) ** 2
    return float(energy.sum())


def kinetic_energy(g, v):
    return float(0.5 * (g.node_mass[:, None] * v[0] ** 2).sum())


@pytest.mark.parametrize("solver, dt", [("jacobi", SOLVER_SUBSTEP["jacobi"]), ("xpbd", 1e-3), ("xpbd", 5e-4)])
def test_actuator_work_of_a_slow_squeeze_is_the_energy_it_stores(solver, dt):
    """Energy balance, free-floating, no drag or damping: squeezing every ring to half
    over 5 s and over 2 s costs the actuators the elastic energy the tube then holds
    (mostly in the longitudinal springs the braid stretches). The work is the tension
    the spring held times its rest length's change, a substep at a time
    (``Body.spring_work``); the tension after the change would add stiffness x change^2
    a substep (counted so: 22 % of E over 5 s and 11 % over 10 s with Jacobi, a lag's
    1 / T, and 3.2x E with xpbd at 1 ms and one sweep). Measured (f64): Jacobi -0.2 %
    (5 s) and +0.1 % (2 s); xpbd (four sweeps, the fibers in them) -0.9 % at 1 ms and
    -0.4 % at 0.5 ms, within 0.2 % over both ramps, so not the ramp's rate.
    Asserted: within 1 % for Jacobi, 3 % for xpbd (whose tension is its multipliers',
    while its soft springs' energy is read from the positions), and the two
    ramps within 0.5 % of each other (0.3 % measured, Jacobi), so no rate-dependent loss
    hides in it. The ring-matching solver's rings hold an energy of their own, which
    ``elastic_energy`` does not count (mechanics/CALIBRATION.md, "The solver")."""
    g = build(P.replace(drag=0.0, damping=0.0, solver=solver, soft_passes=SOLVER_PASSES[solver]))  # as a config gives them
    ratio = {}
    for ramp in (2, 5):
        b = Body(g, gravity=(0, 0, 0), dt=dt)
        b.reset(ALOFT)
        for k in range(100 * ramp):
            b.set_activation(circumferential=0.5 * (k + 1) / (100 * ramp))
            b.step(int(round(0.01 / dt)))
        settle(b, 1.0)
        x, v = b.positions(), b.velocities()
        stored = elastic_energy(b, g, x, squeeze=0.5) + kinetic_energy(g, v)
        assert stored > 0.1  # J: a real load, not a trivial balance
        ratio[ramp] = b.actuator_work()[0] / stored
    assert ratio[5] == pytest.approx(1.0, abs=0.01 if solver == "jacobi" else 0.03), ratio
    assert ratio[2] == pytest.approx(ratio[5], abs=0.005), ratio


def test_under_an_even_squeeze_the_circle_rule_gives_the_local_rule_rest_lengths_and_work():
    """``ring_bend_rest = "circle"`` puts each ring bending spring on the chord of its arc
    on the circle the squeezed ring closes on; under the same squeeze all round, that
    circle is the ring's rest circle scaled, as under the local rule: the rest lengths
    and the actuators' work the same to rounding (f64)."""
    runs = {}
    for rule in ("local", "circle"):
        b = Body(build(P.replace(ring_bend_rest=rule)), gravity=(0, 0, 0))
        b.reset(ALOFT)
        b.set_activation(circumferential=0.6, longitudinal=0.2)
        settle(b, 0.05)
        runs[rule] = b.rest_now.to_numpy()[0], b.actuator_work()[0], b.positions()
    (rest_l, work_l, x_l), (rest_c, work_c, x_c) = runs["local"], runs["circle"]
    assert work_l > 0.01 and work_c == pytest.approx(work_l, rel=1e-9)
    assert np.abs(rest_c - rest_l).max() < 1e-12 and np.abs(x_c - x_l).max() < 1e-9


def test_an_uneven_squeeze_leaves_the_rings_in_a_shape_they_can_take():
    """``ring_bend_rest = "circle"``, free-floating, no drag or damping: the command 0.4 (1
    + cos theta) on every ring (full at +y, none at -y: the turn's uneven squeeze, made
    large) ramped over 2 s, then 1 s held. The rest shape is one the ring can take: the
    ring springs and their bending springs end within 2 % of their rest lengths
    (measured 0.83 % and 0.14 %; under the local rule, whose stretches of ring each sit
    on a circle of their own radius, a shape that does not close, 21.6 % and 18.6 %:
    ``python studies/body/probe_bend_rest.py``). The actuators' positive work is at least
    the energy the tube then holds (measured 2.4x: the motors take no energy back, and
    some are driven back here)."""
    g = build(P.replace(drag=0.0, damping=0.0, ring_bend_rest="circle"))
    b = Body(g, gravity=(0, 0, 0))
    b.reset(ALOFT)
    theta = 2 * np.pi * (np.arange(P.strands) + 0.5) / P.strands  # the sectors' angles from +y
    for k in range(200):
        b.set_activation(circumferential=0.4 * (1 + np.cos(theta)) * (k + 1) / 200)
        settle(b, 0.01)
    settle(b, 1.0)
    x, rest = b.positions(), b.rest_now.to_numpy()[0]
    stretch = observe.spring_lengths(g, x)[0] / rest - 1
    for kind in (RING, RING_BEND):
        assert np.abs(stretch[g.kinds == kind]).max() < 0.02, kind
    stored = elastic_energy(b, g, x, rest=rest) + kinetic_energy(g, b.velocities())
    assert stored > 0.1 and b.actuator_work()[0] > stored  # J: a real load


def test_energy_never_increases_with_damping_and_no_actuation():
    b = Body(G, gravity=(0, 0, 0))
    b.reset(ALOFT)
    rng = np.random.default_rng(1)  # (the default drag is on: it only dissipates)
    b.set_velocities(0.2 * rng.normal(size=(1, G.n_nodes, 3)))
    energies = []
    for _ in range(200):
        settle(b, 0.005)
        v, x = b.velocities(), b.positions()
        energies.append(kinetic_energy(G, v) + elastic_energy(b, G, x))
    e = np.array(energies)
    assert e[-1] < 0.2 * e[0]  # it does dissipate
    # XPBD's energy is that of its constraints, which a single projection pass meets
    # only approximately: allow increases of 1e-6 of the initial energy between samples
    assert np.diff(e).max() < 1e-6 * e[0]


def test_no_tunnelling_through_a_step():
    """The body, its head at the face of a step of a quarter of its diameter, crawls onto
    it; no node ends up inside."""
    step = terrain.step(height=P.radius / 2, at_x=0.75)
    b = Body(G, ContactParams(mu_static=1.0, mu_kinetic=0.8), step)
    b.reset(placed(G, step, x=0.0))
    worst = 0.0
    for k in range(800):  # 8 s
        circ, long = prescribed.wave(P.rings, P.strands, 0.01 * k, 1.0, 0.67, 1.0)
        b.set_activation(circ, long)
        b.step(PER_10MS)
        x = b.positions()[0]
        gap = x[:, 2] - P.node_radius - step.height(x[:, 0], x[:, 1])
        worst = min(worst, gap.min())
    assert b.positions()[0][:, 0].max() > 0.8  # the head is on the step (0.82 m at 8 s)
    assert worst > -2e-3  # never deeper than 2 mm inside the ground (one step's correction)


@functools.lru_cache(maxsize=None)  # two tests read the same crawl
def crawl(amplitude=1.0, wavelength=0.67, frequency=0.5, mu=1.0, seconds=8.0, warmup=2.0, solver=P.solver) -> dict:
    """Prescribed wave toward the tail, sampled every 10 ms after ``warmup``: ``speed``
    (m/s, +x forward), the wave's speed ``V`` (m/s), the sections' strain along the body
    ``section`` (samples, rings - 1), the normal force per ring ``normal`` (samples,
    rings) and the commanded squeeze ``squeeze``; the body solved by ``solver`` at its
    substep."""
    g = G if solver == P.solver else build(P.replace(solver=solver))
    b = Body(g, ContactParams(mu_static=mu, mu_kinetic=0.8 * mu), dt=SOLVER_SUBSTEP[solver])
    settle(b, 0.5)
    section, normal, squeeze = [], [], []
    x_start = None
    for k in range(int(seconds / 0.01)):
        t = 0.01 * k
        circ, long = prescribed.wave(P.rings, P.strands, t, amplitude, wavelength, frequency)
        b.set_activation(circ, long)
        b.step(int(round(0.01 / b.dt)))
        if t >= warmup:
            x = b.positions()
            if x_start is None:
                x_start, t_start = observe.centre_of_mass(x)[0], b.time
            section.append(observe.section_strain(G, x)[0])
            normal.append(b.contacts()[1][0, :, 2].reshape(P.rings, P.strands).sum(axis=1))
            squeeze.append(circ[:, 0])
    speed = (observe.centre_of_mass(b.positions())[0][0] - x_start[0]) / (b.time - t_start)
    return dict(speed=speed, V=theory.wave_speed(wavelength * P.length, frequency), section=np.array(section),
                normal=np.array(normal), squeeze=np.array(squeeze))


def test_prescribed_wave_crawls_opposite_to_the_wave_at_the_theory_speed():
    """Within 15 % of eq. 3's no-slip speed from the rest length (the body's goal; 5.6 %
    short, measured: ``python studies/body/probe_slip.py``)."""
    c = crawl()
    assert c["speed"] > 0  # the wave runs to the tail, the body forward
    assert c["speed"] == pytest.approx(theory.predicted_speed(c["section"], c["V"]), rel=0.15)


def test_the_crawl_falls_short_of_eq_3_by_the_strain_it_stands_on_and_no_more():
    """The sections where one anchor hands the body on to the next are still strained by
    0.9 % (the wave's trough between two rings, the actuators' 50 ms lag): eq. 3 with
    that as its zero is the speed of a body that does not slip where it stands. Within
    1 %: 0.5 % faster measured (f64; the anchors drift forward by about 0.5 mm/s, and
    the standing strain is sampled every 10 ms); an anchor creeping back by a tenth of
    its slip each substep gives 1.2 % slower, and a strain measure off the sections'
    own misses it by far (mechanics/CALIBRATION.md, "The crawl against eq. 3"). The
    body as calibrated, on the Jacobi solver: the default xpbd at 1 ms is 1.1 % slower
    than this speed (measured), as an anchor creeping back would make it."""
    c = crawl(solver="jacobi")
    standing = theory.standing_strain(c["section"], c["normal"])
    assert 0 < standing < 0.2 * c["section"].mean()
    assert c["speed"] == pytest.approx(c["V"] * (c["section"].mean() - standing), rel=0.01)


def test_weight_rests_on_the_wide_sections():
    c = crawl(seconds=5.0)
    normal, squeeze = c["normal"], c["squeeze"]
    total = normal.sum()
    assert normal[squeeze > 0.5].sum() < 0.1 * total  # squeezed, thin sections are lifted
    assert normal[squeeze < 0.2].sum() > 0.6 * total


def test_direction_of_travel_does_not_depend_on_the_step():
    speeds = []
    for dt in (5e-4, DT_MAX):
        b = Body(G, ContactParams(mu_static=1.0, mu_kinetic=0.8), dt=dt)
        x0 = observe.centre_of_mass(b.positions())[0]
        n = int(round(0.01 / dt))
        for k in range(400):
            b.set_activation(*prescribed.wave(P.rings, P.strands, 0.01 * k, 1.0, 0.67, 1.0))
            b.step(n)
        speeds.append((observe.centre_of_mass(b.positions())[0][0] - x0[0]) / 4.0)
    assert min(speeds) > 0.03  # both forward, at several cm/s
    assert max(speeds) < 1.5 * min(speeds)


def test_100k_substeps_of_full_actuation_keep_the_body_within_its_physical_bounds():
    """100k substeps (25 s) of the strongest wave, its pattern jumping every 1,000: a
    stable integrator keeps, after every jump's 1,000 substeps, each node slower than
    twice the fastest the actuators move one (a full squeeze's jump: squeeze_max R /
    actuator_tau = 0.9 m/s at the start of its lag; 1.12 m/s measured, the crawl's own
    motion on top; energy pumped in by the integrator would show as speed), each
    ring's radius within the actuators' range (from (1 - squeeze_max) of the rest
    radius to the rest radius, 5 mm either way for the mesh's give), the body no longer
    than one of its inextensible helical fibers, and no node more than 2 mm under the
    ground."""
    b = Body(G, ContactParams(mu_static=1.0, mu_kinetic=0.8))
    fastest = 2 * P.squeeze_max * P.radius / P.actuator_tau
    fibers = G.kinds == FIBER
    strand = G.rest_lengths[fibers].sum() / (fibers.sum() / (P.rings - 1))  # one helix's length
    for k in range(100):  # 100 x 1,000 substeps
        b.set_activation(*prescribed.wave(P.rings, P.strands, 0.37 * k, 1.0, 0.67, 1.0))
        b.step(1000)
        x = b.positions()[0]
        assert np.all(np.isfinite(x)) and np.linalg.norm(b.velocities()[0], axis=1).max() < fastest, k
        rings = x.reshape(P.rings, P.strands, 3)
        centres = rings.mean(axis=1)
        radius = np.linalg.norm(rings - centres[:, None], axis=2).mean(axis=1)
        assert (1 - P.squeeze_max) * P.radius - 5e-3 < radius.min() and radius.max() < P.radius + 5e-3, k
        assert np.linalg.norm(centres[0] - centres[-1]) < strand, k
        assert x[:, 2].min() > -2e-3, k


@pytest.mark.parametrize("kw,name", [
    (dict(length=0.0), "length"), (dict(radius=-1.0), "radius"), (dict(strands=4), "strands"),
    (dict(strands=13), "strands"), (dict(rings=3), "rings"), (dict(mass=0), "mass"),
])
def test_bad_geometry_names_the_parameter(kw, name):
    """As a config file names it (body.KEY), and as the user's input (exit 2), not a bug."""
    from wormfield.errors import ConfigError

    with pytest.raises(ConfigError, match=f"^body.{name} = "):
        BodyParams(**kw)


@pytest.mark.parametrize("angle", [0.0, 90.0, -5.0, 120.0])
def test_braid_angle_outside_0_90_is_refused(angle):
    with pytest.raises(ValueError, match="braid_angle_deg"):
        BodyParams.from_braid_angle(angle)


def test_braid_angle_sets_the_rings():
    assert BodyParams.from_braid_angle(45.0).braid_angle_deg == pytest.approx(45.0, abs=2.0)


def test_step_beyond_the_stable_range_names_the_bound():
    with pytest.raises(ValueError, match=f"dt = 0.01: must be in \\(0, {DT_MAX}\\]"):
        Body(G, dt=0.01)


def test_bad_activation_is_refused():
    b = Body(G)
    with pytest.raises(ValueError, match="circumferential activation: values must be in"):
        b.set_activation(circumferential=1.5)
    with pytest.raises(ValueError, match="longitudinal activation has shape"):
        b.set_activation(longitudinal=np.zeros((3, 3)))


def test_worms_of_a_batch_are_independent_and_equal_to_single_runs():
    """Three worms with different commands in one batch (on the CPU each worm is a task
    of its own, wormfield/device.py) end where three single-worm bodies end: bit for bit,
    since each worm's arithmetic is the same serial sequence."""
    squeeze = [0.2, 0.6, 1.0]
    batch = Body(G, batch=3)
    batch.reset(placed(G, terrain.flat()))
    wave = [prescribed.wave(P.rings, P.strands, 0.0, a, 0.35, 1.0, 0.3) for a in squeeze]
    batch.set_activation(np.stack([w[0] for w in wave]), np.stack([w[1] for w in wave]))
    batch.step(300)
    for k, a in enumerate(squeeze):
        one = Body(G)
        one.reset(placed(G, terrain.flat()))
        one.set_activation(*wave[k])
        one.step(300)
        assert np.array_equal(one.positions()[0], batch.positions()[k])
    assert not np.allclose(batch.positions()[0], batch.positions()[2])  # the commands mattered


def test_the_interleaved_mirrored_fiber_sweeps_equal_two_sweeps_in_numpy():
    """The fibers' two Gauss-Seidel sweeps (the solve order and its mirror image, from the
    same start, averaged), which the kernel runs interleaved on two position buffers,
    against a NumPy Gauss-Seidel that runs them one after the other, on a body with half
    its mass on the belly (each end moved by its inverse mass over w_i + w_j + alpha):
    the same to f64 rounding (1e-14 m on a 0.7 m body)."""
    import taichi as ti

    @ti.data_oriented
    class FibersOnly(Body):
        @ti.kernel
        def fibers(self, alpha: float):
            for _ in range(1):
                self.fibers_mirrored(0, alpha)

    g = build(P.replace(payload_share=0.5))
    b = FibersOnly(g)
    x0 = g.rest_positions + np.random.default_rng(3).normal(0.0, 2e-3, g.rest_positions.shape)
    b.reset(x0)
    alpha = 300.0  # 1 / (kg): about the inverse masses' size, so that it matters
    b.fibers(alpha)

    nsoft = g.n_springs - len(g.fiber_mirror)
    fibers = g.springs[nsoft:]
    rest = g.rest_lengths[nsoft:]
    w = 1.0 / g.node_mass

    def sweep(x, order):
        for _ in range(P.fiber_passes):
            for c in order:
                i, j = fibers[c]
                d = x[i] - x[j]
                length = np.linalg.norm(d)
                corr = ((rest[c] - length) / ((w[i] + w[j] + alpha) * length)) * d
                x[i] += w[i] * corr
                x[j] -= w[j] * corr
        return x

    forward = sweep(x0.copy(), range(len(fibers)))
    mirrored = sweep(x0.copy(), g.fiber_mirror)
    np.testing.assert_allclose(b.positions()[0], 0.5 * (forward + mirrored), rtol=0, atol=1e-14)


def test_a_right_turn_is_the_mirror_image_of_a_left_turn():
    """Body, commands and flat ground are symmetric under y -> -y, so a worm given the
    prescribed turn of bias -0.3 must move as the mirror image of one given +0.3: node
    (k, j) <-> (k, n/2 - j - k mod 2), y negated. This holds only if each actuated spring
    takes its command at its own angle (half the rings' springs lie between two sectors,
    geometry._sector_position) and the fibers' two sweeps are mirror images under
    y -> -y. The two runs differ only by rounding (f64), which the contacts' stick and
    slip amplify by jumps: measured 2e-15 m after 0.1 s, 2e-13 m at 2.3 s, 5e-9 m at
    2.8 s and 4e-6 m at 3 s (with the fibers in the lattice's order instead of by
    colour, 3e-10 m from the start and 5e-8 m at 3 s), so 2e-5 m against a sideways
    drift of centimetres (the asymmetries this test was written against were 5 cm).
    Then one substep from a state and from its image: the same to f64 rounding
    (1e-14 m)."""
    n, image = P.strands, G.mirror_nodes
    b = Body(G, ContactParams(mu_static=1.0, mu_kinetic=0.8), batch=2)
    start = placed(G, terrain.flat())
    b.reset(np.stack([start, start]))
    for step in range(300):
        turns = [prescribed.turn(P.rings, n, 0.01 * step, 1.0, 0.67, 1.0, bias) for bias in (0.3, -0.3)]
        b.set_activation(np.stack([t[0] for t in turns]), np.stack([t[1] for t in turns]))
        b.step(PER_10MS)
    left, right = b.positions()
    flip = np.array([1.0, -1.0, 1.0])
    assert observe.centre_of_mass(left[None])[0][1] - start[:, 1].mean() > 0.01  # it turned left
    assert np.abs(left - right[image] * flip).max() < 2e-5
    v = b.velocities()[0]
    b.reset(np.stack([left, left[image] * flip]))  # one substep from a state and its image
    b.set_velocities(np.stack([v, v[image] * flip]))
    b.set_activation(np.stack([t[0] for t in turns]), np.stack([t[1] for t in turns]))
    b.step(1)
    left, right = b.positions()
    assert np.abs(left - right[image] * flip).max() < 1e-14


def test_a_free_body_under_a_uniform_squeeze_does_not_roll():
    """A one-way Gauss-Seidel sweep's residual is chiral and spins the tube (about 20
    rad/s in 2 s: mechanics/CALIBRATION.md); the mirrored second sweep cancels it. In the
    air, no gravity, full squeeze for 4 s: roll below 1e-6 deg (a left/right-symmetric
    solver leaves rounding only, 6e-10 deg; a top/bottom mirror instead, 1.2e-3)."""
    b = Body(G, gravity=(0.0, 0.0, 0.0))
    b.reset(ALOFT)
    b.set_activation(*prescribed.uniform(P.rings, P.strands, 1.0))
    settle(b, 4.0)
    assert abs(np.degrees(observe.roll(G, b.positions())[0])) < 1e-6
