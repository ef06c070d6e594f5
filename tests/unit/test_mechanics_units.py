"""Geometry, terrain, theory and prescribed patterns against closed forms (NumPy only),
and the kernel's ground height against the NumPy terrain."""

import math

import numpy as np
import pytest

from wormfield.mechanics import prescribed, terrain, theory
from wormfield.mechanics.geometry import FIBER, LONG, RING, build, placed
from wormfield.mechanics.params import BodyParams, ContactParams


def test_lattice_counts_and_rest_lengths():
    p = BodyParams()
    g = build(p)
    n, R = p.strands, p.rings
    assert g.n_nodes == n * R
    assert (g.kinds == FIBER).sum() == 2 * n * (R - 1)  # two fibers from each node to the next ring
    assert (g.kinds == RING).sum() == n * R and (g.kinds == LONG).sum() == n * (R - 2)
    seg = math.hypot(p.ring_spacing, 2 * p.radius * math.sin(math.pi / (2 * n)))
    assert np.allclose(g.rest_lengths[g.kinds == FIBER], seg)
    # every node has exactly four fiber ends except on the end rings (two)
    ends = np.bincount(g.springs[g.kinds == FIBER].ravel(), minlength=g.n_nodes)
    assert set(ends[n:-n]) == {4} and set(ends[:n]) == {2}
    assert g.triangles.max() < g.n_nodes


@pytest.mark.parametrize("chords, spans", [("quarter", {3}), ("disc", {3, 4, 5})])
def test_the_end_caps_are_chords_across_the_end_rings_alone(chords, spans):
    """BodyParams.end_cap_chords: from every node of the two end rings a chord over a
    quarter turn (3 of 12 nodes), or over 3, 4 and 5 nodes for a disc (a chord over
    half a turn, 6, would be counted twice); each as long as the circle's chord, and
    given end_cap_compliance, not the rings' bending's."""
    from wormfield.mechanics.body import Body
    from wormfield.mechanics.geometry import RING_BEND

    p = BodyParams(end_cap_chords=chords, end_cap_compliance=7e-4, solver="jacobi")  # xpbd stores its effective ones
    g = build(p)
    n, R = p.strands, p.rings
    caps = g.springs[g.cap_chords]
    assert len(caps) == 2 * n * len(spans) and (g.kinds[g.cap_chords] == RING_BEND).all()
    ring = caps // n
    assert (ring[:, 0] == ring[:, 1]).all() and set(ring[:, 0]) == {0, R - 1}
    assert {int(min(d, n - d)) for d in (caps[:, 1] - caps[:, 0]) % n} == spans
    span = (caps[:, 1] - caps[:, 0]) % n
    assert np.allclose(g.rest_lengths[g.cap_chords], 2 * p.radius * np.sin(np.pi * span / n), rtol=1e-12)
    compliance = Body(g).compliance.to_numpy()
    assert (compliance[g.cap_chords] == 7e-4).all()
    assert (compliance[~g.cap_chords & (g.kinds == RING_BEND)] == p.ring_bending_compliance).all()
    assert not build(BodyParams(end_caps=False)).cap_chords.any()


def test_actuated_springs_and_nodes_take_their_sector_by_their_angle():
    """sector s centred at 2 pi (s + 0.5) / n: a spring's (sector_of + sector_frac) puts
    it at its ends' mean angle, a node's at its own; half of each lie between two
    sectors (frac 0.5), the rest on one (0)."""
    from wormfield.mechanics.geometry import node_angles

    p = BodyParams()
    g, n = build(p), p.strands
    theta = node_angles(p).ravel()
    actuated = g.sector_of >= 0
    ends = np.exp(1j * theta[g.springs[actuated]])
    midpoint = np.angle(ends.sum(axis=1))
    at = 2 * np.pi * (g.sector_of[actuated] + g.sector_frac[actuated] + 0.5) / n
    assert np.allclose(np.exp(1j * at), np.exp(1j * midpoint), atol=1e-12)
    node_at = 2 * np.pi * (g.node_sector + g.node_sector_frac + 0.5) / n
    assert np.allclose(np.exp(1j * node_at), np.exp(1j * theta), atol=1e-12)
    assert set(np.unique(g.sector_frac[actuated])) == {0.0, 0.5}
    assert np.mean(g.node_sector_frac == 0.5) == 0.5
    assert np.all(g.sector_of[g.kinds == FIBER] == -1)


