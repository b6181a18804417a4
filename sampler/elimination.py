"""Weighted sample elimination (Yuksel 2015, Sec. 3 and 5.1): exact and data-parallel.

The paper removes, one at a time, the sample of largest weight ``w_i = sum_j w_ij`` and
subtracts its contributions from its neighbours (Figure 2, :mod:`sampler.reference`). This
module produces exactly the same samples in exactly the same order, in parallel rounds:

- Pair weights are fixed-point integers (:func:`sampler.weights.quantize`), so every ``w_i`` is
  an exact integer whatever the summation order. Keys are ``(w_i, -i)``: unique, and the
  sequential algorithm always removes the live sample with the largest key.
- With ``w_ij >= 0`` weights only decrease. A live sample whose key beats the keys of all its
  live neighbours keeps its key until one of them goes, and they can only fall: the sequential
  algorithm removes it before any of them, with exactly its current key. Such local maxima
  are pairwise non-adjacent, so one round removes them all; then every live sample subtracts
  the contributions of its removed neighbours (pull-based, race-free).
- Sequential removal keys strictly decrease, so sorting removed samples by key gives the
  sequential order. The samples removed so far contain every sequential removal with a key
  above ``L``, the largest live key (live keys never grow). Rounds stop once ``M - n`` removed
  keys exceed ``L``; the ``M - n`` largest are the sequential run's first ``M - n``.

Negative pair weights (a custom ``weight`` such as magenta noise) break the monotonicity; such
stages fall back to the sequential reference.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numba import njit, prange

from . import reference
from .neighbors import neighbor_graph
from .weights import (
    WeightFunction,
    d_min_default,
    pair_weights,
    quantization_scale,
    quantize,
    r_max,
)


def eliminate(
    points: np.ndarray,
    n: int,
    *,
    progressive: bool = False,
    tiling: bool = True,
    bounds=None,
    alpha: float = 8.0,
    beta: float = 0.65,
    gamma: float = 1.5,
    d_max: float | None = None,
    dimensions: int | None = None,
    weight: WeightFunction | None = None,
) -> np.ndarray:
    """Select ``n`` of the ``M`` samples in ``points`` by weighted sample elimination.

    Parameters
    ----------
    points : (M, D) or (K, M, D) array of floats
        The input samples; a 3-D array holds K independent sets, eliminated in one call.
    n : int, 0 < n < M
        Number of samples to keep.
    progressive : bool
        Order the output for progressive sampling (Sec. 5.1): after selecting ``n``, keep
        halving the set (size ``s -> s // 2`` while ``s >= 3``), each halving a fresh
        elimination among the survivors with ``d_max`` multiplied by ``2 ** (1 / dimensions)``
        and the first stage's ``r_min``. The output lists the final survivors first, then each
        stage's eliminated samples (stages from the smallest set outward, each in reverse
        order of elimination), so ``out[:2**k]`` is the survivor set of the ``2**k`` stage.
    tiling : bool
        Toroidal (minimum image) distances in the ``bounds`` box; points must lie inside it.
    bounds : ((lo_0, ..., lo_D-1), (hi_0, ..., hi_D-1)), optional
        The sampling domain, default the unit cube. Its volume sets ``r_max``.
    alpha, beta, gamma : float
        Eq. (1) exponent (> 0) and eq. (5) weight-limiting parameters (>= 0; ``beta = 0``
        turns weight limiting off).
    d_max : float, optional
        Neighbourhood radius ``2 r_max``; default ``2 * r_max(dimensions, n, volume(bounds))``.
    dimensions : int, optional
        Dimension of the sampled domain when the samples lie on a lower-dimensional manifold
        (default D). It sets ``r_max`` and the progressive growth of ``d_max``; for a surface
        pass ``d_max = 2 * r_max(2, n, area)`` as well, the box volume is not its area.
    weight : callable, optional
        Replaces eq. (1)/(4): ``weight(d, i, j, d_max) -> w``, called with 1-D arrays of all
        ordered candidate pairs of a stage (``d <= d_max``; each pair once as (i, j), once as
        (j, i)): ``d`` the distances, ``i`` the sample receiving the contribution ``w_ij``,
        ``j`` the contributing one, both *flat* indices into ``points.reshape(-1, D)`` (for a
        (K, M, D) call, sample m of set k is ``k * M + m``), and the stage's ``d_max``. It
        returns an array of ``d``'s shape. Weights may be asymmetric (``w_ij != w_ji``, e.g.
        the density-adaptive ``dhat_ij = d_ij (3 - 2 I(x_i))`` of Sec. 5.2). Negative weights
        (magenta noise, ``w = d_max / d - 3``) run on the slower sequential path.

    Returns
    -------
    (n,) or (K, n) int64 array of indices into the set(s). Not progressive: ascending.

    The default pair weight is ``w_ij = (1 - dhat_ij / d_max) ** alpha`` with
    ``dhat_ij = clamp(d_ij, 2 r_min, d_max)`` and
    ``2 r_min = d_max (1 - (n / M) ** gamma) beta``. Ties between equal weights go to the
    lower index (it is eliminated first).
    """
    return run_stages(points, n, progressive=progressive, tiling=tiling, bounds=bounds,
                      alpha=alpha, beta=beta, gamma=gamma, d_max=d_max, dimensions=dimensions,
                      weight=weight, stage=fast_stage)


def run_stages(points, n, *, progressive=False, tiling=True, bounds=None, alpha=8.0,
               beta=0.65, gamma=1.5, d_max=None, dimensions=None, weight=None, stage):
    """Validate, then run the elimination stage(s) with ``stage`` and order the output."""
    x, batched = _check_points(points)
    k_sets, m, dim_points = x.shape
    n = _check_count(n, m)
    lo, hi = _check_bounds(bounds, dim_points)
    if not isinstance(tiling, (bool, np.bool_)) or not isinstance(progressive, (bool, np.bool_)):
        raise TypeError("tiling and progressive must be booleans")
    if tiling and (np.any(x < lo) or np.any(x > hi)):
        raise ValueError("points lie outside bounds; tiling needs every point inside the box")
    alpha = _check_real("alpha", alpha, positive=True)
    beta = _check_real("beta", beta)
    gamma = _check_real("gamma", gamma)
    dim = _check_dimensions(dimensions, dim_points)
    if weight is not None and not callable(weight):
        raise TypeError(f"weight must be callable or None, got {type(weight).__name__}")
    extent = hi - lo
    if d_max is None:
        d_max = 2.0 * r_max(dim, n, float(np.prod(extent)))
    else:
        d_max = _check_real("d_max", d_max, positive=True)
    d_min = d_min_default(d_max, n, m, beta, gamma)

    members = np.broadcast_to(np.arange(m), (k_sets, m))
    offsets = (np.arange(k_sets) * m)[:, None]
    later_stages = []
    target = n
    while True:
        coords = np.take_along_axis(x, members[:, :, None], axis=1)
        eliminated, survivors = stage(coords, members + offsets, target, d_max, d_min, alpha,
                                      tiling, lo, extent, weight)
        if members.shape[1] != m:
            later_stages.append(np.take_along_axis(members, eliminated[:, ::-1], axis=1))
        members = np.take_along_axis(members, survivors, axis=1)
        if not progressive or target < 3:
            break
        target //= 2
        d_max *= 2.0 ** (1.0 / dim)
    out = np.concatenate([members] + later_stages[::-1], axis=1).astype(np.int64)
    return out if batched else out[0]


def fast_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo, extent, weight):
    """One stage on K sets at once, by parallel rounds; same contract as the reference's."""
    k_sets, s, dim = coords.shape
    x = coords.reshape(k_sets * s, dim)
    if not tiling:  # the grid only needs a box holding the samples
        lo, extent = x.min(axis=0), np.ptp(x, axis=0)
    if weight is None:
        indptr, nbr, q = neighbor_graph(
            x, s, lo, extent, tiling, d_max, default=True, d_min=d_min, alpha=alpha,
            scale_of_degree=lambda max_degree: quantization_scale(max_degree, 1.0))
    else:
        indptr, nbr, values = neighbor_graph(x, s, lo, extent, tiling, d_max, default=False)
        rows = np.repeat(np.arange(k_sets * s), np.diff(indptr))
        flat_ids = ids.ravel()
        w = pair_weights(weight, values.view(np.float64), flat_ids[rows], flat_ids[nbr], d_max)
        if np.any(w < 0):
            return reference.eliminate_stage(coords, ids, target, d_max, d_min, alpha, tiling,
                                             lo, extent, weight)
        set_of_pair = rows // s
        max_abs = np.zeros(k_sets)
        np.maximum.at(max_abs, set_of_pair, np.abs(w))
        max_degree = np.diff(indptr).reshape(k_sets, s).max(axis=1)
        q = quantize(w, quantization_scale(max_degree, max_abs)[set_of_pair])
        del rows, set_of_pair, w, values
    removed, key = _rounds(indptr, nbr, q, s, s - target)
    return _sequential_order(removed, key, k_sets, s, s - target)


