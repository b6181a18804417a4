"""The elimination rounds in numba (see :mod:`sampler.elimination` for why they are exact).

:func:`rounds` removes, round after round, every live sample whose key beats the keys of all
its live neighbours (:mod:`sampler.maxima`), until each set has its ``count`` removals
settled: this module holds the round loop and its stop test. Arguments are grouped as in
:mod:`sampler.round_args`.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from .keys import pack_keys
from .maxima import PARALLEL_MIN, close_gaps, local_maxima, push, push_parts
from .graph import neighbor_row, quantized_pair_weight
from .round_args import State, Weight, row_graph

# The stop test's state: ``pending[:n_pending]`` the removed rows whose keys are not yet above
# their set's live maximum, per set the removals ``counted`` above it, ``removed_bins[k, b]``
# the removed keys with ``key >> shift == b`` and ``live_max``; ``count`` removals a set.
_Tally = namedtuple("_Tally", ["pending", "counted", "removed_bins", "live_max", "shift",
                               "count"])


@njit(cache=True)
def _count_pending_range(c0, c1, pending, key, live_max, counted, set_size):
    """Count into ``counted`` (per set) the removed keys of pending[c0:c1] above their set's
    live maximum and keep the others, in order, at the front of pending[c0:c1]; returns
    their number."""
    kept = 0
    for c in range(c0, c1):
        p = pending[c]
        if ~key[p] > live_max[p // set_size]:
            counted[p // set_size] += 1
        else:
            pending[c0 + kept] = p
            kept += 1
    return kept


@njit(cache=True, parallel=True)
def _count_pending_parallel(pending, n_pending, key, live_max, counted, set_size, chunks, sizes):
    """:func:`_count_pending_range` of pending[:n_pending] in ``chunks`` parallel chunks, each
    with its own counts; the kept runs put together (:func:`~sampler.maxima.close_gaps`)."""
    tally = np.zeros((chunks, counted.shape[0]), np.int64)
    for t in prange(chunks):
        sizes[t] = _count_pending_range(t * n_pending // chunks, (t + 1) * n_pending // chunks,
                                        pending, key, live_max, tally[t], set_size)
    for t in range(chunks):
        counted += tally[t]
    return close_gaps(pending, chunks, n_pending, sizes)


@njit(cache=True)
def _count_pending(pending, n_pending, key, live_max, counted, count, done, set_size, chunks,
                   sizes):
    """Count the removed keys in ``pending`` above their set's live maximum (they stay
    counted: live keys only fall) and keep the others (in ``chunks`` parallel chunks where
    there are many; ``sizes``: scratch of ``chunks``); sets reaching ``count`` are done.
    Returns the new number pending and whether a set just got done."""
    if chunks > 0 and n_pending >= PARALLEL_MIN:
        kept = _count_pending_parallel(pending, n_pending, key, live_max, counted, set_size,
                                       chunks, sizes)
    else:
        kept = _count_pending_range(0, n_pending, pending, key, live_max, counted, set_size)
    finished = False
    for k in range(counted.shape[0]):
        if counted[k] >= count and not done[k]:
            done[k] = True
            finished = True
    return kept, finished


# Most bins of removed keys in all sets of one call of the rounds (:func:`_may_finish`), and
# samples a bin at least: the bins are summed every round, which must cost less than the round.
_KEY_BINS = 1 << 16
_SAMPLES_PER_BIN = 8


@njit(cache=True)
def _key_bins(key_max, k_sets, n):
    """``(shift, bins)``: ``key >> shift`` is below ``bins`` for keys up to ``key_max``, with
    at most :data:`_KEY_BINS` bins, and one per :data:`_SAMPLES_PER_BIN` of the ``n``
    samples, in all over the ``k_sets`` sets (at least one bin a set)."""
    budget = min(_KEY_BINS, n // _SAMPLES_PER_BIN)
    bins = 1
    while bins * 2 * k_sets <= budget:
        bins *= 2
    shift = 0
    while (key_max >> shift) >= bins:
        shift += 1
    return shift, bins


@njit(cache=True)
def _may_finish(removed_bins, shift, live_max, done, count):
    """Whether a set not done may have ``count`` removed keys above its live maximum, so that
    :func:`_count_pending` must count. Those keys lie in the live maximum's bin or above it,
    so when no set has ``count`` of them there, no set would be done by the count, and its
    scan of every pending key (live keys only fall: a key counted later is counted the same)
    can wait for a later round."""
    for k in range(removed_bins.shape[0]):
        if done[k]:
            continue
        first = live_max[k] >> shift if live_max[k] >= 0 else 0
        if removed_bins[k, first:].sum() >= count:
            return True
    return False


@njit(cache=True)
def _count(tally, n_pending, state, chunks, sizes):
    """:func:`_count_pending` of the tally's pending removals."""
    return _count_pending(tally.pending, n_pending, state.key, tally.live_max, tally.counted,
                          tally.count, state.done, state.set_size, chunks, sizes)


