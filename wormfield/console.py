"""Lines for the user's terminal that may fail without ending anything.

After the terminal closes (SIGHUP: an ssh connection dropped) its streams fail with EIO, a
full disk behind ``2> log`` with ENOSPC, a reader that quit (``| head``) with EPIPE.
What the run computed and recorded must not be lost for a message nobody can read, so
the messages of a run's end and of its extras (the progress line, the live view) go
through ``say``, which reports the failure instead of raising it.
"""

from __future__ import annotations

import sys


def say(text: str, file=None, end: str = "\n") -> str | None:
    """``text`` and ``end`` to ``file`` (default stderr), flushed; None when written,
    else why not (``"OSError: [Errno 5] Input/output error"``)."""
    stream = sys.stderr if file is None else file
    try:
        print(text, file=stream, end=end, flush=True)
    except (OSError, ValueError) as e:  # ValueError: the stream was closed
        return f"{type(e).__name__}: {e}"
    return None
