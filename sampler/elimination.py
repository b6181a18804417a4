"""Weighted sample elimination (Yuksel 2015, Sec. 3 and 5.1): exact and data-parallel.

The paper removes, one at a time, the sample of largest weight ``w_i = sum_j w_ij`` and
subtracts its contributions from its neighbours (Figure 2, :mod:`sampler.reference`). This
module produces exactly the same samples in exactly the same order, in rounds:

- Pair weights are fixed-point integers (:func:`sampler.weights.quantize`), so every ``w_i`` is
  an exact integer whatever the summation order. Keys are ``(w_i, -i)``, packed into one
  int64 ``w_i << bits | (s - 1 - i)``: unique, and the sequential algorithm always removes the
  live sample with the largest key.
- With ``w_ij >= 0`` weights only decrease. A live sample whose key beats the keys of all its
  live neighbours keeps its key until one of them goes, and they can only fall: the sequential
  algorithm removes it before any of them, with exactly its current key. Such local maxima
  are pairwise non-adjacent, so one round removes them all (the test runs in parallel for big
  rounds); then their contributions are subtracted from their live neighbours.
- Sequential removal keys strictly decrease, so sorting removed samples by key gives the
  sequential order. The samples removed so far contain every sequential removal with a key
  above ``L``, the largest live key (live keys never grow). Rounds stop once ``M - n`` removed
  keys exceed ``L``; the ``M - n`` largest are the sequential run's first ``M - n``.

Many sets (a (K, M, D) call with the default weight) run one set per thread, each whole
elimination in cache. Negative pair weights (a custom ``weight`` such as magenta noise) break
the monotonicity, and keys that would not fit int64 (:func:`keys_fit`: only for absurd
neighbour counts) cannot be packed; such stages run the sequential reference. With
``backend="llvm"`` or ``"cuda"`` the rounds run on Dr.Jit (:mod:`sampler.rounds_drjit`) on the
numba-built graph, with the same result.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit, prange

from . import checks, reference
from .neighbors import (
    grid_layout,
    neighbor_graph,
    parallel_chunks,
    set_graph,
    squared_threshold,
)
from .weights import (
    WeightFunction,
    d_min_default,
    pair_weights,
    quantization_scale,
    quantize,
    r_max,
)


# Rounds with fewer active samples run serially (a parallel launch costs more than they do).
_PARALLEL_MIN = 32768
# Many sets: one thread per set, its whole elimination in cache.
_PER_SET_MIN_SETS = 4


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
    backend: str = "numba",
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
    backend : {"numba", "llvm", "cuda"}
        Where the data-parallel rounds run: numba on the CPU, or Dr.Jit's LLVM (CPU) or CUDA
        (GPU) backend (:mod:`sampler.rounds_drjit`, the same code on both). The neighbour
        graph is always built by numba on the CPU; the result is the same on every backend.

    Returns
    -------
    (n,) or (K, n) int64 array of indices into the set(s). Not progressive: ascending.

    The default pair weight is ``w_ij = (1 - dhat_ij / d_max) ** alpha`` with
    ``dhat_ij = clamp(d_ij, 2 r_min, d_max)`` and
    ``2 r_min = d_max (1 - (n / M) ** gamma) beta``. Ties between equal weights go to the
    lower index (it is eliminated first).
    """
    if backend not in ("numba", "llvm", "cuda"):
        raise ValueError(f"backend must be 'numba', 'llvm' or 'cuda', got {backend!r}")
    if backend != "numba":
        from .rounds_drjit import array_module  # drjit only when asked for

        array_module(backend)  # fail early where the device is missing
    return run_stages(points, n, progressive=progressive, tiling=tiling, bounds=bounds,
                      alpha=alpha, beta=beta, gamma=gamma, d_max=d_max, dimensions=dimensions,
                      weight=weight, stage=functools.partial(fast_stage, backend=backend))