@njit(cache=True)
def _count_round(fresh, n_fresh, n_pending, state, tally, chunks, sizes):
    """The stop test after a round's local maxima ``fresh[:n_fresh]``: their sets' live
    maxima, then the count where a set may be done (:func:`_may_finish`). Returns the new
    number pending and whether a set just got done."""
    # Each set's largest unfrozen live key is a local maximum, so it is among the fresh
    # ones; where none is, every live key is below the floor and every removed one at or
    # above it (a frozen key is never a maximum), so -1 counts the same keys.
    live_max = tally.live_max
    live_max[:] = -1
    for c in range(n_fresh):
        k = fresh[c] // state.set_size
        live_max[k] = max(live_max[k], state.key[fresh[c]])
    if _may_finish(tally.removed_bins, tally.shift, live_max, state.done, tally.count):
        return _count(tally, n_pending, state, chunks, sizes)
    return n_pending, False


@njit(cache=True)
def _retire(fresh, n_fresh, n_pending, state, tally):
    """Remove the local maxima ``fresh[:n_fresh]`` of sets not done: keep each key k as
    ``~k`` (< 0, so it never beats a live key), bin it and make it pending. Returns the new
    number pending."""
    key, set_size = state.key, state.set_size
    for c in range(n_fresh):  # pending[n_pending] is at or before fresh[c]: read first
        p = fresh[c]
        k = p // set_size
        if not state.done[k]:
            tally.removed_bins[k, key[p] >> tally.shift] += 1
            key[p] = ~key[p]
            tally.pending[n_pending] = p
            n_pending += 1
    return n_pending


