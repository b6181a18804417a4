"""The paper's Figure 2 on one set's graph, one removal at a time: for small sets it costs less
than the rounds, on the same keys and with the same removals.
"""

from __future__ import annotations

import numpy as np
from numba import njit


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
    ``order[:count]`` gets the removed rows in order: the removals of
    :func:`sampler.rounds_numba.rounds`.

    The largest key is found in two levels: blocks of about sqrt(s) rows keep their largest
    key, so a removal scans the blocks' maxima and one block, and a fallen key rescans its
    block only when it was the block's largest: scans that predict well, where a heap's
    sifts mispredict about every other branch."""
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


__all__ = ["sequential"]