def _sequential_order(removed, key, k_sets, s, count):
    """The ``count`` largest removal keys per set, in decreasing key order, and the rest."""
    idx = np.flatnonzero(removed)
    set_id = idx // s
    order = idx[np.lexsort((idx, -key[idx], set_id))]
    start = np.zeros(k_sets, np.int64)
    np.cumsum(np.bincount(set_id, minlength=k_sets)[:-1], out=start[1:])
    eliminated = order[start[:, None] + np.arange(count)]
    keep = np.ones(k_sets * s, bool)
    keep[eliminated.ravel()] = False
    offsets = (np.arange(k_sets) * s)[:, None]
    survivors = np.flatnonzero(keep).reshape(k_sets, s - count)
    return eliminated - offsets, survivors - offsets


@njit(cache=True, inline="always")
def _beats(wa, a, wb, b):
    return wa > wb or (wa == wb and a < b)


@njit(cache=True, parallel=True)
def _row_sums(indptr, q):
    n = indptr.shape[0] - 1
    w = np.empty(n, np.int64)
    for p in prange(n):
        acc = 0
        for e in range(indptr[p], indptr[p + 1]):
            acc += q[e]
        w[p] = acc
    return w


@njit(cache=True, parallel=True)
def _local_maxima(active, indptr, nbr, w, alive):
    """Mask of the active samples whose key beats the keys of all their live neighbours."""
    top = np.zeros(active.shape[0], np.bool_)
    for a in prange(active.shape[0]):
        p = active[a]
        best = True
        for e in range(indptr[p], indptr[p + 1]):
            j = nbr[e]
            if alive[j] and _beats(w[j], j, w[p], p):
                best = False
                break
        top[a] = best
    return top


