"""The paper's peristalsis theory (section II.A, eqs. 1-5) and a slip measure.

A strain wave ``eps(l - t V)`` travels at speed ``V`` (m/s, along the undeformed body)
from the head (l = 0) toward the tail. ``eps`` is the axial strain (positive:
elongation) relative to the sections that anchor the body on the ground. Then the head
moves forward (away from the tail) with

    P(t)  = integral_0^{tV} eps(l - tV) dl = integral_{-tV}^{0} eps(s) ds     (1, 2)
    Vp(t) = eps(-tV) V                                                      (3)
    Ap(t) = -V^2 eps'(-tV)                                                  (4)
    F     = rho V^2 eps(-tV)                                                (5)

and, averaged over a period, the body advances at ``V`` times the mean strain over one
wavelength: the no-slip speed every crawling result is judged against. ``eps`` is the
strain of the sections along the body (``observe.section_strain``), and its zero is the
rest length: a body that touches down on sections still strained by ``eps_0`` advances
at ``V`` times (mean strain - ``eps_0``) at most (``standing_strain`` measures ``eps_0``).
"""

from __future__ import annotations

import numpy as np


def head_displacement(eps, V: float, t, samples: int = 2001):
    """Eq. 1-2: forward displacement of the head at times ``t`` (m); ``eps`` a function of
    the wave coordinate s = l - tV (m)."""
    t = np.atleast_1d(np.asarray(t, float))
    out = np.empty_like(t)
    for k, tk in enumerate(t):
        s = np.linspace(-tk * V, 0.0, samples)
        out[k] = np.trapezoid(eps(s), s) if tk > 0 else 0.0
    return out


def head_velocity(eps, V: float, t):
    """Eq. 3: Vp = eps(-tV) V, m/s."""
    return eps(-np.asarray(t, float) * V) * V


def head_acceleration(deps, V: float, t):
    """Eq. 4: Ap = -V^2 eps'(-tV), m/s^2; ``deps`` the derivative of eps in s."""
    return -V ** 2 * deps(-np.asarray(t, float) * V)


def ground_reaction(eps, rho: float, V: float, t):
    """Eq. 5: total ground reaction F = rho V^2 eps(-tV), N; ``rho`` in kg/m."""
    return rho * V ** 2 * eps(-np.asarray(t, float) * V)


def wave_speed(wavelength: float, frequency: float) -> float:
    """V = wavelength (m) x frequency (Hz)."""
    return wavelength * frequency


def predicted_speed(strain_over_wavelength, V: float) -> float:
    """Mean crawling speed without slip: V times the mean strain (relative to the anchored
    sections) over one wavelength. Direction: opposite to the wave."""
    return float(V * np.mean(strain_over_wavelength))


def standing_strain(section_strain, normal) -> float:
    """The strain of the sections the body stands on where one anchor hands it on to the
    next: the mean of ``section_strain`` (samples, rings - 1) over the sections whose two
    rings both carry weight, each weighted by the lesser of its rings' normal forces
    ``normal`` (samples, rings), N."""
    section_strain, normal = np.asarray(section_strain, float), np.asarray(normal, float)
    both = np.minimum(normal[:, :-1], normal[:, 1:])
    return float((both * section_strain).sum() / both.sum())


def slip(simulated_displacement: float, predicted_displacement: float) -> float:
    """1 - simulated / predicted: 0 is crawling without slip, 1 is no progress at all,
    negative is faster than the theory (sections that slide forward while they carry
    weight, or another propulsion)."""
    if predicted_displacement == 0:
        return float("nan")
    return float(1.0 - simulated_displacement / predicted_displacement)
