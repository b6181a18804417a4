"""The sweep's neighbour graph (numba), where no axis has 3 grid cells (few samples, so that
d_max is a large part of the box): each set sorted by x_0, and only pairs whose x_0 differ by
at most d_max (circularly when tiling) tested, each once, then mirrored into both rows.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

from .primitives import (CELL_SLACK, Distances, add_axis_squares, chunk_regions, edge_values,
                         even_bounds, mirror_pairs, prefix_summed, settle, sink_with)

__all__ = ["Sweep", "python_sweep_graph", "sweep_graph", "sweep_half"]

#: Each set's samples sorted by ``key0`` (x_0 relative to the box's ``lo``), ``xt`` (D, n)
#: their coordinates transposed; pairs are looked for up to ``reach`` along x_0.
Sweep = namedtuple("Sweep", ["key0", "xt", "reach"])


@njit(cache=True)
def _sorted(x, lo, d_max, set_size):
    """``(perm, sweep)``: every set stably sorted by x_0 - lo_0 (in [0, L_0] when tiling);
    distances come from the original coordinates, the shifted ones only bound the window."""
    n = x.shape[0]
    key = x[:, 0] - lo[0]
    perm = np.empty(n, np.int64)
    for k in range(n // set_size):
        first = k * set_size
        perm[first:first + set_size] = first + np.argsort(key[first:first + set_size],
                                                          kind="mergesort")
    xt = np.ascontiguousarray(x[perm].T)
    return perm, Sweep(key[perm], xt, d_max * CELL_SLACK)


@njit(cache=True)
def _window_squared_distances(xt, p, q0, q1, extent, tiling, buf):
    """buf[:q1-q0] = squared distances from p to q0..q1-1, axis by axis over the transposed
    coordinates xt (D, n): the loop over q vectorizes; the floats of every distance."""
    for ax in range(xt.shape[0]):
        add_axis_squares(buf, xt[ax], xt[ax, p], q0, q1 - q0, extent[ax], tiling, ax == 0)


@njit(cache=True)
def _sweep_range(p0, p1, sweep, space, sink, pos, limit):
    """Pairs (p, q), q after p along x_0 (circularly when tiling), for p in p0..p1-1.
    counts[p] gets p's number of pairs; the pairs go to the :data:`~.primitives.Distances`
    sink from ``pos`` on while below ``limit``. Returns ``pos`` plus the number of pairs
    (stored or not)."""
    set_size = space.set_size
    span0 = space.extent[0]
    # With 2 d_max >= L_0 the circular x_0 window covers the whole set: then visit each pair
    # once, from its first sample in sorted order.
    whole = space.tiling and 2.0 * sweep.reach >= span0
    buf = np.empty(set_size, np.float64)
    for p in range(p0, p1):
        first = (p // set_size) * set_size
        last = first + set_size
        keys = sweep.key0[first:last]
        if whole:
            end, wrap_end = last, first
        else:
            end = first + np.searchsorted(keys, sweep.key0[p] + sweep.reach, side="right")
            wrap_end = first
            if space.tiling:  # the window continues past L_0 at the start of the set
                wrap_end = first + np.searchsorted(keys, sweep.key0[p] + sweep.reach - span0,
                                                   side="right")
        start = pos
        for q0, q1 in ((p + 1, end), (first, min(wrap_end, p))):
            if q1 <= q0:
                continue
            _window_squared_distances(sweep.xt, p, q0, q1, space.extent, space.tiling, buf)
            for k in range(q1 - q0):
                if buf[k] <= space.d2_max:
                    if pos < limit:
                        sink.nbr[pos] = q0 + k
                        sink.dist[pos] = math.sqrt(buf[k])
                    pos += 1
        sink.counts[p] = pos - start
    return pos


@njit(cache=True, parallel=True)
def _sweep_chunks(sweep, space, sink, chunks):
    """:func:`_sweep_range` of every chunk of samples in parallel, each storing from its start
    below its limit and counting its pairs into ``used``."""
    used = chunks.used  # a local: numba drops stores into a tuple's array inside prange
    for k in prange(used.shape[0]):
        at = chunks.start[k]
        used[k] = _sweep_range(chunks.first[k], chunks.end[k], sweep, space, sink, at,
                               chunks.limit[k]) - at


@njit(cache=True)
def _run(sweep, space, sink, chunks):
    """:func:`_sweep_chunks`, serially for a single chunk (also inside another parallel
    loop)."""
    if chunks.used.shape[0] > 1:
        _sweep_chunks(sweep, space, sink, chunks)
    elif chunks.used.shape[0] == 1:
        at = chunks.start[0]
        chunks.used[0] = _sweep_range(chunks.first[0], chunks.end[0], sweep, space, sink, at,
                                      chunks.limit[0]) - at


@njit(cache=True)
def sweep_half(sweep, space, sink, chunks):
    """The pairs of the sweep, each once, into a :data:`~.primitives.Distances` sink in
    ``chunks`` chunks (parallel where more than one), sized from the pair counts of a sample
    of rows; returns the sink, its ``counts`` prefix-summed in place (the half rows' ends)."""
    n = sweep.xt.shape[1]
    chunks = max(1, min(n, chunks))
    if chunks == 1:  # serially: count, then store exactly (small sets: no probe, no settling)
        total = _sweep_range(0, n, sweep, space, sink_with(sink, 0), 0, 0)
        sink = sink_with(sink, total)
        _sweep_range(0, n, sweep, space, sink, 0, total)
        return prefix_summed(sink)
    probe = np.unique(np.linspace(0, n - 1, min(n, 1024)).astype(np.int64))
    empty = sink_with(sink, 0)
    total = 0
    for p in probe:
        total += _sweep_range(p, p + 1, sweep, space, empty, 0, 0)
    plan = chunk_regions(even_bounds(n, chunks),
                         np.full(chunks, total / probe.shape[0] * n / chunks))
    sink = sink_with(sink, plan.limit[chunks - 1])
    _run(sweep, space, sink, plan)
    sink, again = settle(sink, plan)
    _run(sweep, space, sink, again)
    return prefix_summed(sink)



@njit(cache=True)
def sweep_graph(x, lo, space, d_max, weight, chunks):
    """The sweep's CSR graph of the (n, D) samples ``x`` with the box's ``lo`` (``d_max``
    the radius of ``space``'s threshold):
    ``(perm, indptr, nbr, values)``, values the distances without a weight (None), else the
    quantized default weights."""
    n = x.shape[0]
    perm, sweep = _sorted(x, lo, d_max, space.set_size)
    half_ptr = np.zeros(n + 1, np.int64)
    sink = sweep_half(sweep, space, Distances(half_ptr[1:], np.empty(0, np.int64),
                                              np.empty(0, np.float64)), chunks)
    indptr, nbr, values = mirror_pairs(half_ptr, sink.nbr,
                                       edge_values(weight, half_ptr, sink.dist, space.set_size))
    return perm, indptr, nbr, values


# Python calls it, compiled functions its callee: numba 0.68 fails to box the arrays of a
# cached function that was loaded as the callee of another one first.
@njit(cache=True)
def python_sweep_graph(x, lo, space, d_max, weight, chunks):
    """:func:`sweep_graph`."""
    return sweep_graph(x, lo, space, d_max, weight, chunks)