def run_stages(points, n, *, progressive=False, tiling=True, bounds=None, alpha=8.0,
               beta=0.65, gamma=1.5, d_max=None, dimensions=None, weight=None, stage):
    """Validate, then run the elimination stage(s) with ``stage`` and order the output."""
    x, batched = checks.point_sets(points)
    k_sets, m, dim_points = x.shape
    n = checks.count(n, m)
    lo, hi = checks.box(bounds, dim_points)
    if not isinstance(tiling, (bool, np.bool_)) or not isinstance(progressive, (bool, np.bool_)):
        raise TypeError("tiling and progressive must be booleans")
    outside = bool(np.any(x < lo) or np.any(x > hi))
    if tiling and outside:
        raise ValueError("points lie outside bounds; tiling needs every point inside the box")
    if outside and d_max is None:
        raise ValueError("points lie outside bounds, whose volume sets r_max and d_max; pass "
                         "bounds that hold the points, or d_max")
    alpha = checks.real("alpha", alpha, positive=True)
    beta = checks.real("beta", beta)
    gamma = checks.real("gamma", gamma)
    dim = checks.dimensions(dimensions, dim_points)
    if weight is not None and not callable(weight):
        raise TypeError(f"weight must be callable or None, got {type(weight).__name__}")
    extent = hi - lo
    if d_max is None:
        d_max = 2.0 * r_max(dim, n, float(np.prod(extent)))
    else:
        d_max = checks.real("d_max", d_max, positive=True)
    d_min = d_min_default(d_max, n, m, beta, gamma)
    if d_min >= d_max and weight is None:
        raise ValueError(f"beta={beta:g} makes the weight-limit distance 2 r_min >= d_max: every "
                         f"pair weight would be 0 (use beta < {1 / (1 - (n / m) ** gamma):.3g})")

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


def fast_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo, extent, weight, *,
               backend="numba"):
    """One stage on K sets at once, by parallel rounds; same contract as the reference's.

    ``backend`` runs the rounds in numba or in Dr.Jit (``"llvm"``, ``"cuda"``)."""
    k_sets, s, dim = coords.shape
    x = coords.reshape(k_sets * s, dim)
    if not tiling:  # the grid only needs a box holding the samples
        lo, extent = x.min(axis=0), np.ptp(x, axis=0)
    bits = key_bits(s)
    if weight is None and k_sets >= _PER_SET_MIN_SETS and backend == "numba":
        axes, ncell = grid_layout(extent, d_max, s)
        eliminated, survivors = _eliminate_sets(
            x, s, s - target, extent, tiling, d_max, squared_threshold(d_max), d_min, alpha,
            np.full(k_sets, quantization_scale(1.0)), lo, ncell, axes, bits)
        if np.all(eliminated[:, 0] >= 0):
            return eliminated, survivors
        return reference.eliminate_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo,
                                         extent, weight)
    if weight is None:
        perm, indptr, nbr, q, _ = neighbor_graph(
            x, s, lo, extent, tiling, d_max, default=True, d_min=d_min, alpha=alpha,
            scale=np.full(k_sets, quantization_scale(1.0)))  # the default weight's bound
    else:
        perm, indptr, nbr, _, dist = neighbor_graph(x, s, lo, extent, tiling, d_max,
                                                    default=False)
        rows = np.repeat(np.arange(k_sets * s), np.diff(indptr))
        flat_ids = ids.ravel()[perm]
        w = pair_weights(weight, dist, flat_ids[rows], flat_ids[nbr], d_max)
        if np.any(w < 0):
            return reference.eliminate_stage(coords, ids, target, d_max, d_min, alpha, tiling,
                                             lo, extent, weight)
        set_of_pair = perm[rows] // s
        max_abs = np.zeros(k_sets)
        np.maximum.at(max_abs, set_of_pair, np.abs(w))
        q = quantize(w, quantization_scale(max_abs)[set_of_pair])
        del set_of_pair, w, dist
    if not keys_fit(int(np.diff(indptr).max(initial=0)), s):
        return reference.eliminate_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo,
                                         extent, weight)
    key = np.empty(k_sets * s, np.int64)
    if backend == "numba":
        q_transposed = q if weight is None else q[_reverse_edges(indptr, nbr)]  # default: symmetric
        key[perm] = _rounds(indptr, nbr, q, q_transposed, perm, s, s - target, bits,
                            parallel_chunks())
    else:
        from .rounds_drjit import rounds

        key[perm] = rounds(indptr, nbr, q, perm, s, s - target, bits, backend=backend)
    return _sequential_order(key, k_sets, s, s - target)


