"""Wave measures from a kymograph ``K[t, x]`` (time rows, axial cells; row 0 at the head).

Method: complex demodulation at the dominant spatial frequency. Over the body's interior
(the soft-boundary ramps left out), each frame's mean is removed, and a least-squares
sinusoid fit averaged over frames gives the wavenumber ``k`` (cycles/cell).
The complex amplitude ``A(t) = sum_x K(t, x) exp(-2 pi i k x)`` then turns with the wave:
for ``cos(2 pi (k x - f t))``, a wave moving toward +x (the tail) at ``v = f / k``, its
angle turns as ``-2 pi f t``, so its rate gives the temporal frequency and, with its sign,
the direction. A static wave keeps
its angle. The same amplitude in two groups gives their phase relation.
"""

from __future__ import annotations

from dataclasses import dataclass

import functools

import numpy as np


@dataclass(frozen=True)
class WaveStats:
    spatial_freq: float  # cycles per cell
    waves_on_body: float  # spatial_freq * n_axial
    temporal_freq: float  # cycles per time unit of the kymograph (>= 0)
    phase_velocity: float  # cells per time unit, + toward the tail (increasing row)
    amplitude: float  # mean peak-to-peak of a frame over the interior


def _interior(kymo: np.ndarray, margin: float):
    n = kymo.shape[1]
    lo, hi = int(round(margin * n)), n - int(round(margin * n))
    seg = kymo[:, lo:hi] - kymo[:, lo:hi].mean(axis=1, keepdims=True)
    return seg, np.arange(lo, hi)


COARSE = 10  # spatial_frequency's first pass tries every COARSE-th of its 2,000 frequencies


@functools.lru_cache(maxsize=16)
def _fit_basis(n_cells: int, margin: float, k_max: float):
    """The trial frequencies, their cos and sin over the interior, and the normal
    equations' sums, which depend on the grid only: cached, since the slip estimate asks
    for every record of a run."""
    x = _interior(np.zeros((1, n_cells)), margin)[1]
    ks = np.linspace(0.5 / len(x), k_max, 2000)
    phase = 2 * np.pi * np.outer(ks, x - x.mean())  # (nk, n)
    c, s = np.cos(phase), np.sin(phase)
    # normal equations of the 2-term fit, per k; frames share them
    return ks, c, s, (c * c).sum(1), (s * s).sum(1), (c * s).sum(1)


def spatial_frequency(kymo: np.ndarray, margin: float = 0.1, k_max: float = 0.25) -> float:
    """Dominant spatial frequency, cycles per cell, of the frames' interiors.

    A least-squares sinusoid fit (the Lomb-Scargle periodogram on a uniform grid) rather
    than an FFT peak: the body holds only one or two waves, too few cycles for an FFT's
    resolution, while the fit of ``a cos + b sin`` resolves any non-integer count. The
    search starts at half a wave over the window (below that a fit only follows the mean)."""
    seg, x = _interior(kymo, margin)
    ks, c, s, cc, ss, cs = _fit_basis(kymo.shape[1], margin, k_max)

    def explained(rows):  # the fit's explained sum of squares at ks[rows], frame mean
        yc, ys = seg @ c[rows].T, seg @ s[rows].T  # (T, len(rows))
        a, b, m = ss[rows], cc[rows], cs[rows]
        return ((a * yc ** 2 - 2 * m * yc * ys + b * ys ** 2) / (a * b - m ** 2)).mean(axis=0)

    # every COARSE-th trial frequency, then all of them within one coarse step of the best:
    # a tenth of the work (the slip estimate calls this every record). A peak of the fit is
    # about 1 / window wide, 7 coarse steps for the default 120-cell window, so the best
    # coarse point lies on the highest peak's slope.
    coarse = np.arange(0, len(ks), COARSE)
    best = coarse[np.argmax(explained(coarse))]
    fine = np.arange(max(best - COARSE, 0), min(best + COARSE + 1, len(ks)))
    return float(ks[fine[np.argmax(explained(fine))]])


def complex_amplitude(kymo: np.ndarray, k: float, margin: float = 0.1) -> np.ndarray:
    """A(t) = sum_x w(x) (K(t,x) - mean_t) exp(-2 pi i k x), shape (T,)."""
    seg, x = _interior(kymo, margin)
    return (seg * np.hanning(len(x))) @ np.exp(-2j * np.pi * k * x)


def wave_stats(kymo: np.ndarray, dt: float, margin: float = 0.1) -> WaveStats:
    """Measures of a kymograph sampled every ``dt`` time units."""
    k = spatial_frequency(kymo, margin)
    a = complex_amplitude(kymo, k, margin)
    # angle of A turns by -2 pi f dt per frame for a wave moving toward +x
    rate = -np.angle(a[1:] * np.conj(a[:-1])).mean() / dt / (2 * np.pi)
    seg, _ = _interior(kymo, margin)
    return WaveStats(
        spatial_freq=k,
        waves_on_body=k * kymo.shape[1],
        temporal_freq=float(abs(rate)),
        phase_velocity=float(rate / k) if k > 0 else 0.0,
        amplitude=float((seg.max(axis=1) - seg.min(axis=1)).mean()),
    )


def phase_relation(kymo_a: np.ndarray, kymo_b: np.ndarray, margin: float = 0.1) -> float:
    """Phase of group b's wave relative to group a's, radians in (-pi, pi]; pi is
    alternation (one group's peak where the other's trough is)."""
    k = spatial_frequency(kymo_a, margin)
    za, zb = complex_amplitude(kymo_a, k, margin), complex_amplitude(kymo_b, k, margin)
    return float(np.angle(np.sum(zb * np.conj(za))))


def kymographs(field, frames: int, every: int = 1, column: int = 0, worm: int = 0,
               groups=("circumferential", "longitudinal")) -> tuple:
    """Step ``field`` (a NeuralField or ReferenceField) ``frames * every`` steps and return
    E of each group along the body, one row per frame: a tuple of (frames, n_axial)."""
    out = tuple(np.empty((frames, field.params.n_axial)) for _ in groups)
    for k in range(frames):
        field.step(every)
        for g, a in zip(groups, out):
            a[k] = field.read(g, "E")[worm, :, column]
    return out


def kymograph(field, frames: int, every: int = 1, group: str = "circumferential",
              column: int = 0, worm: int = 0) -> np.ndarray:
    """``kymographs`` of one group: shape (frames, n_axial)."""
    return kymographs(field, frames, every, column, worm, groups=(group,))[0]
