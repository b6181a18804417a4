"""The stages of an elimination and the order of its output, and every stage of a set in one
compiled call.

:func:`stage_schedule` is the schedule and :func:`place_stage` a stage's part of the output
order for both drivers: the stage-by-stage path of :mod:`sampler.elimination` (any weight,
any backend) and :func:`set_schedule` (default weight, numba: every stage of one set,
graph, removals and order, in cache), which :func:`eliminate_sets` runs one set per thread.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from .keys import key_bits, keys_fit
from .graph import max_degree, set_graph, set_rows, squared_threshold
from .rounds_numba import row_rounds
from .sequential import sequential

#: The stages: stage t keeps ``targets[t]`` of the previous stage's survivors with
#: ``d_maxs[t]`` (``d2_maxs[t]`` its :func:`~sampler.graph.squared_threshold`); the
#: default weight's ``d_min``, ``alpha`` and quantization ``scale`` are the same in every stage.
Stages = namedtuple("Stages", ["targets", "d_maxs", "d2_maxs", "d_min", "alpha", "scale"])

# One compiled set's stages of at most this many samples run sequentially
# (:func:`~sampler.sequential.sequential`); larger ones run rounds, whose cost does not grow
# with sqrt(s) per removal.
_SEQUENTIAL_MAX = 16384


def stage_schedule(n: int, d_max: float, dim: int, progressive: bool, d_min: float,
                   alpha: float, scale: float) -> Stages:
    """The :data:`Stages` of an elimination: ``n`` with ``d_max``, then, when progressive,
    halvings ``s -> s // 2`` while ``s >= 3`` with ``d_max * 2 ** (1 / dim)`` each.

    Parameters
    ----------
    n, d_max : int, float
        The first stage's target and neighbourhood radius.
    dim : int
        Dimension of the sampled domain.
    progressive : bool
        Whether the halvings follow.
    d_min, alpha, scale : float
        The default weight's ``2 r_min``, exponent and quantization scale.

    Returns
    -------
    Stages
    """
    targets, d_maxs = [n], [d_max]
    while progressive and targets[-1] >= 3:
        targets.append(targets[-1] // 2)
        d_maxs.append(d_maxs[-1] * 2.0 ** (1.0 / dim))
    return Stages(np.array(targets, np.int64), np.array(d_maxs),
                  np.array([squared_threshold(d) for d in d_maxs]), float(d_min), float(alpha),
                  float(scale))


# Python calls place_stage and set_schedule, compiled functions their callees _place_stage
# and _set_schedule: numba 0.68 fails to box the arrays of a cached function that was loaded
# as the callee of another one first.
@njit(cache=True)
def place_stage(members: np.ndarray, eliminated: np.ndarray, survivors: np.ndarray,
                out: np.ndarray) -> np.ndarray:
    """:func:`_place_stage`, for Python."""
    return _place_stage(members, eliminated, survivors, out)


@njit(cache=True)
def _place_stage(members, eliminated, survivors, out):
    """One stage's part of the output order, for K sets: the members (``members`` (K, s))
    of the survivors (positions ``survivors`` (K, target), ascending) are returned, and the
    eliminated ones (``eliminated`` (K, count), in order of removal) go to
    ``out[:, target:s]`` last removed first, where that lies inside ``out`` (every stage but
    the first). ``out`` (K, n) thus lists the last survivors first, then each later stage's
    eliminations, the last stage's first, once the last survivors fill its front."""
    k_sets, count = eliminated.shape
    target = survivors.shape[1]
    kept = np.empty((k_sets, target), np.int64)
    for k in range(k_sets):
        if target + count <= out.shape[1]:
            for c in range(count):
                out[k, target + c] = members[k, eliminated[k, count - 1 - c]]
        for j in range(target):
            kept[k, j] = members[k, survivors[k, j]]
    return kept


