"""Strain and contact sensing on the field grid, and what it injects into Ia and Ip.

Readings come from the body (host arrays, once per control step): local axial strain
(the longitudinal springs around each ring and sector) and ground contact (how much of a
ring's nodes near each sector touches the ground, a touch between two nodes read as
``SensorParams.contact_reading`` says, ``mechanics.observe.contact_fraction``), mapped
onto the field grid, the contact weighted around the body by where its sensors sit
(``SensorParams.contact_sensors``). With ``feedback``
off nothing is injected, so a run is exactly the open-loop one.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from .grid import GridMap, mirror_weights
from .params import SensorParams


class SensorFeedback:
    def __init__(self, params: SensorParams, grid: GridMap, batch: int, control_dt: float, seed=0):
        """``seed``: the sensor-noise seed of every worm, or a list with one per worm
        (each worm draws from its own generator, so worm b of a batch reads what a
        single run with its seed reads)."""
        self.params = params
        self.grid = grid
        self.batch = batch
        self.delay_steps = int(round(params.delay / control_dt))
        seeds = list(seed) if isinstance(seed, (list, tuple)) else [seed] * batch
        if len(seeds) != batch:
            raise ValueError(f"seed = {seed!r}: must be an integer or one integer per worm ({batch})")
        self.seeds = seeds
        self.queue = deque()
        self.mirror = mirror_weights(grid.n_circ)
        theta = 2 * np.pi * (np.arange(grid.n_circ) + 0.5) / grid.n_circ  # sensors/grid.py's angles
        self.contact_weight = (np.maximum(0.0, np.cos(2 * theta)) if params.contact_sensors == "flanks"
                               else np.ones(grid.n_circ))
        self.reset()

    def reset(self) -> None:
        """Empty the delay line and restart every worm's noise from its seed."""
        self.queue.clear()
        self.rngs = [np.random.default_rng(s) for s in self.seeds]

    def read(self, axial_strain: np.ndarray, contact: np.ndarray) -> dict:
        """Maps on the field grid (batch, n_axial, n_circ) from body-grid readings
        (batch, rings, sectors): axial strain and contact fraction, noise added."""
        maps = {"axial_strain": self.grid.to_field(axial_strain),
                "contact": self.grid.to_field(contact.astype(np.float64)) * self.contact_weight}
        if self.params.noise > 0:
            for k in maps:
                maps[k] = maps[k] + np.stack([g.normal(0.0, self.params.noise, maps[k].shape[1:])
                                              for g in self.rngs])
        return maps

    def injection(self, maps: dict) -> tuple[np.ndarray, np.ndarray] | None:
        """(input to Ia, input to Ip) to inject now, after the delay; None with feedback
        off (or while the delay line fills)."""
        if not self.params.feedback:
            return None
        p = self.params
        if p.around == "mean":
            maps = {k: np.broadcast_to(m.mean(axis=2, keepdims=True), m.shape) for k, m in maps.items()}
        elif p.around == "mirror":
            maps = {k: 0.5 * (m + m @ self.mirror.T) for k, m in maps.items()}
        ia = p.strain_Ia * maps["axial_strain"] + p.contact_Ia * maps["contact"]
        ip = p.strain_Ip * maps["axial_strain"] + p.contact_Ip * maps["contact"]
        self.queue.append((ia, ip))
        if len(self.queue) <= self.delay_steps:
            return None
        return self.queue.popleft()
