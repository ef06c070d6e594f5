"""The body's solvers (``BodyParams.solver``, mechanics/CALIBRATION.md "The solver"):
each stage against a NumPy implementation of its own, and the invariants every solver
must keep (momentum, the mirror symmetry, no roll of a free body). CPU, f64."""

import math

import numpy as np
import pytest
import taichi as ti

from wormfield.mechanics import observe, prescribed, terrain
from wormfield.mechanics.body import Body, chebyshev_weights
from wormfield.mechanics.sweep_order import mirror_colouring, soft_mirror
from wormfield.mechanics.geometry import FIBER, build, placed
from wormfield.mechanics.params import SOLVER_SUBSTEP, SUBSTEP, BodyParams, ContactParams
from wormfield.mechanics.ring_shape import ring_rest_offsets, shape_share

SOLVERS = {  # what each solver is tested with
    "jacobi": dict(solver="jacobi"),
    "chebyshev": dict(solver="jacobi", soft_passes=4, chebyshev_rho=0.9),
    "gauss_seidel": dict(solver="gauss_seidel", soft_passes=2, sor_omega=1.3),
    "shape": dict(solver="shape"),
    "xpbd": dict(solver="xpbd", soft_passes=4),
}


@ti.data_oriented
class Stages(Body):
    """A body whose solver stages run alone, on positions set from the host."""

    @ti.kernel
    def soft(self):
        for _ in range(1):
            _work = self._rest_lengths_and_work(0)
            self.solve_soft_springs(0)

    def rings_matched(self, share: float) -> None:
        """Every ring matched once with ``share`` (in place of the body's dt's)."""
        self.ring_shape.share[None] = share
        self._match_rings()

    @ti.kernel
    def _match_rings(self):
        for _ in range(1):
            for k in range(self.rings):
                self.ring_shape.match(self, 0, k)


def perturbed(g, seed=3, scale=2e-3):
    return g.rest_positions + np.random.default_rng(seed).normal(0.0, scale, g.rest_positions.shape)


def match_numpy(x, mass, rest, rho, share):
    """One ring (n nodes) toward its goal, as mechanics/ring_shape.py describes it."""
    n = len(x)
    c = (mass[:, None] * x).sum(0) / mass.sum()
    q = rho[:, None] * rest
    q = q - (mass[:, None] * q).sum(0) / mass.sum()
    r = x - c
    area = sum(np.cross(r[j], r[(j + 1) % n]) for j in range(n))
    normal = area / np.linalg.norm(area)
    u = r[0] - r[0] @ normal * normal
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    pu, pv = r @ u, r @ v
    phi = math.atan2((mass * (q[:, 0] * pv - q[:, 1] * pu)).sum(), (mass * (pu * q[:, 0] + pv * q[:, 1])).sum())
    gu = math.cos(phi) * q[:, 0] - math.sin(phi) * q[:, 1]
    gv = math.sin(phi) * q[:, 0] + math.cos(phi) * q[:, 1]
    goal = gu[:, None] * u + gv[:, None] * v
    inplane = r - (r @ normal)[:, None] * normal
    return x + share * (goal - inplane), normal


