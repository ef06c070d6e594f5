"""Resampling between the body grid (rings x sectors) and the field grid
(n_axial x n_circ): linear along the body, periodic linear around it.

Positions: along the body, field cell i sits at (i + 0.5 - head) / (n_axial - head - tail)
of the body from the head, ring k at k / (rings - 1); around it, column j at angle
2 pi (j + 0.5) / n, the same convention for sectors and for field columns (from +y, the
left side). ``head``, ``tail``: field cells beyond the head end and the tail end of the
body (row 0 is at the head), where the field's boundary (its ramp, and the birth of each
wave at the head) lies off the body; they drive no ring, and take the sensors' readings
of the nearest end ring.
"""

from __future__ import annotations

import numpy as np


def _axial_weights(n_from: int, n_to: int, from_cells: bool, head: int = 0, tail: int = 0):
    """Interpolation matrix (n_to, n_from) along the body; positions beyond the source's
    ends take its end value. ``head``, ``tail``: the field's cells beyond each end."""
    if from_cells:  # field cells -> rings
        src = (np.arange(n_from) + 0.5 - head) / (n_from - head - tail)
        dst = np.arange(n_to) / (n_to - 1)
    else:  # rings -> field cells
        src = np.arange(n_from) / (n_from - 1)
        dst = (np.arange(n_to) + 0.5 - head) / (n_to - head - tail)
    W = np.zeros((n_to, n_from))
    pos = np.interp(dst, src, np.arange(n_from))
    lo = np.clip(np.floor(pos).astype(int), 0, n_from - 1)
    hi = np.minimum(lo + 1, n_from - 1)
    f = pos - lo
    W[np.arange(n_to), lo] += 1 - f
    W[np.arange(n_to), hi] += f
    return W


def _periodic_rows(pos: np.ndarray, n_from: int) -> np.ndarray:
    """(len(pos), n_from): row r interpolates linearly, periodically, at ``pos[r]`` in
    source column units."""
    W = np.zeros((len(pos), n_from))
    lo = np.floor(pos).astype(int)
    f = pos - lo
    W[np.arange(len(pos)), lo % n_from] += 1 - f
    W[np.arange(len(pos)), (lo + 1) % n_from] += f
    return W


def _circ_weights(n_from: int, n_to: int):
    """Periodic interpolation matrix (n_to, n_from) around the body."""
    if n_from == 1:
        return np.ones((n_to, 1))
    if n_to == 1:  # one column: the mean around the body
        return np.full((1, n_from), 1.0 / n_from)
    return _periodic_rows((np.arange(n_to) + 0.5) * n_from / n_to - 0.5, n_from)


def mirror_weights(n: int) -> np.ndarray:
    """(n, n): column j of a field row <- the row at the mirror image of j's angle under
    y -> -y (angle a -> pi - a), periodic linear between columns (an odd n's images fall
    half-way between two)."""
    return _periodic_rows((n / 2 - 1 - np.arange(n)) % n, n)  # a = 2 pi (j + 0.5) / n


class GridMap:
    """Linear maps field grid <-> body grid, built once."""

    def __init__(self, n_axial: int, n_circ: int, rings: int, sectors: int, margin: int = 0,
                 margin_tail: int | None = None):
        """``margin``: the field's cells beyond the head end of the body, and beyond the
        tail end unless ``margin_tail`` gives those."""
        tail = margin if margin_tail is None else margin_tail
        if not (margin >= 0 and tail >= 0 and margin + tail < n_axial - 1):
            raise ValueError(f"margin = {margin!r}, margin_tail = {tail!r}: each must be >= 0, and together "
                             f"leave at least two of the n_axial = {n_axial} cells on the body")
        self.margin, self.margin_tail, self.n_circ = margin, tail, n_circ
        self.to_body_axial = _axial_weights(n_axial, rings, from_cells=True, head=margin, tail=tail)
        self.to_field_axial = _axial_weights(rings, n_axial, from_cells=False, head=margin, tail=tail)
        self.to_body_circ = _circ_weights(n_circ, sectors)
        # averaging sectors into columns when there are fewer columns than sectors
        self.to_field_circ = _circ_weights(sectors, n_circ)

    # Worm by worm: a product over the whole batch lets BLAS pick its blocking by the
    # batch size, and worm b of a batch would differ from a single run in the last bits.
    def to_body(self, a: np.ndarray) -> np.ndarray:
        """(batch, n_axial, n_circ) -> (batch, rings, sectors)."""
        return np.stack([self.to_body_axial @ w @ self.to_body_circ.T for w in np.asarray(a, np.float64)])

    def to_field(self, a: np.ndarray) -> np.ndarray:
        """(batch, rings, sectors) -> (batch, n_axial, n_circ)."""
        return np.stack([self.to_field_axial @ w @ self.to_field_circ.T for w in np.asarray(a, np.float64)])
