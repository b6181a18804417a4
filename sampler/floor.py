"""The rounds on a compact graph, with a floor per set below which keys are frozen.

:func:`compact_rounds` guesses each set's floor (:func:`_estimated_weight`, from a pilot run
of the rounds on a few slabs of the set) and runs :func:`sampler.rounds_numba.rounds_on_keys`
with it; the floor changes the work, never the result.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .keys import key_bits
from .graph import neighbor_row, quantized_pair_weight
from .round_args import row_graph
from .rounds_numba import rounds_on_keys

#: The share of :func:`_estimated_weight` that :func:`compact_rounds` takes as the floor: below
#: 1, since a floor above T costs a thaw, one below it only fewer frozen samples.
FLOOR_SHARE = 0.75
# The pilot of _estimated_weight: the rows of about this many samples ** ((D - 1) / D), a
# few slabs of cells (rows are in cell order).
_PILOT_SLABS = 8


@njit(cache=True)
def compact_rounds(key, graph, weight, count, bits, chunks, floor_share):
    """The rounds on initial keys ``key`` (:func:`sampler.keys.initial_keys`) of a compact
    :data:`~sampler.round_args.Graph` (:func:`~sampler.round_args.offset_graph`), overwritten
    with the removal keys (-1: not removed); each removed sample's contributions are
    recomputed with :func:`~sampler.graph.quantized_pair_weight` (``weight``), the same
    integers the graph summed.

    The rounds start with a floor per set, a guess at the key T of the set's ``count``-th
    sequential removal (``floor_share`` times :func:`_estimated_weight`; :data:`FLOOR_SHARE`
    by default, 0: no floor): a live key below it is frozen. Keys only fall, so a frozen
    sample would be removed after every key at or above the floor; if the floor is at most
    T, the ``count`` sequential removals all have keys >= T >= floor and none of them is
    frozen. A frozen key never beats an active one (it is below the floor, they are not), so
    the local-maximum test is unchanged for the rest; a frozen sample is neither removed nor
    pushed to (its key, an upper bound from then on, stays below the floor), and every
    removed key is at or above the floor, so the stop test is unchanged too.
    Most of the samples that the rounds would remove below T stay frozen. A floor above T
    leaves the set short of ``count`` counted keys once no key is active: the frozen keys
    are then recomputed from their live neighbours and the floor lowered (thawed), until the
    set is done (floor 0: no key frozen).
    """
    set_size = graph.relative
    k_sets = key.shape[0] // set_size
    floor = np.zeros(k_sets, np.int64)
    if floor_share > 0:
        most = (np.int64(1) << (62 - bits)) - 1  # no key's weight part is larger
        for k in range(k_sets):
            estimate = _estimated_weight(graph, weight, count, k)
            floor[k] = np.int64(min(floor_share * estimate, most)) << bits
    return rounds_on_keys(key, graph, weight, set_size, count, bits, chunks, floor)


@njit(cache=True)
def _estimated_weight(graph, weight, count, k):
    """A guess at the weight of set k's ``count``-th sequential removal (for the floor of
    :func:`compact_rounds`; any value gives the same result): the weight of the last of
    ``count * w / s`` removals by the rounds on the set's first ``w`` rows alone (a few
    slabs of cells, with their edges among themselves). Samples on the slabs' faces miss
    neighbours, which lowers the guess (the safe side). 0 where the set is too small."""
    set_size = graph.relative
    first = k * set_size
    dim = graph.xt.shape[0]
    w = min(set_size, max(2048, int(_PILOT_SLABS * set_size ** ((dim - 1) / dim))))
    target = count * w // set_size
    if target < 1 or w == set_size:
        return 0
    sub_ptr, sub_nbr, sub_q, sub_key = _pilot_graph(graph, weight, first, w)
    sub_bits = key_bits(w)
    removal = rounds_on_keys(sub_key, row_graph(sub_ptr, sub_nbr, sub_q), weight, w, target,
                             sub_bits, 0, np.zeros(1, np.int64))
    removal.sort()
    return removal[w - target] >> sub_bits


@njit(cache=True)
def _pilot_graph(graph, weight, first, w):
    """The graph of rows first..first+w-1 of a compact graph among themselves, as row numbers
    from 0 with their quantized weights (symmetric), and its initial keys."""
    indptr, nbr, relative = graph.indptr, graph.nbr, graph.relative
    sub_ptr = np.zeros(w + 1, np.int64)
    for r in range(w):
        for e in range(indptr[first + r], indptr[first + r + 1]):
            j = neighbor_row(first + r, nbr[e], relative) - first
            sub_ptr[r + 1] += j < w
        sub_ptr[r + 1] += sub_ptr[r]
    sub_nbr = np.empty(sub_ptr[w], np.int64)
    sub_q = np.empty(sub_ptr[w], np.int64)
    sub_bits = key_bits(w)
    sub_key = np.empty(w, np.int64)
    at = 0
    for r in range(w):
        acc = 0
        for e in range(indptr[first + r], indptr[first + r + 1]):
            j = neighbor_row(first + r, nbr[e], relative) - first
            if j < w:
                sub_nbr[at] = j
                sub_q[at] = quantized_pair_weight(graph.xt, first + r, first + j, graph.extent,
                                                  graph.tiling, weight.d_max, weight.d_min,
                                                  weight.alpha, weight.scale)
                acc += sub_q[at]
                at += 1
        sub_key[r] = (acc << sub_bits) | (w - 1 - r)
    return sub_ptr, sub_nbr, sub_q, sub_key


__all__ = ["FLOOR_SHARE", "compact_rounds"]
