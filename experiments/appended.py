"""The one rule for the files a run appends a line to and a resume reads back (a sweep's
``results.csv``, the suite's ``rows.jsonl``): every line is written whole, its line end
last, in one write followed by a flush, so a line is complete exactly when its line end
reached the file. A kill or a full disk mid-write leaves at most one torn line, at the
end, with no line end; ``drop_torn_tail`` finds it, says so and cuts it off before the
file is read or appended to, so a torn row is never counted as done and the next row
never glued onto it."""

from __future__ import annotations

import os


def torn_tail(path: str) -> bytes:
    """The bytes after the last line end of ``path`` (b"" where it ends whole, is empty or
    is absent)."""
    if not os.path.exists(path):
        return b""
    with open(path, "rb") as fh:
        size = fh.seek(0, os.SEEK_END)
        chunk, pos = b"", size
        while pos > 0:  # backwards to the last line end, a block at a time
            step = min(65536, pos)
            pos -= step
            fh.seek(pos)
            chunk = fh.read(step) + chunk
            if b"\n" in chunk:
                break
    return chunk[chunk.rfind(b"\n") + 1:]


def drop_torn_tail(path: str, progress=None) -> int:
    """Cut a torn last line off ``path`` (``torn_tail``); returns how many bytes went, and
    tells ``progress`` (a callable taking a line) what was dropped and why."""
    tail = torn_tail(path)
    if not tail:
        return 0
    with open(path, "rb+") as fh:
        fh.truncate(os.path.getsize(path) - len(tail))
    if progress is not None:
        shown = tail[:60].decode(errors="replace") + ("..." if len(tail) > 60 else "")
        progress(f"{path}: its last line was cut short (a stop or a full disk during its write: {len(tail)} "
                 f"bytes, {shown!r}); dropped, its run runs again")
    return len(tail)
