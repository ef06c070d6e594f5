"""The suite's figures: every run's path seen from above, a panel per scenario; the
speed of each scenario and controller with its spread over seeds; and each ladder's
success and speed against its rungs, a panel per ladder and controller.

    wormfield bench --report DIR    # DIR's table and figures again from DIR/results.json

``wormfield bench`` draws them as it writes its results.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .png import write_png

COLOURS = {"open_loop": "tab:blue", "feedback": "tab:green", "sine": "tab:gray"}
SEED_STYLES = ["-", "--", ":", "-.", (0, (5, 1, 1, 1)), (0, (1, 3))]
WALL_KINDS = ("step", "channel", "bend")  # terrains whose edges are drawn as lines


def _ground(scenario: dict):
    from wormfield import config
    from wormfield.simulation import make_terrain

    return make_terrain(config.Terrain(**scenario.get("config", {}).get("terrain", {})))


def _save(fig, title: str | None, path: str) -> str:
    """The figure, titled, laid out and written to ``path`` (PNG, 80 dpi), then closed."""
    import matplotlib.pyplot as plt

    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    write_png(fig, path, dpi=80)
    plt.close(fig)
    return path


def draw_ground(ax, ground, xlim, ylim) -> None:
    """The walls' and the step's edges as lines, a friction patch shaded."""
    xs = np.linspace(*xlim, 300)
    ys = np.linspace(*ylim, 300)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    if ground.kind in WALL_KINDS:
        H = ground.height(X, Y)
        top = float(np.nanmax(np.abs(H)))
        if top > 0:
            ax.contour(X, Y, np.abs(H), levels=[0.5 * top], colors="0.3", linewidths=1.2)
    if ground.kind == "patch":
        F = ground.friction_scale(X, Y)
        ax.contourf(X, Y, F, levels=[-1, 0.999, 2], colors=["#f2d9a0", "none"])


def _draw_rule(ax, rule: dict, start) -> None:
    """The line the tail ring must pass (red, dashed), where the rule has one."""
    if rule["kind"] == "past":
        from wormfield.metrics import along_path

        path = np.asarray(rule["path"])
        s = along_path(path, path)
        k = min(int(np.searchsorted(s, rule["distance_m"])), len(path) - 1)
        (px, py), (qx, qy) = path[max(k - 1, 0)], path[k]
        t = (rule["distance_m"] - s[max(k - 1, 0)]) / max(s[k] - s[max(k - 1, 0)], 1e-12)
        x, y = px + t * (qx - px), py + t * (qy - py)
        dx, dy = qx - px, qy - py
        ax.axline((x, y), (x - dy, y + dx), color="tab:red", lw=1.0, ls="--", label="rule")
    elif rule["kind"] == "forward":
        ax.axvline(start[0] + rule["distance_m"], color="tab:red", lw=1.0, ls="--", label="rule")


def trajectories(results: list[dict], out: str, scenarios: dict | None = None) -> str:
    """A panel per scenario: each run's centre of mass from above (m), colour by
    controller, line style by seed, the start (black dot), the line of the success rule
    (red) and the walls or the step's edge (grey)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from .bench import load_scenarios

    scenarios = scenarios if scenarios is not None else load_scenarios("all")
    names = list(dict.fromkeys(r["scenario"] for r in results))
    cols = min(6, len(names))
    nrow = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(nrow, cols, figsize=(4.0 * cols, 3.6 * nrow), squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        runs = [r for r in results if r["scenario"] == name and r["trajectory"]]
        seeds = sorted({r["seed"] for r in runs})
        starts = [r["trajectory"][0] for r in runs] or [[0.0, 0.0]]
        for r in runs:
            xy = np.asarray(r["trajectory"])
            ax.plot(xy[:, 0], xy[:, 1], color=COLOURS.get(r["controller"], "k"), lw=1,
                    ls=SEED_STYLES[seeds.index(r["seed"]) % len(SEED_STYLES)])
        ax.plot(*np.mean(starts, axis=0), "ko", ms=4)
        sc = scenarios.get(name)
        if sc is not None:
            _draw_rule(ax, sc["rule"], np.mean(starts, axis=0))
        pts = np.concatenate([np.asarray(r["trajectory"]) for r in runs]) if runs else np.zeros((1, 2))
        pad = 0.25
        xlim = (pts[:, 0].min() - pad, pts[:, 0].max() + pad)
        ylim = (pts[:, 1].min() - pad, pts[:, 1].max() + pad)
        if sc is not None:
            draw_ground(ax, _ground(sc), xlim, ylim)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("x (m)", fontsize=8)
        ax.set_ylabel("y (m)", fontsize=8)
        ax.tick_params(labelsize=7)
        handles = [Line2D([], [], color=COLOURS.get(c, "k"), lw=1.5, label=c)
                   for c in dict.fromkeys(r["controller"] for r in runs)]
        if len(seeds) > 1:
            handles += [Line2D([], [], color="0.4", lw=1, ls=SEED_STYLES[k % len(SEED_STYLES)], label=f"seed {s}")
                        for k, s in enumerate(seeds)]
        handles += [Line2D([], [], color="k", marker="o", ls="", ms=4, label="start")]
        ax.legend(handles=handles + [h for h in ax.get_legend_handles_labels()[0] if h.get_label() == "rule"],
                  fontsize=6, loc="best", framealpha=0.7)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    return _save(fig, "the centre of mass seen from above", os.path.join(out, "trajectories.png"))


def speeds(rows: list[dict], out: str, controllers=("open_loop", "feedback", "sine")) -> str:
    """Speed per scenario and controller: the mean over seeds, the bars' whiskers one
    standard deviation over seeds."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["scenario"] for r in rows))
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(names)), 3.8))
    width = 0.27
    for k, ctrl in enumerate(controllers):
        found = [next((r for r in rows if r["scenario"] == sc and r["controller"] == ctrl), None) for sc in names]
        found = [r if r is None or r.get("seed_set", "held-out") == "held-out" else None for r in found]
        v = [r["speed_bl_min"] if r else float("nan") for r in found]
        sd = [r.get("speed_bl_min_sd", 0.0) if r else 0.0 for r in found]
        ax.bar([i + (k - 1) * width for i in range(len(names))], v, width, yerr=sd, capsize=2,
               error_kw=dict(lw=0.8), label=ctrl, color=COLOURS[ctrl])
    ax.axhline(0, color="0.5", lw=0.6)
    ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("speed (body lengths / min)")
    ax.set_title("speed along the initial heading: mean over seeds, whiskers one standard deviation", fontsize=9)
    ax.legend(fontsize=8)
    return _save(fig, None, os.path.join(out, "speed.png"))


def ladder_plots(items: list[dict], out: str, controllers=("open_loop", "feedback", "sine")) -> str | None:
    """A panel per ladder (rows) and controller (columns): the share of held-out seeds
    that succeeded (bars) and the speed (line, right axis) at each rung, the rung passed
    at ``bench.PASS_SHARE`` and above marked by the dotted line."""
    from .bench import PASS_SHARE

    if not items:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(it["ladder"] for it in items))
    controllers = [c for c in controllers if any(it["controller"] == c for it in items)]
    fig, axes = plt.subplots(len(names), len(controllers), figsize=(3.2 * len(controllers), 2.2 * len(names)),
                             squeeze=False)
    for i, name in enumerate(names):
        for j, ctrl in enumerate(controllers):
            ax = axes[i, j]
            it = next((x for x in items if x["ladder"] == name and x["controller"] == ctrl), None)
            if it is None:
                ax.axis("off")
                continue
            pos = range(len(it["rungs"]))
            ax.bar(pos, [100 * v for v in it["success"]], color=COLOURS.get(ctrl, "k"), alpha=0.6)
            ax.axhline(100 * PASS_SHARE, color="0.3", lw=0.8, ls=":")
            ax.set_ylim(0, 105)
            ax.set_xticks(list(pos), [f"{v:g}" for v in it["rungs"]], fontsize=7)
            ax.tick_params(labelsize=7)
            ax.set_title(f"{name} ({it['unit']}): {ctrl}", fontsize=8)
            if j == 0:
                ax.set_ylabel("success (%)", fontsize=7)
            twin = ax.twinx()
            twin.plot(list(pos), it["speed_bl_min"], "k.-", lw=1)
            finite = [v for v in it["speed_bl_min"] if math.isfinite(v)]
            twin.set_ylim(min([0.0, *finite]), 1.1 * max([0.1, *finite]))  # from 0: no exaggeration
            twin.tick_params(labelsize=7)
            if j == len(controllers) - 1:
                twin.set_ylabel("speed (BL/min)", fontsize=7)
    return _save(fig, "ladders: success over held-out seeds (bars) and speed (line) at each rung",
                 os.path.join(out, "ladders.png"))


def plots(results: list[dict], rows: list[dict], out: str, scenarios: dict | None = None) -> list[str]:
    from .bench import ladders, load_scenarios

    scenarios = scenarios if scenarios is not None else load_scenarios("all")
    files = [trajectories(results, out, scenarios), speeds(rows, out)]
    lad = ladder_plots(ladders(rows, scenarios), out)
    return files + ([lad] if lad else [])
