"""The sensors against hand-computed cases: the strain of a body with one gap between
rings widened by a known amount, the contact share of known nodes touching, each gain's
sign, and the delay to its exact number of control steps."""

import math

import numpy as np
import pytest

from wormfield.mechanics import observe
from wormfield.mechanics.geometry import build
from wormfield.mechanics.params import BodyParams
from wormfield.sensors import GridMap, SensorFeedback, SensorParams
from wormfield.sensors.params import GAINS

G = build(BodyParams())
RINGS, SECTORS = G.grid
H = G.params.ring_spacing


def test_a_widened_gap_strains_the_two_rings_whose_springs_cross_it():
    """Rings 0 .. c-1 moved d along the body: the longitudinal springs from ring c-2 to c
    and from c-1 to c+1 (reported at their middle rings c-1 and c) lengthen by d over
    their rest length 2h; every other one keeps its length."""
    c, d = 10, 0.004
    x = G.rest_positions.copy()
    x[:c * SECTORS, 0] += d
    e = observe.axial_strain(G, x[None])[0]
    expected = np.zeros((RINGS, SECTORS))
    expected[c - 1] = expected[c] = d / (2 * H)
    assert np.allclose(e, expected, atol=1e-12)  # f64 rounding of lengths of ~0.05 m


def test_a_uniform_stretch_is_read_everywhere():
    x = G.rest_positions.copy()
    x[:, 0] *= 1.03
    assert np.allclose(observe.axial_strain(G, x[None]), 0.03, atol=1e-12)


def test_the_sections_strain_is_along_the_body_where_the_surface_springs_read_more():
    """Ring c squeezed to half its radius: the sections on either side keep their length
    (0 along the body), while the longitudinal springs that end on it (from ring c - 2
    and to ring c + 2, reported at rings c - 1 and c + 1) run from radius R to R / 2 over
    2h and read sqrt((2h)^2 + (R/2)^2) / 2h - 1. A gap widened by d reads d / h on its
    own section alone."""
    c, d = 10, 0.004
    x = G.rest_positions.copy()
    ring = slice(c * SECTORS, (c + 1) * SECTORS)
    centre = x[ring].mean(axis=0)
    x[ring] = centre + 0.5 * (x[ring] - centre)
    assert np.allclose(observe.section_strain(G, x[None]), 0.0, atol=1e-12)
    surface = observe.axial_strain(G, x[None])[0]
    R = G.params.radius
    assert np.allclose(surface[[c - 1, c + 1]], math.hypot(2 * H, R / 2) / (2 * H) - 1, atol=1e-12)
    x = G.rest_positions.copy()
    x[:c * SECTORS, 0] += d
    expected = np.zeros(RINGS - 1)
    expected[c - 1] = d / H
    assert np.allclose(observe.section_strain(G, x[None])[0], expected, atol=1e-12)


def test_contact_is_the_share_of_the_nodes_near_each_cell_that_touch():
    """Ring 4 touching all round reads 1 there; one node of ring 6 touching reads 1 in its
    own sector when the ring's nodes sit on the sectors' angles, or 0.5 in the two
    sectors it sits between when they sit half-way."""
    touching = np.zeros(G.n_nodes, bool)
    touching[4 * SECTORS:5 * SECTORS] = True
    node = 6 * SECTORS + 3
    touching[node] = True
    c = observe.contact_fraction(G, touching[None])[0]
    assert np.all(c[4] == 1.0)
    s, f = G.node_sector[node], G.node_sector_frac[node]
    expected = np.zeros(SECTORS)
    if f == 0:
        expected[s] = 1.0
    else:  # half-way: each of the two sectors is shared by two nodes
        assert f == pytest.approx(0.5)
        expected[s] = expected[(s + 1) % SECTORS] = 0.5
    assert np.allclose(c[6], expected)
    others = [k for k in range(RINGS) if k not in (4, 6)]
    assert np.all(c[others] == 0.0)


def only(**given) -> SensorParams:
    """Feedback on with the gains given and every other gain 0 (not the calibrated
    defaults), contact read all round the body unless given."""
    return SensorParams(feedback=True, **{"contact_sensors": "everywhere", **{g: 0.0 for g in GAINS}, **given})


def _feedback(**gains):
    grid = GridMap(60, 4, RINGS, SECTORS)
    return SensorFeedback(only(**gains), grid, batch=1, control_dt=0.01), grid


