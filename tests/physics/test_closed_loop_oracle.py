"""The closed loop against a second implementation of it: the NumPy reference field
(``fields/reference.py``), given each control step the descending weights and the
sensors' injection computed here from the body's state (hand-written, from the paper's
loop: strain and contact read at the step's start, times their gains, into Ia and Ip of
both groups, held for the step's field steps), must follow the Taichi field of the
coupled simulation step by step. And the neural crawl against the theory's no-slip
speed from its own measured wave and strain (eq. 3)."""

import numpy as np
import pytest

from wormfield import config
from wormfield.descending import per_column
from wormfield.fields.reference import ReferenceField
from wormfield.mechanics import observe, theory
from wormfield.simulation import Simulation
from tests.tolerances import TOL


def hand_injection(sim, x, in_contact):
    """(Ia, Ip) inputs on the field grid from one worm's body state, by the sensors'
    definition: the ring-to-ring strain and the share of each sector touching the
    ground, resampled onto the field's cells, times the config's gains."""
    p = sim.cfg.sensors
    strain = sim.grid.to_field(np.nan_to_num(observe.axial_strain(sim.geometry, x)))
    contact = sim.grid.to_field(observe.contact_fraction(sim.geometry, in_contact).astype(float))
    return p.strain_Ia * strain + p.contact_Ia * contact, p.strain_Ip * strain + p.contact_Ip * contact


@pytest.mark.parametrize("turn", [0.0, 0.6])
def test_the_coupled_field_follows_the_reference_fed_the_same_sensors(turn):
    """1 s of the default config with feedback on (the calibrated gains), straight and
    turning: after every control step the Taichi field equals the reference to the f64
    field-against-reference tolerance. A sign, gain, delay or ordering error in the loop
    (the injection one step late, into the wrong population or group, the weights of the
    wrong side) moves the field by far more: one step of a gain's input is ~1e-3."""
    cfg = config.load(None, ["sensors.feedback=true", f"descending.turn={turn}", "simulation.duration=1.0"])
    sim = Simulation(cfg)
    ref = ReferenceField(sim.field.params)
    ref.X[:] = sim.coupling.field_state()
    d = cfg.descending
    w_iae, w_ipe = per_column(dict(w_iae=d.w_iae, w_ipe=d.w_ipe, turn=turn, pitch=0.0), d.turn_gain,
                              cfg.fields.n_circ, d.turn_circ)
    ref.set_descending(w_iae[:, None, :], w_ipe[:, None, :])
    worst = 0.0
    for _ in range(100):
        state = sim.body.snapshot()
        ia, ip = hand_injection(sim, state["x"], state["in_contact"])
        for group in ("circumferential", "longitudinal"):
            ref.inject(group, "Ia", ia)
            ref.inject(group, "Ip", ip)
        sim.advance(1)
        ref.step(sim.field_steps)
        worst = max(worst, np.abs(sim.coupling.field_state() - ref.X).max())
    assert np.abs(ia).max() > 1e-3 and np.abs(ip).max() > 1e-3  # the sensors did inject
    assert worst < TOL["field_vs_reference_f64"], worst


def test_the_neural_crawl_goes_at_the_theorys_speed_from_its_own_wave_and_strain():
    """The default neural run, 12 s, the last 8 measured: its speed against eq. 3's
    no-slip speed from the strain wave measured on its own body (the strain of the rings
    along the body, averaged around, the end rings left out) and the wave speed measured
    from its squeeze (``Metrics.wave_speed``). Within 15 %, the bound the prescribed
    wave's crawl earned (tests/physics/test_body.py): the same contact physics."""
    from wormfield.metrics import Metrics

    cfg = config.load(None, ["simulation.duration=12.0"])
    sim = Simulation(cfg)
    metrics = Metrics(sim)
    strains, start = [], None
    for k in range(120):
        sim.advance(10)
        obs = sim.observe()
        metrics.add(obs)
        if sim.t > 4.0 - 1e-9:
            if start is None:
                start = (observe.centre_of_mass(obs.positions)[0], sim.t)
            strains.append(observe.axial_strain(sim.geometry, obs.positions)[0].mean(axis=1))
    travelled = observe.centre_of_mass(sim.body.positions())[0] - start[0]
    heading = observe.heading(sim.geometry, sim.start_positions[None])[0]
    speed = (travelled[0] * np.cos(heading) + travelled[1] * np.sin(heading)) / (sim.t - start[1])
    wave = metrics.wave_speed()
    predicted = theory.predicted_speed(np.array(strains)[:, 2:-2], abs(wave))
    assert wave > 0 and speed > 0  # the waves run to the tail, the body forward
    assert speed == pytest.approx(predicted, rel=0.15), (speed, predicted)
