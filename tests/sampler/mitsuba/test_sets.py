"""The shared progressive sets of the Mitsuba sampler and their memory/disk cache."""

import os
from pathlib import Path

import numpy as np
import pytest

from sampler.mitsuba import cache, sets


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    """Every test gets an empty cache folder and an empty memory cache."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    sets.clear_memory_cache()
    yield tmp_path
    sets.clear_memory_cache()


def test_shapes_range_and_determinism():
    family = sets.generate(16, seed=3, mode="union2d", ratio=5)
    assert family.pairs.shape == (sets.PAIR_SETS, 16, 2)
    assert family.singles.shape == (sets.SINGLE_SETS, 16)
    for array in (family.pairs, family.singles):
        assert array.dtype == np.float32
        assert np.all(array >= 0) and np.all(array < 1)
    again = sets.generate(16, seed=3, mode="union2d", ratio=5)
    np.testing.assert_array_equal(family.pairs, again.pairs)
    np.testing.assert_array_equal(family.singles, again.singles)
    other = sets.generate(16, seed=4, mode="union2d", ratio=5)
    assert not np.array_equal(family.pairs, other.pairs)


def test_every_power_of_two_prefix_is_a_poisson_disk_set():
    """The stored sets are progressive: rho >= 0.60 for the prefixes 4, 8, ..., 64 of every
    2D and 1D set (a random order of the same points gives ~0.3-0.5)."""
    import sampler

    family = sets.generate(64, seed=0)
    for points in list(family.pairs) + [s[:, None] for s in family.singles]:
        for k in (4, 8, 16, 32, 64):
            rho, _ = sampler.rho(points[:k].astype(np.float64), tiling=True)
            assert rho >= 0.60, (k, rho)
        shuffled = points[np.random.default_rng(0).permutation(64)]
        assert sets.worst_prefix_rho(shuffled) < 0.55


def test_joint_mode_couples_the_first_three_pairs():
    family = sets.generate(16, seed=0, mode="joint")
    assert family.joint_pairs == sets.JOINT_PAIRS
    six = np.concatenate([family.pairs[k] for k in range(sets.JOINT_PAIRS)], axis=1)
    import sampler

    rho6, _ = sampler.rho(six.astype(np.float64), tiling=True)
    rho6_shuffled, _ = sampler.rho(np.concatenate(
        [family.pairs[0], family.pairs[1][::-1], family.pairs[2]], axis=1).astype(np.float64),
        tiling=True)
    assert rho6 > rho6_shuffled  # one 6D Poisson disk set, not three unrelated 2D sets
    assert sets.generate(16, seed=0, mode="union2d").joint_pairs == 0


def test_memory_cache_returns_the_same_object():
    a = sets.load(8, seed=1)
    assert sets.load(8, seed=1) is a
    assert sets.load(8, seed=2) is not a


def test_disk_cache_is_reused_by_a_new_process(monkeypatch, private_cache):
    first = sets.load(8, seed=1, mode="joint", ratio=4)
    path = sets.cache_path(8, 1, "joint", 4.0)
    assert path.is_file() and path.parent == private_cache / "sample-elimination"
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary left over
    sets.clear_memory_cache()  # what a second process starts with

    def fail(*args, **kwargs):
        raise AssertionError("regenerated although a valid cache file exists")

    monkeypatch.setattr(sets, "generate", fail)
    second = sets.load(8, seed=1, mode="joint", ratio=4)
    np.testing.assert_array_equal(first.pairs, second.pairs)
    np.testing.assert_array_equal(first.singles, second.singles)


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "wrong_shape",
                                    "out_of_range"])
def test_corrupt_cache_file_is_regenerated(damage, monkeypatch):
    good = sets.load(8, seed=5)
    path = sets.cache_path(8, 5, "union2d", sets.DEFAULT_RATIO)
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "flip":  # a changed sample value: only the checksum notices
        with np.load(path) as f:
            pairs, singles, checksum = f["pairs"].copy(), f["singles"], f["checksum"]
        pairs[0, 0, 0] = np.float32(0.5) if pairs[0, 0, 0] != 0.5 else np.float32(0.25)
        np.savez(path, pairs=pairs, singles=singles, checksum=checksum)
    elif damage == "out_of_range":  # a good checksum over a value outside [0, 1)
        pairs = good.pairs.copy()
        pairs[0, 0, 0] = np.float32(1.5)
        cache.write(path, {"pairs": pairs, "singles": good.singles})
    elif damage == "garbage":
        path.write_bytes(os.urandom(len(data)))
    else:
        np.savez(path, pairs=np.zeros((2, 8, 2), np.float32), singles=good.singles,
                 checksum=np.array("0"))
    sets.clear_memory_cache()
    calls = []
    generate = sets.generate
    monkeypatch.setattr(sets, "generate", lambda *a, **k: calls.append(1) or generate(*a, **k))
    again = sets.load(8, seed=5)
    assert calls == [1]
    np.testing.assert_array_equal(again.pairs, good.pairs)
    sets.clear_memory_cache()
    monkeypatch.setattr(sets, "generate", generate)
    assert sets._read(path, 8) is not None  # the regenerated file was written back


def test_unwritable_cache_warns_and_still_works(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    with pytest.warns(RuntimeWarning, match="cache not written"):
        family = sets.load(4, seed=0)
    assert family.pairs.shape == (sets.PAIR_SETS, 4, 2)


def test_cache_dir_default(monkeypatch):
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert sets.cache_dir() == \
        sets.Path(os.path.expanduser("~")) / ".cache" / "sample-elimination"


@pytest.mark.parametrize("kwargs, error, word", [
    ({"sample_count": 0}, ValueError, "sample_count"),
    ({"sample_count": 12}, ValueError, "sample_count"),
    ({"sample_count": 2.0}, TypeError, "sample_count"),
    ({"mode": "dual"}, ValueError, "mode"),
    ({"ratio": 1.0}, ValueError, "ratio"),
    ({"ratio": float("nan")}, ValueError, "ratio"),
    ({"ratio": "5"}, TypeError, "ratio"),
])
def test_bad_parameters(kwargs, error, word):
    args = {"sample_count": 8, **kwargs}
    with pytest.raises(error, match=word):
        sets.load(args.pop("sample_count"), **args)


def test_other_code_does_not_reuse_the_cache(monkeypatch):
    sets.load(4, seed=0)
    old = sets.cache_path(4, 0, "union2d", sets.DEFAULT_RATIO)
    sets.clear_memory_cache()
    monkeypatch.setattr(sets, "code_fingerprint", lambda: "000000000000")
    calls = []
    generate = sets.generate
    monkeypatch.setattr(sets, "generate", lambda *a, **k: calls.append(1) or generate(*a, **k))
    sets.load(4, seed=0)
    assert calls == [1] and sets.cache_path(4, 0, "union2d", sets.DEFAULT_RATIO) != old


def test_close_ratios_get_their_own_cache_files():
    assert sets.cache_path(64, 0, "union2d", 5.0) != sets.cache_path(64, 0, "union2d", 5.0000001)


def copy_package(tmp_path):
    """A copy of the ``sampler`` package's sources under ``tmp_path``."""
    package = Path(sets.__file__).resolve().parents[1]
    for source in package.rglob("*.py"):
        target = tmp_path / "sampler" / source.relative_to(package)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(source.read_bytes())
    return tmp_path / "sampler"