def test_a_ring_matched_moves_as_the_numpy_shape_match_and_keeps_momentum_and_spin():
    """Every ring of a perturbed body, under a squeeze that varies around it, one match of
    share 0.3: the kernel's nodes equal the NumPy implementation's to f64 rounding; the
    corrections' momentum and torque about the ring's normal are zero (mass-weighted
    centroid, the Procrustes angle); with share 1 a ring is its goal, a circle of radius
    rho R."""
    p = BodyParams(solver="shape", payload_share=0.5)
    g = build(p)
    b = Stages(g)
    x0 = perturbed(g)
    b.reset(x0)
    rings, n = g.grid
    act = np.random.default_rng(4).uniform(0.0, 1.0, (1, rings, n))
    b.act_c.from_numpy(act)
    b.rings_matched(0.3)
    x = b.positions()[0]
    rest = ring_rest_offsets(g)
    frac, sec = g.node_sector_frac, g.node_sector
    for k in range(rings):
        nodes = np.arange(k * n, (k + 1) * n)
        a = (1 - frac[nodes]) * act[0, k, sec[nodes]] + frac[nodes] * act[0, k, (sec[nodes] + 1) % n]
        rho = 1 - p.squeeze_max * a
        m = g.node_mass[nodes]
        expected, normal = match_numpy(x0[nodes], m, rest[nodes], rho, 0.3)
        np.testing.assert_allclose(x[nodes], expected, rtol=0, atol=1e-14)
        dx = x[nodes] - x0[nodes]
        assert np.abs((m[:, None] * dx).sum(0)).max() < 1e-15
        r = x0[nodes] - (m[:, None] * x0[nodes]).sum(0) / m.sum()
        assert abs((m[:, None] * np.cross(r, dx)).sum(0) @ normal) < 1e-16
    b.reset(x0)
    b.act_c.from_numpy(np.full((1, rings, n), 0.5))
    b.rings_matched(1.0)
    x = b.positions()[0].reshape(rings, n, 3)
    radius = np.linalg.norm((x - x.mean(axis=1, keepdims=True))[..., 1:], axis=2)  # the rings face +x
    # planar to the perturbation's tilt (2e-3 m nodes): the radius within that of rho R
    assert np.abs(radius / ((1 - 0.5 * p.squeeze_max) * p.radius) - 1).max() < 0.02


def test_the_share_is_backward_euler_for_the_stiffness():
    """s = k dt^2 / (1 + k dt^2): the implicit step of x'' = -k x from rest; below 1 at any
    dt (unconditionally stable), and k dt^2 for a small one."""
    assert shape_share(2e6, 1e-3) == pytest.approx(2.0 / 3.0)
    assert shape_share(1e3, 1e-4) == pytest.approx(1e-5, rel=1e-4)
    assert 0 < shape_share(1e12, 1.0) < 1


def test_chebyshev_weights_tend_to_the_optimal_over_relaxation():
    """omega_k -> 2 / (1 + sqrt(1 - rho^2)), the limit of Wang's recursion; the first is
    plain Jacobi."""
    w = chebyshev_weights(0.9, 60)
    assert w[0] == 1.0 and w[1] == pytest.approx(2 / (2 - 0.81))
    assert w[-1] == pytest.approx(2 / (1 + math.sqrt(1 - 0.81)), rel=1e-12)


def jacobi_pass(x, springs, rest, den, w, omega):
    d = x[springs[:, 0]] - x[springs[:, 1]]
    length = np.linalg.norm(d, axis=1)
    corr = (omega * -(length - rest) / (den * length))[:, None] * d
    out = x.copy()
    np.add.at(out, springs[:, 0], w[springs[:, 0], None] * corr)
    np.subtract.at(out, springs[:, 1], w[springs[:, 1], None] * corr)
    return out


def soft_stage(solver: dict, dt: float = SUBSTEP):
    """A perturbed body's soft springs solved once by ``Stages.soft`` at substep ``dt``:
    (params, geometry, body, start, (the springs it solves: the soft ones, with "xpbd"
    the fibers too; their rest lengths now, the projections' denominators, the nodes'
    inverse masses)) for a NumPy implementation to redo."""
    p = BodyParams(**solver)
    g = build(p)
    b = Stages(g, dt=dt)
    x0 = perturbed(g)
    b.reset(x0)
    b.soft()
    numpy_inputs = (g.springs[:b.n_solved], b.rest_now.to_numpy()[0], b.jacobi_denominator.to_numpy(),
                    1.0 / g.node_mass)
    return p, g, b, x0, numpy_inputs


