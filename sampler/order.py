"""The removal order: each set's removal keys (from the rounds) sorted, read as positions.

Sequential removal keys strictly decrease, so the ``count`` largest removal keys of a set, in
decreasing order, are the sequential run's first ``count`` removals (:mod:`sampler.elimination`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .graph import stable_offsets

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
    passes as the largest key has digits, no comparisons); in ``chunks`` on the threads from
    :data:`_PARALLEL_SORT_MIN` keys on. ``keys`` is the first buffer of the passes
    (overwritten; no copy, which would be the largest array of a large set's order)."""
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


__all__ = ["removal_order"]