def test_the_fingerprint_is_the_installed_code_s():
    assert sets.code_fingerprint() == sets.fingerprint(Path(sets.__file__).resolve().parents[1])


@pytest.mark.parametrize("edited", ["cli.py", "files.py", "dart.py", "rounds_drjit.py",
                                    "mitsuba/elimination.py", "mitsuba/scrambling.py"])
def test_editing_code_that_does_not_make_the_sets_keeps_the_cache(tmp_path, edited):
    package = copy_package(tmp_path)
    before = sets.fingerprint(package)
    with open(package / edited, "a") as f:
        f.write("\n# an edited comment\n")
    assert sets.fingerprint(package) == before


@pytest.mark.parametrize("edited", sets.FINGERPRINT_SOURCES)
def test_editing_code_that_makes_the_sets_changes_the_cache_key(tmp_path, edited):
    package = copy_package(tmp_path)
    before = sets.fingerprint(package)
    with open(package / edited, "a") as f:
        f.write("\n# an edited comment\n")
    assert sets.fingerprint(package) != before


def test_the_fingerprint_lists_every_module_the_sets_import():
    """A new library module that the elimination imports must join the fingerprint (or be
    listed here as one that cannot change the sets)."""
    from tests.test_layers import graph

    not_set_making = {"sampler.files", "sampler.rounds_drjit"}  # atomic writes; Dr.Jit backend
    edges, seen, todo = graph(), set(), ["sampler.mitsuba.sets"]
    while todo:
        module = todo.pop()
        if module not in seen:
            seen.add(module)
            todo.extend(edges[module])
    listed = {("sampler." + name[:-3].replace("/", ".")).removesuffix(".__init__")
              for name in sets.FINGERPRINT_SOURCES}
    assert seen - not_set_making == listed
