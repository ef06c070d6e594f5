"""One run's figure from its MCAP file (``wormfield figure run RUN.mcap``): the
kymographs of both groups' E (the mean around the body, head at the top), the speed and
the roll over time, and the path of the centre of mass from above on its ground."""

from __future__ import annotations

import numpy as np

from .png import write_png


def plot_run(run, out: str) -> str:
    """``run``: a ``logs.reader.RunFile``; writes the PNG ``out``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wormfield.fields.params import GROUPS
    from wormfield.logs.replay import config_of, ground_of_run, kymograph

    from .suite_plots import draw_ground

    cfg = config_of(run)
    metrics = run.messages.get("/metrics", [])
    t = np.array([ns / 1e9 for ns, _ in metrics])
    m = {k: np.array([getattr(msg, k) for _, msg in metrics]) for k in ("com_x", "com_y", "speed", "roll")}
    fig = plt.figure(figsize=(12, 7))
    grid = fig.add_gridspec(2, 3, width_ratios=[1, 1, 1.3])
    for k, g in enumerate(GROUPS):
        ax = fig.add_subplot(grid[0, k])
        frames = run.messages.get(f"/fields/{g}/E", [])
        if frames:
            kymo = kymograph(frames)
            times = [ns / 1e9 for ns, _ in frames]
            shown = ax.imshow(kymo, aspect="auto", cmap="viridis", interpolation="nearest",
                              extent=[times[0], times[-1], kymo.shape[0], 0])
            fig.colorbar(shown, ax=ax, label="E, mean around the body")
        else:
            ax.text(0.5, 0.5, "no field (prescribed mode)", ha="center", transform=ax.transAxes)
        ax.set_title(f"{g} E", fontsize=10)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("axial cell (0 = head end)")
    ax = fig.add_subplot(grid[1, 0])
    ax.plot(t, m["speed"] * 60 / cfg.body.length, lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("speed (body lengths / min)")
    ax.set_title("speed of the centre of mass", fontsize=10)
    ax = fig.add_subplot(grid[1, 1])
    ax.plot(t, np.degrees(m["roll"]), lw=0.8, color="tab:purple")
    ax.axhline(90, color="tab:red", lw=0.6, ls="--")
    ax.axhline(-90, color="tab:red", lw=0.6, ls="--")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("roll (deg)")
    ax.set_title("roll about the body axis (dashed: rolled over)", fontsize=10)
    ax = fig.add_subplot(grid[:, 2])
    if len(t):
        pad = max(0.3, cfg.body.length / 2)
        xlim = (m["com_x"].min() - pad, m["com_x"].max() + pad)
        ylim = (m["com_y"].min() - pad, m["com_y"].max() + pad)
        draw_ground(ax, ground_of_run(run, cfg), xlim, ylim)
        ax.plot(m["com_x"], m["com_y"], color="tab:blue", lw=1.2, label="centre of mass")
        ax.plot(m["com_x"][0], m["com_y"][0], "ko", ms=5, label="start")
        ax.plot(m["com_x"][-1], m["com_y"][-1], "k^", ms=6, label=f"t = {t[-1]:.1f} s")
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"path from above ({cfg.terrain.kind} ground)", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    fig.suptitle(run.path, fontsize=9)
    fig.tight_layout()
    write_png(fig, out, dpi=90)
    plt.close(fig)
    return out
