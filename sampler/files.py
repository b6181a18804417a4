"""Atomic file writes: a temporary file in the target's folder, renamed into place.

An interrupted run (Ctrl-C, a crash) never leaves a half-written file under the final name,
and two processes writing the same file never see each other's partial output.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a unique temporary path next to ``path``; rename it to ``path`` if the block succeeds.

    The temporary name keeps ``path``'s suffix, so writers that pick a format from it (numpy,
    matplotlib) behave as for ``path``. The folder is created if needed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}",
                               dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
