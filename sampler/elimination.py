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
the monotonicity, and keys that would not fit int64 (:func:`sampler.keys.keys_fit`: only for absurd
neighbour counts) cannot be packed; such stages run the sequential reference. With
``backend="llvm"`` or ``"cuda"`` the rounds run on Dr.Jit (:mod:`sampler.rounds_drjit`) on the
numba-built graph, with the same result.
"""

from __future__ import annotations

import numpy as np

from . import arguments, checks, reference
from .floor import FLOOR_SHARE, compact_rounds
from .keys import initial_keys, key_bits, keys_fit
from .graph import (compact_graph, max_degree, neighbor_graph, parallel_chunks, quantized_graph,
                    sort_chunks)
from .order import removal_order
from .round_args import Weight, offset_graph
from .rounds_numba import rounds
from .schedule import eliminate_sets, place_stage, set_schedule, stage_schedule
from .weights import WeightFunction, pair_weights, quantization_scale, quantize

# Default weight on numba: from this many sets on, one thread per set, each set's whole
# schedule in cache; a single set of at most _ONE_CALL_MAX samples runs in one serial call
# (parallel launches and Python per stage cost more than such a set).
_PER_SET_MIN_SETS = 4
_ONE_CALL_MAX = 16384
_DEFAULT_SCALE = float(quantization_scale(1.0))  # the default weight's bound is 1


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
    stage = _stage_for(backend)
    args = arguments.elimination_arguments(points, n, progressive=progressive, tiling=tiling,
                                           bounds=bounds, alpha=alpha, beta=beta, gamma=gamma,
                                           d_max=d_max, dimensions=dimensions, weight=weight)
    stages = _schedule(args)
    k_sets, m, _ = args.x.shape
    out = None
    if weight is None and backend == "numba" and (k_sets >= _PER_SET_MIN_SETS
                                                   or k_sets * m <= _ONE_CALL_MAX):
        out = _compiled_schedule(args, stages)
    if out is None:
        out = _stages(args, stages, stage)
    return out if args.batched else out[0]


def _stage_for(backend):
    """The stage function of the rounds on ``backend`` (the contract of
    :func:`sampler.reference.eliminate_stage`), where that backend can run."""
    checks.choice("backend", backend, ("numba", "llvm", "cuda"))
    if backend == "numba":
        return _fast_stage
    from .rounds_drjit import array_module, rounds as drjit_rounds  # drjit only when asked for

    array_module(backend)  # fail early where the device is missing

    def run(indptr, nbr, q, perm, s, count, bits, symmetric):
        # Rows pull their removed neighbours' contributions along their own edges: no transpose.
        return drjit_rounds(indptr, nbr, q, perm, s, count, bits, backend=backend)

    return _graph_stage(run)


def _run_stages(points, n, *, stage, **options):
    """Validate, then run the elimination stage(s) with ``stage`` and order the output."""
    args = arguments.elimination_arguments(points, n, **options)
    out = _stages(args, _schedule(args), stage)
    return out if args.batched else out[0]


def _schedule(args):
    """The :data:`~sampler.schedule.Stages` of checked arguments, for both paths."""
    return stage_schedule(args.n, args.d_max, args.dim, args.progressive, args.d_min, args.alpha,
                          _DEFAULT_SCALE)


def _compiled_schedule(args, stages):
    """Every stage of every set in one compiled call (default weight, numba), or None where
    some stage's keys would not fit int64."""
    x = np.ascontiguousarray(args.x)
    extent = args.hi - args.lo
    if x.shape[0] == 1:
        out = np.empty((1, args.n), np.int64)
        return out if set_schedule(x[0], stages, args.lo, extent, args.tiling, out[0]) else None
    out, fit = eliminate_sets(x, stages, args.lo, extent, args.tiling)
    return out if fit else None


def _stages(args, stages, stage):
    """Run the :data:`~sampler.schedule.Stages` of checked arguments with ``stage``, in the
    output order of :func:`~sampler.schedule.place_stage`; (K, n) output."""
    x, lo, extent = args.x, args.lo, args.hi - args.lo
    k_sets, m, _ = x.shape
    members = np.tile(np.arange(m), (k_sets, 1))
    offsets = (np.arange(k_sets) * m)[:, None]
    out = np.empty((k_sets, args.n), np.int64)
    for target, d_max in zip(stages.targets.tolist(), stages.d_maxs.tolist()):
        # The first stage sees every sample: no copies of large inputs.
        first = members.shape[1] == m
        coords = x if first else np.take_along_axis(x, members[:, :, None], axis=1)
        ids = members if first and k_sets == 1 else members + offsets
        eliminated, survivors = stage(coords, ids, target, d_max, stages.d_min, stages.alpha,
                                      args.tiling, lo, extent, args.weight)
        del coords, ids
        members = place_stage(members, eliminated, survivors, out)
    out[:, :members.shape[1]] = members
    return out


