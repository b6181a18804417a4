"""The elimination rounds in numba (see :mod:`sampler.elimination` for why they are exact).

:func:`rounds` removes, round after round, every live sample whose key beats the keys of all
its live neighbours; :func:`sequential` removes one sample at a time, as the paper does, on
the same keys (for small sets it costs less); :func:`set_schedule` runs every stage of one
set (graph, removals and order) in one compiled call, in cache, and :func:`eliminate_sets`
many such sets, one set per thread.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .graph import (move_left, neighbor_row, quantized_pair_weight, set_graph, set_rows,
                    stable_offsets)

# Rounds with fewer active samples test them serially: a parallel launch costs more than
# they do, much more on a busy machine.
_PARALLEL_MIN = 32768
# Pushes from fewer removed samples run serially. A round seldom removes 32768 (about a
# twelfth of the active samples are local maxima in 2D), so with the test's limit nearly every
# push was serial; from 4096 on (about 45K edges) 2 threads gain: 2D tiled 100K from 300K
# 0.219 -> 0.170 s on 2 quiet cores, 1024 no better.
_PARALLEL_PUSH_MIN = 4096
# One compiled set's stages of at most this many samples run sequentially
# (:func:`sequential`); larger ones run rounds, whose cost does not grow with sqrt(s) per
# removal.
_SEQUENTIAL_MAX = 16384


def key_bits(set_size: int) -> int:
    """Bits of the index part of a key: keys are ``w << bits | (s - 1 - m)``, m the index in
    the set, so one int64 comparison orders by weight, then lower index."""
    return max(1, int(set_size - 1).bit_length())


def keys_fit(max_degree: int, set_size: int) -> bool:
    """Quantized pair weights are <= 2**30, so keys stay below 2**63 iff this holds."""
    return max_degree < 2 ** (62 - 30 - key_bits(set_size))


@njit(cache=True)
def _local_maxima_range(a0, a1, active, indptr, nbr, relative, key, blocker, top, floor,
                        set_size):
    """top[a] for a in a0..a1-1: does active sample a beat all its live neighbours?

    Removed samples have negative keys and so never beat a live one. ``blocker[p]``
    remembers the neighbour that last beat p: it usually still does, which makes the test
    O(1). ``relative``: 0, or the set size when ``nbr`` holds offsets (:func:`neighbor_row`).
    A key below its set's ``floor`` is frozen (:func:`compact_rounds`): never a maximum.
    """
    for a in range(a0, a1):
        p = active[a]
        kp = key[p]
        if kp < floor[p // set_size]:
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
def _split_range(a0, a1, active, fresh, top, key, floor, set_size):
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
        elif key[p] >= floor[p // set_size]:
            active[a0 + kept] = p
            kept += 1
    return n_fresh, kept


@njit(cache=True)
def _close_gaps(values, chunks, n, sizes):
    """Move the runs values[a0_k:a0_k + sizes[k]] (a0_k = k n // chunks) together, in order;
    returns their total."""
    at = 0
    for k in range(chunks):
        move_left(values, k * n // chunks, at, sizes[k])
        at += sizes[k]
    return at


@njit(cache=True, parallel=True)
def _local_maxima_parallel(active, n, fresh, indptr, nbr, relative, key, blocker, top, floor,
                           set_size, chunks, sizes):
    """:func:`_local_maxima_range` and :func:`_split_range` of active[:n] in ``chunks``
    parallel chunks, then the chunks' runs put together (:func:`_close_gaps`): the same
    fresh and active lists as serially. ``sizes``: (2, chunks) scratch. Returns
    ``(n_fresh, n_active)``."""
    for k in prange(chunks):
        a0, a1 = k * n // chunks, (k + 1) * n // chunks
        _local_maxima_range(a0, a1, active, indptr, nbr, relative, key, blocker, top, floor,
                            set_size)
        sizes[0, k], sizes[1, k] = _split_range(a0, a1, active, fresh, top, key, floor, set_size)
    return (_close_gaps(fresh, chunks, n, sizes[0]), _close_gaps(active, chunks, n, sizes[1]))


@njit(cache=True)
def _push(fresh, c0, c1, indptr, nbr, q_transposed, relative, xt, extent, tiling, d_max, d_min,
          alpha, scale, set_size, bits, key, done, floor):
    """Subtract the contributions of the local maxima fresh[c0:c1] (of sets not done) from
    their live neighbours whose keys are not frozen (at least the set's ``floor``;
    :func:`compact_rounds` says where the contributions come from)."""
    for c in range(c0, c1):
        p = fresh[c]
        if done[p // set_size]:
            continue
        least = floor[p // set_size]
        for e in range(indptr[p], indptr[p + 1]):
            if relative == 0:
                i = nbr[e]
                if key[i] >= least:
                    key[i] -= np.int64(q_transposed[e]) << bits
            else:
                i = neighbor_row(p, nbr[e], relative)
                if key[i] >= least:
                    key[i] -= quantized_pair_weight(xt, i, p, extent, tiling, d_max, d_min,
                                                    alpha, scale) << bits


@njit(cache=True)
def _push_parts(indptr, nbr, relative):
    """Row blocks per set for :func:`_push_parallel`: an even number, each at least
    2 R + 1 rows for offsets |o| <= R, so blocks of the same parity never share a neighbour
    (in a tiled set the last block is next to the first). 0: push serially (row numbers, or
    sets too small for two blocks)."""
    if relative == 0:
        return 0
    reach = 0
    for e in range(nbr.shape[0]):
        reach = max(reach, abs(np.int64(nbr[e])))
    return 2 * (relative // (2 * (2 * reach + 1)))


@njit(cache=True, parallel=True)
def _push_parallel(fresh, parts, indptr, nbr, q_transposed, relative, xt, extent, tiling, d_max,
                   d_min, alpha, scale, set_size, bits, key, done, floor):
    """:func:`_push` in parallel: ``fresh`` ascending, split at the ``parts`` row blocks of
    each set (:func:`_push_parts`); the even blocks, then the odd ones, each block by one
    thread, so no two threads write the same key."""
    blocks = (key.shape[0] // set_size) * parts
    edges = np.empty(blocks + 1, np.int64)  # fresh[edges[b]:edges[b + 1]] lie in block b
    for b in range(blocks + 1):
        k, j = divmod(b, parts)
        edges[b] = np.searchsorted(fresh, k * set_size + j * set_size // parts)
    for parity in range(2):
        for h in prange(blocks // 2):
            b = 2 * h + parity
            _push(fresh, edges[b], edges[b + 1], indptr, nbr, q_transposed, relative, xt, extent,
                  tiling, d_max, d_min, alpha, scale, set_size, bits, key, done, floor)


@njit(cache=True)
def _initial_keys(wsum, rank, set_size, bits):
    for r in range(wsum.shape[0]):
        wsum[r] = (wsum[r] << bits) | (set_size - 1 - rank[r] % set_size)
    return wsum


# Python calls these two, compiled functions their callees: numba 0.68 fails to box the
# arrays of a cached function that was loaded as the callee of another one first.
@njit(cache=True)
def initial_keys(wsum, rank, set_size, bits):
    """Keys ``w << bits | (s - 1 - m)`` in place over the row sums ``wsum`` (row r is sample
    m = rank[r] % s)."""
    return _initial_keys(wsum, rank, set_size, bits)


@njit(cache=True)
def compact_rounds(key, indptr, nbr, q_transposed, relative, xt, extent, tiling, d_max, d_min,
                   alpha, scale, set_size, count, bits, chunks, floor_share):
    """:func:`rounds` on initial keys ``key`` (:func:`initial_keys`), overwritten with the
    removal keys (-1: not removed). The graph is either ``nbr`` row numbers with the
    contributions ``q_transposed`` (``relative`` 0), or compact
    (:func:`sampler.neighbors.compact_graph`: ``relative`` the set size, ``nbr`` offsets,
    ``q_transposed`` empty): then each removed sample's contributions are recomputed from
    the coordinates ``xt`` with :func:`~sampler.neighbors.quantized_pair_weight`, the same
    integers the graph summed.

    On a compact graph the rounds start with a floor per set, a guess at the key T of the
    set's ``count``-th sequential removal (``floor_share`` times :func:`_estimated_weight`;
    :data:`FLOOR_SHARE` by default, 0: no floor): a live key below it is frozen. Keys only
    fall, so a frozen sample would be removed after every key at or above the floor; if the
    floor is at most T, the ``count`` sequential removals all have keys >= T >= floor and
    none of them is frozen. A frozen key never beats an active one (it is
    below the floor, they are not), so the local-maximum test is unchanged for the rest; a
    frozen sample is neither removed nor pushed to (its key, an upper bound from then on,
    stays below the floor), and every removed key is at or above the floor, so the stop
    test is unchanged too.
    Most of the samples that the rounds would remove below T (a third of them in a set of
    300K -> 100K) stay frozen. A floor above T leaves the set short of ``count`` counted keys
    once no key is active: the frozen keys are then recomputed from their live neighbours
    and the floor lowered (:func:`_thaw`), until the set is done (floor 0: no key frozen).
    """
    k_sets = key.shape[0] // set_size
    floor = np.zeros(k_sets, np.int64)
    if relative > 0 and floor_share > 0:
        most = (np.int64(1) << (62 - bits)) - 1  # no key's weight part is larger
        for k in range(k_sets):
            weight = _estimated_weight(indptr, nbr, relative, xt, extent, tiling, d_max, d_min,
                                       alpha, scale, set_size, count, k)
            floor[k] = np.int64(min(floor_share * weight, most)) << bits
    return _rounds(key, indptr, nbr, q_transposed, relative, xt, extent, tiling, d_max, d_min,
                   alpha, scale, set_size, count, bits, chunks, floor)


#: The share of :func:`_estimated_weight` that :func:`compact_rounds` takes as the floor: below
#: 1, since a floor above T costs a thaw, one below it only fewer frozen samples.
FLOOR_SHARE = 0.75
# The pilot of _estimated_weight: the rows of about this many samples ** ((D - 1) / D), a
# few slabs of cells (rows are in cell order).
_PILOT_SLABS = 8


@njit(cache=True)
def _estimated_weight(indptr, nbr, relative, xt, extent, tiling, d_max, d_min, alpha, scale,
                      set_size, count, k):
    """A guess at the weight of set k's ``count``-th sequential removal (for the floor of
    :func:`compact_rounds`; any value gives the same result): the weight of the last of
    ``count * w / s`` removals by the rounds on the set's first ``w`` rows alone (a few
    slabs of cells, with their edges among themselves). Samples on the slabs' faces miss
    neighbours, which lowers the guess (the safe side). 0 where the set is too small."""
    first = k * set_size
    dim = xt.shape[0]
    w = min(set_size, max(2048, int(_PILOT_SLABS * set_size ** ((dim - 1) / dim))))
    target = count * w // set_size
    if target < 1 or w == set_size:
        return 0
    sub_ptr = np.zeros(w + 1, np.int64)
    for r in range(w):
        for e in range(indptr[first + r], indptr[first + r + 1]):
            j = neighbor_row(first + r, nbr[e], relative) - first
            sub_ptr[r + 1] += j < w
        sub_ptr[r + 1] += sub_ptr[r]
    sub_nbr = np.empty(sub_ptr[w], np.int64)
    sub_q = np.empty(sub_ptr[w], np.int64)
    sub_bits = _bits(w)
    sub_key = np.empty(w, np.int64)
    at = 0
    for r in range(w):
        acc = 0
        for e in range(indptr[first + r], indptr[first + r + 1]):
            j = neighbor_row(first + r, nbr[e], relative) - first
            if j < w:
                sub_nbr[at] = j
                sub_q[at] = quantized_pair_weight(xt, first + r, first + j, extent, tiling,
                                                  d_max, d_min, alpha, scale)
                acc += sub_q[at]
                at += 1
        sub_key[r] = (acc << sub_bits) | (w - 1 - r)
    removal = _rounds(sub_key, sub_ptr, sub_nbr, sub_q, 0, xt, extent, tiling, d_max, d_min,
                      alpha, scale, w, target, sub_bits, 0, np.zeros(1, np.int64))
    removal.sort()
    return removal[w - target] >> sub_bits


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
    with its own counts; the kept runs put together (:func:`_close_gaps`)."""
    tally = np.zeros((chunks, counted.shape[0]), np.int64)
    for t in prange(chunks):
        sizes[t] = _count_pending_range(t * n_pending // chunks, (t + 1) * n_pending // chunks,
                                        pending, key, live_max, tally[t], set_size)
    for t in range(chunks):
        counted += tally[t]
    return _close_gaps(pending, chunks, n_pending, sizes)


