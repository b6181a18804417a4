"""Numba's on-disk kernel cache, kept consistent with the package's sources.

Numba keys a cached kernel by its own file's timestamp and size alone. A kernel that calls a
compiled function of another module keeps that callee's old machine code after the other
module changes (an upgrade, an edit of a checkout), and can then give wrong results or crash
while loading. :func:`refresh` keeps a digest of every kernel module of the package beside
each cache directory and empties those directories when the digest changed, so numba
recompiles from the current sources. It runs once at ``import sampler``, before any kernel is
loaded.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numba
from numba.core.caching import CacheImpl

__all__ = ["DIGEST_NAME", "cache_dirs", "kernel_modules", "refresh", "sources_digest"]

#: The digest's file name in each cache directory.
DIGEST_NAME = "sample-elimination-sources.sha256"
PACKAGE = Path(__file__).resolve().parent
_KERNEL = re.compile(r"^\s*@(?:numba\.)?n?jit\b", re.M)


def kernel_modules(root: Path = PACKAGE) -> list[Path]:
    """The modules below ``root`` that define numba kernels, sorted."""
    return sorted(p for p in root.rglob("*.py") if _KERNEL.search(p.read_text(encoding="utf-8")))


def sources_digest(modules: list[Path], root: Path = PACKAGE) -> str:
    """SHA-256 over the modules' paths (relative to ``root``) and contents."""
    digest = hashlib.sha256()
    for path in modules:
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _probe() -> None:
    """Stands in for a kernel: numba's locators read only its first line number."""


def cache_dirs(modules: list[Path]) -> set[Path]:
    """Where numba caches the kernels of ``modules``: the first of its locators that
    accepts each file (``NUMBA_CACHE_DIR``, the file's ``__pycache__``, the user's cache)."""
    dirs = set()
    for path in modules:
        for locator in CacheImpl._locator_classes:
            found = locator.from_function(_probe, str(path))
            if found is not None:
                dirs.add(Path(found.get_cache_path()))
                break
    return dirs


def refresh(root: Path = PACKAGE) -> None:
    """Empty the kernel caches of ``root``'s modules where they were built from other sources.

    Only numba's index and data files (``*.nbi``, ``*.nbc``) go; a directory that cannot be
    written is left as it is (numba then caches elsewhere or not at all).
    """
    modules = kernel_modules(root)
    digest = sources_digest(modules, root)
    for folder in cache_dirs(modules):
        stamp = folder / DIGEST_NAME
        try:
            if stamp.is_file() and stamp.read_text() == digest:
                continue
            for cached in (*folder.glob("*.nbi"), *folder.glob("*.nbc")):
                cached.unlink(missing_ok=True)
            partial = stamp.with_name(f"{stamp.name}.{os.getpid()}")
            partial.write_text(digest)
            partial.replace(stamp)
        except OSError:
            continue


def launch_threads() -> None:
    """Start numba's threading layer. A kernel loaded from the cache that calls parallel code
    (``set_schedule`` reaches the parallel rounds) links against the layer's scheduler, which
    numba starts only when it compiles or first runs a parallel function itself: a process
    whose first call is such a cached serial kernel would jump into an unloaded scheduler."""
    numba.get_num_threads()
