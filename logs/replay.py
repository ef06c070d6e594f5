"""Replay runs' MCAP files into one rerun recording (``wormfield replay``).

One run: its entities at the root (``logs/scene.py`` lists them), z up
(``ViewCoordinates`` on the root), the kymographs static, and a blueprint that shows
body, kymographs, field and sensor maps and one plot per unit on one screen, the 3-D
view framing the whole path. Several runs: each under ``runs/<k>_<file name>``, on the
one timeline (synchronised on simulated time), a 3-D view per run side by side and
each plot overlaying every run.
"""

from __future__ import annotations

import os
import tomllib

import numpy as np

from wormfield.fields.params import GROUPS, POPULATIONS

from .reader import RunFile
from .scene import Scene


def _image(msg) -> np.ndarray:
    return np.frombuffer(msg.data, dtype=np.float32).reshape(msg.height, msg.width)


def kymograph(frames) -> np.ndarray:
    """(axial cells, records): each record's map averaged around the body."""
    return np.stack([_image(im).mean(axis=1) for _, im in frames], axis=1)


def config_of(run: RunFile):
    """The config the run ran (the embedded default for a file without one)."""
    from wormfield import config

    text = run.metadata.get("config", {}).get("toml")
    return config.from_dict(tomllib.loads(text)) if text else config.Config()


def ground_of_run(run: RunFile, cfg):
    """The ground the run had: from its ``/world/terrain`` message, or (a file written
    before the message existed) rebuilt from its config."""
    from wormfield.simulation import make_terrain

    from .recorder import ground_of

    msgs = run.messages.get("/world/terrain")
    return ground_of(msgs[0][1]) if msgs else make_terrain(cfg.terrain)


def _range(frames) -> tuple[float, float]:
    values = np.concatenate([_image(m).ravel() for _, m in frames]) if frames else np.zeros(1)
    values = values[np.isfinite(values)]
    return (float(values.min()), float(values.max())) if values.size else (0.0, 1.0)


def _com(nodes: list) -> np.ndarray:
    """(records, 3) m: the centre of mass at each record of ``RunFile.nodes``."""
    return np.array([pts.mean(axis=0) for _, pts in nodes])


def _eye(centre, extent: float):
    import rerun.blueprint as rrb

    cx, cy, cz = centre
    d = max(extent, 0.7)
    return rrb.EyeControls3D(position=[cx - 0.6 * d, cy - 1.4 * d, cz + 0.9 * d], look_target=[cx, cy, cz],
                             eye_up=[0.0, 0.0, 1.0])


ANGLE_SPAN_DEG = 10.0  # the heading/roll plot shows at least +-this: a straight run's 1e-11 is no signal


def angle_range(runs) -> tuple[float, float]:
    """The heading and roll plot's range, deg: the runs' headings and rolls (from the
    first record) with a margin, and at least +-``ANGLE_SPAN_DEG``, so that a straight,
    level run shows flat lines rather than its rounding autoscaled to fill the plot."""
    lo, hi = -ANGLE_SPAN_DEG, ANGLE_SPAN_DEG
    for run in runs:
        rows = run.messages.get("/metrics", [])
        if rows:
            heading = np.degrees(np.unwrap([m.heading for _, m in rows]))
            roll = np.degrees(np.unwrap([m.roll for _, m in rows]))
            both = np.concatenate([heading, roll])  # roll is NaN in files written before it existed
            if np.isfinite(both).any():
                lo, hi = min(lo, float(np.nanmin(both))), max(hi, float(np.nanmax(both)))
    margin = 0.05 * (hi - lo)
    return float(lo - margin), float(hi + margin)