@njit(cache=True)
def _without_done(active, n_active, state):
    """Drop the samples of sets just done from active[:n_active]; returns the number left."""
    kept = 0
    for a in range(n_active):
        p = active[a]
        if not state.done[p // state.set_size]:
            active[kept] = p
            kept += 1
    return kept


@njit(cache=True)
def _first_active(state, active):
    """Fill ``active`` with the rows whose keys are at or above their set's floor; returns
    their number and the largest key."""
    n_active = 0
    key_max = np.int64(0)
    for p in range(state.key.shape[0]):
        key_max = max(key_max, state.key[p])
        if state.key[p] >= state.floor[p // state.set_size]:
            active[n_active] = p
            n_active += 1
    return n_active, key_max


@njit(cache=True)
def _thaw(graph, weight, state, active):
    """Lower the floor of every set not done that has one (no key is active: the floor was
    above the set's T): recompute its frozen keys (below the floor, upper bounds) from
    their live neighbours, halve the floor (at most the largest live key, so that at least
    one is active again) and make the live keys at or above it active. Returns the number
    of active keys (compact graphs only)."""
    key, floor, set_size = state.key, state.floor, state.set_size
    mask = (np.int64(1) << state.bits) - 1
    n_active = 0
    for k in range(floor.shape[0]):
        if state.done[k] or floor[k] == 0:
            continue
        best = np.int64(-1)
        for r in range(k * set_size, (k + 1) * set_size):
            if 0 <= key[r] < floor[k]:
                acc = 0
                for e in range(graph.indptr[r], graph.indptr[r + 1]):
                    j = neighbor_row(r, graph.nbr[e], graph.relative)
                    if key[j] >= 0:
                        acc += quantized_pair_weight(graph.xt, r, j, graph.extent, graph.tiling,
                                                     weight.d_max, weight.d_min, weight.alpha,
                                                     weight.scale)
                key[r] = (acc << state.bits) | (key[r] & mask)
            best = max(best, key[r])
        if best < 0:  # every sample removed
            floor[k] = 0
            continue
        floor[k] = min(floor[k] >> 1, best) if floor[k] >> 1 > mask else 0
        for r in range(k * set_size, (k + 1) * set_size):
            if key[r] >= floor[k]:
                active[n_active] = r
                n_active += 1
    return n_active


@njit(cache=True)
def rounds_on_keys(key, graph, weight, set_size, count, bits, chunks, floor):
    """The rounds on initial keys ``key`` (:func:`sampler.keys.initial_keys`) of the
    :data:`~sampler.round_args.Graph` ``graph``, overwritten with the keys at removal (-1:
    not removed). ``weight``: the default weight's parameters, for a compact graph's
    contributions; ``floor`` per set (0: none; above 0 on compact graphs only, see
    :func:`sampler.floor.compact_rounds`). Rounds with many active samples run in ``chunks``
    parallel chunks (0: always serial)."""
    n = key.shape[0]
    k_sets = n // set_size
    state = State(key, np.full(n, -1, np.int32), floor, np.zeros(k_sets, np.bool_), set_size,
                  bits)
    active = np.empty(n, np.int32)  # active[:n_active]: unfrozen live samples of sets not done
    n_active, key_max = _first_active(state, active)
    # Keys only fall, so no removed key exceeds key_max and every one has a bin. Removed and
    # live rows are disjoint, so n_pending + n_active <= n, and a round's local maxima, at
    # most n_active, fit at the end of ``pending``: no array of their own.
    shift, n_bins = _key_bins(key_max, k_sets, n)
    tally = _Tally(np.empty(n, np.int32), np.zeros(k_sets, np.int64),
                   np.zeros((k_sets, n_bins), np.int64), np.empty(k_sets, np.int64), shift, count)
    n_pending = 0
    top = np.empty(n, np.bool_)
    parts = push_parts(graph) if chunks > 0 else 0
    sizes = np.empty((2, max(1, chunks)), np.int64)
    while True:
        if n_active == 0:  # every live key is frozen: count the last removals, then thaw
            tally.live_max[:] = -1
            n_pending, _ = _count(tally, n_pending, state, chunks, sizes[0])
            n_active = _thaw(graph, weight, state, active)
            if n_active == 0:
                break
        fresh = tally.pending[n - n_active:]
        n_fresh, n_active = local_maxima(active, n_active, fresh, graph, state, top, chunks,
                                         sizes)
        n_pending, finished = _count_round(fresh, n_fresh, n_pending, state, tally, chunks,
                                           sizes[0])
        push(fresh, n_fresh, parts, graph, weight, state)
        n_pending = _retire(fresh, n_fresh, n_pending, state, tally)
        if finished:
            n_active = _without_done(active, n_active, state)
    for p in range(n):
        key[p] = ~key[p] if key[p] < 0 else -1
    return key


# Python calls rounds, compiled functions its callee row_rounds: numba 0.68 fails to box the
# arrays of a cached function that was loaded as the callee of another one first.
@njit(cache=True)
def rounds(indptr: np.ndarray, nbr: np.ndarray, q: np.ndarray, q_transposed: np.ndarray,
           rank: np.ndarray, set_size: int, count: int, bits: int, chunks: int) -> np.ndarray:
    """:func:`row_rounds`, for Python."""
    return row_rounds(indptr, nbr, q, q_transposed, rank, set_size, count, bits, chunks)


@njit(cache=True)
def row_rounds(indptr, nbr, q, q_transposed, rank, set_size, count, bits, chunks):
    """Rounds of local-maximum removal until each set has ``count`` keys above its live max.

    Row r of the graph is sample ``rank[r]`` (flat index k * s + m: its set k and index m;
    the rows of set k are k * s ... k * s + s - 1);
    ``q[e]`` for the edge r -> nbr[e] is what nbr[e] contributes to r, ``q_transposed[e]`` what
    r contributes to nbr[e]. Keys are ``w << bits | (s - 1 - m)`` (:mod:`sampler.keys`).
    Rounds with many active samples run in ``chunks`` parallel chunks (0: always serial).
    Returns, per row, the key at removal, -1 if not removed.
    """
    n = indptr.shape[0] - 1
    key = np.zeros(n, np.int64)
    for p in range(n):
        for e in range(indptr[p], indptr[p + 1]):
            key[p] += q[e]
    # Row numbers carry their contributions: the weight's parameters are not read.
    return rounds_on_keys(pack_keys(key, rank, set_size, bits),
                          row_graph(indptr, nbr, q_transposed), Weight(1.0, 0.0, 1.0, 1.0),
                          set_size, count, bits, chunks, np.zeros(n // set_size, np.int64))


__all__ = ["rounds", "rounds_on_keys", "row_rounds"]
