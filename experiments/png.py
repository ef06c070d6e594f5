"""PNG files that say when they could not be written.

Matplotlib's PNG writer does not report a failed write: on a full disk it leaves a cut
file, or none, and returns as if it had written it (``savefig`` to /dev/full returns
without an error). So the figure is drawn into memory and written here, where a failed
write raises an ``OSError`` naming the file.
"""

from __future__ import annotations

import io

from ..files import write_whole


def write_png(fig, path: str, dpi: int) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    write_whole(path, buffer.getvalue(), "wb")
