"""Terrain: a plane of any slope plus an optional heightfield, and generators.

The ground height is ``h(x, y) = slope_x x + slope_y y + H(x, y)``, with ``H`` bilinear
on a regular grid (zero outside it). Generators return a ``Terrain``; all are NumPy and
built once. A heightfield's cells should be a few centimetres or finer: a step is then a
steep ramp over one cell, which a node climbs instead of being teleported over.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from wormfield.errors import InputError

KINDS = ("flat", "slope", "bumps", "step", "rough", "channel", "bend", "patch")


@dataclass(frozen=True)
class Terrain:
    slope_x: float = 0.0  # dh/dx of the plane
    slope_y: float = 0.0  # dh/dy of the plane
    heights: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))  # (nx, ny) m
    origin: tuple[float, float] = (-1.0, -1.0)  # (x, y) of heights[0, 0], m
    spacing: float = 1.0  # grid cell, m
    kind: str = "flat"
    # friction multiplier of the contact's mu_static and mu_kinetic on the heights' grid,
    # cell by cell (the nearest node; 1 outside the grid): patches of other friction
    friction: np.ndarray = field(default_factory=lambda: np.ones((2, 2)))

    def height(self, x, y):
        """Ground height at points (x, y) (NumPy), m: the same formula as the kernel."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        return self.slope_x * x + self.slope_y * y + bilinear(self.heights, self.origin, self.spacing, x, y)

    def friction_scale(self, x, y):
        """Friction multiplier at points (x, y) (NumPy): the same rule as the kernel."""
        nx, ny = self.friction.shape
        u = np.floor((np.asarray(x, float) - self.origin[0]) / self.spacing + 0.5)
        w = np.floor((np.asarray(y, float) - self.origin[1]) / self.spacing + 0.5)
        inside = (u >= 0) & (u <= nx - 1) & (w >= 0) & (w <= ny - 1)
        i, j = np.clip(u, 0, nx - 1).astype(int), np.clip(w, 0, ny - 1).astype(int)
        return np.where(inside, self.friction[i, j], 1.0)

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
    if not (isinstance(angle_deg, numbers.Real) and -80 <= angle_deg <= 80):  # terrain.slope_deg's range
        raise InputError(f"slope angle_deg = {angle_deg!r}: must be a number in [-80, 80] degrees")
    t, d = math.tan(math.radians(angle_deg)), math.radians(direction_deg)
    return Terrain(slope_x=t * math.cos(d), slope_y=t * math.sin(d), kind="slope")


def _grid(x_range, y_range, spacing):
    xs = np.arange(x_range[0], x_range[1] + spacing / 2, spacing)
    ys = np.arange(y_range[0], y_range[1] + spacing / 2, spacing)
    return xs, ys, np.meshgrid(xs, ys, indexing="ij")


def heightfield(heights: np.ndarray, origin=(0.0, 0.0), spacing: float = 0.02, kind="heightfield",
                friction: np.ndarray | None = None) -> Terrain:
    h = np.asarray(heights, dtype=np.float64)
    if h.ndim != 2 or min(h.shape) < 2:
        raise InputError(f"{kind} heights: must be a 2-D array of at least 2 x 2, got shape {h.shape}")
    if not np.all(np.isfinite(h)):  # from a builder: one of its arguments was not finite
        raise InputError(f"{kind} heights: {int((~np.isfinite(h)).sum())} of {h.size} are not finite (NaN or inf)")
    if isinstance(spacing, bool) or not isinstance(spacing, numbers.Real) or not math.isfinite(spacing) or spacing <= 0:
        raise InputError(f"spacing = {spacing!r}: must be a number > 0")
    f = np.ones_like(h) if friction is None else np.asarray(friction, dtype=np.float64)
    if f.shape != h.shape or not np.all(np.isfinite(f)) or f.min() < 0:
        raise InputError(f"friction: must be a finite, non-negative array of the heights' shape {h.shape}, "
                         f"got shape {f.shape}")
    return Terrain(heights=h, origin=(float(origin[0]), float(origin[1])), spacing=float(spacing), kind=kind,
                   friction=f)


def bumps(height=0.02, wavelength=0.25, end_x=4.0, x_range=(-1.0, 4.0), y_range=(-1.5, 1.5),
          spacing=0.02) -> Terrain:
    """Smooth bumps ``height`` high, ``wavelength`` apart, as ridges across the path:
    h = height (1 - cos k (x - end_x)) / 2 up to ``x = end_x`` (a trough, so the ground
    is continuous there), flat beyond. Every line along x crosses them at full height,
    so a body crawling along x meets each bump with all its rings; there is no slope
    across the path to roll a body aside (an egg-crate has one, and flat lines between
    its bumps along which a body meets none)."""
    xs, ys, (X, _) = _grid(x_range, y_range, spacing)
    k = 2 * math.pi / wavelength
    h = np.where(X <= end_x, 0.5 * height * (1 - np.cos(k * (X - end_x))), 0.0)
    return heightfield(h, (xs[0], ys[0]), spacing, kind="bumps")


def step(height=0.05, at_x=1.0, x_range=(-1.0, 4.0), y_range=(-1.5, 1.5), spacing=0.01) -> Terrain:
    """A step up of ``height`` at ``x = at_x`` (down for a negative height)."""
    xs, ys, (X, _) = _grid(x_range, y_range, spacing)
    return heightfield(np.where(X >= at_x, height, 0.0), (xs[0], ys[0]), spacing, kind="step")


