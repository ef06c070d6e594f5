"""Reading a run's MCAP file back, including one cut short by a crash.

A finished file is read through its index; a file without a summary (the run was
killed) is read record by record until the damaged tail, and reported as truncated.
Any problem with the file is a ``RecordingError`` with a message for the user.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

MAGIC = b"\x89MCAP0\r\n"
KNOWN_TOPICS = re.compile(r"^(/body/nodes|/body/contacts|/fields/(circumferential|longitudinal)/(E|Ia|Ip)"
                          r"|/sensors/[A-Za-z0-9_]+|/control/descending|/metrics|/log)$")


class RecordingError(Exception):
    """The file cannot be read as a wormfield recording; the message says why."""


@dataclass
class RunFile:
    path: str
    messages: dict = field(default_factory=dict)  # topic -> list of (log_time ns, decoded message)
    schemas: dict = field(default_factory=dict)  # topic -> schema name
    metadata: dict = field(default_factory=dict)  # name -> {key: value}
    attachments: dict = field(default_factory=dict)  # name -> bytes
    truncated: bool = False
    damage: str = ""  # what stopped the reading of a truncated file

    @property
    def duration(self) -> float:
        times = [m[-1][0] for m in self.messages.values() if m]
        return max(times) / 1e9 if times else 0.0


def read_run(path: str) -> RunFile:
    if not os.path.exists(path):
        raise RecordingError(f"{path}: no such file")
    with open(path, "rb") as fh:
        if fh.read(len(MAGIC)) != MAGIC:
            raise RecordingError(f"{path}: not an MCAP file (its first bytes are not the MCAP magic)")
        fh.seek(0)
        run = RunFile(path=path)
        factory = DecoderFactory()
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        decoders: dict[int, object] = {}
        try:
            for record in StreamReader(fh, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    ch = channels[record.channel_id]
                    if record.channel_id not in decoders:
                        dec = factory.decoder_for(ch.message_encoding, schemas.get(ch.schema_id))
                        if dec is None:
                            raise RecordingError(f"{path}: topic {ch.topic} is not protobuf-encoded")
                        decoders[record.channel_id] = dec
                        run.schemas[ch.topic] = schemas[ch.schema_id].name
                    run.messages.setdefault(ch.topic, []).append((record.log_time, decoders[record.channel_id](record.data)))
                elif isinstance(record, Metadata):
                    run.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Attachment):
                    run.attachments[record.name] = record.data
        except RecordingError:
            raise
        except (McapError, EOFError, ValueError, KeyError, OSError) as e:
            run.truncated, run.damage = True, f"{type(e).__name__}: {e}"
    if not run.messages and not run.metadata:
        raise RecordingError(f"{path}: holds no readable records" + (f" ({run.damage})" if run.damage else ""))
    unknown = sorted(t for t in run.messages if not KNOWN_TOPICS.match(t))
    if unknown:
        raise RecordingError(f"{path}: topics outside the wormfield contract: {', '.join(unknown)}")
    if "/body/nodes" not in run.messages:
        raise RecordingError(f"{path}: no /body/nodes topic: not a wormfield run")
    return run
