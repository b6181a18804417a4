"""Dart throwing as a sample elimination (Yuksel 2015, Sec. 3).

Given a Poisson disk radius ``r``, dart throwing tests the samples in index order and keeps a
sample only if no kept sample lies closer than ``2 r``: of two close samples it always
eliminates the one with the greater index. It is the baseline the paper compares weighted
sample elimination against (Fig. 3), and, unlike elimination, it takes ``r`` rather than the
output size, so it may return fewer samples than wanted.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import checks
from .graph import neighbor_graph


@njit(cache=True)
def _throw(perm, indptr, nbr, dist, two_r, limit):
    """Test samples in index order; graph row ``r`` is sample ``perm[r]``."""
    row = np.empty_like(perm)
    row[perm] = np.arange(perm.shape[0])
    kept = np.zeros(perm.shape[0], np.bool_)
    count = 0
    for i in range(kept.shape[0]):
        if count == limit:
            break
        ok = True
        for t in range(indptr[row[i]], indptr[row[i] + 1]):
            j = perm[nbr[t]]
            if j < i and kept[j] and dist[t] < two_r:
                ok = False
                break
        if ok:
            kept[i] = True
            count += 1
    return np.flatnonzero(kept)


def dart_throwing(points: np.ndarray, r: float, *, n: int | None = None, tiling: bool = True,
                  bounds=None) -> np.ndarray:
    """Indices of the samples dart throwing keeps, in index order.

    Parameters
    ----------
    points : (M, D) array of floats
        The candidate darts, tested in index order.
    r : float > 0
        Poisson disk radius: kept samples are at least ``2 r`` apart.
    n : int, optional
        Stop once ``n`` samples are kept (default: test every sample). Fewer than ``n`` are
        returned when the candidates run out first.
    tiling, bounds
        As for :func:`sampler.eliminate`: toroidal distances in the ``bounds`` box (default
        the unit cube).
    """
    sets, batched = checks.point_sets(points)
    if batched:
        raise ValueError(f"points must be one (M, D) set, got shape {sets.shape}")
    x = sets[0]
    r = checks.real("r", r, strict=True)
    if n is not None:
        n = checks.integer("n", n, minimum=1)
    tiling = checks.boolean("tiling", tiling)
    lo, hi = checks.box(bounds, x.shape[1])
    if tiling and (np.any(x < lo) or np.any(x > hi)):
        raise ValueError("points lie outside bounds; tiling needs every point inside the box")
    if not tiling:
        lo, hi = x.min(axis=0), x.max(axis=0)
    perm, indptr, nbr, dist = neighbor_graph(x, len(x), lo, hi - lo, tiling, 2.0 * r)
    limit = len(x) if n is None else n
    return _throw(perm, indptr, nbr, dist, 2.0 * r, limit).astype(np.int64)