def rough(rms=0.01, correlation=0.05, seed=0, end_x=None, x_range=(-1.0, 4.0), y_range=(-1.5, 1.5),
          spacing=0.02) -> Terrain:
    """Gaussian random ground of the given rms height and correlation length, all over
    the grid, or up to ``x = end_x`` and flat beyond: its heights then fade to zero over
    the last two correlation lengths (a cut would leave a ledge of a few cm). ``rms`` is
    that of the rough part, before the fade."""
    from scipy.ndimage import gaussian_filter

    xs, ys, (X, _) = _grid(x_range, y_range, spacing)
    noise = np.random.default_rng(seed).normal(size=X.shape)
    h = gaussian_filter(noise, correlation / spacing, mode="wrap")
    h *= rms / max(h.std(), 1e-12)
    h -= h.mean()
    if end_x is not None:
        fade = np.clip((end_x - X) / (2 * correlation), 0.0, 1.0)
        h *= fade * fade * (3 - 2 * fade)  # smoothstep: no kink where the fade starts
    return heightfield(h, (xs[0], ys[0]), spacing, kind="rough")


def channel(width=0.4, wall=0.15, x_range=(-1.0, 4.0), y_range=(-1.0, 1.0), spacing=0.02) -> Terrain:
    """A straight channel along x, ``width`` between walls of height ``wall``."""
    xs, ys, (_, Y) = _grid(x_range, y_range, spacing)
    h = np.where(np.abs(Y) > width / 2, wall, 0.0)
    return heightfield(h, (xs[0], ys[0]), spacing, kind="channel")


def bend_extent(radius: float, at_x: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The x and y ranges (m) of a bend's heightfield: from a metre behind the start to a
    metre past the square of its arc (what ``bend`` builds, and the memory check counts)."""
    reach = radius + 1.0
    return (-1.0, at_x + reach), (-1.0, radius + reach)


def bend(width=0.4, wall=0.15, radius=1.4, at_x=0.8, angle_deg=90.0, spacing=0.02) -> Terrain:
    """A channel ``width`` wide between walls of height ``wall``: straight along +x up to
    ``x = at_x``, then an arc of ``radius`` (its centreline) turning by ``angle_deg`` (to
    the left when positive, to the right when negative: the left bend's mirror image in
    y), then straight again."""
    if not (0 < abs(angle_deg) <= 180):
        raise ValueError(f"bend angle_deg = {angle_deg}: must be in [-180, 0) (right) or (0, 180] (left) degrees")
    if radius <= width / 2:
        raise ValueError(f"bend radius = {radius}: must exceed half the width ({width / 2})")
    a = math.radians(abs(angle_deg))
    cx, cy = at_x, radius  # the arc's centre
    ex, ey = cx + radius * math.sin(a), cy - radius * math.cos(a)  # where the arc ends
    tx, ty = math.cos(a), math.sin(a)  # direction of the last straight
    xs, ys, (X, Y) = _grid(*bend_extent(radius, at_x), spacing)
    before = np.where(X <= at_x, np.abs(Y), np.hypot(X - at_x, Y))  # to the first straight (x <= at_x)
    phi = np.arctan2(X - cx, cy - Y)  # angle swept along the arc from its start
    on_arc = (phi >= 0) & (phi <= a)
    arc = np.where(on_arc, np.abs(np.hypot(X - cx, Y - cy) - radius), np.inf)
    along = (X - ex) * tx + (Y - ey) * ty
    after = np.where(along >= 0, np.abs(-(X - ex) * ty + (Y - ey) * tx), np.hypot(X - ex, Y - ey))
    distance = np.minimum(np.minimum(before, arc), after)
    h = np.where(distance > width / 2, wall, 0.0)
    if angle_deg < 0:  # the mirror image: y -> -y
        return heightfield(h[:, ::-1], (xs[0], -ys[-1]), spacing, kind="bend")
    return heightfield(h, (xs[0], ys[0]), spacing, kind="bend")


def bend_point(radius=1.4, at_x=0.8, angle_deg=45.0) -> tuple[float, float]:
    """The point of a ``bend``'s centreline ``angle_deg`` into its arc (negative: a right
    bend's)."""
    a = math.radians(abs(angle_deg))
    return at_x + radius * math.sin(a), math.copysign(radius * (1 - math.cos(a)), angle_deg)


def bend_centreline(radius=1.4, at_x=0.8, angle_deg=90.0, start_x=-1.0, after=1.0,
                    step_deg=2.0) -> tuple[np.ndarray, float]:
    """A ``bend``'s centreline as a polyline (K, 2) m, from ``x = start_x`` along the first
    straight, the arc every ``step_deg`` and ``after`` m of the last straight, and how far
    along it the arc ends, m."""
    n = max(2, int(math.ceil(abs(angle_deg) / step_deg)) + 1)
    arc = [bend_point(radius, at_x, a) for a in np.linspace(0.0, angle_deg, n)]
    a = math.radians(angle_deg)
    end = arc[-1]
    path = np.array([(start_x, 0.0), *arc, (end[0] + after * math.cos(a), end[1] + after * math.sin(a))])
    return path, (at_x - start_x) + radius * abs(a)


def patch(scale=0.25, at_x=0.8, length=0.6, x_range=(-1.0, 4.0), y_range=(-1.5, 1.5), spacing=0.02) -> Terrain:
    """Flat ground whose friction is ``scale`` times the contact's between ``x = at_x``
    and ``at_x + length``, across the whole width."""
    if scale < 0:
        raise ValueError(f"patch scale = {scale}: must be >= 0")
    xs, ys, (X, _) = _grid(x_range, y_range, spacing)
    f = np.where((X >= at_x) & (X <= at_x + length), scale, 1.0)
    return heightfield(np.zeros_like(X), (xs[0], ys[0]), spacing, kind="patch", friction=f)