def test_braid_angle_of_the_default_body():
    assert BodyParams().braid_angle_deg == pytest.approx(45.0, abs=1.0)


def test_bilinear_heightfield_and_plane():
    t = terrain.heightfield(np.array([[0.0, 1.0], [2.0, 3.0]]), origin=(0, 0), spacing=1.0)
    assert t.height(0.5, 0.5) == pytest.approx(1.5)
    assert t.height(1.0, 0.0) == pytest.approx(2.0)
    assert t.height(5.0, 5.0) == 0.0  # outside the grid
    s = terrain.slope(30.0, direction_deg=90.0)
    assert s.height(0.0, 1.0) == pytest.approx(math.tan(math.radians(30)))
    assert s.height(1.0, 0.0) == pytest.approx(0.0, abs=1e-12)


def test_generators_have_the_asked_shape():
    st = terrain.step(height=0.05, at_x=1.0)
    assert st.height(0.9, 0.0) == 0.0 and st.height(1.1, 0.0) == pytest.approx(0.05)
    r = terrain.rough(rms=0.01, seed=3)
    assert r.heights.std() == pytest.approx(0.01, rel=1e-6)
    c = terrain.channel(width=0.4, wall=0.15)
    assert c.height(1.0, 0.0) == 0.0 and c.height(1.0, 0.5) == pytest.approx(0.15)
    with pytest.raises(ValueError, match="slope angle_deg = 85"):
        terrain.slope(85.0)


def test_a_right_bend_is_the_left_ones_mirror_image_and_rough_ground_fades_out():
    left = terrain.bend(width=0.4, wall=0.15, radius=0.5, at_x=0.8, angle_deg=120.0)
    right = terrain.bend(width=0.4, wall=0.15, radius=0.5, at_x=0.8, angle_deg=-120.0)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-0.5, 2.0, 500), rng.uniform(-0.5, 2.0, 500)
    # to rounding: the mirrored grid's origin is -y_max, its cells' offsets computed anew
    np.testing.assert_allclose(right.height(x, -y), left.height(x, y), rtol=0, atol=1e-12)
    assert terrain.bend_point(0.5, 0.8, -60.0) == pytest.approx((0.8 + 0.5 * math.sin(math.radians(60)), -0.25))
    path, end = terrain.bend_centreline(0.5, 0.8, -120.0)
    assert right.height(*path.T).max() == 0.0  # the centreline is floor all along
    assert end == pytest.approx(1.8 + 0.5 * math.radians(120))
    r = terrain.rough(rms=0.02, correlation=0.05, seed=1, end_x=1.0)
    assert r.height(1.0, 0.0) == 0.0 and np.all(r.height(np.full(50, 1.5), np.linspace(-1, 1, 50)) == 0.0)
    assert r.height(np.linspace(0.0, 0.9, 400), np.zeros(400)).std() > 0.01  # rough up to the fade


def test_bend_channel_follows_its_arc():
    """90-degree bend of radius 1.4 m starting at x = 0.8: the floor is along the
    centreline (straight, on the arc, after it), the walls a width/2 off it."""
    b = terrain.bend(width=0.4, wall=0.15, radius=1.4, at_x=0.8, angle_deg=90.0)
    for a in (0.0, 30.0, 60.0, 90.0):  # on the centreline of the arc
        x, y = terrain.bend_point(1.4, 0.8, a)
        assert b.height(x, y) == 0.0
        # 0.3 m toward the arc's centre (inside the turn) is wall
        c = np.array([0.8, 1.4])
        p = np.array([x, y]) + 0.3 * (c - np.array([x, y])) / 1.4
        assert b.height(*p) == pytest.approx(0.15)
    assert b.height(0.0, 0.0) == 0.0 and b.height(0.0, 0.3) == pytest.approx(0.15)  # first straight
    assert b.height(2.2, 2.5) == 0.0 and b.height(2.5, 2.5) == pytest.approx(0.15)  # after: along +y
    assert terrain.bend_point(1.4, 0.8, 90.0) == pytest.approx((2.2, 1.4))


