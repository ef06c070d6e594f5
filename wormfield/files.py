"""Files written whole in one go, a failed write an ``OSError`` naming the file.

A write that fails at its close (a full disk, a quota) raises an OSError without a file
name; re-raised with it, ``cli.main`` turns it into exit 2 naming the file
(``cli.WRITE_REFUSED``).
"""

from __future__ import annotations


def write_whole(path: str, data, mode: str = "w") -> None:
    """``data`` (str for a text ``mode``, bytes for a binary one) into ``path``."""
    try:
        with open(path, mode) as fh:
            fh.write(data)
    except OSError as e:
        raise OSError(e.errno, e.strerror, path) from None