def _reverse_edges(indptr, nbr):
    """For every edge r -> c of a symmetric CSR graph, the position of the edge c -> r."""
    rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    forward = rows * len(indptr) + nbr
    order = np.argsort(forward, kind="stable")
    return order[np.searchsorted(forward[order], nbr.astype(np.int64) * len(indptr) + rows)]


def _sequential_order(key, k_sets, s, count):
    """Per set, the ``count`` largest removal keys (>= 0) in decreasing order, as local
    positions, and the other positions, ascending."""
    idx = np.flatnonzero(key >= 0)
    set_id = idx // s
    order = idx[np.lexsort((-key[idx], set_id))]
    start = np.zeros(k_sets, np.int64)
    np.cumsum(np.bincount(set_id, minlength=k_sets)[:-1], out=start[1:])
    eliminated = order[start[:, None] + np.arange(count)]
    keep = np.ones(k_sets * s, bool)
    keep[eliminated.ravel()] = False
    offsets = (np.arange(k_sets) * s)[:, None]
    survivors = np.flatnonzero(keep).reshape(k_sets, s - count)
    return eliminated - offsets, survivors - offsets


def key_bits(set_size: int) -> int:
    """Bits of the index part of a key: keys are ``w << bits | (s - 1 - m)``, m the index in
    the set, so one int64 comparison orders by weight, then lower index."""
    return max(1, int(set_size - 1).bit_length())


def keys_fit(max_degree: int, set_size: int) -> bool:
    """Quantized pair weights are <= 2**30, so keys stay below 2**63 iff this holds."""
    return max_degree < 2 ** (62 - 30 - key_bits(set_size))


@njit(cache=True)
def _local_maxima_range(a0, a1, active, indptr, nbr, key, blocker, top):
    """top[a] for a in a0..a1-1: does active sample a beat all its live neighbours?

    Removed samples have key -1 and so never beat a live one. ``blocker[p]`` remembers the
    neighbour that last beat p: it usually still does, which makes the test O(1).
    """
    for a in range(a0, a1):
        p = active[a]
        kp = key[p]
        b = blocker[p]
        if b >= 0 and key[b] > kp:
            top[a] = False
            continue
        best = True
        for e in range(indptr[p], indptr[p + 1]):
            j = nbr[e]
            if key[j] > kp:
                blocker[p] = j
                best = False
                break
        top[a] = best


@njit(cache=True, parallel=True)
def _local_maxima_parallel(active, indptr, nbr, key, blocker, top, chunks):
    n = active.shape[0]
    for k in prange(chunks):
        _local_maxima_range(k * n // chunks, (k + 1) * n // chunks, active, indptr, nbr, key,
                            blocker, top)