def test_friction_patch_and_bumps_trough():
    f = terrain.patch(scale=0.25, at_x=0.8, length=0.6)
    assert f.friction_scale(1.0, 0.3) == 0.25 and f.friction_scale(0.5, 0.0) == 1.0
    assert f.friction_scale(1.5, 0.0) == 1.0 and f.friction_scale(50.0, 0.0) == 1.0  # outside the grid
    assert np.all(f.heights == 0.0)
    bumps = terrain.bumps(height=0.02, wavelength=0.25, end_x=1.0)
    for y in (0.0, 0.07, -0.3):  # ridges across the path: the same along every line of travel
        assert bumps.height(0.875, y) == pytest.approx(0.02, rel=0.02)  # a crest (bilinear on 2 cm cells)
        # a trough, to the bilinear cells: H/2 (1 - cos(k 1 cm)) = 0.3 mm between nodes
        assert bumps.height(0.75, y) == pytest.approx(0.0, abs=4e-4)
    assert bumps.height(1.0, 0.0) == pytest.approx(0.0, abs=1e-12) and bumps.height(1.3, 0.0) == 0.0  # ends in a trough
    with pytest.raises(ValueError, match="friction: must be"):
        terrain.heightfield(np.zeros((3, 3)), friction=np.ones((2, 2)))


def test_placed_body_touches_the_slope():
    p = BodyParams()
    g = build(p)
    s = terrain.slope(20.0)
    x = placed(g, s, x=0.3)
    gap = x[:, 2] - p.node_radius - s.height(x[:, 0], x[:, 1])
    assert gap.min() == pytest.approx(0.0, abs=1e-12)
    axis = x[g.head_nodes].mean(0) - x[g.tail_nodes].mean(0)
    assert math.degrees(math.atan2(axis[2], axis[0])) == pytest.approx(20.0, abs=1e-6)


def test_theory_for_a_constant_strain_wave():
    eps0, V = 0.1, 0.3
    eps = lambda s: np.full_like(np.asarray(s, float), eps0)
    t = np.array([0.0, 1.0, 2.5])
    assert np.allclose(theory.head_displacement(eps, V, t), eps0 * V * t)
    assert np.allclose(theory.head_velocity(eps, V, t), eps0 * V)
    assert np.allclose(theory.ground_reaction(eps, 2.0, V, t), 2.0 * V ** 2 * eps0)


def test_the_standing_strain_is_read_where_both_rings_of_a_section_carry_weight():
    """Three rings: weight on rings 0 and 1 only (2 N and 1 N) weighs section 0 by 1 N and
    section 1 by none; a second sample with rings 1 and 2 (1 N each) weighs section 1."""
    section = np.array([[0.01, 0.5], [0.3, 0.02]])
    normal = np.array([[2.0, 1.0, 0.0], [0.0, 1.0, 1.0]])
    assert theory.standing_strain(section, normal) == pytest.approx((0.01 + 0.02) / 2, rel=1e-12)


def test_theory_for_a_sine_wave():
    lam, V, a = 0.5, 0.2, 0.1
    k = 2 * math.pi / lam
    eps = lambda s: a * (1 - np.cos(k * s))
    deps = lambda s: a * k * np.sin(k * s)
    t = np.linspace(0, 5, 11)
    # P = a (tV - sin(k tV) / k)
    assert np.allclose(theory.head_displacement(eps, V, t), a * (t * V - np.sin(k * t * V) / k), atol=1e-9)
    assert np.allclose(theory.head_acceleration(deps, V, t), -V ** 2 * a * k * np.sin(-k * t * V))
    assert theory.predicted_speed(eps(np.linspace(0, lam, 10001)[:-1]), V) == pytest.approx(a * V, rel=1e-6)
    assert theory.slip(0.8, 1.0) == pytest.approx(0.2)


