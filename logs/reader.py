"""Reading a run's MCAP file back, including one cut short by a crash or damaged.

The file is read record by record. Where that stops before the end:
- a file with its summary (a finished run whose bytes were damaged later) is read again
  chunk by chunk through its index: a chunk that does not decode is reported as corrupt
  with its time range (``RunFile.corrupt``), and the chunks after it are read;
- a file without one (the run was killed) keeps what was complete up to the damaged
  tail, and is reported as truncated.
Any problem that leaves nothing to read is a ``RecordingError`` with a message for the
user.
"""

from __future__ import annotations

import io
import os
import re
import stat
from dataclasses import dataclass, field

import numpy as np
import zstandard
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, DataEnd, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from google.protobuf.message import DecodeError
from mcap_protobuf.decoder import DecoderFactory

MAGIC = b"\x89MCAP0\r\n"
KNOWN_TOPICS = re.compile(r"^(/body/nodes|/body/contacts|/fields/(circumferential|longitudinal)/(E|Ia|Ip)"
                          r"|/sensors/[A-Za-z0-9_]+|/control/descending|/metrics|/world/terrain|/log)$")
# what a damaged byte raises from mcap's readers and their decompressors (lz4:
# RuntimeError), caught around their parsing only: the reader's own code is outside
DAMAGE = (McapError, EOFError, ValueError, KeyError, OSError, IndexError, RuntimeError, zstandard.ZstdError)


class RecordingError(Exception):
    """The file cannot be read as a wormfield recording; the message says why."""


class _Damaged(Exception):
    """A record that parsed but cannot be taken as it says: damage of the file, not a
    fault of this reader (whose own exceptions propagate as the bugs they are)."""


