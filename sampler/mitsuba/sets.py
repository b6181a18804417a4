"""The shared progressive sample sets served by the Mitsuba sampler, and their cache.

A *set family* is everything the ``elimination`` sampler gathers from:

- ``pairs``: ``(PAIR_SETS, N, 2)`` float32, ``PAIR_SETS`` independent progressive, tileable
  Poisson disk sets in ``[0, 1)^2`` (the sampler's ``next_2d`` dimensions 0, 1, 2, ...);
- ``singles``: ``(SINGLE_SETS, N)`` float32, independent progressive tileable 1D sets
  (``next_1d``).

Each set is ``sampler.eliminate(points, N, progressive=True, tiling=True)`` applied to
``M = ceil(ratio * N)`` uniform random points, so every power-of-two prefix of it is itself a
Poisson disk set (paper Sec. 5.1); of :data:`TRIES` such sets the one whose worst prefix (4,
8, ..., N samples) has the largest rho is kept. In mode ``"joint"`` the first
:data:`JOINT_PAIRS` pairs are not independent: they are the coordinate pairs (0, 1), (2, 3),
(4, 5) of *one* progressive 6D elimination (without weight limiting, see :data:`JOINT_BETA`),
so sample ``k`` of the three pairs is one 6D Poisson disk sample.

A family is a deterministic function of ``(sample_count, seed, mode, ratio)``. It is generated
once per process (in-memory cache) and stored under the user's cache directory
(``$XDG_CACHE_HOME/sample-elimination`` or ``~/.cache/sample-elimination``), so a second process
reuses it; the file name includes a fingerprint of the code that makes the sets
(:data:`FINGERPRINT_SOURCES`), so families made by other code are not reused. Cache files
(:mod:`sampler.mitsuba.cache`, shared with the pmj02 tables) are written atomically and
validated on read (arrays, shapes, dtype, range and a SHA-256 checksum); a file that fails any
check is regenerated, never trusted.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import checks
from . import cache

MODES = ("union2d", "joint")
#: Independent 2D sets: pixel, lens, light, then two per further bounce (light, BSDF) for
#: three bounces; later ``next_2d`` dimensions reuse them with an independent scramble.
PAIR_SETS = 8
#: Independent 1D sets for ``next_1d`` (BSDF component choice, time, Russian roulette...).
SINGLE_SETS = 4
#: Leading pairs that come from one 6D set in mode ``"joint"`` (pixel, lens, light).
JOINT_PAIRS = 3
#: Weight limiting of the 6D set. The paper's beta = 0.65 is tuned in 2D; in 6D eq. (3)
#: overestimates r_max, so the limit distance exceeds typical neighbour distances and the full
#: set gets worse than random (docs/sampler.md, "The sets").
JOINT_BETA = 0.0
#: Default candidate-to-sample ratio M/N (see README: per-pixel prefix rho against M/N).
DEFAULT_RATIO = 5.0
#: Candidates per stored set. Every pixel shares these few sets, so one poor draw would show in
#: every pixel, and a poor draw is common enough to keep the best of 4 by worst prefix rho
#: (docs/sampler.md, "The sets").
TRIES = 4


@dataclass(frozen=True)
class SetFamily:
    """The sets of one ``(sample_count, seed, mode, ratio)``; see the module docstring."""

    sample_count: int
    seed: int
    mode: str
    ratio: float
    pairs: np.ndarray
    singles: np.ndarray

    @property
    def joint_pairs(self) -> int:
        """How many leading pairs share one 6D sample index (0 in mode ``"union2d"``)."""
        return JOINT_PAIRS if self.mode == "joint" else 0


def check_parameters(sample_count: int, seed: int, mode: str, ratio: float) -> None:
    """Raise ``ValueError``/``TypeError`` naming the first bad parameter."""
    checks.power_of_two("sample_count", sample_count)
    checks.integer("seed", seed)
    checks.choice("mode", mode, MODES)
    checks.real("ratio (M/N)", ratio, low=1.0, strict=True)


def candidate_count(sample_count: int, ratio: float) -> int:
    """``M = ceil(ratio * N)``, at least ``N + 1`` (elimination needs n < M)."""
    return max(sample_count + 1, math.ceil(ratio * sample_count - 1e-9))


def worst_prefix_rho(points: np.ndarray) -> float:
    """The smallest rho (toroidal, Sec. 4) over the prefixes of 4, 8, ..., all of ``points``;
    ``inf`` when there are fewer than 4."""
    from ..stats import rho

    return min((rho(points[:1 << k].astype(np.float64), tiling=True)[0]
                for k in range(2, len(points).bit_length())), default=math.inf)


def _progressive(rng: np.random.Generator, count: int, n: int, m: int, dim: int,
                 beta: float = 0.65) -> np.ndarray:
    """``count`` progressive tileable sets of ``n`` from ``m`` uniform points, each the best of
    :data:`TRIES` independent ones by :func:`worst_prefix_rho` (one batched elimination)."""
    from ..elimination import eliminate

    points = rng.random((count * TRIES, m, dim), dtype=np.float32)
    order = eliminate(points, n, progressive=True, tiling=True, beta=beta)
    candidates = np.take_along_axis(points, order[:, :, None], axis=1)
    quality = np.array([worst_prefix_rho(c) for c in candidates]).reshape(count, TRIES)
    best = np.arange(count) * TRIES + np.argmax(quality, axis=1)
    return candidates[best]


def generate(sample_count: int, *, seed: int = 0, mode: str = "union2d",
             ratio: float = DEFAULT_RATIO) -> SetFamily:
    """Generate a set family from scratch (no cache); deterministic in its arguments.

    The random candidates are drawn as float32 in ``[0, 1)`` so the stored samples are exactly
    the eliminated points (no rounding up to 1.0).
    """
    check_parameters(sample_count, seed, mode, ratio)
    n, m = sample_count, candidate_count(sample_count, ratio)
    rng = np.random.default_rng([seed & 0xFFFFFFFF, n, MODES.index(mode), round(ratio * 1000)])
    if mode == "joint":
        joint = _progressive(rng, 1, n, m, 2 * JOINT_PAIRS, beta=JOINT_BETA)[0]
        pairs = np.concatenate([joint.reshape(n, JOINT_PAIRS, 2).transpose(1, 0, 2),
                                _progressive(rng, PAIR_SETS - JOINT_PAIRS, n, m, 2)])
    else:
        pairs = _progressive(rng, PAIR_SETS, n, m, 2)
    singles = _progressive(rng, SINGLE_SETS, n, m, 1)[..., 0]
    return SetFamily(n, seed, mode, float(ratio), np.ascontiguousarray(pairs),
                     np.ascontiguousarray(singles))


def cache_dir() -> Path:
    """The folder of the disk cache (:func:`sampler.mitsuba.cache.cache_dir`)."""
    return cache.cache_dir()


#: The sources, relative to the ``sampler`` package, that determine a set family: this module
#: and the elimination library code it runs. The command line, the plugins, the figures and
#: the Dr.Jit backend (not used for the sets) are not in it, so editing them keeps the cache.
FINGERPRINT_SOURCES = (
    "mitsuba/sets.py", "elimination.py", "arguments.py", "rounds_numba.py", "keys.py",
    "round_args.py", "maxima.py", "floor.py", "order.py", "sequential.py", "schedule.py",
    "graph/__init__.py", "graph/primitives.py", "graph/grid.py", "graph/sweep.py",
    "graph/compact.py", "graph/rows.py", "graph/tree.py",
    "weights.py", "checks.py", "stats.py", "reference.py", "mitsuba/cache.py",
)


def fingerprint(package: Path) -> str:
    """Short SHA-256 of the :data:`FINGERPRINT_SOURCES` under the ``package`` folder."""
    return cache.fingerprint(package / name for name in FINGERPRINT_SOURCES)


@functools.cache
def code_fingerprint() -> str:
    """:func:`fingerprint` of the installed ``sampler`` package.

    Part of every cache file name, so that a change of the code that makes the sets never
    serves families made by an older version.
    """
    return fingerprint(Path(__file__).resolve().parents[1])


def cache_path(sample_count: int, seed: int, mode: str, ratio: float) -> Path:
    """File of one family in :func:`cache_dir`: the key and :func:`code_fingerprint` in its
    name."""
    # float.hex: two ratios that differ in any bit (and so may differ in M) never share a file.
    return cache_dir() / (f"sets-{code_fingerprint()}-{mode}-n{sample_count}"
                          f"-r{float(ratio).hex()}-s{seed}-p{PAIR_SETS}-q{SINGLE_SETS}.npz")


def _valid(arrays: dict, sample_count: int) -> bool:
    """Shapes, dtype and range of a family's arrays."""
    pairs, singles = arrays.get("pairs"), arrays.get("singles")
    if pairs is None or singles is None or pairs.dtype != np.float32 \
            or singles.dtype != np.float32 or pairs.shape != (PAIR_SETS, sample_count, 2) \
            or singles.shape != (SINGLE_SETS, sample_count):
        return False
    return all(np.all(array >= 0) and np.all(array < 1) for array in (pairs, singles))