def test_prescribed_patterns():
    c, l = prescribed.uniform(10, 12, 0.7)
    assert np.all(c == 0.7) and np.all(l == 0)
    c0, _ = prescribed.wave(28, 12, 0.0, 1.0, 0.5, 1.0)
    assert c0.min() == pytest.approx(0.0) and c0.max() == pytest.approx(1.0, abs=0.02)
    # the wave moves toward the tail at f lambda = 0.5 body lengths / s: after 2/27 s it
    # has moved one ring (1/27 body lengths), so each ring has what the one before had
    c1, _ = prescribed.wave(28, 12, 2 / 27, 1.0, 0.5, 1.0)
    np.testing.assert_allclose(c1[1:], c0[:-1], atol=1e-12)
    assert c0[0, 0] == 0.0  # the head starts uncontracted (phase 0)
    ct, _ = prescribed.turn(28, 12, 0.0, 1.0, 0.5, 1.0, bias=1.0)
    ang = prescribed.sector_angles(12)
    left, right = np.cos(ang) > 0.5, np.cos(ang) < -0.5
    assert ct[:, left].sum() < ct[:, right].sum()  # a left turn squeezes the right side more
    with pytest.raises(ValueError, match="amplitude = 1.5"):
        prescribed.wave(28, 12, 0.0, 1.5, 0.5, 1.0)


def test_contact_parameters_validated():
    with pytest.raises(ValueError, match="mu_kinetic = 0.9: must be <= mu_static"):
        ContactParams(mu_static=0.5, mu_kinetic=0.9)


def test_grid_maps_preserve_constants_and_agree_with_the_device_coupling():
    from wormfield.coupling import FieldToBody
    from wormfield.fields import FieldParams, NeuralField
    from wormfield.mechanics.body import Body
    from wormfield.sensors import GridMap

    p = BodyParams()
    g = build(p)
    grid = GridMap(150, 8, p.rings, p.strands)
    ones = np.ones((1, 150, 8))
    assert np.allclose(grid.to_body(ones), 1.0) and np.allclose(grid.to_field(np.ones((1, 28, 12))), 1.0)
    f, b = NeuralField(FieldParams(n_circ=8)), Body(g)
    f.set_descending(1.3, 0.7)
    f.step(300)
    expect_c = np.clip(grid.to_body(f.read("circumferential", "E")), 0, 1)
    expect_l = np.clip(grid.to_body(f.read("longitudinal", "E")), 0, 1)
    assert expect_c.max() > 0.5
    for by_worm in (True, False):  # the CPU's loop, and a GPU's (a thread a body cell)
        coupling = FieldToBody(f, b, grid)
        coupling.by_worm = by_worm
        b.set_activation(np.zeros((p.rings, p.strands)), np.zeros((p.rings, p.strands)))
        coupling.apply()
        assert np.abs(b.cmd_c.to_numpy() - expect_c).max() < 1e-12
        assert np.abs(b.cmd_l.to_numpy() - expect_l).max() < 1e-12


@pytest.mark.parametrize("head, tail", [(20, 20), (30, 12)])
def test_a_field_margin_puts_the_body_between_the_margins(head, tail):
    """control.field_margin_head h and _tail t: field cell i sits at (i + 0.5 - h) / (n - h
    - t) of the body, so a field linear in its cell index reaches ring k as h - 0.5 + k (n
    - h - t) / (rings - 1) exactly (linear interpolation of a linear profile); rings to
    field: linear inside the body, the end rings' values over the margins; no margin is
    the plain map."""
    from wormfield.sensors import GridMap

    n, rings = 190, 28
    grid = GridMap(n, 1, rings, 12, margin=head, margin_tail=tail)
    on_body = n - head - tail
    ring_pos = grid.to_body_axial @ np.arange(n, dtype=float)
    assert np.allclose(ring_pos, head - 0.5 + np.arange(rings) * on_body / (rings - 1), atol=1e-12)
    assert np.allclose(grid.to_body_axial[:, :head - 1], 0) and np.allclose(grid.to_body_axial[:, n - tail + 1:], 0)
    cells = grid.to_field_axial @ np.arange(rings, dtype=float)  # ring index at each cell
    body = slice(head, n - tail)
    expect = np.clip((np.arange(n) + 0.5 - head) / on_body * (rings - 1), 0, rings - 1)
    assert np.allclose(cells, expect, atol=1e-12)
    assert np.all(cells[:head] == 0) and np.all(cells[n - tail:] == rings - 1) and np.all(np.diff(cells[body]) > 0)
    plain = GridMap(150, 8, rings, 12)
    assert np.array_equal(GridMap(150, 8, rings, 12, margin=0).to_body_axial, plain.to_body_axial)
    assert np.array_equal(GridMap(n, 8, rings, 12, margin=20).to_body_axial,
                          GridMap(n, 8, rings, 12, margin=20, margin_tail=20).to_body_axial)
    with pytest.raises(ValueError, match="margin = 75"):
        GridMap(150, 8, rings, 12, margin=75)
    with pytest.raises(ValueError, match="margin_tail = 100"):
        GridMap(150, 8, rings, 12, margin=49, margin_tail=100)


