"""What the body reports, from node positions (NumPy): strains per sector on the body
grid, centre of mass, heading, roll and length. Positions (batch, N, 3) m, ring by ring from
the head."""

from __future__ import annotations

import numpy as np

from .geometry import LONG, RING, BodyGeometry, node_angles


def spring_lengths(g: BodyGeometry, x: np.ndarray) -> np.ndarray:
    """(batch, S) current length of every spring, m."""
    return np.linalg.norm(x[:, g.springs[:, 0]] - x[:, g.springs[:, 1]], axis=-1)


def on_grid(g: BodyGeometry, values: np.ndarray, ring: np.ndarray, sector: np.ndarray,
            frac: np.ndarray) -> np.ndarray:
    """(batch, rings, sectors) from per-item ``values`` (batch, items) at rings ``ring``
    and angles between ``sector`` and the next (``frac`` on toward it): each cell the
    weighted mean of the items near it, linear in angle (geometry._sector_position);
    NaN where none is."""
    rings, sectors = g.grid
    B, cells = values.shape[0], rings * sectors
    at = np.concatenate([ring * sectors + sector, ring * sectors + (sector + 1) % sectors])
    w = np.concatenate([1.0 - frac, frac])
    flat = (np.arange(B)[:, None] * cells + at[None, :]).ravel()
    total = np.bincount(flat, weights=np.tile(w, B) * np.concatenate([values, values], axis=1).ravel(),
                        minlength=B * cells)
    weight = np.bincount(at, weights=w, minlength=cells)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(weight > 0, total.reshape(B, cells) / weight, np.nan).reshape(B, rings, sectors)


def _on_grid(g: BodyGeometry, x, kind):
    sel = g.kinds == kind
    ends = g.springs[sel]  # only this kind's lengths (a sixth of all springs for LONG)
    strain = np.linalg.norm(x[:, ends[:, 0]] - x[:, ends[:, 1]], axis=-1) / g.rest_lengths[sel] - 1.0
    return on_grid(g, strain, g.ring_of[sel], g.sector_of[sel], g.sector_frac[sel])


def contact_fraction(g: BodyGeometry, contact: np.ndarray) -> np.ndarray:
    """(batch, rings, sectors) in [0, 1]: how much of the nodes near each cell touches the
    ground, from ``contact`` (batch, N): each node's share of the touch
    (``Body.contact_share``, 0 to 1) or whether it touches (bool)."""
    ring = np.arange(g.n_nodes) // g.grid[1]  # nodes ring by ring, a sector's worth each
    return on_grid(g, np.asarray(contact, np.float64).reshape(-1, g.n_nodes), ring, g.node_sector,
                   g.node_sector_frac)


def circumferential_strain(g: BodyGeometry, x) -> np.ndarray:
    """(batch, rings, sectors): ring chord / rest chord - 1 (negative when squeezed)."""
    return _on_grid(g, x, RING)


def axial_strain(g: BodyGeometry, x) -> np.ndarray:
    """(batch, rings, sectors): longitudinal spring length / rest - 1. A longitudinal
    spring spans rings k-1..k+1 and is reported at ring k; the end rings copy their
    neighbours."""
    e = _on_grid(g, x, LONG)
    e[:, 0], e[:, -1] = e[:, 1], e[:, -2]
    return e


def centre_of_mass(x, masses=None) -> np.ndarray:
    """(batch, 3) m: of the nodes at ``x`` (batch, N, 3) with ``masses`` (N,) kg
    (``BodyGeometry.node_mass``); without masses, of equal ones (the nodes' mean)."""
    if masses is None:
        return x.mean(axis=1)
    m = np.asarray(masses, np.float64)
    return np.einsum("n,bnd->bd", m, x) / m.sum()


def ring_centres(g: BodyGeometry, x) -> np.ndarray:
    rings, sectors = g.grid
    return x.reshape(x.shape[0], rings, sectors, 3).mean(axis=2)


