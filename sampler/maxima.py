"""One round's two steps on the graph: find the live local maxima (the samples removed this
round) and push their contributions to their live neighbours, serially or on the threads.

Arguments are grouped (:mod:`sampler.round_args`): ``graph`` a :data:`~sampler.round_args.Graph`,
``weight`` a :data:`~sampler.round_args.Weight`, ``state`` a
:data:`~sampler.round_args.State`.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .graph import move_left, neighbor_row, quantized_pair_weight

#: Rounds with fewer active samples (and counts of fewer pending ones) run serially: a
#: parallel launch costs more than they do, much more on a busy machine.
PARALLEL_MIN = 32768
# Pushes from fewer removed samples run serially. A round seldom removes PARALLEL_MIN (about a
# twelfth of the active samples are local maxima in 2D), so pushes need a lower limit of
# their own (about 45K edges).
_PARALLEL_PUSH_MIN = 4096


@njit(cache=True)
def _local_maxima_range(a0, a1, active, graph, state, top):
    """top[a] for a in a0..a1-1: does active sample a beat all its live neighbours?

    Removed samples have negative keys and so never beat a live one. ``blocker[p]``
    remembers the neighbour that last beat p: it usually still does, which makes the test
    O(1). A key below its set's ``floor`` is frozen (:func:`sampler.floor.compact_rounds`):
    never a maximum.
    """
    key, blocker = state.key, state.blocker
    indptr, nbr, relative = graph.indptr, graph.nbr, graph.relative
    for a in range(a0, a1):
        p = active[a]
        kp = key[p]
        if kp < state.floor[p // state.set_size]:
            top[a] = False
            continue
        b = blocker[p]
        if b >= 0 and key[b] > kp:
            top[a] = False
            continue
        best = True
        for e in range(indptr[p], indptr[p + 1]):
            j = nbr[e] if relative == 0 else neighbor_row(p, nbr[e], relative)
            if key[j] > kp:
                blocker[p] = j
                best = False
                break
        top[a] = best


@njit(cache=True)
def _split_range(a0, a1, active, fresh, top, state):
    """Split active[a0:a1] by :func:`_local_maxima_range`'s ``top``, keeping the order: the
    local maxima to fresh[a0:], the unfrozen rest to the front of active[a0:a1] (the frozen
    ones leave). Returns their numbers."""
    n_fresh = 0
    kept = 0
    for a in range(a0, a1):
        p = active[a]
        if top[a]:
            fresh[a0 + n_fresh] = p
            n_fresh += 1
        elif state.key[p] >= state.floor[p // state.set_size]:
            active[a0 + kept] = p
            kept += 1
    return n_fresh, kept


@njit(cache=True)
def close_gaps(values, chunks, n, sizes):
    """Move the runs values[a0_k:a0_k + sizes[k]] (a0_k = k n // chunks) together, in order;
    returns their total."""
    at = 0
    for k in range(chunks):
        move_left(values, k * n // chunks, at, sizes[k])
        at += sizes[k]
    return at


@njit(cache=True, parallel=True)
def _local_maxima_parallel(active, n, fresh, graph, state, top, chunks, sizes):
    """:func:`_local_maxima_range` and :func:`_split_range` of active[:n] in ``chunks``
    parallel chunks, then the chunks' runs put together (:func:`close_gaps`): the same
    fresh and active lists as serially. ``sizes``: (2, chunks) scratch. Returns
    ``(n_fresh, n_active)``."""
    for k in prange(chunks):
        a0, a1 = k * n // chunks, (k + 1) * n // chunks
        _local_maxima_range(a0, a1, active, graph, state, top)
        sizes[0, k], sizes[1, k] = _split_range(a0, a1, active, fresh, top, state)
    return (close_gaps(fresh, chunks, n, sizes[0]), close_gaps(active, chunks, n, sizes[1]))


@njit(cache=True)
def local_maxima(active, n_active, fresh, graph, state, top, chunks, sizes):
    """Split active[:n_active] into the local maxima (to ``fresh``, in order), the rest that
    stays active (to the front of ``active``) and the frozen keys (they leave), in ``chunks``
    parallel chunks for big rounds (0: serially). Returns ``(n_fresh, n_active)``."""
    if chunks > 0 and n_active >= PARALLEL_MIN:
        return _local_maxima_parallel(active, n_active, fresh, graph, state, top, chunks, sizes)
    _local_maxima_range(0, n_active, active, graph, state, top)
    return _split_range(0, n_active, active, fresh, top, state)


@njit(cache=True)
def _push(fresh, c0, c1, graph, weight, state):
    """Subtract the contributions of the local maxima fresh[c0:c1] (of sets not done) from
    their live neighbours whose keys are not frozen (at least the set's ``floor``)."""
    key, indptr, nbr, bits = state.key, graph.indptr, graph.nbr, state.bits
    for c in range(c0, c1):
        p = fresh[c]
        if state.done[p // state.set_size]:
            continue
        least = state.floor[p // state.set_size]
        for e in range(indptr[p], indptr[p + 1]):
            if graph.relative == 0:
                i = nbr[e]
                if key[i] >= least:
                    key[i] -= np.int64(graph.q_transposed[e]) << bits
            else:
                i = neighbor_row(p, nbr[e], graph.relative)
                if key[i] >= least:
                    key[i] -= quantized_pair_weight(graph.xt, i, p, graph.extent, graph.tiling,
                                                    weight.d_max, weight.d_min, weight.alpha,
                                                    weight.scale) << bits


@njit(cache=True)
def push_parts(graph):
    """Row blocks per set for :func:`_push_parallel`: an even number, each at least
    2 R + 1 rows for offsets |o| <= R, so blocks of the same parity never share a neighbour
    (in a tiled set the last block is next to the first). 0: push serially (row numbers, or
    sets too small for two blocks)."""
    if graph.relative == 0:
        return 0
    reach = 0
    for e in range(graph.nbr.shape[0]):
        reach = max(reach, abs(np.int64(graph.nbr[e])))
    return 2 * (graph.relative // (2 * (2 * reach + 1)))


@njit(cache=True, parallel=True)
def _push_parallel(fresh, parts, graph, weight, state):
    """:func:`_push` in parallel: ``fresh`` ascending, split at the ``parts`` row blocks of
    each set (:func:`push_parts`); the even blocks, then the odd ones, each block by one
    thread, so no two threads write the same key."""
    set_size = state.set_size
    blocks = (state.key.shape[0] // set_size) * parts
    edges = np.empty(blocks + 1, np.int64)  # fresh[edges[b]:edges[b + 1]] lie in block b
    for b in range(blocks + 1):
        k, j = divmod(b, parts)
        edges[b] = np.searchsorted(fresh, k * set_size + j * set_size // parts)
    for parity in range(2):
        for h in prange(blocks // 2):
            b = 2 * h + parity
            _push(fresh, edges[b], edges[b + 1], graph, weight, state)


@njit(cache=True)
def push(fresh, n_fresh, parts, graph, weight, state):
    """Push the contributions of the local maxima fresh[:n_fresh] (ascending), in parallel
    row blocks (:func:`push_parts`, 0: serially) for many. Local maxima are pairwise
    non-adjacent, and integer sums do not depend on the order."""
    if parts > 0 and n_fresh >= _PARALLEL_PUSH_MIN:
        _push_parallel(fresh[:n_fresh], parts, graph, weight, state)
    else:
        _push(fresh, 0, n_fresh, graph, weight, state)


__all__ = ["PARALLEL_MIN", "close_gaps", "local_maxima", "push", "push_parts"]