@pytest.mark.parametrize("gain, target", [("strain_Ia", 0), ("strain_Ip", 1), ("contact_Ia", 0), ("contact_Ip", 1)])
def test_a_positive_gain_adds_input_to_its_population_only(gain, target):
    """A positive reading and a positive gain give a positive input (more inhibition:
    the input adds to that population's drive, fields/field.py) to the named
    population and nothing to the other."""
    fb, grid = _feedback(**{gain: 0.5})
    strain = np.full((1, RINGS, SECTORS), 0.02 if gain.startswith("strain") else 0.0)
    contact = np.full((1, RINGS, SECTORS), 1.0 if gain.startswith("contact") else 0.0)
    inj = fb.injection(fb.read(strain, contact))
    reading = 0.02 if gain.startswith("strain") else 1.0
    assert np.allclose(inj[target], 0.5 * reading) and np.all(inj[1 - target] == 0.0)


def test_input_to_ia_raises_ia_and_then_lowers_e():
    """The sign through the field (forward Euler, every population from the state before
    the step): with a positive input to Ia, after one step Ia is higher in every cell (the
    sigmoid rises strictly) and E the same; after a second, E is lower or equal in every
    cell and lower somewhere (Ia inhibits E through K_a)."""
    from wormfield.fields import FieldParams, NeuralField

    p = FieldParams(n_axial=60, n_circ=1)
    a, b = NeuralField(p), NeuralField(p)
    for f in (a, b):
        f.set_descending(1.4, 0.6)
    a.inject_inhibitory(0.5, 0.0)
    a.step(1), b.step(1)
    ia_a, ia_b = a.read("circumferential", "Ia"), b.read("circumferential", "Ia")
    assert np.all(ia_a > ia_b)
    assert np.array_equal(a.read("circumferential", "E"), b.read("circumferential", "E"))
    a.step(1), b.step(1)
    e_a, e_b = a.read("circumferential", "E"), b.read("circumferential", "E")
    assert np.all(e_a <= e_b + 1e-15) and np.any(e_a < e_b - 1e-6)


def test_the_delay_holds_an_injection_back_its_exact_number_of_control_steps():
    """delay 0.03 s at 10 ms control steps: the first three calls inject nothing, the
    fourth what was read at the first, and so on."""
    grid = GridMap(60, 4, RINGS, SECTORS)
    fb = SensorFeedback(only(strain_Ia=1.0, delay=0.03), grid, batch=1, control_dt=0.01)
    got = []
    for k in range(6):
        strain = np.full((1, RINGS, SECTORS), 0.01 * (k + 1))
        got.append(fb.injection(fb.read(strain, np.zeros((1, RINGS, SECTORS)))))
    assert got[:3] == [None, None, None]
    for k in range(3, 6):
        assert np.allclose(got[k][0], 0.01 * (k - 2))  # the reading of call k - 3


def test_flank_sensors_feel_a_wall_and_not_the_ground_under_the_belly():
    """``contact_sensors = "flanks"`` on 8 field columns (angles 22.5 + 45 j degrees from
    the left side, through the top): the bottom sectors touching (a tube on the ground)
    read nothing; the left sectors touching (a wall) read on the left flank, the columns
    at 22.5 degrees either side of the horizontal weighted cos 45 degrees, as
    "everywhere" reads them but for that weight."""
    grid = GridMap(60, 8, RINGS, SECTORS)
    flanks = SensorFeedback(SensorParams(feedback=True, contact_sensors="flanks"), grid, batch=1, control_dt=0.01)
    everywhere = SensorFeedback(SensorParams(feedback=True, contact_sensors="everywhere"), grid, batch=1,
                                control_dt=0.01)
    angle = np.degrees(2 * np.pi * (np.arange(SECTORS) + 0.5) / SECTORS)
    strain = np.zeros((1, RINGS, SECTORS))
    belly = np.broadcast_to(((angle > 225) & (angle < 315)).astype(float), (1, RINGS, SECTORS))
    assert everywhere.read(strain, belly)["contact"].max() > 0.5
    assert flanks.read(strain, belly)["contact"].max() < 1e-12
    wall = np.broadcast_to(((angle < 45) | (angle > 315)).astype(float), (1, RINGS, SECTORS))
    felt, full = flanks.read(strain, wall)["contact"], everywhere.read(strain, wall)["contact"]
    assert np.allclose(felt[..., [0, 7]], np.cos(np.radians(45)) * full[..., [0, 7]]) and full[..., [0, 7]].min() > 0.5
    assert np.all(felt[..., 1:7] <= 1e-12 + full[..., 1:7] * np.cos(np.radians(45)))


def test_an_unknown_contact_sensor_placement_is_refused():
    with pytest.raises(ValueError, match="contact_sensors = 'belly'.*'everywhere', 'flanks'"):
        SensorParams(contact_sensors="belly")
