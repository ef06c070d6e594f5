"""The small ``wormfield.*`` protobuf messages of the recording, built at import from a
descriptor (no generated code): their schemas travel in the MCAP file like Foxglove's.

- ``wormfield.Contacts``: per node, ring by ring from the head: in contact (bool),
  normal and friction force (N, world frame, x y z interleaved), averaged over the
  control step's substeps.
- ``wormfield.Descending``: w_iae, w_ipe, turn, pitch in force.
- ``wormfield.Metrics``: t (s), centre of mass (m, world), heading (rad, counter-
  clockwise from +x), speed (m/s), body length (m), slip (running, dimensionless), roll
  (rad about the tail -> head axis from as built, unwrapped).
- ``wormfield.Terrain``: the ground (``mechanics.terrain.Terrain``): its kind, the
  plane's slopes, and the heightfield on its grid (``nx`` x ``ny`` cells ``spacing`` m
  apart from ``origin``, x-major) with the friction multiplier on the same grid (empty:
  1 everywhere).
"""

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

_F = descriptor_pb2.FieldDescriptorProto
_SCALARS = {"double": _F.TYPE_DOUBLE, "float": _F.TYPE_FLOAT, "bool": _F.TYPE_BOOL,
            "uint32": _F.TYPE_UINT32, "uint64": _F.TYPE_UINT64,
            "string": _F.TYPE_STRING}

MESSAGES = {
    "Contacts": [("t", "double", False), ("in_contact", "bool", True),
                 ("normal_force", "float", True), ("friction_force", "float", True)],
    "Descending": [("t", "double", False), ("w_iae", "double", False), ("w_ipe", "double", False),
                   ("turn", "double", False), ("pitch", "double", False)],
    "Metrics": [("t", "double", False), ("com_x", "double", False), ("com_y", "double", False),
                ("com_z", "double", False), ("heading", "double", False), ("speed", "double", False),
                ("body_length", "double", False), ("slip", "double", False), ("roll", "double", False)],
    "Terrain": [("kind", "string", False), ("slope_x", "double", False), ("slope_y", "double", False),
                ("origin_x", "double", False), ("origin_y", "double", False), ("spacing", "double", False),
                ("nx", "uint32", False), ("ny", "uint32", False), ("heights", "float", True),
                ("friction", "float", True)],
}


def _build():
    fdp = descriptor_pb2.FileDescriptorProto(name="wormfield.proto", package="wormfield", syntax="proto3")
    for name, fields in MESSAGES.items():
        m = fdp.message_type.add(name=name)
        for number, (fname, ftype, repeated) in enumerate(fields, start=1):
            m.field.add(name=fname, number=number, type=_SCALARS[ftype],
                        label=_F.LABEL_REPEATED if repeated else _F.LABEL_OPTIONAL)
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    return {name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"wormfield.{name}"))
            for name in MESSAGES}


_classes = _build()
Contacts = _classes["Contacts"]
Descending = _classes["Descending"]
Metrics = _classes["Metrics"]
Terrain = _classes["Terrain"]
