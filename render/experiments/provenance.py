"""What made a result: the version of the code and the machine, recorded with each result.

- :func:`code_version`: ``git <commit>`` of the checkout the package runs from (with
  ``, uncommitted changes`` where tracked files differ from it), else the installed
  package's version; then the Mitsuba and Dr.Jit versions;
- :func:`machine`: processor, cores, memory, operating system and Python, in one line.

Both are computed once per process: a sweep's worker records them in every row it returns,
so a row of a cluster run names the machine that timed it.
"""

from __future__ import annotations

import functools
import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path

__all__ = ["ROOT", "code_version", "machine"]

#: The checkout (or installation) folder that holds the ``render`` package.
ROOT = Path(__file__).resolve().parents[2]


def _git(*args: str) -> str | None:
    """Output of ``git -C ROOT args`` (stripped), None where git or the checkout is absent."""
    try:
        done = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                              timeout=10, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def _version(package: str) -> str:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


@functools.cache
def code_version() -> str:
    """The code that runs here, e.g. ``git 1a2b..., mitsuba 3.9.1, drjit 1.5.0``."""
    commit = _git("rev-parse", "HEAD") if (ROOT / ".git").exists() else None
    if commit:
        changed = _git("status", "--porcelain", "--untracked-files=no")
        code = f"git {commit}" + (", uncommitted changes" if changed else "")
    else:
        code = f"sample-elimination {_version('sample-elimination')}"
    return f"{code}, mitsuba {_version('mitsuba')}, drjit {_version('drjit')}"


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory() -> str:
    try:
        return f"{os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.0f} GiB"
    except (ValueError, OSError, AttributeError):
        return "memory unknown"


@functools.cache
def machine() -> str:
    """This machine, e.g. ``AMD EPYC 7B13, 2 cores, 24 GiB, Linux-6.1-x86_64, Python 3.11.2``."""
    return (f"{_cpu()}, {os.cpu_count()} cores, {_memory()}, {platform.platform(terse=True)}, "
            f"Python {platform.python_version()}")
