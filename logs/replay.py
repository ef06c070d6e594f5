"""Replay a run's MCAP file into a rerun recording (``wormfield replay``).

Entities, on the timeline ``sim_time`` (seconds of simulation):
- ``body/mesh``: the tube surface (Mesh3D from the attached topology), m, world frame;
- ``body/contacts``: the nodes touching the ground (red points);
- ``fields/<group>/<population>``: each population as an image (rows = axial cells,
  head at the top);
- ``kymograph/<group>``: E of column 0 over the whole run (static image, rows = axial
  cells, columns = records);
- ``metrics/<name>``: speed (m/s), heading (rad), roll (rad), slip, body length (m);
plus a default blueprint: the body in 3-D beside the kymographs and the metric plots.
"""

from __future__ import annotations

import json

import numpy as np

from wormfield.fields.params import GROUPS, POPULATIONS

from .reader import RunFile

METRICS = ("speed", "heading", "roll", "slip", "body_length")


def _image(msg) -> np.ndarray:
    return np.frombuffer(msg.data, dtype=np.float32).reshape(msg.height, msg.width)


def blueprint():
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="body", name="body"),
            rrb.Vertical(
                rrb.Spatial2DView(origin="kymograph/circumferential", name="kymograph: circumferential E"),
                rrb.Spatial2DView(origin="kymograph/longitudinal", name="kymograph: longitudinal E"),
                rrb.TimeSeriesView(origin="metrics", name="metrics"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def replay(run: RunFile, save: str | None = None, spawn: bool = False) -> dict:
    """Log ``run`` into a rerun recording, saved to ``save`` (.rrd) or sent to a
    spawned viewer. Returns counts of what was logged."""
    import rerun as rr

    rr.init("wormfield", recording_id=run.metadata.get("run", {}).get("seed", "0") + ":" + run.path,
            spawn=False)
    if save:
        rr.save(save, default_blueprint=blueprint())
    elif spawn:
        rr.spawn(default_blueprint=blueprint())
    topo = json.loads(run.attachments.get("mesh_topology.json", b"{}") or b"{}")
    triangles = np.asarray(topo.get("triangles", []), dtype=np.uint32)
    counts = {"mesh": 0, "contacts": 0, "fields": 0, "metrics": 0}

    contacts = {t: m for t, m in run.messages.get("/body/contacts", [])}
    for t_ns, pc in run.messages["/body/nodes"]:
        rr.set_time("sim_time", duration=t_ns / 1e9)
        pts = np.frombuffer(pc.data, dtype=np.float32).reshape(-1, pc.point_stride // 4)[:, :3]
        if len(triangles):
            rr.log("body/mesh", rr.Mesh3D(vertex_positions=pts, triangle_indices=triangles,
                                          albedo_factor=[0.75, 0.7, 0.55, 1.0]))
        else:
            rr.log("body/mesh", rr.Points3D(pts, radii=0.004))
        counts["mesh"] += 1
        c = contacts.get(t_ns)
        if c is not None:
            touching = np.asarray(c.in_contact, dtype=bool)
            rr.log("body/contacts", rr.Points3D(pts[touching], colors=[230, 40, 40], radii=0.006))
            counts["contacts"] += 1

    for g in GROUPS:
        for p in POPULATIONS:
            for t_ns, im in run.messages.get(f"/fields/{g}/{p}", []):
                rr.set_time("sim_time", duration=t_ns / 1e9)
                rr.log(f"fields/{g}/{p}", rr.Image(_image(im)))
                counts["fields"] += 1
        frames = run.messages.get(f"/fields/{g}/E", [])
        if frames:
            kymo = np.stack([_image(im)[:, 0] for _, im in frames], axis=1)
            rr.log(f"kymograph/{g}", rr.Image(np.clip(kymo, 0.0, 1.0)), static=True)

    for t_ns, m in run.messages.get("/metrics", []):
        rr.set_time("sim_time", duration=t_ns / 1e9)
        for name in METRICS:
            value = getattr(m, name)
            if np.isfinite(value):
                rr.log(f"metrics/{name}", rr.Scalars(value))
        counts["metrics"] += 1
    for t_ns, msg in run.messages.get("/log", []):
        rr.set_time("sim_time", duration=t_ns / 1e9)
        rr.log("log", rr.TextLog(msg.message))
    if save:
        rr.disconnect()
    return counts
