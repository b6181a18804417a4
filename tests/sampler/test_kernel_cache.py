"""The kernel cache is emptied exactly when a kernel module's source changed.

Catches a refresh that never clears (stale cross-module machine code, which can crash numba's
loader), one that clears on every import (every start recompiles), and a digest blind to a
module's contents or to a new module.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from sampler import kernel_cache

KERNEL = "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + {}\n"


@pytest.fixture
def package(tmp_path, monkeypatch) -> Path:
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    root = tmp_path / "pkg"
    (root / "__pycache__").mkdir(parents=True)
    (root / "a.py").write_text(KERNEL.format(1))
    (root / "plain.py").write_text("x = 'jit in a string is not a kernel'\n")
    return root


def cached(root: Path) -> list[str]:
    return sorted(p.name for p in (root / "__pycache__").glob("*.nb?"))


def fill(root: Path) -> None:
    for name in ("a.f-4.py311.nbi", "a.f-4.py311.1.nbc"):
        (root / "__pycache__" / name).write_bytes(b"cached")


def test_caches_stay_while_sources_stay_and_go_when_one_changes(package):
    assert kernel_cache.kernel_modules(package) == [package / "a.py"]
    assert kernel_cache.cache_dirs([package / "a.py"]) == {package / "__pycache__"}
    fill(package)
    kernel_cache.refresh(package)  # no digest yet: built from unknown sources
    assert cached(package) == []
    fill(package)
    kernel_cache.refresh(package)
    kernel_cache.refresh(package)
    assert len(cached(package)) == 2
    (package / "a.py").write_text(KERNEL.format(2))  # same size, other contents
    kernel_cache.refresh(package)
    assert cached(package) == []
    fill(package)
    (package / "plain.py").write_text("y = 2\n")  # not a kernel module
    kernel_cache.refresh(package)
    assert len(cached(package)) == 2
    (package / "b.py").write_text(KERNEL.format(3))  # a new kernel module
    kernel_cache.refresh(package)
    assert cached(package) == []


def test_the_installed_package_has_a_current_digest():
    """``import sampler`` refreshed the package's caches: their digests are the sources'."""
    modules = kernel_cache.kernel_modules()
    digest = kernel_cache.sources_digest(modules)
    for folder in kernel_cache.cache_dirs(modules):
        assert (folder / kernel_cache.DIGEST_NAME).read_text() == digest
