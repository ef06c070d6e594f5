"""One mapping from a run's records to rerun entities, shared by the replay of a file
(``logs/replay.py``) and the live view of a running simulation (``logs/live.py``).

Entities, under the scene's ``prefix`` ('' for one run; one prefix per run side by
side), on the timeline ``sim_time`` (seconds of simulation), metres in the world frame:
- ``body/mesh``: the tube surface (Mesh3D with vertex normals, so that it is shaded),
  coloured by how far each ring is squeezed (its mean radius against the rest radius:
  the peristaltic wave, seen on the body);
- ``body/fibers``: the helical fibers as line segments; ``body/contacts``: the nodes
  touching the ground (red points); ``body/com``: the centre of mass now, and
  ``body/com_path`` its path;
- ``terrain``: the ground (static Mesh3D over a region around the path: slopes, step,
  bumps, rough ground, channel walls and bend; friction patches darker where the
  friction is lower);
- ``fields/<group>/<population>`` and ``sensors/<name>``: each map as a colour-mapped
  image (viridis over a fixed range per map; rows = axial cells, head at the top, each
  cell drawn some times wider than tall so that the columns around the body can be
  seen), the maps of a group side by side;
- ``metrics/speed`` (m/s), ``metrics/heading_deg`` and ``metrics/roll_deg`` (degrees),
  ``metrics/slip``, ``metrics/body_length`` (m), ``descending/<signal>``; ``log``, with a
  warning where the body rolled past 90 degrees.
"""

from __future__ import annotations

import functools
import math

import numpy as np

# /metrics field -> (entity, factor to the plotted unit)
METRICS = {"speed": ("metrics/speed", 1.0), "heading": ("metrics/heading_deg", 180 / math.pi),
           "roll": ("metrics/roll_deg", 180 / math.pi), "slip": ("metrics/slip", 1.0),
           "body_length": ("metrics/body_length", 1.0)}
DESCENDING = ("w_iae", "w_ipe", "turn", "pitch")
SQUEEZE_RANGE = 0.45  # the colour scale's top: the default actuators' largest squeeze
IMAGE_GAP = 4.0  # pixels between the maps of a group


@functools.cache
def _viridis() -> np.ndarray:
    """(256, 3) uint8: the viridis scale, looked up once (a live view colours every map
    at every record)."""
    from matplotlib import colormaps

    return (colormaps["viridis"](np.linspace(0.0, 1.0, 256))[:, :3] * 255).astype(np.uint8)


