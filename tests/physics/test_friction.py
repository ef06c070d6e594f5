"""Anisotropic Coulomb friction against the analytical sliding block: a rigid block
launched along the ground stops after v0^2 / (2 g mu_k m), where m is the friction's
multiplier for its direction of slip in the body's frame (forward: toward the head)."""

import numpy as np
import pytest

from wormfield.mechanics import terrain
from wormfield.mechanics.body import Body
from wormfield.mechanics.geometry import block, placed
from wormfield.mechanics.params import BodyParams, ContactParams

V0 = 0.5  # m/s
MU_K = 0.4
ANISOTROPY = dict(forward=2.0, backward=0.5, sideways=1.25)


def _stopping_distance(direction) -> float:
    g = block(BodyParams().replace(drag=0.0))  # no air drag in the analytical case
    ground = terrain.flat()
    body = Body(g, ContactParams(mu_static=0.5, mu_kinetic=MU_K, **ANISOTROPY), ground)
    body.reset(placed(g, ground))
    body.step(int(round(0.05 / body.dt)))  # resting on the ground
    x0 = body.positions()[0].mean(axis=0)
    body.set_velocities(np.broadcast_to(V0 * np.asarray(direction, float), (1, g.n_nodes, 3)))
    body.step(int(round(1.0 / body.dt)))  # 1 s: long stopped
    return float(np.linalg.norm(body.positions()[0].mean(axis=0) - x0))


@pytest.mark.parametrize("direction, multiplier", [
    ((1.0, 0.0, 0.0), ANISOTROPY["forward"]),    # head first
    ((-1.0, 0.0, 0.0), ANISOTROPY["backward"]),  # tail first
    ((0.0, 1.0, 0.0), ANISOTROPY["sideways"]),
])
def test_a_launched_block_stops_where_its_directions_friction_stops_it(direction, multiplier):
    """Tolerance 5 %: position-level friction stops the block within a substep's travel
    (0.5 mm at 1 ms) of the continuous answer, 3 % of the shortest distance (16 mm)."""
    expected = V0 ** 2 / (2 * 9.81 * MU_K * multiplier)
    assert _stopping_distance(direction) == pytest.approx(expected, rel=0.05)


def test_forward_and_backward_differ_as_their_multipliers():
    """Both ways on the same block: the distances' ratio is the multipliers' (4) to the
    same tolerance, so a swapped pair of multipliers fails."""
    ratio = _stopping_distance((-1.0, 0.0, 0.0)) / _stopping_distance((1.0, 0.0, 0.0))
    assert ratio == pytest.approx(ANISOTROPY["forward"] / ANISOTROPY["backward"], rel=0.05)