def test_the_chebyshev_passes_equal_numpys():
    """Four Jacobi passes over the soft springs mixed by Chebyshev's weights (the kernel
    keeps the iterate two passes back in a buffer of its own) against NumPy: the same to
    f64 rounding."""
    p, g, b, x0, (springs, rest, den, w) = soft_stage(SOLVERS["chebyshev"])
    omega = chebyshev_weights(p.chebyshev_rho, p.soft_passes)
    before, x = x0, jacobi_pass(x0, springs, rest, den, w, p.jacobi_omega)
    for k in range(1, p.soft_passes):
        y = jacobi_pass(x, springs, rest, den, w, p.jacobi_omega)
        before, x = x, omega[k] * (y - before) + before
    np.testing.assert_allclose(b.positions()[0], x, rtol=0, atol=1e-14)


def test_the_gauss_seidel_sweeps_equal_two_numpy_sweeps_averaged():
    """The soft springs swept in their order and in its mirror image from the same start,
    over-relaxed, averaged: against NumPy sweeping one after the other; and the mirror
    order is a permutation whose every spring's image is of its kind."""
    p, g, b, x0, (springs, rest, den, w) = soft_stage(SOLVERS["gauss_seidel"])
    nsoft = len(springs)
    mirror = soft_mirror(g, nsoft)
    assert sorted(mirror) == list(range(nsoft)) and np.array_equal(g.kinds[mirror], g.kinds[:nsoft])

    def sweep(x, order):
        for _ in range(p.soft_passes):
            for c in order:
                i, j = springs[c]
                d = x[i] - x[j]
                length = np.linalg.norm(d)
                corr = (p.sor_omega * (rest[c] - length) / (den[c] * length)) * d
                x[i] += w[i] * corr
                x[j] -= w[j] * corr
        return x

    expected = 0.5 * (sweep(x0.copy(), range(nsoft)) + sweep(x0.copy(), mirror))
    np.testing.assert_allclose(b.positions()[0], expected, rtol=0, atol=1e-14)


@pytest.mark.parametrize("fibers", [False, True])
def test_the_mirror_colouring_holds_every_spring_once_in_independent_mirror_closed_colours(fibers):
    """Each of the springs coloured (the soft ones; with the fibers, as "xpbd" sweeps them)
    in one item; no two items of a colour share a node; a colour holds its springs'
    mirror images; a pair item is a spring and its image that share a node."""
    g = build(BodyParams())
    nsoft = g.n_springs if fibers else g.n_springs - len(g.fiber_mirror)
    items, starts = mirror_colouring(g, nsoft)
    mirror = soft_mirror(g, nsoft)
    held = items[items >= 0]
    assert sorted(held) == list(range(nsoft))
    for k in range(len(starts) - 1):
        colour = items[starts[k]:starts[k + 1]]
        springs = colour[colour >= 0]
        assert set(mirror[springs]) == set(springs)
        for c, m in colour:
            if m >= 0:
                assert mirror[c] == m and set(g.springs[c]) & set(g.springs[m])
        nodes = [set(g.springs[c]) | (set(g.springs[m]) if m >= 0 else set()) for c, m in colour]
        assert sum(len(n) for n in nodes) == len(set().union(*nodes))
    # first fit: 14 colours as built (a node has up to 13 soft springs), 16 with the fibers (15)
    assert len(starts) - 1 <= (18 if fibers else 16)


