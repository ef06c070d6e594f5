"""Replay a run's MCAP file into a rerun recording (``wormfield replay``).

Entities, on the timeline ``sim_time`` (seconds of simulation), z up (``ViewCoordinates``
on the root), metres in the world frame:
- ``body/mesh``: the tube surface (Mesh3D from the attached topology, with vertex
  normals so that it is shaded), coloured by how far each ring is squeezed (its mean
  radius against the rest radius: the peristaltic wave, seen on the body);
- ``body/fibers``: the helical fibers as line segments; ``body/contacts``: the nodes
  touching the ground (red points); ``body/com``: the centre of mass now, and
  ``body/com_path`` its whole path (static);
- ``terrain``: the ground the run had (static Mesh3D over the region the body crossed,
  rebuilt from the run's config: slopes, step, bumps, rough ground, channel walls and
  bend; friction patches darker where the friction is lower);
- ``fields/<group>/<population>`` and ``sensors/<name>``: each map as a colour-mapped
  image (viridis, one fixed range per map over the whole run: rows = axial cells, head
  at the top, each cell drawn some times wider than tall so that the columns around the
  body can be seen);
- ``kymograph/<group>``: E over the run (static; rows = axial cells, head at the top,
  columns = records, each cell the mean around the body), labelled at head, tail and the
  run's first and last time;
- ``metrics/speed`` (m/s), ``metrics/heading_deg`` and ``metrics/roll_deg`` (degrees),
  ``metrics/slip``, ``metrics/body_length`` (m), ``descending/<signal>``; ``log``, with a
  warning where the body rolled past 90 degrees;
plus a default blueprint: the 3-D view framing the whole path, the kymographs, the field
images and one plot per unit on one screen.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np

from wormfield.fields.params import GROUPS, POPULATIONS

from .reader import RunFile

# /metrics field -> (entity, factor to the plotted unit)
METRICS = {"speed": ("metrics/speed", 1.0), "heading": ("metrics/heading_deg", 180 / math.pi),
           "roll": ("metrics/roll_deg", 180 / math.pi), "slip": ("metrics/slip", 1.0),
           "body_length": ("metrics/body_length", 1.0)}
DESCENDING = ("w_iae", "w_ipe", "turn", "pitch")
SQUEEZE_RANGE = 0.45  # the colour scale's top: the default actuators' largest squeeze


def _image(msg) -> np.ndarray:
    return np.frombuffer(msg.data, dtype=np.float32).reshape(msg.height, msg.width)


def coloured(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``a`` as viridis RGB (uint8), ``lo`` .. ``hi`` onto the whole scale."""
    from matplotlib import colormaps

    span = hi - lo if hi > lo else 1.0
    rgba = colormaps["viridis"](np.clip((np.asarray(a, float) - lo) / span, 0.0, 1.0))
    return (rgba[..., :3] * 255).astype(np.uint8)