@njit(cache=True)
def _sequential_stage(x, stages, t, lo, extent, tiling):
    """The removals of stage t of one set by :func:`~sampler.sequential.sequential`, as
    sample numbers in order of removal, and whether the keys fit (else the order is empty)."""
    s = x.shape[0]
    perm, first, last, nbr, q = set_rows(x, extent, tiling, stages.d_maxs[t], stages.d2_maxs[t],
                                         stages.d_min, stages.alpha, stages.scale, lo)
    bits = key_bits(s)
    key = np.empty(s, np.int64)
    degree = 0
    for r in range(s):
        degree = max(degree, last[r] - first[r])
        acc = 0
        for e in range(first[r], last[r]):
            acc += q[e]
        key[r] = (acc << bits) | (s - 1 - perm[r])
    if not keys_fit(degree, bits):
        return np.empty(0, np.int64), False
    count = s - stages.targets[t]
    order = np.empty(count, np.int64)
    sequential(first, last, nbr, q, key, count, bits, order)
    return perm[order], True


@njit(cache=True)
def _rounds_stage(x, stages, t, lo, extent, tiling):
    """:func:`_sequential_stage` by :func:`~sampler.rounds_numba.row_rounds` (serially), for
    large sets."""
    s = x.shape[0]
    perm, indptr, nbr, q = set_graph(x, extent, tiling, stages.d_maxs[t], stages.d2_maxs[t],
                                     stages.d_min, stages.alpha, stages.scale, lo)
    bits = key_bits(s)
    if not keys_fit(max_degree(indptr), bits):
        return np.empty(0, np.int64), False
    count = s - stages.targets[t]
    key = np.empty(s, np.int64)
    key[perm] = row_rounds(indptr, nbr, q, q, perm, s, count, bits, 0)
    return np.argsort(-key)[:count], True  # unique keys: the sequential order


@njit(cache=True)
def set_schedule(x: np.ndarray, stages: Stages, lo: np.ndarray, extent: np.ndarray,
                 tiling: bool, out: np.ndarray) -> bool:
    """:func:`_set_schedule`, for Python."""
    return _set_schedule(x, stages, lo, extent, tiling, out)


@njit(cache=True)
def _set_schedule(x, stages, lo, extent, tiling, out):
    """All :data:`Stages` of one (M, D) set serially, in cache (default weights). Writes
    ``out`` (targets[0],) in the order of :func:`_place_stage`. Stages of at most
    ``_SEQUENTIAL_MAX`` samples run :func:`~sampler.sequential.sequential`, larger ones
    :func:`~sampler.rounds_numba.rounds` (serially), with the same result.
    Untiled, each stage's grid spans its samples' box. Returns False, ``out`` undefined,
    where a stage's keys would not fit int64 (:func:`~sampler.keys.keys_fit`)."""
    members = np.arange(x.shape[0]).reshape(1, x.shape[0])
    placed = out.reshape(1, out.shape[0])
    for t in range(stages.targets.shape[0]):
        s = members.shape[1]
        coords = x[members[0]]
        box_lo, box = lo, extent
        if not tiling:
            box_lo = np.empty(x.shape[1])
            box = np.empty(x.shape[1])
            for ax in range(x.shape[1]):
                box_lo[ax] = coords[:, ax].min()
                box[ax] = coords[:, ax].max() - box_lo[ax]
        if s <= _SEQUENTIAL_MAX:
            order, fit = _sequential_stage(coords, stages, t, box_lo, box, tiling)
        else:
            order, fit = _rounds_stage(coords, stages, t, box_lo, box, tiling)
        if not fit:
            return False
        kept = np.ones(s, np.bool_)
        kept[order] = False
        survivors = np.flatnonzero(kept)
        members = _place_stage(members, order.reshape(1, order.shape[0]),
                               survivors.reshape(1, survivors.shape[0]), placed)
    out[:members.shape[1]] = members[0]
    return True


@njit(cache=True, parallel=True)
def eliminate_sets(x, stages, lo, extent, tiling):
    """:func:`_set_schedule` for each of the K sets of x (K, M, D), one set per thread.
    Returns (K, targets[0]) and whether every set's keys fit."""
    k_sets = x.shape[0]
    out = np.empty((k_sets, stages.targets[0]), np.int64)
    fit = np.empty(k_sets, np.bool_)
    for k in prange(k_sets):
        fit[k] = _set_schedule(x[k], stages, lo, extent, tiling, out[k])
    return out, np.all(fit)


__all__ = ["Stages", "eliminate_sets", "place_stage", "set_schedule", "stage_schedule"]