@pytest.mark.parametrize("n_circ", [8, 12, 7])
def test_the_mirrored_feedback_keeps_top_and_bottom_and_drops_left_and_right(n_circ):
    """sensors.around: a reading y + z around the body (cos a + sin a at angle a from +y,
    the left side, through +z) is injected as itself ("local"), as its part symmetric
    under y -> -y, z ("mirror": exactly where every column's image is a column, even
    n_circ; linear interpolation between the two nearest columns otherwise, within
    1 - cos(pi / n) of the 'half-way' column's reading), and as each ring's mean, 0
    ("mean"). Gains 1 into Ip, strain only."""
    from wormfield.sensors import GridMap, SensorFeedback, SensorParams

    a = 2 * np.pi * (np.arange(n_circ) + 0.5) / n_circ  # the same angles for sectors and columns
    grid = GridMap(40, n_circ, 10, n_circ)
    reading = np.broadcast_to(np.cos(a) + np.sin(a), (2, 10, n_circ))

    def injected(around):
        gains = dict(strain_Ia=0.0, contact_Ia=0.0, contact_Ip=0.0, strain_Ip=1.0)
        fb = SensorFeedback(SensorParams(feedback=True, around=around, **gains), grid, 2, 0.01)
        return fb.injection(fb.read(reading, np.zeros((2, 10, n_circ), bool)))[1]

    assert np.allclose(injected("local"), np.cos(a) + np.sin(a), atol=1e-12)
    tol = 1e-12 if n_circ % 2 == 0 else 1 - np.cos(np.pi / n_circ)
    assert np.allclose(injected("mirror"), np.sin(a), atol=tol)
    assert np.allclose(injected("mean"), 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="around = 'ring'"):
        SensorParams(around="ring")


def test_the_blurred_readout_is_a_gaussian_along_the_body_then_the_grid_map():
    """control.readout_blur: the device's commands are the NumPy map of E blurred along
    the body (a row-normalised Gaussian, cut at 3 sd), clipped; a constant stays
    constant, a single cell spreads with the given sd; 0 is the plain map."""
    from wormfield.coupling import FieldToBody, blur_rows
    from wormfield.fields import FieldParams, NeuralField
    from wormfield.mechanics.body import Body
    from wormfield.sensors import GridMap

    def dense_blur(n, sd):  # the definition, written as a whole (n, n) matrix: a second implementation
        if sd == 0:
            return np.eye(n)
        d = np.arange(n)[:, None] - np.arange(n)[None, :]
        g = np.where(np.abs(d) <= int(np.ceil(3 * sd)), np.exp(-0.5 * (d / sd) ** 2), 0.0)
        return g / g.sum(axis=1, keepdims=True)

    blur = blur_rows(np.eye(150), 10.0)  # the device's map read through the identity: the blur itself
    assert np.allclose(blur.sum(axis=1), 1.0) and np.array_equal(blur_rows(np.eye(150), 0.0), np.eye(150))
    spread = blur[75]
    assert abs(np.sqrt((spread * (np.arange(150) - 75) ** 2).sum()) - 10.0) < 0.3  # sd, less the 3-sd cut
    assert np.count_nonzero(spread) == 61
    for sd in (0.0, 1.3, 10.0):  # the banded form against the dense definition
        W = GridMap(150, 8, 28, 12, margin=20).to_body_axial
        assert np.abs(blur_rows(W, sd) - W @ dense_blur(150, sd)).max() < 1e-15  # rounding of a 61-term sum
    p = BodyParams()
    grid = GridMap(150, 8, p.rings, p.strands)
    f, b = NeuralField(FieldParams(n_circ=8)), Body(build(p))
    f.set_descending(1.3, 0.7)
    f.step(300)
    coupling = FieldToBody(f, b, grid, blur=10.0)
    coupling.apply()
    for name, cmd in (("circumferential", b.cmd_c), ("longitudinal", b.cmd_l)):
        E = f.read(name, "E")
        expect = np.clip(np.stack([grid.to_body_axial @ blur @ e @ grid.to_body_circ.T for e in E]), 0, 1)
        assert np.abs(cmd.to_numpy() - expect).max() < 1e-12
        assert np.abs(expect - np.clip(grid.to_body(E), 0, 1)).max() > 0.1  # the blur changed it
    assert coupling.taps > 4 and FieldToBody(f, b, grid).taps == 4