def vertex_normals(pts: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Unit normals at the vertices: the area-weighted normals of the triangles around each."""
    a, b, c = (pts[triangles[:, k]] for k in range(3))
    face = np.cross(b - a, c - a)
    n = np.zeros_like(pts)
    for k in range(3):
        np.add.at(n, triangles[:, k], face)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def ring_squeeze(pts: np.ndarray, rings: int, sectors: int, radius: float) -> np.ndarray:
    """Per node, 1 - its ring's mean radius / the rest radius (0 relaxed, + squeezed)."""
    r = pts.reshape(rings, sectors, 3)
    mean = np.linalg.norm(r - r.mean(axis=1, keepdims=True), axis=2).mean(axis=1)
    return np.repeat(1.0 - mean / radius, sectors)


def _config(run: RunFile):
    from wormfield import config

    text = run.metadata.get("config", {}).get("toml")
    return config.from_dict(tomllib.loads(text)) if text else config.Config()


def terrain_mesh(cfg, path_xy: np.ndarray, margin: float = 0.8, spacing: float = 0.02) -> dict:
    """Mesh3D arguments for the run's ground over the region its path crossed."""
    from wormfield.simulation import make_terrain

    ground = make_terrain(cfg.terrain)
    (x0, y0), (x1, y1) = path_xy.min(axis=0) - margin, path_xy.max(axis=0) + margin
    xs, ys = np.arange(x0, x1 + spacing, spacing), np.arange(y0, y1 + spacing, spacing)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([X, Y, ground.height(X, Y)], axis=-1).reshape(-1, 3)
    nx, ny = X.shape
    k = np.arange(nx * ny).reshape(nx, ny)[:-1, :-1].ravel()
    tri = np.concatenate([np.stack([k, k + ny, k + 1], 1), np.stack([k + 1, k + ny, k + ny + 1], 1)])
    shade = 0.35 + 0.4 * np.clip(ground.friction_scale(X, Y).ravel(), 0.0, 1.5) / 1.5
    colours = (np.stack([shade * 0.9, shade, shade * 0.8], axis=1) * 255).astype(np.uint8)
    return dict(vertex_positions=pts, triangle_indices=tri.astype(np.uint32),
                vertex_normals=vertex_normals(pts, tri), vertex_colors=colours)


def _range(frames) -> tuple[float, float]:
    values = np.concatenate([_image(m).ravel() for _, m in frames]) if frames else np.zeros(1)
    values = values[np.isfinite(values)]
    return (float(values.min()), float(values.max())) if values.size else (0.0, 1.0)


def _side_by_side(entities: list[str], width: float, gap: float = 4.0) -> None:
    """Static 2-D offsets that put the images of ``entities``, each ``width`` pixels wide,
    in a row with ``gap`` pixels between them, labelled by their last path element."""
    import rerun as rr

    for k, entity in enumerate(entities):
        rr.log(entity, rr.Transform3D(translation=[k * (width + gap), 0.0, 0.0]), static=True)
        rr.log(f"{entity}/label", rr.Points2D([[width / 2, -2.0]], radii=0.1, labels=[entity.rsplit("/", 1)[-1]],
                                              show_labels=True), static=True)


def blueprint(centre=(0.0, 0.0, 0.1), extent: float = 1.0, sensors=()):
    """Body, kymographs, field images and plots on one screen; the 3-D eye framing a path
    of ``extent`` m around ``centre``."""
    import rerun.blueprint as rrb

    cx, cy, cz = centre
    d = max(extent, 0.7)
    eye = rrb.EyeControls3D(position=[cx - 0.6 * d, cy - 1.4 * d, cz + 0.9 * d], look_target=[cx, cy, cz],
                            eye_up=[0.0, 0.0, 1.0])
    # one view per group and one for the sensors, their maps side by side (``_side_by_side``):
    # fewer views draw faster, which a software renderer needs
    maps = [rrb.Spatial2DView(origin=f"fields/{g}", name=f"{g}: E, Ia, Ip") for g in GROUPS]
    if sensors:
        maps.append(rrb.Spatial2DView(origin="sensors", name="sensors: " + ", ".join(sensors)))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/", contents=["/body/**", "/terrain/**"], name="body", eye_controls=eye),
                rrb.Horizontal(
                    rrb.Spatial2DView(origin="kymograph/circumferential", name="kymograph: circumferential E"),
                    rrb.Spatial2DView(origin="kymograph/longitudinal", name="kymograph: longitudinal E"),
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(
                rrb.Horizontal(*maps),
                rrb.TimeSeriesView(origin="metrics/speed", name="speed (m/s)"),
                rrb.TimeSeriesView(origin="/", contents=["/metrics/heading_deg", "/metrics/roll_deg"],
                                   name="heading, roll (deg)"),
                rrb.TimeSeriesView(origin="metrics/slip", name="slip"),
                rrb.TimeSeriesView(origin="metrics/body_length", name="body length (m)"),
                rrb.TimeSeriesView(origin="descending", name="descending signals"),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="sim_time", play_state="following"),  # opens on the run's last record
        collapse_panels=True,
    )


def replay(run: RunFile, save: str | None = None, spawn: bool = False) -> dict:
    """Log ``run`` into a rerun recording, saved to ``save`` (.rrd) or sent to a
    spawned viewer. Returns counts of what was logged."""
    import rerun as rr

    cfg = _config(run)
    nodes = [(t, np.frombuffer(pc.data, dtype=np.float32).reshape(-1, pc.point_stride // 4)[:, :3])
             for t, pc in run.messages["/body/nodes"]]
    com = np.array([pts.mean(axis=0) for _, pts in nodes])
    extent = float(np.ptp(com[:, :2], axis=0).max()) + cfg.body.length
    sensors = sorted(t.split("/", 2)[2] for t in run.messages if t.startswith("/sensors/"))
    bp = blueprint(tuple(com.mean(axis=0)), extent, sensors)
    rr.init("wormfield", recording_id=run.metadata.get("run", {}).get("seed", "0") + ":" + run.path,
            spawn=False)
    if save:
        rr.save(save, default_blueprint=bp)
    elif spawn:
        rr.spawn(default_blueprint=bp)
    rr.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rr.log("terrain", rr.Mesh3D(**terrain_mesh(cfg, com[:, :2])), static=True)
    rr.log("body/com_path", rr.LineStrips3D([com], colors=[250, 200, 60], radii=0.002), static=True)

    topo = json.loads(run.attachments.get("mesh_topology.json", b"{}") or b"{}")
    triangles = np.asarray(topo.get("triangles", []), dtype=np.uint32)
    edges = np.asarray(topo.get("edges", []), dtype=np.int64)
    rings, sectors = topo.get("rings"), topo.get("sectors")
    counts = {"mesh": 0, "contacts": 0, "fields": 0, "metrics": 0}
    contacts = {t: m for t, m in run.messages.get("/body/contacts", [])}
    for (t_ns, pts), c in zip(nodes, com):
        rr.set_time("sim_time", duration=t_ns / 1e9)
        if len(triangles) and rings and sectors:
            squeeze = ring_squeeze(pts, rings, sectors, cfg.body.radius)
            rr.log("body/mesh", rr.Mesh3D(vertex_positions=pts, triangle_indices=triangles,
                                          vertex_normals=vertex_normals(pts, triangles),
                                          vertex_colors=coloured(squeeze, 0.0, SQUEEZE_RANGE)))
        else:
            rr.log("body/mesh", rr.Points3D(pts, radii=0.004))
        if len(edges):
            rr.log("body/fibers", rr.LineStrips3D(pts[edges], colors=[40, 40, 40], radii=0.0008))
        rr.log("body/com", rr.Points3D([c], colors=[250, 200, 60], radii=0.01))
        counts["mesh"] += 1
        contact = contacts.get(t_ns)
        if contact is not None:
            touching = np.asarray(contact.in_contact, dtype=bool)
            rr.log("body/contacts", rr.Points3D(pts[touching], colors=[230, 40, 40], radii=0.006))
            counts["contacts"] += 1

    groups = [[f"fields/{g}/{p}" for p in POPULATIONS] for g in GROUPS] + [[f"sensors/{s}" for s in sensors]]
    for entities in groups:
        width = 0
        for entity in entities:
            frames = run.messages.get("/" + entity, [])
            lo, hi = _range(frames)
            for t_ns, im in frames:
                rr.set_time("sim_time", duration=t_ns / 1e9)
                image = _image(im)
                image = np.repeat(image, max(1, image.shape[0] // (4 * image.shape[1])), axis=1)  # cells 4:1, not 26:1
                width = image.shape[1]
                rr.log(entity, rr.Image(coloured(image, lo, hi)))
                counts["fields"] += entity.startswith("fields/")
        if width:
            _side_by_side(entities, width)
    for g in GROUPS:
        frames = run.messages.get(f"/fields/{g}/E", [])
        if frames:
            kymo = np.stack([_image(im).mean(axis=1) for _, im in frames], axis=1)
            kymo = np.repeat(kymo, max(1, kymo.shape[0] // kymo.shape[1]), axis=1)  # about square
            lo, hi = _range(frames)
            rr.log(f"kymograph/{g}", rr.Image(coloured(kymo, lo, hi)), static=True)
            rows, cols = kymo.shape
            rr.log(f"kymograph/{g}/labels", rr.Points2D(
                [[0, 0], [0, rows - 1], [cols - 1, rows - 1]], radii=0.5, colors=[255, 255, 255],
                labels=["head, t = 0", "tail", f"t = {frames[-1][0] / 1e9:.1f} s"],
                show_labels=True), static=True)

    rolled = False
    for t_ns, m in run.messages.get("/metrics", []):
        rr.set_time("sim_time", duration=t_ns / 1e9)
        for name, (entity, factor) in METRICS.items():
            value = getattr(m, name) * factor
            if np.isfinite(value):
                rr.log(entity, rr.Scalars(value))
        if not rolled and abs(m.roll) > math.pi / 2:
            rolled = True
            rr.log("log", rr.TextLog(f"rolled past 90 degrees at t = {t_ns / 1e9:.2f} s", level=rr.TextLogLevel.WARN))
        counts["metrics"] += 1
    for t_ns, d in run.messages.get("/control/descending", []):
        rr.set_time("sim_time", duration=t_ns / 1e9)
        for name in DESCENDING:
            rr.log(f"descending/{name}", rr.Scalars(getattr(d, name)))
    for t_ns, msg in run.messages.get("/log", []):
        rr.set_time("sim_time", duration=t_ns / 1e9)
        rr.log("log", rr.TextLog(msg.message))
    if save:
        rr.disconnect()
    return counts
