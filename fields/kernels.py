"""Host-side (NumPy) pieces shared by the Taichi field and the reference: the sigmoid,
the convolution kernels and their multiply-adds, the soft-boundary ramp, the boundary
index map, the initial pattern and the counter-based noise. Built once per field; pure functions.

Convention for the axial kernels: ``(K * X)(x) = sum_u K(u) X(x - u)``, with ``u`` in
cells and row 0 at the head. ``K_a`` has its mass at ``u = -offset``: Ia at ``y``
inhibits E at ``y - offset``, the cells ahead of it (toward the head); ``K_p`` the
reverse. With equal widths, ``(K_a * Ia)(x) = (K_c * Ia)(x + offset)`` and
``(K_p * Ip)(x) = (K_c * Ip)(x - offset)``: one convolution with ``K_c`` over a domain
extended by the offset gives all three inhibitory terms.
"""

from __future__ import annotations

import math

import numpy as np

from .params import FieldParams


def sigmoid(x, p: FieldParams):
    """S(x) = gain / (1 + a exp(-slope x)) - shift (paper eq. 6). S(0) = 0 for the seed values."""
    return p.sig_gain / (1.0 + p.sig_a * np.exp(-p.sig_slope * np.asarray(x))) - p.sig_shift


def gaussian(sigma: float, radius: int, shift: int = 0) -> np.ndarray:
    """Gaussian weights K(u) for u = -radius-|shift| .. radius+|shift|, mean at ``shift``,
    cut at ``radius`` cells from the mean and normalised to sum 1. Index k holds
    u = k - (radius + |shift|)."""
    half = radius + abs(shift)
    u = np.arange(-half, half + 1, dtype=np.float64)
    w = np.exp(-0.5 * ((u - shift) / sigma) ** 2)
    w[np.abs(u - shift) > radius] = 0.0
    return w / w.sum()


def circ_kernel(sigma_rad: float, n_circ: int, truncate: float) -> np.ndarray:
    """Periodic Gaussian around the body: weights for offsets -r .. r cells (r <= (n-1)//2),
    the wrapped Gaussian of sd ``sigma_rad`` radians, renormalised to sum 1."""
    if n_circ == 1:
        return np.ones(1)
    cell = 2 * math.pi / n_circ
    r = min(int(math.ceil(truncate * sigma_rad / cell)), (n_circ - 1) // 2)
    v = np.arange(-r, r + 1, dtype=np.float64) * cell
    # wrap: sum the images so that a wide kernel on a coarse ring is still periodic
    w = sum(np.exp(-0.5 * ((v + k * 2 * math.pi) / sigma_rad) ** 2) for k in range(-3, 4))
    return w / w.sum()


def ramp(p: FieldParams) -> np.ndarray:
    """Per-cell factor applied to E at the start of every step (shape (n_axial,)).

    "soft": linear from 0 at the outermost cell to 1 over ``ramp_fraction`` of the body at
    each end (the paper's soft zero padding); otherwise all ones."""
    n = p.n_axial
    if p.boundary != "soft" or p.n_ramp == 0:
        return np.ones(n)
    x = np.arange(n, dtype=np.float64)
    dist = np.minimum(x, n - 1 - x)  # cells from the nearer end
    return np.clip(dist / p.n_ramp, 0.0, 1.0)


def source_index(i: np.ndarray, n: int, boundary: str) -> np.ndarray:
    """Map axial indices (any integer) onto [0, n) for the boundary mode; -1 means zero.

    mirror is half-sample symmetric (..., 1, 0 | 0, 1, ..., n-1 | n-1, n-2, ...),
    the same as scipy.ndimage's "reflect"."""
    i = np.asarray(i)
    if boundary == "circular":
        return np.mod(i, n)
    if boundary == "mirror":
        k = np.mod(i, 2 * n)
        return np.where(k >= n, 2 * n - 1 - k, k)
    return np.where((i >= 0) & (i < n), i, -1)


def initial_pattern(p: FieldParams) -> np.ndarray:
    """Initial E of the circumferential group along the body, shape (n_axial,); the
    longitudinal group starts from its mirror image (amplitude minus this), so the two
    groups begin in alternation. Ia and Ip start at zero."""
    x = np.arange(p.n_axial, dtype=np.float64)
    if p.initial_pattern == "sine":
        s = 0.5 * (1 + np.sin(2 * math.pi * p.initial_waves * (x + 0.5) / p.n_axial))
    else:
        c = p.initial_position * (p.n_axial - 1)
        s = np.exp(-0.5 * ((x - c) / p.initial_width) ** 2)
    return p.initial_amplitude * s


def convolution_macs(p: FieldParams) -> int:
    """Multiply-adds of the convolutions of one step, as the kernels compute them (the
    symmetric taps folded: one multiply per tap pair)."""
    ne = p.n_axial + 2 * p.offset
    axial = p.n_circ * (p.n_axial * (p.radius_e + 1) + 2 * ne * (p.radius_i + 1))
    circ = 0
    if p.n_circ > 1:
        rce = len(circ_kernel(p.sigma_e_circ, p.n_circ, p.truncate)) // 2
        rci = len(circ_kernel(p.sigma_i_circ, p.n_circ, p.truncate)) // 2
        circ = p.n_circ * (p.n_axial * (rce + 1) + 2 * ne * (rci + 1))
    stages = 2 if p.integrator == "heun" else 1
    return 2 * stages * (axial + circ)  # two groups


# --- counter-based normal noise, bit-identical in NumPy and Taichi -------------------
# A 32-bit integer hash (lowbias32 by C. Wellons) of (seed, step, cell) gives two uniform
# numbers, and Box-Muller a normal one. No generator state: the same cell at the same
# step always draws the same number, whatever the threading or chunking.
MASK = 0xFFFFFFFF


def hash32(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.uint64) & MASK
    x ^= x >> 16
    x = (x * 0x7FEB352D) & MASK
    x ^= x >> 15
    x = (x * 0x846CA68B) & MASK
    x ^= x >> 16
    return x


def worm_seeds(seed, batch: int) -> np.ndarray:
    """One 32-bit noise seed per worm from an int (all worms) or a sequence (one each)."""
    seeds = np.atleast_1d(np.asarray(seed, dtype=np.int64))
    if seeds.ndim != 1 or len(seeds) not in (1, batch):
        raise ValueError(f"seed = {seed!r}: must be an integer or one integer per worm ({batch})")
    return np.broadcast_to(seeds, (batch,)).astype(np.uint64) & MASK


def normal_noise(seed: int, step: int, cell: np.ndarray) -> np.ndarray:
    """Standard normal numbers for flat cell indices ``cell`` at field step ``step``."""
    base = hash32(np.uint64((seed * 0x9E3779B9 + step * 0x85EBCA6B) & MASK) ^ np.asarray(cell, np.uint64))
    h1 = hash32(base ^ 0x68E31DA4)
    h2 = hash32(base ^ 0x1B56C4E9)
    u1 = (h1.astype(np.float64) + 1.0) / 4294967296.0  # (0, 1]
    u2 = h2.astype(np.float64) / 4294967296.0
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2 * math.pi * u2)
