"""The closed loop against a second implementation of it: the NumPy reference field
(``fields/reference.py``), given each control step the descending weights and the
sensors' injection computed here from the body's state (hand-written, from the paper's
loop: strain and contact read at the step's start, times their gains, into Ia and Ip of
both groups, held for the step's field steps), must follow the Taichi field of the
coupled simulation step by step. (The neural crawl against eq. 3:
tests/physics/test_closed_loop.py.)"""

import numpy as np
import pytest

from wormfield import config
from wormfield.descending import per_column
from wormfield.fields.reference import ReferenceField
from wormfield.mechanics import observe
from wormfield.simulation import Simulation
from tests.tolerances import TOL


def hand_injection(sim, x, in_contact):
    """(Ia, Ip) inputs on the field grid from one worm's body state, by the sensors'
    definition: the ring-to-ring strain and the share of each sector's nodes touching
    the ground (the default reading, "nearest"), resampled onto the field's cells, on
    the flanks only where so configured (field column j at 2 pi (j + 0.5) / n_circ from
    the left side, weighted max(0, cos 2 theta)), times the config's gains."""
    p = sim.cfg.sensors
    strain = sim.grid.to_field(np.nan_to_num(observe.axial_strain(sim.geometry, x)))
    contact = sim.grid.to_field(observe.contact_fraction(sim.geometry, in_contact))
    if p.contact_sensors == "flanks":
        theta = 2 * np.pi * (np.arange(contact.shape[-1]) + 0.5) / contact.shape[-1]
        contact = contact * np.maximum(0.0, np.cos(2 * theta))
    return p.strain_Ia * strain + p.contact_Ia * contact, p.strain_Ip * strain + p.contact_Ip * contact


EVERYWHERE = ['sensors.contact_sensors="everywhere"', "sensors.strain_Ip=-0.69"]


@pytest.mark.parametrize("turn, sets", [(0.0, []), (0.6, EVERYWHERE)])
def test_the_coupled_field_follows_the_reference_fed_the_same_sensors(turn, sets):
    """1 s with feedback on, straight with the calibrated gains (contact on the flanks,
    none into Ip from strain: on level ground Ip is given nothing), and turning with
    contact read all round and strain into Ip as well (every path of the loop): after
    every control step the Taichi field equals the reference to the f64
    field-against-reference tolerance. A sign, gain, delay or ordering error in the loop
    (the injection one step late, into the wrong population or group, the weights of the
    wrong side) moves the field by far more: one step of a gain's input is ~1e-3."""
    cfg = config.load(None, ["sensors.feedback=true", f"descending.turn={turn}", "simulation.duration=1.0", *sets])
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
        ref.step(sim.field_steps_per_step)
        worst = max(worst, np.abs(sim.coupling.field_state() - ref.X).max())
    assert np.abs(ia).max() > 1e-3  # the sensors did inject
    assert np.abs(ip).max() > 1e-3 if sets else not ip.any()
    assert worst < TOL["field_vs_reference_f64"], worst