def test_the_xpbd_sweeps_and_restarts_equal_numpys():
    """Four sweeps in the mirror colouring's order, each spring's multiplier carried from
    sweep to sweep, a pair item's two steps from the same positions, and half-way (before
    the third) the positions restarted, x = x~ + M^-1 sum grad C(x) lambda: against
    NumPy, to f64 rounding."""
    p, g, b, x0, (springs, rest, den, w) = soft_stage(SOLVERS["xpbd"], dt=1e-3)
    alpha = b.alpha.to_numpy()
    items, _ = mirror_colouring(g, len(springs))
    lam, x = np.zeros(len(springs)), x0.copy()

    def step(c):
        i, j = springs[c]
        d = x[i] - x[j]
        length = np.linalg.norm(d)
        dlam = -(length - rest[c] + alpha[c] * lam[c]) / den[c]
        lam[c] += dlam
        return dlam / length * d

    def move(corrections):
        for c, m in items:
            for spring, corr in [(c, corrections[c])] + ([(m, corrections[m])] if m >= 0 else []):
                i, j = springs[spring]
                x[i] += w[i] * corr
                x[j] -= w[j] * corr

    for sweep in range(p.soft_passes):
        if sweep == p.soft_passes // 2:
            d = x[springs[:, 0]] - x[springs[:, 1]]
            along = (lam / np.linalg.norm(d, axis=1))[:, None] * d
            x[:] = x0
            move(along)
        for c, m in items:
            corrections = {c: step(c)}
            if m >= 0:
                corrections[m] = step(m)
            for spring, corr in corrections.items():
                i, j = springs[spring]
                x[i] += w[i] * corr
                x[j] -= w[j] * corr
    np.testing.assert_allclose(b.positions()[0], x, rtol=0, atol=1e-14)


def test_the_xpbd_sweeps_converge_to_the_implicit_step_at_the_calibrated_stiffness():
    """Backward Euler of the mesh (the soft springs and the fibers, one solve) from a
    perturbed start x0 minimises 1/2 sum m |x - x0|^2 + sum C^2 / (2 alpha), alpha =
    compliance / dt^2 (Macklin et al. 2016), with each soft spring's compliance the one a
    "jacobi" pass realises at its substep, (c + w dt_J^2) / omega, the fibers' their own
    (a NumPy recomputation from the parameters). In the linear regime (nodes 2 um off
    their rest places) 48 sweeps at 1 ms leave the minimum's gradient below 1e-4 of its
    terms' size, with fibers of compliance 1e-4 m/N (measured: 0.26 after 4 sweeps, 0.11
    after 8, 5e-4 after 32, 1.5e-5 after 48). At their own 1e-7 the system is too stiff
    for sweeps to converge (the gradient 290x the inertia's size after 4, 23x after 64,
    though the fibers' strain halves): the body's sweeps interleave the fibers with the
    soft springs, they do not solve the fibers' forces (mechanics/CALIBRATION.md, "One
    solve for the soft springs and the fibers"). Farther off it stays at the size of the
    springs' rotation: XPBD moves each node along the spring's direction at the time of
    its projection, not the final one."""
    p = BodyParams(solver="xpbd", soft_passes=48, fiber_compliance=1e-4)
    g = build(p)
    b = Stages(g, dt=1e-3)
    x0 = perturbed(g, scale=2e-6)
    b.reset(x0)
    b.soft()
    assert b.n_solved == g.n_springs  # the fibers in the same solve
    springs, rest, w = g.springs, b.rest_now.to_numpy()[0], 1.0 / g.node_mass
    c = np.array([p.fiber_compliance, p.fiber_bending_compliance, p.ring_compliance, p.ring_bending_compliance,
                  p.longitudinal_compliance])[g.kinds]
    c[g.cap_chords] = p.end_cap_compliance
    pair = w[springs[:, 0]] + w[springs[:, 1]]
    fiber = g.kinds == FIBER  # the fibers at their own compliance; the soft springs at the calibrated one
    alpha = np.where(fiber, c, (c + pair * SOLVER_SUBSTEP["jacobi"] ** 2) / p.jacobi_omega) / 1e-3 ** 2
    np.testing.assert_allclose(b.alpha.to_numpy(), alpha, rtol=1e-12)
    np.testing.assert_array_equal(rest[fiber], g.rest_lengths[fiber])
    x = b.positions()[0]
    d = x[springs[:, 0]] - x[springs[:, 1]]
    length = np.linalg.norm(d, axis=1)
    force = ((length - rest) / alpha)[:, None] * d / length[:, None]  # -dE/dx at end 1, along the spring
    inertia = g.node_mass[:, None] * (x - x0)
    grad = inertia.copy()
    np.add.at(grad, springs[:, 0], force)
    np.subtract.at(grad, springs[:, 1], force)
    assert np.abs(x - x0).max() > 1e-7  # the springs moved the nodes
    assert np.abs(grad).max() < 1e-4 * np.abs(inertia).max()


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_solver_keeps_momentum_without_gravity_and_contact(solver):
    """Internal forces only, actuated, half the mass on the belly: momentum to rounding."""
    g = build(BodyParams(**SOLVERS[solver], drag=0.0, payload_share=0.5))
    b = Body(g, gravity=(0, 0, 0), dt=1e-3)
    b.reset(g.rest_positions + np.array([0.0, 0.0, 1.0]))
    b.set_velocities(0.05 * np.random.default_rng(0).normal(size=(1, g.n_nodes, 3)))
    p0 = (g.node_mass[:, None] * b.velocities()[0]).sum(0)
    b.set_activation(*prescribed.wave(*g.grid, 0.0, 1.0, 0.67, 1.0))
    b.step(500)
    assert np.abs((g.node_mass[:, None] * b.velocities()[0]).sum(0) - p0).max() < 1e-10