def coloured(a: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``a`` as viridis RGB (uint8), ``lo`` .. ``hi`` onto the whole scale (256 steps)."""
    span = hi - lo if hi > lo else 1.0
    level = np.clip((np.asarray(a, float) - lo) / span, 0.0, 1.0)
    return _viridis()[np.rint(np.nan_to_num(level) * 255).astype(np.intp)]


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


def terrain_mesh(ground, path_xy: np.ndarray, margin: float = 0.8, spacing: float = 0.02) -> dict:
    """Mesh3D arguments for ``ground`` (``mechanics.terrain.Terrain``) over the region
    the path crossed, ``margin`` m beyond it."""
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


def widened(image: np.ndarray) -> np.ndarray:
    """A map's columns repeated so that its cells are about 4:1 (tall:wide), not 26:1."""
    return np.repeat(image, max(1, image.shape[0] // (4 * image.shape[1])), axis=1)


class Scene:
    """Logs one run's records as rerun entities under ``prefix``, into the current
    recording. ``topology``: the mesh attachment (``Simulation.topology``); ``radius``
    the body's rest radius (m), for the squeeze's colour."""

    def __init__(self, topology: dict, radius: float, prefix: str = ""):
        self.prefix = prefix.strip("/")
        self.triangles = np.asarray(topology.get("triangles", []), dtype=np.uint32)
        self.edges = np.asarray(topology.get("edges", []), dtype=np.int64)
        self.rings, self.sectors = topology.get("rings"), topology.get("sectors")
        self.radius = radius
        self.rolled = False
        self._placed: set[str] = set()  # map groups laid out side by side already

    def path(self, entity: str) -> str:
        return f"{self.prefix}/{entity}" if self.prefix else entity

    def log(self, entity: str, value, static: bool = False) -> None:
        import rerun as rr

        rr.log(self.path(entity), value, static=static)

    @staticmethod
    def at(t: float) -> None:
        import rerun as rr

        rr.set_time("sim_time", duration=t)

    def terrain(self, ground, path_xy: np.ndarray, margin: float = 0.8) -> None:
        import rerun as rr

        self.log("terrain", rr.Mesh3D(**terrain_mesh(ground, path_xy, margin)), static=True)

    def com_path(self, com: np.ndarray, static: bool = True) -> None:
        import rerun as rr

        self.log("body/com_path", rr.LineStrips3D([com], colors=[250, 200, 60], radii=0.002), static=static)

    def body(self, pts: np.ndarray, in_contact=None) -> None:
        """The nodes ``pts`` (N, 3) m now; ``in_contact`` (N,) bool, the nodes touching."""
        import rerun as rr

        pts = np.asarray(pts, dtype=np.float32)
        if len(self.triangles) and self.rings and self.sectors:
            squeeze = ring_squeeze(pts, self.rings, self.sectors, self.radius)
            self.log("body/mesh", rr.Mesh3D(vertex_positions=pts, triangle_indices=self.triangles,
                                            vertex_normals=vertex_normals(pts, self.triangles),
                                            vertex_colors=coloured(squeeze, 0.0, SQUEEZE_RANGE)))
        else:
            self.log("body/mesh", rr.Points3D(pts, radii=0.004))
        if len(self.edges):
            self.log("body/fibers", rr.LineStrips3D(pts[self.edges], colors=[40, 40, 40], radii=0.0008))
        self.log("body/com", rr.Points3D([pts.mean(axis=0)], colors=[250, 200, 60], radii=0.01))
        if in_contact is not None:
            touching = np.asarray(in_contact, dtype=bool)
            self.log("body/contacts", rr.Points3D(pts[touching], colors=[230, 40, 40], radii=0.006))

    def maps(self, group: str, images: dict, ranges: dict) -> None:
        """The maps of one group (``fields/<group>`` or ``sensors``) now, side by side:
        ``images`` {name: (n_axial, n_circ)}, ``ranges`` {name: (lo, hi)} fixed per map."""
        import rerun as rr

        width = 0
        for name, image in images.items():
            image = widened(np.asarray(image, dtype=np.float64))
            width = image.shape[1]
            self.log(f"{group}/{name}", rr.Image(coloured(image, *ranges[name])))
        if group not in self._placed and width:
            self._placed.add(group)
            for k, name in enumerate(images):  # static 2-D offsets: one row of maps, labelled
                entity = f"{group}/{name}"
                self.log(entity, rr.Transform3D(translation=[k * (width + IMAGE_GAP), 0.0, 0.0]), static=True)
                self.log(f"{entity}/label", rr.Points2D([[width / 2, -2.0]], radii=0.1, labels=[name],
                                                        show_labels=True), static=True)

    def kymograph(self, group: str, kymo: np.ndarray, lo: float, hi: float, t_end: float) -> None:
        """E over the run: rows = axial cells (head at the top), columns = records, each
        cell the mean around the body."""
        import rerun as rr

        kymo = np.repeat(kymo, max(1, kymo.shape[0] // kymo.shape[1]), axis=1)  # about square
        self.log(f"kymograph/{group}", rr.Image(coloured(kymo, lo, hi)), static=True)
        rows, cols = kymo.shape
        self.log(f"kymograph/{group}/labels", rr.Points2D(
            [[0, 0], [0, rows - 1], [cols - 1, rows - 1]], radii=0.5, colors=[255, 255, 255],
            labels=["head, t = 0", "tail", f"t = {t_end:.1f} s"], show_labels=True), static=True)

    def metrics(self, t: float, m) -> None:
        """One ``/metrics`` record (attributes speed, heading, roll, slip, body_length),
        one plot per unit; the first roll past 90 degrees as a warning."""
        import rerun as rr

        for name, (entity, factor) in METRICS.items():
            value = getattr(m, name) * factor
            if np.isfinite(value):
                self.log(entity, rr.Scalars(value))
        if not self.rolled and abs(m.roll) > math.pi / 2:
            self.rolled = True
            self.text(f"rolled past 90 degrees at t = {t:.2f} s", warning=True)

    def descending(self, d) -> None:
        import rerun as rr

        for name in DESCENDING:
            self.log(f"descending/{name}", rr.Scalars(getattr(d, name)))

    def text(self, message: str, warning: bool = False) -> None:
        import rerun as rr

        self.log("log", rr.TextLog(message, level=rr.TextLogLevel.WARN if warning else rr.TextLogLevel.INFO))