@njit(cache=True, parallel=True)
def _pull(active, indptr, nbr, q, w, alive, hit):
    """Every live sample subtracts the contributions of its neighbours removed this round."""
    for a in prange(active.shape[0]):
        p = active[a]
        if alive[p]:
            acc = 0
            for e in range(indptr[p], indptr[p + 1]):
                if hit[nbr[e]]:
                    acc += q[e]
            w[p] -= acc


@njit(cache=True)
def _rounds(indptr, nbr, q, set_size, count):
    """Rounds of local-maximum removal until each set has ``count`` keys above its live max.

    Returns the removed mask and the weights (the removal key for removed samples).
    """
    n = indptr.shape[0] - 1
    k_sets = n // set_size
    w = _row_sums(indptr, q)
    alive = np.ones(n, np.bool_)
    hit = np.zeros(n, np.bool_)  # removed in the current round
    removed = np.zeros(n, np.bool_)
    counted = np.zeros(k_sets, np.int64)  # removed with a key above the live maximum
    pending = np.empty(0, np.int64)  # removed, key not (yet) above the live maximum
    active = np.arange(n)  # live samples of the sets not finished
    while active.shape[0] > 0:
        fresh = active[_local_maxima(active, indptr, nbr, w, alive)]
        for p in fresh:
            alive[p] = False
            hit[p] = True
            removed[p] = True
        _pull(active, indptr, nbr, q, w, alive, hit)
        for p in fresh:
            hit[p] = False
        # The largest live key of each set (lw = -1: none left; weights are >= 0).
        lw = np.full(k_sets, -1, np.int64)
        li = np.full(k_sets, n, np.int64)
        for p in active:
            if alive[p]:
                k = p // set_size
                if _beats(w[p], p, lw[k], li[k]):
                    lw[k] = w[p]
                    li[k] = p
        candidates = np.concatenate((pending, fresh))
        keep = np.ones(candidates.shape[0], np.bool_)
        for c in range(candidates.shape[0]):
            p = candidates[c]
            k = p // set_size
            if _beats(w[p], p, lw[k], li[k]):
                counted[k] += 1
                keep[c] = False
        pending = candidates[keep]
        still = np.empty(active.shape[0], np.bool_)
        for a in range(active.shape[0]):
            p = active[a]
            still[a] = alive[p] and counted[p // set_size] < count
        active = active[still]
    return removed, w


def _check_points(points):
    """(M, D) or (K, M, D) finite floats -> ((K, M, D) float64 array, batched?)."""
    try:
        x = np.asarray(points)
    except (ValueError, TypeError) as err:  # ragged nested sequences
        raise ValueError(f"points must be a rectangular (M, D) or (K, M, D) array: {err}")
    if x.dtype.kind not in "fiu" or x.dtype == np.bool_:
        raise TypeError(f"points must be real numbers, got dtype {x.dtype}")
    if x.ndim not in (2, 3):
        raise ValueError(f"points must have shape (M, D) or (K, M, D), got shape {x.shape}")
    if x.size == 0:
        raise ValueError(f"points is empty (shape {x.shape})")
    x = x.astype(np.float64, copy=False)
    if not np.all(np.isfinite(x)):
        raise ValueError("points contain NaN or infinite coordinates")
    batched = x.ndim == 3
    return (x if batched else x[None]), batched


def _check_count(n, m):
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, numbers.Integral):
        raise TypeError(f"n must be an integer, got {type(n).__name__}")
    n = int(n)
    if not 0 < n < m:
        raise ValueError(f"n must satisfy 0 < n < M = {m} (the number of input points), got {n}")
    return n