@pytest.mark.parametrize("solver", SOLVERS)
def test_every_solver_moves_a_state_and_its_mirror_image_alike(solver):
    """A substep (1 ms) from a crawling, turning state and from its mirror image (y -> -y),
    under mirrored turn commands: the same to f64 rounding, 1e-13 m."""
    g = build(BodyParams(**SOLVERS[solver]))
    n, image, flip = g.grid[1], g.mirror_nodes, np.array([1.0, -1.0, 1.0])
    b = Body(g, ContactParams(mu_static=1.0, mu_kinetic=0.8), batch=2, dt=1e-3)
    start = placed(g, terrain.flat())
    b.reset(np.stack([start, start]))
    for step in range(50):
        turns = [prescribed.turn(g.grid[0], n, 0.01 * step, 1.0, 0.67, 1.0, bias) for bias in (0.3, 0.3)]
        b.set_activation(np.stack([t[0] for t in turns]), np.stack([t[1] for t in turns]))
        b.step(10)
    x, v = b.positions()[0], b.velocities()[0]
    b.reset(np.stack([x, x[image] * flip]))
    b.set_velocities(np.stack([v, v[image] * flip]))
    turns = [prescribed.turn(g.grid[0], n, 0.5, 1.0, 0.67, 1.0, bias) for bias in (0.3, -0.3)]
    b.set_activation(np.stack([t[0] for t in turns]), np.stack([t[1] for t in turns]))
    b.step(1)
    left, right = b.positions()
    assert np.abs(left - right[image] * flip).max() < 1e-13


@pytest.mark.parametrize("solver", SOLVERS)
def test_no_solver_rolls_a_free_body(solver):
    """In the air, no gravity, full squeeze for 2 s at 1 ms: roll below 1e-6 deg (a
    solver with a handedness spins the tube: mechanics/CALIBRATION.md)."""
    g = build(BodyParams(**SOLVERS[solver]))
    b = Body(g, gravity=(0.0, 0.0, 0.0), dt=1e-3)
    b.reset(g.rest_positions + np.array([0.0, 0.0, 1.0]))
    b.set_activation(*prescribed.uniform(*g.grid, 1.0))
    b.step(2000)
    assert abs(np.degrees(observe.roll(g, b.positions())[0])) < 1e-6


def test_gauss_seidel_is_refused_in_the_wide_schedule():
    with pytest.raises(ValueError, match="fused schedule only"):
        Body(build(BodyParams(solver="gauss_seidel")), schedule="wide")
