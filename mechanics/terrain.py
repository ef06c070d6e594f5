"""Terrain: a plane of any slope plus an optional heightfield, and generators.

The ground height is ``h(x, y) = slope_x x + slope_y y + H(x, y)``, with ``H`` bilinear
on a regular grid (zero outside it). Generators return a ``Terrain``; all are NumPy and
built once. A heightfield's cells should be a few centimetres or finer: a step is then a
steep ramp over one cell, which a node climbs instead of being teleported over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

KINDS = ("flat", "slope", "bumps", "step", "rough", "channel")


@dataclass(frozen=True)
class Terrain:
    slope_x: float = 0.0  # dh/dx of the plane
    slope_y: float = 0.0  # dh/dy of the plane
    heights: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))  # (nx, ny) m
    origin: tuple[float, float] = (-1.0, -1.0)  # (x, y) of heights[0, 0], m
    spacing: float = 1.0  # grid cell, m
    kind: str = "flat"

    def height(self, x, y):
        """Ground height at points (x, y) (NumPy), m: the same formula as the kernel."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        return self.slope_x * x + self.slope_y * y + bilinear(self.heights, self.origin, self.spacing, x, y)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        nx, ny = self.heights.shape
        x0, y0 = self.origin
        return x0, x0 + (nx - 1) * self.spacing, y0, y0 + (ny - 1) * self.spacing


def bilinear(h, origin, spacing, x, y):
    """Bilinear interpolation of grid ``h``; zero outside the grid."""
    nx, ny = h.shape
    u, v = (x - origin[0]) / spacing, (y - origin[1]) / spacing
    inside = (u >= 0) & (u <= nx - 1) & (v >= 0) & (v <= ny - 1)
    i = np.clip(np.floor(u).astype(int), 0, nx - 2)
    j = np.clip(np.floor(v).astype(int), 0, ny - 2)
    fu, fv = np.clip(u - i, 0, 1), np.clip(v - j, 0, 1)
    val = ((1 - fu) * (1 - fv) * h[i, j] + fu * (1 - fv) * h[i + 1, j]
           + (1 - fu) * fv * h[i, j + 1] + fu * fv * h[i + 1, j + 1])
    return np.where(inside, val, 0.0)


def flat() -> Terrain:
    return Terrain()


def slope(angle_deg: float, direction_deg: float = 0.0) -> Terrain:
    """A plane rising at ``angle_deg`` toward ``direction_deg`` (0 = +x, 90 = +y)."""
    if not -80 < angle_deg < 80:
        raise ValueError(f"slope angle_deg = {angle_deg}: must be in (-80, 80) degrees")
    t, d = math.tan(math.radians(angle_deg)), math.radians(direction_deg)
    return Terrain(slope_x=t * math.cos(d), slope_y=t * math.sin(d), kind="slope")


def _grid(x_range, y_range, spacing):
    xs = np.arange(x_range[0], x_range[1] + spacing / 2, spacing)
    ys = np.arange(y_range[0], y_range[1] + spacing / 2, spacing)
    return xs, ys, np.meshgrid(xs, ys, indexing="ij")


def heightfield(heights: np.ndarray, origin=(0.0, 0.0), spacing: float = 0.02, kind="heightfield") -> Terrain:
    h = np.asarray(heights, dtype=np.float64)
    if h.ndim != 2 or min(h.shape) < 2 or not np.all(np.isfinite(h)):
        raise ValueError(f"heights: must be a finite 2-D array of at least 2 x 2, got shape {h.shape}")
    if spacing <= 0:
        raise ValueError(f"spacing = {spacing}: must be > 0")
    return Terrain(heights=h, origin=(float(origin[0]), float(origin[1])), spacing=float(spacing), kind=kind)


def bumps(height=0.02, wavelength=0.25, x_range=(-1.0, 4.0), y_range=(-1.5, 1.5), spacing=0.02) -> Terrain:
    """Smooth bumps: ``height`` peak to peak, egg-crate of ``wavelength``."""
    xs, ys, (X, Y) = _grid(x_range, y_range, spacing)
    k = 2 * math.pi / wavelength
    h = 0.25 * height * (1 + np.cos(k * X)) * (1 + np.cos(k * Y))
    return heightfield(h, (xs[0], ys[0]), spacing, kind="bumps")


def step(height=0.05, at_x=1.0, x_range=(-1.0, 4.0), y_range=(-1.5, 1.5), spacing=0.01) -> Terrain:
    """A step up of ``height`` at ``x = at_x`` (down for a negative height)."""
    xs, ys, (X, _) = _grid(x_range, y_range, spacing)
    return heightfield(np.where(X >= at_x, height, 0.0), (xs[0], ys[0]), spacing, kind="step")


def rough(rms=0.01, correlation=0.05, seed=0, x_range=(-1.0, 4.0), y_range=(-1.5, 1.5), spacing=0.02) -> Terrain:
    """Gaussian random ground of the given rms height and correlation length."""
    from scipy.ndimage import gaussian_filter

    xs, ys, (X, _) = _grid(x_range, y_range, spacing)
    noise = np.random.default_rng(seed).normal(size=X.shape)
    h = gaussian_filter(noise, correlation / spacing, mode="wrap")
    h *= rms / max(h.std(), 1e-12)
    return heightfield(h - h.mean(), (xs[0], ys[0]), spacing, kind="rough")


def channel(width=0.4, wall=0.15, x_range=(-1.0, 4.0), y_range=(-1.0, 1.0), spacing=0.02) -> Terrain:
    """A straight channel along x, ``width`` between walls of height ``wall``."""
    xs, ys, (_, Y) = _grid(x_range, y_range, spacing)
    h = np.where(np.abs(Y) > width / 2, wall, 0.0)
    return heightfield(h, (xs[0], ys[0]), spacing, kind="channel")