def _read(path: Path, sample_count: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The arrays of a cache file, or ``None`` if it is missing or fails any check."""
    arrays = cache.read(path, lambda arrays: _valid(arrays, sample_count))
    return None if arrays is None else (arrays["pairs"], arrays["singles"])


_store = cache.TableCache("sample set")


def load(sample_count: int, *, seed: int = 0, mode: str = "union2d",
         ratio: float = DEFAULT_RATIO, disk: bool = True) -> SetFamily:
    """The family for these parameters: from memory, else the disk cache, else generated.

    ``disk=False`` skips the disk cache (neither read nor written). An unwritable cache folder
    only costs a warning: the family is still returned and kept in memory.
    """
    check_parameters(sample_count, seed, mode, ratio)
    disk = checks.boolean("disk", disk)
    key = (int(sample_count), int(seed), mode, float(ratio))

    def make() -> dict:
        family = generate(sample_count, seed=seed, mode=mode, ratio=ratio)
        return {"pairs": family.pairs, "singles": family.singles}

    # Say why the first render may pause: numba compiles the elimination on first use.
    return _store.get(key, cache_path(*key) if disk else None, make=make,
                      valid=lambda arrays: _valid(arrays, sample_count),
                      wrap=lambda arrays: SetFamily(*key, arrays["pairs"], arrays["singles"]),
                      note=f"the {mode} sets of {sample_count} samples (a new install first "
                           f"compiles numba kernels, ~30 s)")


def clear_memory_cache() -> None:
    """Forget the in-memory families (the disk cache stays)."""
    _store.clear()
