"""MCAP recording of a run (the contract documented in
logs/SCHEMA.md). Protobuf-encoded; ``log_time`` = simulation time in ns; ``sequence`` =
the control step. Crash safety: the chunk in progress is closed and the file flushed
about once a wall-clock second, so a killed run loses at most its last second; a clean
``close`` writes the summary and index.
"""

from __future__ import annotations

import json
import time

import numpy as np
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from mcap.writer import CompressionType, Writer
from mcap.well_known import MessageEncoding
from mcap_protobuf.schema import register_schema

from .messages import Contacts, Descending, Metrics, Terrain

FLUSH_EVERY = 1.0  # wall seconds
LEVELS = {"debug": Log.DEBUG, "info": Log.INFO, "warning": Log.WARNING, "error": Log.ERROR}


def _stamp(msg_field, t: float):
    msg_field.seconds = int(t)
    msg_field.nanos = int(round((t - int(t)) * 1e9)) % 1_000_000_000


def raw_image(a: np.ndarray, t: float, frame: str = "field") -> RawImage:
    """A 2-D float32 array as a Foxglove RawImage 32FC1 (height = rows)."""
    a = np.ascontiguousarray(a, dtype=np.float32)
    im = RawImage(frame_id=frame, width=a.shape[1], height=a.shape[0], encoding="32FC1",
                  step=4 * a.shape[1], data=a.tobytes())
    _stamp(im.timestamp, t)
    return im


def point_cloud(x: np.ndarray, t: float) -> PointCloud:
    """Node positions (N, 3) m as a Foxglove PointCloud of float32 x, y, z in 'world'."""
    pc = PointCloud(frame_id="world", point_stride=12,
                    data=np.ascontiguousarray(x, dtype=np.float32).tobytes())
    _stamp(pc.timestamp, t)
    pc.pose.orientation.w = 1.0
    for k, name in enumerate("xyz"):
        pc.fields.append(PackedElementField(name=name, offset=4 * k, type=PackedElementField.FLOAT32))
    return pc


def terrain_message(ground) -> Terrain:
    """The ground (``mechanics.terrain.Terrain``) as a ``wormfield.Terrain``: all a reader
    needs to draw it, the rough ground's random heights included."""
    nx, ny = ground.heights.shape
    msg = Terrain(kind=ground.kind, slope_x=ground.slope_x, slope_y=ground.slope_y, origin_x=ground.origin[0],
                  origin_y=ground.origin[1], spacing=ground.spacing, nx=nx, ny=ny)
    msg.heights.extend(np.asarray(ground.heights, np.float32).ravel().tolist())
    if np.any(ground.friction != 1.0):
        msg.friction.extend(np.asarray(ground.friction, np.float32).ravel().tolist())
    return msg


def ground_of(msg: Terrain):
    """The ``mechanics.terrain.Terrain`` a ``wormfield.Terrain`` message describes."""
    from wormfield.mechanics.terrain import Terrain as Ground

    shape = (msg.nx, msg.ny)
    heights = np.asarray(msg.heights, np.float64).reshape(shape)
    friction = np.asarray(msg.friction, np.float64).reshape(shape) if len(msg.friction) else np.ones(shape)
    return Ground(slope_x=msg.slope_x, slope_y=msg.slope_y, heights=heights, origin=(msg.origin_x, msg.origin_y),
                  spacing=msg.spacing, kind=msg.kind, friction=friction)


class Recorder:
    """Writes one run's MCAP file. Call ``record`` each logged step, ``log`` for events,
    ``close`` at the end (also on failure: the file is then complete up to it)."""

    def __init__(self, path: str, config_toml: str, run_info: dict, topology: dict, ground=None):
        self.path = path
        self._fh = open(path, "wb")
        self._w = Writer(self._fh, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="wormfield")
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._last_flush = time.monotonic()
        self._w.add_metadata("config", {"toml": config_toml})
        self._w.add_metadata("run", {k: str(v) for k, v in run_info.items()})
        self._w.add_attachment(create_time=time.time_ns(), log_time=0, name="mesh_topology.json",
                               media_type="application/json", data=json.dumps(topology).encode())
        self.closed = False
        if ground is not None:
            self.write("/world/terrain", terrain_message(ground), 0.0, 0)

    def _channel(self, topic: str, cls) -> int:
        if topic not in self._channels:
            name = cls.DESCRIPTOR.full_name
            if name not in self._schemas:
                self._schemas[name] = register_schema(self._w, cls)
            self._channels[topic] = self._w.register_channel(topic=topic, message_encoding=MessageEncoding.Protobuf,
                                                             schema_id=self._schemas[name])
        return self._channels[topic]

    def write(self, topic: str, msg, t: float, step: int) -> None:
        ns = int(round(t * 1e9))
        self._w.add_message(channel_id=self._channel(topic, type(msg)), log_time=ns, publish_time=ns,
                            data=msg.SerializeToString(), sequence=step)

    def record(self, t: float, step: int, positions, in_contact, f_normal, f_friction,
               fields: dict, sensors: dict, descending: dict, metrics: dict) -> None:
        """One logged step of worm 0. ``fields``: {(group, population): (n_axial, n_circ)};
        ``sensors``: {name: (n_axial, n_circ)}."""
        self.write("/body/nodes", point_cloud(positions, t), t, step)
        c = Contacts(t=t)
        c.in_contact.extend(in_contact.tolist())
        c.normal_force.extend(np.asarray(f_normal, np.float32).ravel().tolist())
        c.friction_force.extend(np.asarray(f_friction, np.float32).ravel().tolist())
        self.write("/body/contacts", c, t, step)
        for (group, pop), a in fields.items():
            self.write(f"/fields/{group}/{pop}", raw_image(a, t), t, step)
        for name, a in sensors.items():
            self.write(f"/sensors/{name}", raw_image(a, t), t, step)
        self.write("/control/descending", Descending(t=t, **{k: float(descending[k]) for k in
                                                             ("w_iae", "w_ipe", "turn", "pitch")}), t, step)
        com = metrics["com"]
        slip = metrics["slip"]
        self.write("/metrics", Metrics(t=t, com_x=com[0], com_y=com[1], com_z=com[2], heading=metrics["heading"],
                                       speed=metrics["speed"], body_length=metrics["body_length"],
                                       slip=float("nan") if slip is None else slip,
                                       roll=metrics.get("roll", float("nan"))), t, step)
        self.maybe_flush()

    def log(self, t: float, level: str, text: str, step: int = 0) -> None:
        msg = Log(level=LEVELS[level], message=text, name="wormfield")
        _stamp(msg.timestamp, t)
        self.write("/log", msg, t, step)
        self.maybe_flush(force=level in ("warning", "error"))

    def maybe_flush(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._last_flush >= FLUSH_EVERY:
            self._w.flush()
            self._last_flush = now

    def abandon(self) -> None:
        """Close the file without finishing it, after a failed write: what was flushed
        before stays readable as a file cut short."""
        if not self.closed:
            self.closed = True
            try:
                self._fh.close()
            except OSError:
                pass

    def close(self) -> None:
        if not self.closed:
            self._w.finish()
            self._fh.close()
            self.closed = True
