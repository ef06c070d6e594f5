"""NumPy/SciPy implementation of the neural field (paper eq. 6): the test oracle and the
benchmark baseline. Vectorised over the whole grid (batch x axial x circumferential)
with separable ``scipy.ndimage.convolve1d`` passes; no Python loop over cells.

Two ways to form the inhibitory terms, which must agree:
- ``literal=True``: five convolutions per group, each with its own kernel (K_a and K_p as
  shifted Gaussians), boundaries by scipy's own modes. The equations as written.
- ``literal=False`` (default): the shortcut the Taichi field uses: one K_c convolution of
  Ia and of Ip over the body extended by the offset, read at shifted rows (the same
  arithmetic as the Taichi field, so the benchmark compares like with like).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import convolve1d

from . import kernels as K
from .params import GROUPS, POPULATIONS, FieldParams

SCIPY_MODE = {"soft": "constant", "zero": "constant", "mirror": "reflect", "circular": "wrap"}


class ReferenceField:
    """Same interface as ``fields.NeuralField``; state ``X`` has shape
    (group 2, population 3, batch, n_axial, n_circ), population order E, Ia, Ip."""

    def __init__(self, params: FieldParams, batch: int = 1, literal: bool = False):
        self.params = p = params
        self.batch = batch
        self.literal = literal
        shape = (batch, p.n_axial, p.n_circ)
        self.ke = K.gaussian(p.sigma_e, p.radius_e)
        self.kc = K.gaussian(p.sigma_i, p.radius_i)
        self.ka = K.gaussian(p.sigma_i, p.radius_i, shift=-p.offset)
        self.kp = K.gaussian(p.sigma_i, p.radius_i, shift=+p.offset)
        self.kce = K.circ_kernel(p.sigma_e_circ, p.n_circ, p.truncate)
        self.kci = K.circ_kernel(p.sigma_i_circ, p.n_circ, p.truncate)
        self.ramp = K.ramp(p)[None, :, None]
        self.w_iae = np.ones((2, batch, p.n_circ))  # per group, worm, column
        self.w_ipe = np.ones((2, batch, p.n_circ))
        self.U = np.zeros((2, 2) + shape)  # sensor input to (group, Ia/Ip)
        self.X = np.zeros((2, 3) + shape)
        self.reset()

    # --- interface -------------------------------------------------------------------
    def reset(self, seed=0) -> None:
        p = self.params
        self.seeds, self.n_steps = K.worm_seeds(seed, self.X.shape[2]), 0
        s = K.initial_pattern(p)[None, :, None]
        self.X[:] = 0.0
        self.X[0, 0] = s
        self.X[1, 0] = p.initial_amplitude - s

    def set_descending(self, w_iae, w_ipe) -> None:
        shape = (2, self.batch, self.params.n_circ)
        self.w_iae = np.broadcast_to(np.asarray(w_iae, np.float64), shape).copy()
        self.w_ipe = np.broadcast_to(np.asarray(w_ipe, np.float64), shape).copy()

    def inject(self, group: str, pop: str, values) -> None:
        g, q = GROUPS.index(group), ("Ia", "Ip").index(pop)
        self.U[g, q] = np.broadcast_to(values, self.U.shape[2:])

    def read(self, group: str, pop: str) -> np.ndarray:
        return self.X[GROUPS.index(group), POPULATIONS.index(pop)].copy()

    def step(self, n: int = 1) -> None:
        p = self.params
        for _ in range(int(n)):
            self.X[:, 0] *= self.ramp
            x0 = self.X.copy()
            d1 = self._rhs(x0)
            if p.integrator == "euler":
                self.X = x0 + p.dt * d1
            else:
                d2 = self._rhs(x0 + p.dt * d1)
                self.X = x0 + 0.5 * p.dt * (d1 + d2)
            if p.noise_std > 0:
                # per worm, the cell index within the worm: (group, axial, circ)
                X0 = self.X[:, 0]
                cells = np.arange(X0[:, 0].size).reshape(X0[:, 0].shape)
                xi = np.stack([K.normal_noise(int(s), self.n_steps, cells) for s in self.seeds], axis=1)
                self.X[:, 0] += p.noise_std * math.sqrt(p.dt) * xi
            self.n_steps += 1

    # --- the equations ---------------------------------------------------------------
    def _circ(self, a, k):
        return a if len(k) == 1 else convolve1d(a, k, axis=-1, mode="wrap")

    def _axial(self, a, k):
        return convolve1d(a, k, axis=-2, mode=SCIPY_MODE[self.params.boundary], cval=0.0)

    def _inhibitory_terms(self, ia, ip):
        """(K_a * Ia, K_p * Ip, K_c * Ia, K_c * Ip), each on the body grid."""
        p = self.params
        if self.literal:
            c = lambda a, k: self._circ(self._axial(a, k), self.kci)
            return c(ia, self.ka), c(ip, self.kp), c(ia, self.kc), c(ip, self.kc)
        n, d, h = p.n_axial, p.offset, p.radius_i + p.offset
        src = K.source_index(np.arange(-h, n + h), n, p.boundary)
        ext = []
        for a in (ia, ip):
            padded = np.where((src >= 0)[None, :, None], a[:, np.maximum(src, 0), :], 0.0)
            full = convolve1d(padded, self.kc, axis=-2, mode="constant")
            ext.append(self._circ(full[:, h - d:h + n + d], self.kci))  # rows x = -d .. n+d-1
        cia, cip = ext
        return cia[:, 2 * d:], cip[:, :n], cia[:, d:n + d], cip[:, d:n + d]

    def _rhs(self, X):
        p = self.params
        S = lambda x: K.sigmoid(x, p)
        terms = []
        for g in range(2):
            ke_e = self._circ(self._axial(X[g, 0], self.ke), self.kce)
            terms.append((ke_e,) + self._inhibitory_terms(X[g, 1], X[g, 2]))
        D = np.empty_like(X)
        for g in range(2):
            wa, wp = self.w_iae[g, :, None, :], self.w_ipe[g, :, None, :]
            ke_e, ka_ia, kp_ip, kc_ia, kc_ip = terms[g]
            cross = 0.5 * (terms[1 - g][3] + terms[1 - g][4])  # C_g = K_c * 0.5 (Ia_h + Ip_h)
            D[g, 0] = (-X[g, 0] + S(p.w_ee * ke_e - wa * ka_ia - wp * kp_ip - p.w_ice * cross)) / p.tau_e
            D[g, 1] = (-X[g, 1] + S(p.w_ei * ke_e - p.w_ii * kc_ia + self.U[g, 0])) / p.tau_i
            D[g, 2] = (-X[g, 2] + S(p.w_ei * ke_e - p.w_ii * kc_ip + self.U[g, 1])) / p.tau_i
        return D