def _plots(prefixes=("",), angles: tuple[float, float] | None = None) -> list:
    """One plot per unit, each overlaying the runs under ``prefixes``; the heading and
    roll over ``angles`` (deg; None: scaled to the data, as a live view's must)."""
    import rerun.blueprint as rrb

    def under(*entities):
        return [f"/{p}/{e}".replace("//", "/") for p in prefixes for e in entities]

    return [rrb.TimeSeriesView(origin="/", contents=under("metrics/speed"), name="speed (m/s)"),
            rrb.TimeSeriesView(origin="/", contents=under("metrics/heading_deg", "metrics/roll_deg"),
                               name="heading, roll (deg)",
                               axis_y=None if angles is None else rrb.ScalarAxis(range=angles, zoom_lock=False)),
            rrb.TimeSeriesView(origin="/", contents=under("metrics/slip"), name="slip"),
            rrb.TimeSeriesView(origin="/", contents=under("metrics/body_length"), name="body length (m)"),
            rrb.TimeSeriesView(origin="/", contents=under("descending/**"), name="descending signals")]


def blueprint(centre=(0.0, 0.0, 0.1), extent: float = 1.0, sensors=(), angles=None):
    """Body, kymographs, field images and plots on one screen; the 3-D eye framing a path
    of ``extent`` m around ``centre``; ``angles``: the heading and roll plot's range."""
    import rerun.blueprint as rrb

    # one view per group and one for the sensors, their maps side by side (``Scene.maps``):
    # fewer views draw faster, which a software renderer needs
    maps = [rrb.Spatial2DView(origin=f"fields/{g}", name=f"{g}: E, Ia, Ip") for g in GROUPS]
    if sensors:
        maps.append(rrb.Spatial2DView(origin="sensors", name="sensors: " + ", ".join(sensors)))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/", contents=["/body/**", "/terrain/**"], name="body",
                                  eye_controls=_eye(centre, extent)),
                rrb.Horizontal(
                    rrb.Spatial2DView(origin="kymograph/circumferential", name="kymograph: circumferential E"),
                    rrb.Spatial2DView(origin="kymograph/longitudinal", name="kymograph: longitudinal E"),
                ),
                row_shares=[3, 2],
            ),
            # the maps' row as tall as two plots: a map of 229 cells drawn in a sixth of the
            # column's height was a few pixels wide
            rrb.Vertical(rrb.Horizontal(*maps), *_plots(angles=angles), row_shares=[2, 1, 1, 1, 1, 1]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time", play_state="following"),  # opens on the run's last record
        collapse_panels=True,
    )


def blueprint_side_by_side(views: list[tuple[str, str, tuple, float]], angles=None):
    """A 3-D view per run (``views``: prefix, name, centre, extent) in a row, and the
    plots of every run overlaid below."""
    import rerun.blueprint as rrb

    bodies = [rrb.Spatial3DView(origin="/", contents=[f"/{p}/body/**", f"/{p}/terrain/**"], name=name,
                                eye_controls=_eye(centre, extent)) for p, name, centre, extent in views]
    prefixes = [p for p, *_ in views]
    return rrb.Blueprint(
        rrb.Vertical(rrb.Horizontal(*bodies), rrb.Horizontal(*_plots(prefixes, angles)), row_shares=[3, 2]),
        rrb.TimePanel(timeline="sim_time", play_state="following"),
        collapse_panels=True,
    )


def log_run(run: RunFile, prefix: str = "") -> dict:
    """Log one run's records under ``prefix`` into the current recording. Returns
    counts of what was logged."""
    cfg = config_of(run)
    scene = Scene(_topology(run), cfg.body.radius, prefix)
    nodes = run.nodes()
    com = _com(nodes)
    scene.terrain(ground_of_run(run, cfg), com[:, :2])
    scene.com_path(com)
    counts = {"mesh": 0, "contacts": 0, "fields": 0, "metrics": 0}
    contacts = {t: m for t, m in run.messages.get("/body/contacts", [])}
    for t_ns, pts in nodes:
        scene.at(t_ns / 1e9)
        contact = contacts.get(t_ns)
        scene.body(pts, None if contact is None else contact.in_contact)
        counts["mesh"] += 1
        counts["contacts"] += contact is not None

    sensors = _sensor_names(run)
    groups = {f"fields/{g}": {p: f"/fields/{g}/{p}" for p in POPULATIONS} for g in GROUPS}
    groups["sensors"] = {s: f"/sensors/{s}" for s in sensors}
    for group, topics in groups.items():
        frames = {name: run.messages.get(topic, []) for name, topic in topics.items()}
        frames = {name: f for name, f in frames.items() if f}
        ranges = {name: _range(f) for name, f in frames.items()}
        by_time: dict[int, dict] = {}
        for name, f in frames.items():
            for t_ns, im in f:
                by_time.setdefault(t_ns, {})[name] = _image(im)
        for t_ns in sorted(by_time):
            scene.at(t_ns / 1e9)
            scene.maps(group, by_time[t_ns], ranges)
            counts["fields"] += len(by_time[t_ns]) if group.startswith("fields/") else 0
    for g in GROUPS:
        frames = run.messages.get(f"/fields/{g}/E", [])
        if frames:
            scene.kymograph(g, kymograph(frames), *_range(frames), frames[-1][0] / 1e9)

    for t_ns, m in run.messages.get("/metrics", []):
        scene.at(t_ns / 1e9)
        scene.metrics(t_ns / 1e9, m)
        counts["metrics"] += 1
    for t_ns, d in run.messages.get("/control/descending", []):
        scene.at(t_ns / 1e9)
        scene.descending(d)
    for t_ns, msg in run.messages.get("/log", []):
        scene.at(t_ns / 1e9)
        scene.text(msg.message)
    return counts


def _topology(run: RunFile) -> dict:
    import json

    return json.loads(run.attachments.get("mesh_topology.json", b"{}") or b"{}")


def _sensor_names(run: RunFile) -> list[str]:
    return sorted(t.split("/", 2)[2] for t in run.messages if t.startswith("/sensors/"))


def _framing(run: RunFile) -> tuple[tuple, float]:
    com = _com(run.nodes())
    return tuple(com.mean(axis=0)), float(np.ptp(com[:, :2], axis=0).max()) + config_of(run).body.length


def prefixes_for(paths: list[str]) -> list[str]:
    """The entity prefix of each run replayed side by side: ``runs/<k>_<file stem>``."""
    stems = [os.path.splitext(os.path.basename(p))[0] for p in paths]
    return ["runs/" + "".join(c if c.isalnum() or c in "-_" else "_" for c in f"{k}_{s}")
            for k, s in enumerate(stems)]


def replay(runs, save: str | None = None, viewer=None) -> dict:
    """Log ``runs`` (a RunFile, or a list of them shown side by side) into one rerun
    recording, saved to ``save`` (.rrd) or sent to ``viewer`` (a ``logs.live.Viewer``,
    started if need be). Returns counts of what was logged."""
    import rerun as rr

    runs = [runs] if isinstance(runs, RunFile) else list(runs)
    if len(runs) == 1:
        run = runs[0]
        bp = blueprint(*_framing(run), _sensor_names(run), angles=angle_range(runs))
        prefixes = [""]
        recording_id = run.metadata.get("run", {}).get("seed", "0") + ":" + run.path
    else:
        prefixes = prefixes_for([r.path for r in runs])
        bp = blueprint_side_by_side([(p, p.split("/", 1)[1], *_framing(r)) for p, r in zip(prefixes, runs)],
                                    angles=angle_range(runs))
        recording_id = "side by side: " + ", ".join(r.path for r in runs)
    rr.init("wormfield", recording_id=recording_id, spawn=False)
    if save:
        rr.save(save, default_blueprint=bp)
    else:
        viewer.connect(bp)
    rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    counts: dict[str, int] = {}
    for run, prefix in zip(runs, prefixes):
        for k, v in log_run(run, prefix).items():
            counts[k] = counts.get(k, 0) + v
    if save:
        rr.disconnect()
    else:
        rr.get_global_data_recording().flush(timeout_sec=30.0)  # all sent before the process ends
    return counts