def heading(g: BodyGeometry, x) -> np.ndarray:
    """(batch,) rad: direction of tail -> head in the x-y plane, 0 along +x,
    counter-clockwise positive (seen from above)."""
    c = ring_centres(g, x)
    d = c[:, 0] - c[:, -1]
    return np.arctan2(d[:, 1], d[:, 0])


def roll(g: BodyGeometry, x) -> np.ndarray:
    """(batch,) rad: the body's roll about its tail -> head axis, right-handed, 0 as
    built (its top, +z at rest, up). The top: each ring's nodes summed from its centre,
    weighted by the sine of their angle at rest (``theta`` from +y through +z), which
    at rest points along +z; its part across the axis, against the vertical."""
    rings, sectors = g.grid
    theta = node_angles(g.params)  # (rings, sectors)
    c = ring_centres(g, x)
    xr = x.reshape(x.shape[0], rings, sectors, 3)
    top = (np.sin(theta)[None, :, :, None] * (xr - c[:, :, None])).sum(axis=(1, 2))
    axis = c[:, 0] - c[:, -1]
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    top -= (top * axis).sum(-1, keepdims=True) * axis
    up = np.array([0.0, 0.0, 1.0])
    return np.arctan2((top * np.cross(axis, up)).sum(-1), top @ up)


def section_strain(g: BodyGeometry, x) -> np.ndarray:
    """(batch, rings - 1): each section's strain along the body, the distance between
    consecutive ring centres over their rest distance, less 1: the strain of eq. 3
    (mechanics/theory.py). The longitudinal springs (``axial_strain``) run on the surface
    between rings of different radii, so they read longer than the section wherever the
    tube narrows or widens (by 1.8 points on average under the prescribed wave:
    ``python studies/body/probe_slip.py``)."""
    c = ring_centres(g, x)
    return np.linalg.norm(np.diff(c, axis=1), axis=-1) / g.params.ring_spacing - 1.0


def body_length(g: BodyGeometry, x) -> np.ndarray:
    """(batch,) m: length of the polyline through the ring centres."""
    c = ring_centres(g, x)
    return np.linalg.norm(np.diff(c, axis=1), axis=-1).sum(axis=1)


def ring_sections(g: BodyGeometry, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each ring's cross-section: (height, width, dent), each (batch, rings), m. The ring's
    nodes are projected onto the plane across the body's local axis (the line through
    the neighbouring rings' centres); height is their extent along the vertical in that
    plane, width their extent across it (horizontal), and dent the largest distance of
    a node inside the convex hull of the projected ring (0 for a convex ring: a dent
    is a node pushed in past its neighbours)."""
    rings, sectors = g.grid
    c = ring_centres(g, x)  # (B, rings, 3)
    axis = np.empty_like(c)
    axis[:, 1:-1] = c[:, :-2] - c[:, 2:]
    axis[:, 0], axis[:, -1] = c[:, 0] - c[:, 1], c[:, -2] - c[:, -1]
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    side = np.cross(np.array([0.0, 0.0, 1.0]), axis)  # horizontal, across the axis
    side /= np.linalg.norm(side, axis=-1, keepdims=True)
    vertical = np.cross(axis, side)
    rel = x.reshape(x.shape[0], rings, sectors, 3) - c[:, :, None]
    u = (rel * side[:, :, None]).sum(-1)  # (B, rings, sectors)
    v = (rel * vertical[:, :, None]).sum(-1)
    height = v.max(-1) - v.min(-1)
    width = u.max(-1) - u.min(-1)
    dent = np.array([[_depth_inside_hull(u[b, k], v[b, k]) for k in range(rings)] for b in range(x.shape[0])])
    return height, width, dent


def _depth_inside_hull(u: np.ndarray, v: np.ndarray) -> float:
    """The largest distance of a point (u, v) inside the convex hull of all of them."""
    from scipy.spatial import ConvexHull

    pts = np.stack([u, v], -1)
    eq = ConvexHull(pts).equations  # rows (n, offset): n . p + offset <= 0 inside, |n| = 1
    return float(max(0.0, (-(pts @ eq[:, :2].T + eq[:, 2])).min(axis=1).max()))
