"""Figures of the neural field: the paper's Fig. 6 and a phase diagram.

    wormfield figure fig6 --out fig6.png
    wormfield figure phase --out phase.png

Both run the Taichi field of the default ``FieldParams`` (150 cells, 1-D).
"""

from __future__ import annotations

import numpy as np

from wormfield.fields import FieldParams
from wormfield.fields.analysis import wave_stats

from .png import write_png

# Fig. 6's schedule of descending signals: (time in tau_e, difference, sum) knots,
# linear in between. Waves first run toward the head (backward crawling), swing to the
# tail (forward), stop (static), restart; the sum rises and falls to change their shape.
FIG6_KNOTS = [(0, -0.6, 2.2), (200, -0.6, 2.2), (300, 0.8, 2.2), (500, 0.8, 2.2),
              (600, 0.4, 2.8), (800, 0.4, 2.8), (850, 0.0, 2.8), (1000, 0.0, 2.8),
              (1050, 0.5, 2.0), (1300, 0.5, 2.0)]
HIDDEN = 50.0  # as in the paper, the first 50 time units are not shown


def schedule(t: np.ndarray, knots=FIG6_KNOTS):
    """(w_iae, w_ipe) at times ``t`` from (time, difference, sum) knots."""
    tk, dk, sk = (np.array(v, dtype=float) for v in zip(*knots))
    d, s = np.interp(t, tk, dk), np.interp(t, tk, sk)
    return 0.5 * (s + d), 0.5 * (s - d)


def run_fig6(params: FieldParams | None = None, every: int = 5):
    """Kymographs of both groups under the Fig. 6 schedule. Returns times (T,), E of the
    circumferential and longitudinal groups (T, n_axial), and w_iae, w_ipe (T,)."""
    from wormfield.fields import NeuralField

    p = params or FieldParams()
    f = NeuralField(p)
    t_end = FIG6_KNOTS[-1][0]
    frames = int(t_end / (p.dt * every))
    t = (np.arange(frames) + 1) * p.dt * every
    wa, wp = schedule(t - p.dt * every)  # the signal in force during each frame's steps
    ec, el = np.empty((frames, p.n_axial)), np.empty((frames, p.n_axial))
    for k in range(frames):
        f.set_descending(wa[k], wp[k])
        f.step(every)
        ec[k] = f.read("circumferential", "E")[0, :, 0]
        el[k] = f.read("longitudinal", "E")[0, :, 0]
    return t, ec, el, wa, wp


def plot_fig6(out: str, params: FieldParams | None = None) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, ec, el, wa, wp = run_fig6(params)
    shown = t >= HIDDEN
    t, ec, el, wa, wp = t[shown], ec[shown], el[shown], wa[shown], wp[shown]
    n = ec.shape[1]
    fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True,
                           gridspec_kw=dict(height_ratios=[3, 1, 1, 1]))
    # both groups in one panel, as the paper draws them: blue circumferential, red longitudinal
    rgb = np.ones((n, len(t), 3))
    c, l = np.clip(ec.T, 0, 1), np.clip(el.T, 0, 1)
    rgb[..., 0] -= c
    rgb[..., 1] -= np.maximum(c, l) * 0.85
    rgb[..., 2] -= l
    ax[0].imshow(np.clip(rgb, 0, 1), aspect="auto", extent=[t[0], t[-1], n, 0], interpolation="nearest")
    ax[0].set_ylabel("cell (0 = head)")
    ax[0].set_title("E along the body: circumferential (blue), longitudinal (red)")
    norm = max(wa.max(), wp.max())
    ax[1].plot(t, wa / norm, label="w_iae (anterior)")
    ax[1].plot(t, wp / norm, label="w_ipe (posterior)")
    ax[1].set_ylabel("normalised")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[2].plot(t, wa - wp, color="k")
    ax[2].axhline(0, color="0.7", lw=0.8)
    ax[2].set_ylabel("difference")
    ax[3].plot(t, wa + wp, color="k")
    ax[3].set_ylabel("sum")
    ax[3].set_xlabel("time (tau_e)")
    fig.suptitle("Fig. 6 reproduced: difference sets speed and direction, sum sets shape")
    fig.tight_layout()
    write_png(fig, out, dpi=90)
    plt.close(fig)
    return out


def run_phase(params: FieldParams | None = None, diffs=None, sums=None,
              settle: float = 250.0, record: float = 150.0):
    """Temporal frequency and waves on the body over a (difference, sum) grid, all grid
    points as one batch of worms. Returns diffs, sums, freq[s, d], waves[s, d]."""
    from wormfield.fields import NeuralField

    p = params or FieldParams()
    diffs = np.linspace(-0.9, 0.9, 13) if diffs is None else np.asarray(diffs)
    sums = np.linspace(1.8, 3.0, 7) if sums is None else np.asarray(sums)
    S, D = np.meshgrid(sums, diffs, indexing="ij")
    batch = S.size
    f = NeuralField(p, batch=batch)
    f.set_descending((0.5 * (S + D)).reshape(batch, 1), (0.5 * (S - D)).reshape(batch, 1))
    f.step(int(settle / p.dt))
    frames = int(record / p.dt)
    kymo = np.empty((batch, frames, p.n_axial))
    for k in range(frames):
        f.step(1)
        kymo[:, k] = f.read("circumferential", "E")[:, :, 0]
    freq, waves = np.full(batch, np.nan), np.full(batch, np.nan)
    for b in range(batch):
        st = wave_stats(kymo[b], p.dt)
        if st.amplitude > 0.3:  # no pattern, no frequency
            freq[b], waves[b] = np.sign(st.phase_velocity) * st.temporal_freq, st.waves_on_body
    return diffs, sums, freq.reshape(S.shape), waves.reshape(S.shape)


def plot_phase(out: str, params: FieldParams | None = None) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    diffs, sums, freq, waves = run_phase(params)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    ext = [diffs[0], diffs[-1], sums[0], sums[-1]]
    lim = np.nanmax(np.abs(freq))
    im0 = ax[0].imshow(freq, origin="lower", aspect="auto", extent=ext, cmap="coolwarm", vmin=-lim, vmax=lim)
    ax[0].set_title("signed temporal frequency (cycles / tau_e)\n+ : waves run to the tail")
    im1 = ax[1].imshow(waves, origin="lower", aspect="auto", extent=ext, cmap="viridis")
    ax[1].set_title("waves on the body")
    for a, im in ((ax[0], im0), (ax[1], im1)):
        a.set_xlabel("difference w_iae - w_ipe")
        a.set_ylabel("sum w_iae + w_ipe")
        fig.colorbar(im, ax=a)
    fig.text(0.5, 0.005, "white: no pattern (amplitude below 0.3)", ha="center", fontsize=8)
    fig.tight_layout()
    write_png(fig, out, dpi=90)
    plt.close(fig)
    return out


FIGURES = {"fig6": plot_fig6, "phase": plot_phase}