def _grid_box(x, tiling, lo, extent):
    """The box of a stage's grid: the domain when tiling, else a box holding the samples."""
    if tiling:
        return lo, extent
    return x.min(axis=0), np.ptp(x, axis=0)


def _fast_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo, extent, weight):
    """One stage on K sets at once, by parallel rounds in numba; same contract as
    :func:`sampler.reference.eliminate_stage`. The default weight runs on the compact graph
    where it applies."""
    if weight is None:
        k_sets, s, dim = coords.shape
        box_lo, box = _grid_box(coords.reshape(k_sets * s, dim), tiling, lo, extent)
        out = _compact_stage(coords, ids, target, d_max, d_min, alpha, tiling, box_lo, box)
        if out is not None:
            return out
    return _numba_graph_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo, extent,
                              weight)


def _numba_rounds(indptr, nbr, q, perm, s, count, bits, symmetric):
    """:func:`~sampler.rounds_numba.rounds` on a stored graph; ``symmetric``: ``q`` is its own
    transpose (the default weight)."""
    q_transposed = q if symmetric else q[_reverse_edges(indptr, nbr)]
    return rounds(indptr, nbr, q, q_transposed, perm, s, count, bits, parallel_chunks())


def _graph_stage(run_rounds):
    """The stage function (the contract of :func:`sampler.reference.eliminate_stage`) of the
    rounds ``run_rounds(indptr, nbr, q, perm, s, count, bits, symmetric)`` on the stored
    neighbour graph with quantized weights (any weight function)."""

    def stage(coords, ids, target, d_max, d_min, alpha, tiling, lo, extent, weight):
        k_sets, s, dim = coords.shape
        x = coords.reshape(k_sets * s, dim)
        lo, extent = _grid_box(x, tiling, lo, extent)
        if weight is None:
            perm, indptr, nbr, q = quantized_graph(x, s, lo, extent, tiling, d_max, d_min,
                                                   alpha, np.full(k_sets, _DEFAULT_SCALE))
        else:
            perm, indptr, nbr, dist = neighbor_graph(x, s, lo, extent, tiling, d_max)
            rows = np.repeat(np.arange(k_sets * s), np.diff(indptr))
            flat_ids = ids.ravel()[perm]
            w = pair_weights(weight, dist, flat_ids[rows], flat_ids[nbr], d_max)
            if np.any(w < 0):
                return reference.eliminate_stage(coords, ids, target, d_max, d_min, alpha,
                                                 tiling, lo, extent, weight)
            q = _quantized(w, perm[rows] // s, k_sets)
            del rows, w, dist
        bits = key_bits(s)
        if not keys_fit(max_degree(indptr), bits):
            return reference.eliminate_stage(coords, ids, target, d_max, d_min, alpha, tiling,
                                             lo, extent, weight)
        key = np.empty(k_sets * s, np.int64)
        key[perm] = run_rounds(indptr, nbr, q, perm, s, s - target, bits, weight is None)
        return _sequential_order(key, k_sets, s, s - target)

    return stage


_numba_graph_stage = _graph_stage(_numba_rounds)


def _quantized(w, set_of_pair, k_sets):
    """Pair weights ``w`` quantized with the scale of their set's largest ``|w|``."""
    max_abs = np.zeros(k_sets)
    np.maximum.at(max_abs, set_of_pair, np.abs(w))
    return quantize(w, quantization_scale(max_abs)[set_of_pair])


def _compact_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo, extent):
    """:func:`_fast_stage` on the default weight's compact grid graph (no stored weights:
    a quarter of the memory per edge), in numba; None where the grid does not apply. Each
    array goes as soon as it is no longer needed: this is the path of the largest sets."""
    k_sets, s, dim = coords.shape
    compact = compact_graph(coords.reshape(k_sets * s, dim), s, lo, extent, tiling, d_max, d_min,
                            alpha, quantization_scale(1.0))
    if compact is None:
        return None
    perm, indptr, nbr, wsum, xt = compact
    del compact
    bits = key_bits(s)
    if not keys_fit(max_degree(indptr), bits):
        return reference.eliminate_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo,
                                         extent, None)
    key = initial_keys(wsum, perm, s, bits)
    del perm, wsum
    graph = offset_graph(indptr, nbr, s, xt, extent, tiling)
    compact_rounds(key, graph, Weight(d_max, d_min, alpha, _DEFAULT_SCALE), s - target, bits,
                   parallel_chunks(), FLOOR_SHARE)
    del graph, indptr, nbr, xt
    return removal_order(key, s, s - target, bits, sort_chunks())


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


__all__ = ["eliminate"]
