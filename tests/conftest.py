"""Test-wide settings."""

import pytest


@pytest.fixture(autouse=True, scope="session")
def private_set_cache(tmp_path_factory):
    """Sampler set families go to a temporary cache, never the user's ~/.cache."""
    patch = pytest.MonkeyPatch()
    patch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("xdg-cache")))
    yield
    patch.undo()
