"""One command at a time in a results folder.

Two suites, sweeps or searches in one folder (the same command started twice, from two
terminals or by an overlapping scheduled job) would both run every missing run, write
the same MCAP files at once (each then garbage) and append the same rows. The first
takes ``DIR/.wormfield.lock`` (an advisory ``flock``, which the system releases when its
process ends, however it ends: a killed command leaves no stale lock); the second is
refused at once, naming the folder and the process that holds it.
"""

from __future__ import annotations

import contextlib
import fcntl
import os

from ..errors import InputError

LOCK_NAME = ".wormfield.lock"


@contextlib.contextmanager
def folder_lock(folder: str, command: str):
    """Hold ``folder``'s lock (the folder made if it is missing) while the block lasts; an
    ``InputError`` if another process holds it. ``command`` names the holder in the file."""
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, LOCK_NAME)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
            raise InputError(f"--out {folder!r}: in use by {holder}; wait for it to finish (or stop it), or give "
                             "another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{command} (pid {os.getpid()})".encode(), 0)
        yield
    finally:
        os.close(fd)  # the lock goes with the descriptor
