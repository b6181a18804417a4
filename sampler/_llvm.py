"""Point Dr.Jit's LLVM backend at a working libLLVM before the backend starts.

Dr.Jit 1.5 aborts with the LLVM 15 shipped by Debian 12 ("Cannot select: fminimum").
The ``karellen-llvm-core`` wheel, a dependency of this project, ships a recent
``libLLVM.so`` inside the Python environment, so ``llvm_ad_rgb`` works after a plain
``pip install`` with nothing installed by root. Dr.Jit reads ``DRJIT_LIBLLVM_PATH``
when its LLVM backend initialises, which happens on first use, so setting it at
import time of :mod:`sampler` (or :mod:`render`) is early enough. A value the user
has already set always wins.
"""

from __future__ import annotations

import importlib.metadata
import os
import sys
from pathlib import Path

ENV = "DRJIT_LIBLLVM_PATH"


def bundled_libllvm() -> Path | None:
    """Path of the libLLVM shared library shipped by ``karellen-llvm-core``, if installed."""
    try:
        dist = importlib.metadata.distribution("karellen-llvm-core")
    except importlib.metadata.PackageNotFoundError:
        return None
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    candidates = [
        Path(dist.locate_file(f)).resolve()
        for f in (dist.files or [])
        if Path(str(f)).name.startswith("libLLVM") and suffix in Path(str(f)).name
    ]
    candidates = [c for c in candidates if c.is_file()]
    # Prefer the versioned file name (libLLVM.so.23.1): it is the real library, not a link.
    candidates.sort(key=lambda p: (p.name.count("."), len(p.name)), reverse=True)
    return candidates[0] if candidates else None


def configure() -> str | None:
    """Set ``DRJIT_LIBLLVM_PATH`` to the bundled libLLVM unless the user set it.

    Returns the value in force afterwards (``None`` if neither exists).
    """
    if os.environ.get(ENV):
        return os.environ[ENV]
    lib = bundled_libllvm()
    if lib is not None:
        os.environ[ENV] = str(lib)
        return str(lib)
    return None