@dataclass
class RunFile:
    path: str
    messages: dict = field(default_factory=dict)  # topic -> list of (log_time ns, decoded message)
    schemas: dict = field(default_factory=dict)  # topic -> schema name
    metadata: dict = field(default_factory=dict)  # name -> {key: value}
    attachments: dict = field(default_factory=dict)  # name -> bytes
    truncated: bool = False
    damage: str = ""  # what stopped the reading of a truncated file
    corrupt: list = field(default_factory=list)  # (first s, last s, why) of each chunk that did not decode

    @property
    def duration(self) -> float:
        times = [m[-1][0] for m in self.messages.values() if m]
        return max(times) / 1e9 if times else 0.0

    def nodes(self) -> list:
        """Each record's node positions: (log_time ns, (N, 3) float32 m), ring by ring
        from the head (logs/SCHEMA.md)."""
        return [(t, np.frombuffer(pc.data, dtype=np.float32).reshape(-1, pc.point_stride // 4)[:, :3])
                for t, pc in self.messages.get("/body/nodes", [])]

    def normal_forces(self) -> list:
        """Each record's normal contact force on every node: (log_time ns, (N, 3)
        float32 N, world frame), its control step's mean."""
        return [(t, np.asarray(c.normal_force, np.float32).reshape(-1, 3))
                for t, c in self.messages.get("/body/contacts", [])]


class _Records:
    """Records into a RunFile: schemas and channels kept, messages decoded by topic."""

    def __init__(self, run: RunFile, schemas=None, channels=None):
        self.run, self.factory, self.decoders = run, DecoderFactory(), {}
        self.schemas: dict[int, Schema] = dict(schemas or {})
        self.channels: dict[int, Channel] = dict(channels or {})

    def add(self, record) -> None:
        run = self.run
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels[record.id] = record
        elif isinstance(record, Message):
            ch = self.channels.get(record.channel_id)
            if ch is None:
                raise _Damaged(f"a message on channel {record.channel_id}, which no channel record declares")
            if record.channel_id not in self.decoders:
                if ch.schema_id not in self.schemas:
                    raise _Damaged(f"channel {ch.topic} names schema {ch.schema_id}, which no schema record declares")
                dec = self.factory.decoder_for(ch.message_encoding, self.schemas[ch.schema_id])
                if dec is None:
                    raise RecordingError(f"{run.path}: topic {ch.topic} is not protobuf-encoded")
                self.decoders[record.channel_id] = dec
                run.schemas[ch.topic] = self.schemas[ch.schema_id].name
            try:
                message = self.decoders[record.channel_id](record.data)
            except DecodeError as e:
                raise _Damaged(f"a {ch.topic} message does not decode ({e})") from None
            run.messages.setdefault(ch.topic, []).append((record.log_time, message))
        elif isinstance(record, Metadata):
            run.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment):
            run.attachments[record.name] = record.data


def _read_stream(path: str) -> tuple[RunFile, bool]:
    """Record by record to the end or the first damage; (the run, whether the data
    section was read to its end)."""
    run = RunFile(path=path)
    records, data_end = _Records(run), False
    with open(path, "rb") as fh:
        stream = iter(StreamReader(fh, validate_crcs=True).records)
        while True:
            try:  # mcap's parsing: what it raises is the file's damage
                record = next(stream)
            except StopIteration:
                break
            except DAMAGE as e:
                run.truncated, run.damage = True, f"{type(e).__name__}: {e}"
                break
            data_end = data_end or isinstance(record, DataEnd)
            try:  # this reader's own faults are not caught: they are bugs
                records.add(record)
            except _Damaged as e:
                run.truncated, run.damage = True, str(e)
                break
    return run, data_end


def _record_at(fh, offset: int, length: int):
    """The one record at ``offset`` (a chunk as it is, not broken up)."""
    fh.seek(offset)
    reader = StreamReader(io.BytesIO(fh.read(length)), skip_magic=True, emit_chunks=True, validate_crcs=True)
    return next(iter(reader.records))


def _read_indexed(path: str) -> RunFile | None:
    """Chunk by chunk through the summary's index; None where the file has no readable
    summary (cut short)."""
    with open(path, "rb") as fh:
        try:
            summary = SeekingReader(fh, validate_crcs=True).get_summary()
        except DAMAGE:
            return None
        if summary is None or not summary.chunk_indexes:
            return None
        run = RunFile(path=path)
        records = _Records(run, summary.schemas, summary.channels)
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            span = (ci.message_start_time / 1e9, ci.message_end_time / 1e9)
            try:
                chunk = list(breakup_chunk(_record_at(fh, ci.chunk_start_offset, ci.chunk_length), validate_crc=True))
            except DAMAGE as e:
                run.corrupt.append((*span, f"{type(e).__name__}: {e}"))
                continue
            try:
                for record in chunk:
                    records.add(record)
            except _Damaged as e:
                run.corrupt.append((*span, str(e)))
        for index in list(summary.metadata_indexes) + list(summary.attachment_indexes):
            try:
                record = _record_at(fh, index.offset, index.length)
            except DAMAGE as e:
                run.damage = run.damage or f"{index.name}: {type(e).__name__}: {e}"
                continue
            records.add(record)
    return run


def read_run(path: str) -> RunFile:
    if not os.path.exists(path):
        raise RecordingError(f"{path}: no such file")
    if os.path.isdir(path):
        raise RecordingError(f"{path}: is a directory; give a run's .mcap file")
    if stat.S_ISFIFO(os.stat(path).st_mode):  # opening it would wait for a writer
        raise RecordingError(f"{path}: a FIFO (named pipe), which would block; give a run's MCAP file")
    with open(path, "rb") as fh:
        if fh.read(len(MAGIC)) != MAGIC:
            raise RecordingError(f"{path}: not an MCAP file (its first bytes are not the MCAP magic)")
    run, data_end = _read_stream(path)
    if run.truncated and data_end:  # every chunk read; the damage is in the summary after them
        run.truncated, run.damage = False, f"the summary section is damaged ({run.damage}); every message was read"
    elif run.truncated:
        indexed = _read_indexed(path)
        if indexed is not None:
            run = indexed
    if not run.messages and not run.metadata:
        raise RecordingError(f"{path}: holds no readable records" + (f" ({run.damage})" if run.damage else ""))
    unknown = sorted(t for t in run.messages if not KNOWN_TOPICS.match(t))
    if unknown:
        raise RecordingError(f"{path}: topics outside the wormfield contract: {', '.join(unknown)}")
    if "/body/nodes" not in run.messages:
        if run.truncated:  # a run's file cut before its first record was written whole
            raise RecordingError(f"{path}: cut short before its first record: no /body/nodes message survived "
                                 f"({run.damage or 'the file ends early'}); nothing to show")
        raise RecordingError(f"{path}: no /body/nodes topic: not a wormfield run")
    return run