@njit(cache=True)
def _count_pending(pending, n_pending, key, live_max, counted, count, done, set_size, chunks,
                   sizes):
    """Count the removed keys in ``pending`` above their set's live maximum (they stay
    counted: live keys only fall) and keep the others (in ``chunks`` parallel chunks where
    there are many; ``sizes``: scratch of ``chunks``); sets reaching ``count`` are done.
    Returns the new number pending and whether a set just got done."""
    if chunks > 0 and n_pending >= _PARALLEL_MIN:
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
def _thaw(key, indptr, nbr, relative, xt, extent, tiling, d_max, d_min, alpha, scale, set_size,
          bits, floor, done, active):
    """Lower the floor of every set not done that has one (no key is active: the floor was
    above the set's T): recompute its frozen keys (below the floor, upper bounds) from
    their live neighbours, halve the floor (at most the largest live key, so that at least
    one is active again) and make the live keys at or above it active. Returns the number
    of active keys (compact graphs only: ``relative`` the set size)."""
    mask = (np.int64(1) << bits) - 1
    n_active = 0
    for k in range(floor.shape[0]):
        if done[k] or floor[k] == 0:
            continue
        best = np.int64(-1)
        for r in range(k * set_size, (k + 1) * set_size):
            if 0 <= key[r] < floor[k]:
                acc = 0
                for e in range(indptr[r], indptr[r + 1]):
                    j = neighbor_row(r, nbr[e], relative)
                    if key[j] >= 0:
                        acc += quantized_pair_weight(xt, r, j, extent, tiling, d_max, d_min,
                                                     alpha, scale)
                key[r] = (acc << bits) | (key[r] & mask)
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
def rounds(indptr, nbr, q, q_transposed, rank, set_size, count, bits, chunks):
    """Rounds of local-maximum removal until each set has ``count`` keys above its live max.

    Row r of the graph is sample ``rank[r]`` (flat index k * s + m: its set k and index m;
    the rows of set k are k * s ... k * s + s - 1);
    ``q[e]`` for the edge r -> nbr[e] is what nbr[e] contributes to r, ``q_transposed[e]`` what
    r contributes to nbr[e]. Keys are ``w << bits | (s - 1 - m)`` (:func:`key_bits`). Rounds
    with many active samples run in ``chunks`` parallel chunks (0: always serial). Returns,
    per row, the key at removal, -1 if not removed.
    """
    n = indptr.shape[0] - 1
    key = np.zeros(n, np.int64)
    for p in range(n):
        for e in range(indptr[p], indptr[p + 1]):
            key[p] += q[e]
    return _rounds(_initial_keys(key, rank, set_size, bits), indptr, nbr, q_transposed, 0,
                   np.empty((0, 0)), np.empty(0), False, 1.0, 0.0, 1.0, 1.0, set_size, count,
                   bits, chunks, np.zeros(n // set_size, np.int64))


@njit(cache=True)
def _rounds(key, indptr, nbr, q_transposed, relative, xt, extent, tiling, d_max, d_min, alpha,
            scale, set_size, count, bits, chunks, floor):
    """:func:`compact_rounds` with the sets' floors (0: none; above 0 on compact graphs only),
    for compiled callers."""
    n = indptr.shape[0] - 1
    k_sets = n // set_size
    # Live keys are >= 0; a removed sample's key k is kept as ~k < 0, which never beats a
    # live key, so no separate array of removal keys.
    blocker = np.full(n, -1, np.int32)
    counted = np.zeros(k_sets, np.int64)  # removed with a key above the set's live maximum
    done = np.zeros(k_sets, np.bool_)
    active = np.empty(n, np.int32)  # active[:n_active]: unfrozen live samples of sets not done
    n_active = 0
    key_max = np.int64(0)
    for p in range(n):
        key_max = max(key_max, key[p])
        if key[p] >= floor[p // set_size]:
            active[n_active] = p
            n_active += 1
    # removed_bins[k, b]: set k's removed keys with key >> shift == b (keys only fall, so
    # none exceeds key_max and every one has a bin).
    shift, n_bins = _key_bins(key_max, k_sets, n)
    removed_bins = np.zeros((k_sets, n_bins), np.int64)
    # pending[:n_pending]: removed, key not above live max. Removed and live rows are
    # disjoint, so n_pending + n_active <= n, and a round's local maxima, at most n_active,
    # fit at the end of the same array: no array of their own.
    pending = np.empty(n, np.int32)
    n_pending = 0
    top = np.empty(n, np.bool_)
    live_max = np.empty(k_sets, np.int64)
    parts = _push_parts(indptr, nbr, relative) if chunks > 0 else 0
    sizes = np.empty((2, max(1, chunks)), np.int64)
    while True:
        if n_active == 0:  # every live key is frozen: count the last removals, then thaw
            live_max[:] = -1
            n_pending, _ = _count_pending(pending, n_pending, key, live_max, counted, count,
                                          done, set_size, chunks, sizes[0])
            n_active = _thaw(key, indptr, nbr, relative, xt, extent, tiling, d_max, d_min, alpha,
                             scale, set_size, bits, floor, done, active)
            if n_active == 0:
                break
        # Split the active samples into local maxima (fresh), the rest (still active) and
        # those frozen (below the floor).
        # Parallel loops cost a launch (much more on a busy machine): only for big rounds.
        fresh = pending[n - n_active:]
        if chunks > 0 and n_active >= _PARALLEL_MIN:
            n_fresh, n_active = _local_maxima_parallel(active, n_active, fresh, indptr, nbr,
                                                       relative, key, blocker, top, floor,
                                                       set_size, chunks, sizes)
        else:
            _local_maxima_range(0, n_active, active, indptr, nbr, relative, key, blocker, top,
                                floor, set_size)
            n_fresh, n_active = _split_range(0, n_active, active, fresh, top, key, floor,
                                             set_size)
        # Each set's largest unfrozen live key is a local maximum, so it is among the fresh
        # ones; where none is, every live key is below the floor and every removed one at or
        # above it (a frozen key is never a maximum), so -1 counts the same keys.
        live_max[:] = -1
        for c in range(n_fresh):
            k = fresh[c] // set_size
            live_max[k] = max(live_max[k], key[fresh[c]])
        finished = False
        if _may_finish(removed_bins, shift, live_max, done, count):
            n_pending, finished = _count_pending(pending, n_pending, key, live_max, counted,
                                                 count, done, set_size, chunks, sizes[0])
        # Push the removed samples' contributions: local maxima are pairwise non-adjacent,
        # and integer sums do not depend on the order.
        if parts > 0 and n_fresh >= _PARALLEL_PUSH_MIN:
            _push_parallel(fresh[:n_fresh], parts, indptr, nbr, q_transposed, relative, xt,
                           extent, tiling, d_max, d_min, alpha, scale, set_size, bits, key, done,
                           floor)
        else:
            _push(fresh, 0, n_fresh, indptr, nbr, q_transposed, relative, xt, extent, tiling,
                  d_max, d_min, alpha, scale, set_size, bits, key, done, floor)
        for c in range(n_fresh):  # pending[n_pending] is at or before fresh[c]: read first
            p = fresh[c]
            k = p // set_size
            if not done[k]:
                removed_bins[k, key[p] >> shift] += 1
                key[p] = ~key[p]
                pending[n_pending] = p
                n_pending += 1
        if finished:  # the samples of sets just done leave the active list
            kept = 0
            for a in range(n_active):
                p = active[a]
                if not done[p // set_size]:
                    active[kept] = p
                    kept += 1
            n_active = kept
    for p in range(n):
        key[p] = ~key[p] if key[p] < 0 else -1
    return key


# Digits of the radix sort of removal keys: 11 bits, 5 passes for keys below 2**55.
_DIGIT_BITS = 11


# Keys sorted on the threads from this many on (each pass two parallel launches).
_PARALLEL_SORT_MIN = 65536


@njit(cache=True)
def _count_digits(source, a0, a1, shift, count):
    """The digits at ``shift`` of source[a0:a1], counted into ``count``."""
    mask = (1 << _DIGIT_BITS) - 1
    for i in range(a0, a1):
        count[(source[i] >> shift) & mask] += 1


@njit(cache=True)
def _scatter_digits(source, a0, a1, target, shift, fill):
    """target[fill[d]] = v for v = source[i], i in a0..a1-1, of digit d, ``fill`` advancing."""
    mask = (1 << _DIGIT_BITS) - 1
    for i in range(a0, a1):
        v = source[i]
        d = (v >> shift) & mask
        target[fill[d]] = v
        fill[d] += 1


@njit(cache=True)
def _digit_pass(source, target, shift, count):
    """One stable counting-sort pass of ``source`` into ``target`` by the digit at ``shift``
    (``count``: one row of 2**_DIGIT_BITS)."""
    count[:] = 0
    _count_digits(source, 0, source.shape[0], shift, count[0])
    stable_offsets(count)
    _scatter_digits(source, 0, source.shape[0], target, shift, count[0])


@njit(cache=True, parallel=True)
def _digit_pass_parallel(source, target, shift, count):
    """:func:`_digit_pass` with one contiguous chunk of ``source`` per row of ``count``, each
    counted and scattered by one thread at the places :func:`stable_offsets` gives (chunks
    in order: the same stable result)."""
    n = source.shape[0]
    chunks = count.shape[0]
    count[:] = 0
    for t in prange(chunks):
        _count_digits(source, t * n // chunks, (t + 1) * n // chunks, shift, count[t])
    stable_offsets(count)
    for t in prange(chunks):
        _scatter_digits(source, t * n // chunks, (t + 1) * n // chunks, target, shift, count[t])


@njit(cache=True)
def _sorted_keys(keys, chunks):
    """The non-negative int64 ``keys`` in increasing order, by an LSD radix sort (as many
    passes as the largest key has digits): about half the time of numba's quicksort on the
    removal keys of a large set; in ``chunks`` on the threads from :data:`_PARALLEL_SORT_MIN`
    keys on. ``keys`` is the first buffer of the passes (overwritten; no copy, which would
    be the largest array of a large set's order)."""
    most = np.int64(0)
    for v in keys:
        most = max(most, v)
    source = keys
    target = np.empty_like(source)
    parallel = source.shape[0] >= _PARALLEL_SORT_MIN
    count = np.empty((max(1, chunks) if parallel else 1, 1 << _DIGIT_BITS), np.int64)
    shift = 0
    while (most >> shift) > 0:
        if parallel:
            _digit_pass_parallel(source, target, shift, count)
        else:
            _digit_pass(source, target, shift, count)
        source, target = target, source
        shift += _DIGIT_BITS
    return source


@njit(cache=True)
def removal_order(key, set_size, count, bits, chunks):
    """Per set (rows k * s ... k * s + s - 1), the ``count`` largest removal keys (>= 0) in
    decreasing order as local positions, read from the keys' index part
    (m = s - 1 - (key & (2**bits - 1))), and the other positions ascending: (K, count) and
    (K, s - count). Large sets sort in ``chunks`` on the threads (:func:`_sorted_keys`)."""
    k_sets = key.shape[0] // set_size
    mask = (np.int64(1) << bits) - 1
    eliminated = np.empty((k_sets, count), np.int64)
    survivors = np.empty((k_sets, set_size - count), np.int64)
    keep = np.empty(set_size, np.bool_)
    for k in range(k_sets):
        rows = key[k * set_size:(k + 1) * set_size]
        removed = np.empty(set_size, np.int64)
        n_removed = 0
        for r in range(set_size):
            if rows[r] >= 0:
                removed[n_removed] = rows[r]
                n_removed += 1
        removed = _sorted_keys(removed[:n_removed], chunks)
        keep[:] = True
        for c in range(count):
            m = set_size - 1 - (removed[n_removed - 1 - c] & mask)
            eliminated[k, c] = m
            keep[m] = False
        j = 0
        for m in range(set_size):
            if keep[m]:
                survivors[k, j] = m
                j += 1
    return eliminated, survivors


@njit(cache=True)
def _bits(set_size):
    """:func:`key_bits` in numba."""
    bits = 1
    while (1 << bits) < set_size:
        bits += 1
    return bits


@njit(cache=True)
def _block_max(key, b, shift):
    """The largest key of block b (rows ``b << shift`` on; removed rows hold -1)."""
    best = np.int64(-1)
    for r in range(b << shift, min((b + 1) << shift, key.shape[0])):
        best = max(best, key[r])
    return best


@njit(cache=True)
def _first(values, lo, hi, value):
    """The first position in lo..hi-1 holding ``value``."""
    for r in range(lo, hi):
        if values[r] == value:
            return r
    return hi


@njit(cache=True)
def sequential(first, last, nbr, q, key, count, bits, order):
    """The paper's Figure 2 on one set's graph (row r's edges at ``first[r]..last[r]-1``):
    ``count`` times, remove the live row of largest key and subtract its contributions
    ``q[e] << bits`` from its live neighbours' keys (symmetric weights: row r's edge e to
    nbr[e] is also what r contributes to it).
    ``key`` (the rows' initial keys, unique and >= 0) is consumed: -1 once removed;
    ``order[:count]`` gets the removed rows in order: the removals of :func:`rounds`.

    The largest key is found in two levels: blocks of about sqrt(s) rows keep their largest
    key, so a removal scans the blocks' maxima and one block, and a fallen key rescans its
    block only when it was the block's largest. Measured on sets of 320 and 5120, this
    takes about half the time of a binary heap (whose sifts mispredict about every other
    branch), of a heap that sinks only the rows reaching the top, and of a tournament tree."""
    s = key.shape[0]
    shift = 0
    while (4 << (2 * shift)) <= s:  # 2**shift <= sqrt(s)
        shift += 1
    blocks = ((s - 1) >> shift) + 1
    top = np.empty(blocks, np.int64)
    for b in range(blocks):
        top[b] = _block_max(key, b, shift)
    for c in range(count):
        best = np.int64(-1)
        for b in range(blocks):
            best = max(best, top[b])
        b = _first(top, 0, blocks, best)
        p = _first(key, b << shift, min((b + 1) << shift, s), best)
        order[c] = p
        key[p] = -1
        top[b] = _block_max(key, b, shift)
        for e in range(first[p], last[p]):
            i = nbr[e]
            k = key[i]
            if k >= 0:
                key[i] = k - (np.int64(q[e]) << bits)
                if top[i >> shift] == k:
                    top[i >> shift] = _block_max(key, i >> shift, shift)


@njit(cache=True)
def _fits(first, last, bits):
    """:func:`keys_fit` of one set's rows."""
    degree = 0
    for r in range(first.shape[0]):
        degree = max(degree, last[r] - first[r])
    return degree < 2 ** (62 - 30 - bits)


@njit(cache=True)
def _sequential_stage(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo, count):
    """The ``count`` removals of one stage of one set by :func:`sequential`, as sample
    numbers in order of removal, and whether the keys fit (else the order is empty)."""
    s = x.shape[0]
    perm, first, last, nbr, q = set_rows(x, extent, tiling, d_max, d2_max, d_min, alpha, scale,
                                         lo)
    bits = _bits(s)
    if not _fits(first, last, bits):
        return np.empty(0, np.int64), False
    key = np.empty(s, np.int64)
    for r in range(s):
        acc = 0
        for e in range(first[r], last[r]):
            acc += q[e]
        key[r] = (acc << bits) | (s - 1 - perm[r])
    order = np.empty(count, np.int64)
    sequential(first, last, nbr, q, key, count, bits, order)
    return perm[order], True


@njit(cache=True)
def _rounds_stage(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo, count):
    """:func:`_sequential_stage` by :func:`rounds` (serially), for large sets."""
    s = x.shape[0]
    perm, indptr, nbr, q = set_graph(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo)
    bits = _bits(s)
    if not _fits(indptr[:-1], indptr[1:], bits):
        return np.empty(0, np.int64), False
    key = np.empty(s, np.int64)
    key[perm] = rounds(indptr, nbr, q, q, perm, s, count, bits, 0)
    return np.argsort(-key)[:count], True  # unique keys: the sequential order


@njit(cache=True)
def set_schedule(x, targets, d_maxs, d2_maxs, d_min, alpha, scale, tiling, lo, extent, out):
    """All stages of one (M, D) set serially, in cache (default weights, quantized with
    ``scale``): stage t keeps ``targets[t]`` of the previous stage's survivors with
    ``d_maxs[t]`` (``d2_maxs[t]`` its :func:`~sampler.neighbors.squared_threshold`). Writes
    ``out`` (targets[0],) as :func:`sampler.elimination.eliminate` orders it: the last
    survivors ascending, then each later stage's eliminated samples in reverse order of
    elimination, the last stage first (stage t's occupy ``out[targets[t]:targets[t-1]]``).
    Stages of at most ``_SEQUENTIAL_MAX`` samples run :func:`sequential`, larger ones
    :func:`rounds` (serially), with the same result.
    Untiled, each stage's grid spans its samples' box. Returns False, ``out`` undefined,
    where a stage's keys would not fit int64 (:func:`keys_fit`)."""
    members = np.arange(x.shape[0])
    for t in range(targets.shape[0]):
        s = members.shape[0]
        coords = x[members]
        box_lo, box = lo, extent
        if not tiling:
            box_lo = np.empty(x.shape[1])
            box = np.empty(x.shape[1])
            for ax in range(x.shape[1]):
                box_lo[ax] = coords[:, ax].min()
                box[ax] = coords[:, ax].max() - box_lo[ax]
        count = s - targets[t]
        if s <= _SEQUENTIAL_MAX:
            order, fit = _sequential_stage(coords, box, tiling, d_maxs[t], d2_maxs[t], d_min,
                                           alpha, scale, box_lo, count)
        else:
            order, fit = _rounds_stage(coords, box, tiling, d_maxs[t], d2_maxs[t], d_min, alpha,
                                       scale, box_lo, count)
        if not fit:
            return False
        kept = np.ones(s, np.bool_)
        kept[order] = False
        if t > 0:
            for c in range(count):
                out[targets[t] + c] = members[order[count - 1 - c]]
        members = members[np.flatnonzero(kept)]
    out[:members.shape[0]] = members
    return True


@njit(cache=True, parallel=True)
def eliminate_sets(x, targets, d_maxs, d2_maxs, d_min, alpha, scale, tiling, lo, extent):
    """:func:`set_schedule` for each of the K sets of x (K, M, D), one set per thread.
    Returns (K, targets[0]) and whether every set's keys fit."""
    k_sets = x.shape[0]
    out = np.empty((k_sets, targets[0]), np.int64)
    fit = np.empty(k_sets, np.bool_)
    for k in prange(k_sets):
        fit[k] = set_schedule(x[k], targets, d_maxs, d2_maxs, d_min, alpha, scale, tiling, lo,
                              extent, out[k])
    return out, np.all(fit)