def _check_real(name, value, *, positive=False):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        need = "positive" if positive else "non-negative"
        raise ValueError(f"{name} must be {need} and finite, got {value}")
    return value


def _check_bounds(bounds, dim):
    if bounds is None:
        return np.zeros(dim), np.ones(dim)
    try:
        b = np.asarray(bounds, dtype=np.float64)
    except (ValueError, TypeError) as err:
        raise ValueError(f"bounds must be ((lo...), (hi...)) with {dim} numbers each: {err}")
    if b.shape != (2, dim):
        raise ValueError(f"bounds must have shape (2, {dim}) = ((lo...), (hi...)), got {b.shape}")
    if not np.all(np.isfinite(b)):
        raise ValueError("bounds must be finite")
    if np.any(b[1] <= b[0]):
        raise ValueError(f"bounds must have lo < hi on every axis, got lo={b[0]}, hi={b[1]}")
    return b[0], b[1]


def _check_dimensions(dimensions, dim_points):
    if dimensions is None:
        return dim_points
    if isinstance(dimensions, (bool, np.bool_)) or not isinstance(dimensions, numbers.Integral):
        raise TypeError(f"dimensions must be an integer, got {type(dimensions).__name__}")
    if not 1 <= dimensions <= dim_points:
        raise ValueError(f"dimensions must be in 1..{dim_points} (the points' D), got {dimensions}")
    return int(dimensions)
