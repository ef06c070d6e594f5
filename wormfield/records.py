"""Bounded, preallocated stores of a run's records: memory fixed at the start of a run,
whatever its length (a 30-minute run must not grow after its first minute).

- ``RecentRows``: the last ``capacity`` rows, in a ring;
- ``ThinnedRows``: the whole run in at most ``capacity`` rows: when full, every other row
  is dropped and from then on every other record kept (the kept records stay evenly
  spaced, their spacing doubling each time), and the latest record is always kept.

Both are filled with NaN when made, so their pages are touched up front and the resident
memory does not creep up as they fill.
"""

from __future__ import annotations

import numpy as np


class RecentRows:
    def __init__(self, capacity: int, width: int):
        if capacity < 1:
            raise ValueError(f"capacity = {capacity}: must be >= 1")
        self.capacity, self.width = capacity, width
        self._rows = np.full((capacity, width), np.nan)
        self.count = 0  # rows added in all

    def __len__(self) -> int:
        return min(self.count, self.capacity)

    def add(self, row) -> None:
        self._rows[self.count % self.capacity] = row
        self.count += 1

    def row(self, k: int) -> np.ndarray:
        """Row k from the end (k < 0) among those kept."""
        if not -len(self) <= k < 0:
            raise IndexError(f"row {k}: {len(self)} rows are kept (use -{len(self)} .. -1)")
        return self._rows[(self.count + k) % self.capacity]

    def last(self, n: int) -> np.ndarray:
        """The last ``n`` rows, oldest first, (n, width) (a copy)."""
        n = min(n, len(self))
        return self._rows[np.arange(self.count - n, self.count) % self.capacity]


class ThinnedRows:
    def __init__(self, capacity: int, width: int):
        if capacity < 2:
            raise ValueError(f"capacity = {capacity}: must be >= 2")
        self.capacity = capacity
        self._rows = np.full((capacity, width), np.nan)
        self._latest = np.full(width, np.nan)
        self.kept = 0  # rows held in _rows
        self.count = 0  # records offered in all
        self.spacing = 1  # records between kept rows

    def add(self, row) -> None:
        self._latest[:] = row
        if self.count % self.spacing == 0:
            if self.kept == self.capacity:  # full: keep every other row, double the spacing
                half = self._rows[::2].copy()
                self.kept = len(half)
                self._rows[:self.kept] = half
                self._rows[self.kept:] = np.nan
                self.spacing *= 2
            if self.count % self.spacing == 0:
                self._rows[self.kept] = row
                self.kept += 1
        self.count += 1

    def rows(self) -> np.ndarray:
        """The kept rows, oldest first, ending with the latest record (a copy)."""
        kept = self._rows[:self.kept]
        if self.count and (self.count - 1) % self.spacing != 0:  # the latest was not kept
            kept = np.vstack([kept, self._latest])
        return kept.copy()