def test_a_snapshot_holds_what_the_single_reads_return():
    from wormfield.mechanics.body import Body

    g = build(BodyParams())
    b = Body(g, batch=2)
    b.reset(placed(g, terrain.flat()))
    rng = np.random.default_rng(0)
    b.set_activation(rng.uniform(0, 1, (2, g.grid[0], g.grid[1])), rng.uniform(0, 1, (2, g.grid[0], g.grid[1])))
    b.step(50)
    s = b.snapshot()
    contact, fn, ft = b.contacts()
    assert contact.any() and s["in_contact"].dtype == bool
    for key, want in (("x", b.positions()), ("in_contact", contact), ("contact_share", b.contact_share.to_numpy()),
                      ("f_normal", fn), ("f_friction", ft),
                      ("cmd_c", b.cmd_c.to_numpy()), ("cmd_l", b.cmd_l.to_numpy()), ("work", b.actuator_work())):
        assert np.array_equal(s[key], want), key


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, -75.0, 150.0])
def test_roll_reads_a_rotation_about_the_body_axis(angle_deg):
    """observe.roll: the rest body rotated rigidly about its axis by a known angle (and
    turned in the plane, which must not matter) reads that angle, right-handed about
    tail -> head."""
    from wormfield.mechanics import observe

    g = build(BodyParams())
    x = g.rest_positions.copy()
    centre = x.mean(axis=0)
    a = math.radians(angle_deg)
    # the head is at +x: a right-handed roll about +x turns +z toward -y
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    h = math.radians(40.0)
    rz = np.array([[math.cos(h), -math.sin(h), 0], [math.sin(h), math.cos(h), 0], [0, 0, 1]])
    y = (x - centre) @ rx.T @ rz.T + centre
    assert abs(observe.roll(g, x[None])[0]) < 1e-12
    assert observe.roll(g, y[None])[0] == pytest.approx(a, abs=1e-12)


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, -75.0, 150.0, 100.0])
def test_the_contacts_read_the_roll_to_within_half_a_strand_spacing(angle_deg):
    """sensors.orientation.contact_roll, a second reading of observe.roll: the rest body
    rolled rigidly and lying on the ground touches it with the nodes lowest in each
    ring (here: within a tenth of the radius of the lowest); their rest angles say the
    roll to within half the angle between strands (15 degrees for 12; the rings'
    alternate offsets halve it again, hence the bound is loose), with the same sign."""
    from wormfield.mechanics import observe
    from wormfield.sensors.orientation import contact_roll

    p = BodyParams()
    g = build(p)
    x = g.rest_positions.copy()
    centre = x.mean(axis=0)
    a = math.radians(angle_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    y = (x - centre) @ rx.T + centre
    touching = y[:, 2] < y[:, 2].min() + 0.1 * p.radius
    sensed = contact_roll(g, touching[None])[0]
    err = math.remainder(sensed - observe.roll(g, y[None])[0], 2 * math.pi)
    assert abs(err) <= 0.5 * (2 * math.pi / p.strands) + 1e-9, math.degrees(err)
    assert np.isnan(contact_roll(g, np.zeros((1, len(y)), bool))[0])  # touching nothing: no reading


def test_ring_sections_of_a_round_ring_and_of_one_with_a_node_pushed_in():
    """The rest tube: every ring (a regular polygon, symmetric under quarter turns) as
    high as wide, and no dent. One top node pushed 20 mm toward the centre: a dent of
    0.02 - R (1 - cos(2 pi / n)), its depth below the chord of its two neighbours."""
    from wormfield.mechanics import observe
    from wormfield.mechanics.geometry import build, node_angles
    from wormfield.mechanics.params import BodyParams

    p = BodyParams()
    g = build(p)
    x = g.rest_positions[None].copy()
    height, width, dent = observe.ring_sections(g, x)
    assert np.abs(height / width - 1).max() < 1e-12
    assert np.abs(dent).max() < 1e-12
    k = 10  # an even ring: a node at the top (theta = pi / 2)
    j = int(np.argmin(np.abs(node_angles(p)[k] - np.pi / 2)))
    x[0, k * p.strands + j, 2] -= 0.02
    expected = 0.02 - p.radius * (1 - np.cos(2 * np.pi / p.strands))
    assert observe.ring_sections(g, x)[2][0, k] == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("roll_deg", [0.0, 6.0, -10.0])
def test_a_ring_touching_between_two_nodes_is_read_by_both_by_their_nearness(roll_deg):
    """Body.contact_share: a ring's lowest point touches the ground between two nodes;
    each reads the share of the touch that its nearness gives it, linear in angle. The
    rest tube rolled by r and put down (then one substep): in the rings offset by half a
    strand (nodes at 255 + r and 285 + r degrees around from +y, the bottom at 270) the
    two lowest read (15 + r) / 30 and (15 - r) / 30. At r = 0 both read a half: the
    symmetric tube's touch is read as symmetric, not given to one node by rounding (a
    flag on the nearer node alone, ``in_contact``, gives it to one of the two, as
    rounding has it: a one-sided reading of a symmetric body, asserted here)."""
    from wormfield.mechanics.body import Body

    p = BodyParams()
    g = build(p)
    r = math.radians(roll_deg)
    x = placed(g, terrain.flat())
    c = x.mean(axis=0)
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    x = (x - c) @ rx.T + c
    x[:, 2] -= x[:, 2].min() - p.node_radius  # the lowest node on the ground
    b = Body(g, terrain=terrain.flat())
    b.reset(x)
    b.step(1)
    share = b.snapshot()["contact_share"][0].reshape(p.rings, p.strands)
    odd = share[1::2]
    n8, n9 = (15 + roll_deg) / 30, (15 - roll_deg) / 30
    # one substep of gravity moves the nodes by g dt^2 ~ 1e-6 m, turning the touching
    # point by ~1e-5 rad of the 0.52 rad between the nodes
    assert np.abs(odd[:, 8] - n8).max() < 1e-4 and np.abs(odd[:, 9] - n9).max() < 1e-4
    others = np.delete(odd, [8, 9], axis=1)
    assert others.max() == 0.0
    nearest = b.snapshot()["in_contact"][0].reshape(p.rings, p.strands)[1::2]
    if roll_deg:  # the nearer node alone
        assert (nearest[:, 8] == (roll_deg > 0)).all() and (nearest[:, 9] == (roll_deg < 0)).all()
    else:  # a tie: one node of the two, whichever rounding made nearer, never both
        assert (nearest[:, 8] != nearest[:, 9]).all()


def test_a_ring_sliding_with_its_lowest_point_beside_a_node_touches_the_ground_once():
    """Body.contact_ring_arcs: one touch a ring, on the arc holding its lowest point, in
    whatever order the ring's arcs are visited. The rest tube rolled by +-0.02 degrees puts
    the even rings' lowest point 35 um beside a node; pressed 2 mm into flat ground and
    sliding sideways at +-1 m/s, one substep's friction moves that node by about a
    quarter millimetre (the kinetic limit, mu_k times the depth), across the lowest point.
    Arcs projected one after another, each reading the one before's correction, then
    touch a second time on the node's other arc (a third node with a share, the shares
    summing to more than 1), in one direction of slide and not in its mirror image: the
    seam that parted a run on rough ground from its mirror image. One touch gives each
    touching ring two neighbouring nodes with shares summing to 1 exactly (wi + wj =
    1); the touch lifts the node beside it out of the ground, so it does not touch
    again on its own."""
    from wormfield.mechanics.body import Body

    p = BodyParams()
    g = build(p)
    cases = [(roll, vy) for roll in (0.02, -0.02) for vy in (1.0, -1.0)]
    start, velocity = [], []
    for roll_deg, vy in cases:
        r = math.radians(roll_deg)
        x = placed(g, terrain.flat())
        c = x.mean(axis=0)
        rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
        x = (x - c) @ rx.T + c
        x[:, 2] -= x[:, 2].min() - p.node_radius + 0.002  # 2 mm into the ground
        start.append(x)
        velocity.append(np.broadcast_to([0.0, vy, 0.0], x.shape))
    b = Body(g, terrain=terrain.flat(), batch=len(cases))
    b.reset(np.stack(start))
    b.set_velocities(np.stack(velocity))
    b.step(1)
    shares = b.snapshot()["contact_share"].reshape(len(cases), p.rings, p.strands)
    for case, share in zip(cases, shares):
        touching = share.sum(axis=1) > 0
        assert touching.all(), case
        for ring in share:
            nodes = np.nonzero(ring)[0]
            assert len(nodes) == 2 and nodes[1] - nodes[0] in (1, p.strands - 1), (case, nodes)
            assert abs(ring.sum() - 1.0) < 1e-12, (case, ring.sum())


def test_the_arcs_search_at_the_crossing_arcs_moves_as_the_search_at_every_arc():
    """Body.contact_ring_arcs takes the angles from the way down of the nodes of the arcs
    whose ends lie on either side of it (or on it) only; the search that takes every
    node's angle (``arc_angles_everywhere``, a second implementation) must find the same
    touches. Rough ground (2 cm rms) and a turn's uneven squeeze, one worm rolled by 7
    degrees, 0.5 s: the two bodies' nodes within 1e-9 m (f64: the angles are the same
    numbers, and the arcs crossing the way down the same arcs; what is left is
    compiled arithmetic that may round otherwise, 1e-14 m, grown by an unchaotic
    crawl's factor of ten or so a second)."""
    from wormfield.mechanics.body import Body

    class EveryArc(Body):
        arc_angles_everywhere = True

    p = BodyParams()
    g = build(p)
    ground = terrain.rough(rms=0.02, seed=4)
    r = math.radians(7.0)
    rolled = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    x0 = placed(g, ground)
    c = x0.mean(axis=0)
    start = np.stack([x0, (x0 - c) @ rolled.T + c + np.array([0.0, 0.0, 0.002])])
    bodies = [cls(g, terrain=ground, batch=2) for cls in (Body, EveryArc)]
    for b in bodies:
        b.reset(start)
    for k in range(50):
        cmd = prescribed.turn(p.rings, p.strands, 0.01 * k, 1.0, 0.67, 1.0, bias=0.6, reach=0.34)
        for b in bodies:
            b.set_activation(*cmd)
            b.step(10)
    assert bodies[0].contacts()[0].any()
    assert np.abs(bodies[0].positions() - bodies[1].positions()).max() < 1e-9


def test_a_reset_puts_the_body_at_rest_where_told():
    """After a run has moved, squeezed and touched, ``reset(positions)``: the positions
    given, every velocity, force, contact, command, activation and the work zero."""
    from wormfield.mechanics.body import Body

    g = build(BodyParams())
    b = Body(g)
    start = placed(g, terrain.flat())
    b.reset(start)
    b.set_activation(0.5, 0.2)
    b.step(2000)
    assert b.contacts()[0].any() and np.abs(b.velocities()).max() > 0 and b.actuator_work()[0] > 0
    there = start + np.array([0.5, -0.2, 0.0])
    b.reset(there)
    contact, fn, ft = b.contacts()
    assert np.array_equal(b.positions()[0], there) and b.time == 0.0
    assert not contact.any() and not b.contact_share.to_numpy().any()
    for name, a in (("v", b.velocities()), ("f_normal", fn), ("f_friction", ft), ("work", b.actuator_work()),
                    *((n, getattr(b, n).to_numpy()) for n in ("x_prev", "cmd_c", "cmd_l", "act_c", "act_l"))):
        if name == "x_prev":
            assert np.array_equal(a[0], there), name
        else:
            assert not np.any(a), name