@njit(cache=True)
def _rounds(indptr, nbr, q, q_transposed, rank, set_size, count, bits, chunks):
    """Rounds of local-maximum removal until each set has ``count`` keys above its live max.

    Row r of the graph is sample ``rank[r]`` (flat index k * s + m: its set k and index m);
    ``q[e]`` for the edge r -> nbr[e] is what nbr[e] contributes to r, ``q_transposed[e]`` what
    r contributes to nbr[e]. Keys are ``w << bits | (s - 1 - m)`` (:func:`key_bits`). Rounds
    with many active samples run in ``chunks`` parallel chunks (0: always serial). Returns,
    per row, the key at removal, -1 if not removed.
    """
    n = indptr.shape[0] - 1
    k_sets = n // set_size
    key = np.empty(n, np.int64)  # live keys; -1 once removed
    for p in range(n):
        acc = 0
        for e in range(indptr[p], indptr[p + 1]):
            acc += q[e]
        key[p] = (acc << bits) | (set_size - 1 - rank[p] % set_size)
    removal = np.full(n, -1, np.int64)
    blocker = np.full(n, -1, np.int64)
    counted = np.zeros(k_sets, np.int64)  # removed with a key above the set's live maximum
    done = np.zeros(k_sets, np.bool_)
    active = np.arange(n)  # active[:n_active]: live samples of the sets not done
    n_active = n
    pending = np.empty(n, np.int64)  # pending[:n_pending]: removed, key not above live max
    n_pending = 0
    fresh = np.empty(n, np.int64)
    top = np.empty(n, np.bool_)
    live_max = np.empty(k_sets, np.int64)
    while n_active > 0:
        # Split the active samples into local maxima (fresh) and the rest (still active).
        # Parallel loops cost a launch (much more on a busy machine): only for big rounds.
        if chunks > 0 and n_active >= _PARALLEL_MIN:
            _local_maxima_parallel(active[:n_active], indptr, nbr, key, blocker, top, chunks)
        else:
            _local_maxima_range(0, n_active, active, indptr, nbr, key, blocker, top)
        n_fresh = 0
        kept = 0
        for a in range(n_active):
            p = active[a]
            if top[a]:
                fresh[n_fresh] = p
                n_fresh += 1
            else:
                active[kept] = p
                kept += 1
        n_active = kept
        # Each set's largest live key is a local maximum, so it is among the fresh ones.
        live_max[:] = -1
        for c in range(n_fresh):
            k = rank[fresh[c]] // set_size
            live_max[k] = max(live_max[k], key[fresh[c]])
        kept = 0
        finished = False
        for c in range(n_pending):
            p = pending[c]
            k = rank[p] // set_size
            if removal[p] > live_max[k]:
                counted[k] += 1
                if counted[k] >= count and not done[k]:
                    done[k] = True
                    finished = True
            else:
                pending[kept] = p
                kept += 1
        n_pending = kept
        for c in range(n_fresh):
            p = fresh[c]
            if done[rank[p] // set_size]:
                continue
            removal[p] = key[p]
            key[p] = -1
            pending[n_pending] = p
            n_pending += 1
        # Push the removed samples' contributions: local maxima are pairwise non-adjacent,
        # and integer sums do not depend on the order.
        for c in range(n_fresh):
            p = fresh[c]
            if key[p] >= 0:  # its set is done: not removed
                continue
            for e in range(indptr[p], indptr[p + 1]):
                i = nbr[e]
                if key[i] >= 0:
                    key[i] -= np.int64(q_transposed[e]) << bits
        if finished:  # the samples of sets just done leave the active list
            kept = 0
            for a in range(n_active):
                p = active[a]
                if not done[rank[p] // set_size]:
                    active[kept] = p
                    kept += 1
            n_active = kept
    return removal


@njit(cache=True, parallel=True)
def _eliminate_sets(x, set_size, count, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo,
                    ncell, axes, bits):
    """Each of the K sets of x (K * s, D) on its own thread, all in cache: graph, rounds and
    order. Default weights only. Returns eliminated (K, count) in order, survivors (K, s-count);
    eliminated rows of -1 where a set's keys would not fit int64 (:func:`keys_fit`)."""
    k_sets = x.shape[0] // set_size
    eliminated = np.empty((k_sets, count), np.int64)
    survivors = np.empty((k_sets, set_size - count), np.int64)
    limit = 2 ** (62 - 30 - bits)
    for k in prange(k_sets):
        perm, indptr, nbr, q = set_graph(x[k * set_size:(k + 1) * set_size], extent, tiling,
                                         d_max, d2_max, d_min, alpha, scale[k], lo, ncell, axes)
        max_degree = 0
        for r in range(set_size):
            max_degree = max(max_degree, indptr[r + 1] - indptr[r])
        if max_degree >= limit:
            eliminated[k] = -1
            continue
        key = np.full(set_size, -1, np.int64)
        key[perm] = _rounds(indptr, nbr, q, q, perm, set_size, count, bits, 0)
        order = np.argsort(-key)  # unique keys: the sequential order first, then the rest
        eliminated[k] = order[:count]
        survivors[k] = np.sort(order[count:])
    return eliminated, survivors
