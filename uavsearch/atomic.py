"""Files written whole: under a temporary name beside the file, then renamed over it.

Several processes may write one output directory at once (two `reproduce --cells` runs finishing together
rewrite the same tables, report, figures and indexes), and a reader may open a file while it is being
written. A rename within a directory is atomic, so a reader (or a second writer) sees the old file or the
new one, never a torn one. The temporary name is hidden, carries the writer's process id (two writers never
share one) and ends in ".tmp", so no glob for the final files (`raw/*.json`) picks it up; it is removed if
the writing fails.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
from typing import Iterator


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[pathlib.Path]:
    """The temporary path to write `path` to; on leaving the block it replaces `path` (or, on an error, is
    removed). A writer that infers the format from the name must be told it (`savefig(..., format=...)`)."""
    path = pathlib.Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomic(path: str | os.PathLike, text: str) -> None:
    """Write `text` to `path` whole (`atomic_path`)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
