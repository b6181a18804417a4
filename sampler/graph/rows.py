"""The graph of one set for its elimination, serially, with quantized default weights
(numba): :func:`set_rows` and :func:`set_graph`, what one thread of a many-set elimination
builds.

Where the grid applies (1D-3D, :func:`~.grid.grid_layout` finds axes) each unordered pair is
tested once by a forward stencil over the cells and written into both its rows; elsewhere
these defer to the sweep (:mod:`.sweep`) and the k-d tree (:mod:`.tree`). A layer above the
builders: it sorts with the grid's counting sort and falls back on the other two.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .grid import GRID_MAX_DIM, cell_runs_last_axis, grid_layout, grid_sort, layout
from .primitives import Space, Weight, add_pair, mirror_pairs, pair_weight
from .sweep import sweep_graph
from .tree import tree_graph

__all__ = ["set_graph", "set_rows"]

#: One set sorted by cell for the forward traversals: ``x3`` (3, s) the coordinates
#: transposed, axes beyond D zero; ``period`` (3,) the tiling period per axis, inf where not
#: tiling and beyond D, so that ``min(t, L - t)`` is ``t`` there and the squared distance
#: ``t_0**2 + t_1**2 + t_2**2`` has exactly the floats of every other graph (adding 0 changes
#: nothing); ``start`` each cell's first row, ``ncell`` the cells per gridded axis.
Cells = namedtuple("Cells", ["x3", "period", "start", "ncell", "tiling", "d2_max"])
#: What a forward traversal needs: the row-major ``stride`` of the cells,
#: :func:`_forward_offsets` of the leading axes (``prefixes``) and the buffers of
#: :func:`_forward_runs`.
Stencil = namedtuple("Stencil", ["stride", "prefixes", "run_lo", "run_hi", "coord"])

#: In 1D and 2D rows get :func:`_block_capacity` while that is at most this many edges per
#: sample and block cell (uniform sets reserve 5-10: cells of about d_max hold a few
#: samples); beyond (clustered sets, whose bound nears s per row), and in 3D, where the 27
#: cells hold many times the d_max ball (arrays of that size cost more in page faults and
#: cache misses than the mirror saves), the pairs are listed once and mirrored.
_ROOM_PER_CELL = 16
#: ... and while the room is at most this many entries: two int32 arrays of at most 128 KiB,
#: below glibc's default mmap threshold; larger ones are fresh mappings whose page faults
#: cost more than the mirror saves.
_ROOM_MAX = 32768


@njit(cache=True)
def _forward_offsets(g):
    """The offsets in {-1, 0, 1}**g whose first nonzero entry is +1, one per row: with the
    zero offset, each pair of distinct neighbouring cells is visited from exactly one end."""
    total = 3**g
    out = np.empty((total, g), np.int64)
    n = 0
    for t in range(total):
        rest = t
        for a in range(g - 1, -1, -1):
            out[n, a] = rest % 3 - 1
            rest //= 3
        first = 0
        for a in range(g):
            if out[n, a] != 0:
                first = out[n, a]
                break
        n += first > 0
    return out[:n]


@njit(cache=True)
def _stencil(ncell):
    """The :data:`Stencil` of cells ``ncell``."""
    g = ncell.shape[0]
    stride = np.empty(g, np.int64)
    acc_stride = 1
    for a in range(g - 1, -1, -1):
        stride[a] = acc_stride
        acc_stride *= ncell[a]
    prefixes = _forward_offsets(g - 1)
    run_lo = np.empty(2 * prefixes.shape[0] + 1, np.int64)
    run_hi = np.empty(2 * prefixes.shape[0] + 1, np.int64)
    return Stencil(stride, prefixes, run_lo, run_hi, np.empty(g, np.int64))


@njit(cache=True, inline="always")
def _forward_runs(c, cells, st):
    """The runs of samples that the samples of cell c meet besides their own cell (see
    :func:`_grid_rows_once`) into ``st.run_lo``/``st.run_hi``; returns their number."""
    ncell, start, tiling, coord = cells.ncell, cells.start, cells.tiling, st.coord
    g = ncell.shape[0]
    last = ncell[g - 1]
    rest = c
    for a in range(g - 1, -1, -1):
        coord[a] = rest % ncell[a]
        rest //= ncell[a]
    runs = 0
    k = coord[g - 1] + 1
    if k < last or tiling:  # the next cell on the last axis
        row0 = c - coord[g - 1]
        k = k if k < last else 0
        st.run_lo[runs], st.run_hi[runs] = start[row0 + k], start[row0 + k + 1]
        runs += 1
    for r in range(st.prefixes.shape[0]):
        row = 0
        inside = True
        for a in range(g - 1):
            k = coord[a] + st.prefixes[r, a]
            if k < 0 or k >= ncell[a]:
                inside = tiling
                k = k + ncell[a] if k < 0 else k - ncell[a]
            row += k * st.stride[a]
        if not inside:
            continue
        runs = cell_runs_last_axis(row, coord[g - 1] - 1, coord[g - 1] + 1, last, tiling, start,
                                   st.run_lo, st.run_hi, runs)
    return runs


@njit(cache=True, inline="always")
def _cell_stencil(c, cells, st):
    """Cell c of a forward traversal: ``(p0, p1, runs, tests)``, its samples p0..p1-1, the
    number of runs of :func:`_forward_runs` and how many samples one of them tests at most
    (:func:`_hits`); no runs for an empty cell."""
    p0, p1 = cells.start[c], cells.start[c + 1]
    if p0 == p1:
        return p0, p1, 0, 0
    runs = _forward_runs(c, cells, st)
    tests = p1 - p0
    for r in range(runs):
        tests += st.run_hi[r] - st.run_lo[r]
    return p0, p1, runs, tests


@njit(cache=True, inline="always")
def _hits(p, p1, runs, cells, st, cand, pos, d2):
    """The samples within d_max that sample p meets (the later ones of its cell, up to p1,
    then the runs of :func:`_forward_runs`): their rows into ``cand`` from ``pos`` on, their
    squared distances into ``d2`` from 0 on; returns ``pos`` plus their number."""
    x3, d2_max = cells.x3, cells.d2_max
    period0, period1, period2 = cells.period[0], cells.period[1], cells.period[2]
    # Each test stores its candidate and keeps it iff it hits (branch-free: a third hit, at
    # random); p's coordinates in locals, since the stores could alias them.
    x0, x1, x2 = x3[0, p], x3[1, p], x3[2, p]
    first = pos
    for r in range(-1, runs):
        q0, q1 = (p + 1, p1) if r < 0 else (st.run_lo[r], st.run_hi[r])
        for j in range(q0, q1):
            t0 = abs(x0 - x3[0, j])
            t0 = min(t0, period0 - t0)
            t1 = abs(x1 - x3[1, j])
            t1 = min(t1, period1 - t1)
            t2 = abs(x2 - x3[2, j])
            t2 = min(t2, period2 - t2)
            dd = t0 * t0 + t1 * t1 + t2 * t2
            cand[pos] = j
            d2[pos - first] = dd
            pos += dd <= d2_max
    return pos


@njit(cache=True)
def _cell_pairs(p0, p1, runs, cells, st, weight, half, d2, pos):
    """The pairs of :func:`_half_grid_pairs` found from the samples p0..p1-1 of one cell,
    stored from ``pos`` on into ``half = (half_ptr, half_nbr, half_q)`` (room for every
    test); returns the new ``pos``."""
    half_ptr, half_nbr, half_q = half
    for p in range(p0, p1):
        first = pos
        pos = _hits(p, p1, runs, cells, st, half_nbr, pos, d2)
        for h in range(pos - first):
            half_q[first + h] = pair_weight(weight, d2[h])
        half_ptr[p + 1] = pos
    return pos


@njit(cache=True)
def _cell_rows(p0, p1, runs, cells, st, weight, rows, cand, d2):
    """The pairs of :func:`_grid_rows_once` found from the samples p0..p1-1 of one cell,
    each written into both its rows at ``fill`` (advanced) of ``rows = (fill, nbr, q)``."""
    fill, nbr, q = rows
    for p in range(p0, p1):
        h = _hits(p, p1, runs, cells, st, cand, 0, d2)
        at = fill[p]  # in a local: the stores of add_pair could alias fill[p]
        for k in range(h):
            at = add_pair(p, cand[k], pair_weight(weight, d2[k]), at, fill, nbr, q)
        fill[p] = at


@njit(cache=True)
def _half_grid_pairs(cells, weight):
    """The pairs of :func:`_grid_rows_once` listed once, each in the row it is found from:
    ``(half_ptr, half_nbr, half_q)`` (for :func:`~.primitives.mirror_pairs`; the buffers grow
    as needed). Where reserving rows does not pay (3D, clustered and large sets)."""
    n = cells.x3.shape[1]
    st = _stencil(cells.ncell)
    half_ptr = np.zeros(n + 1, np.int64)
    cap = 16 * n + 64
    half_nbr = np.empty(cap, np.int32)
    half_q = np.empty(cap, np.int32)
    d2 = np.empty(64)  # one row's tests
    pos = 0
    for c in range(cells.start.shape[0] - 1):
        p0, p1, runs, tests = _cell_stencil(c, cells, st)
        if tests > d2.shape[0]:
            d2 = np.empty(2 * tests)
        if pos + (p1 - p0) * tests > cap:
            cap = max(2 * cap, pos + (p1 - p0) * tests)
            grown_nbr = np.empty(cap, np.int32)
            grown_q = np.empty(cap, np.int32)
            grown_nbr[:pos] = half_nbr[:pos]
            grown_q[:pos] = half_q[:pos]
            half_nbr, half_q = grown_nbr, grown_q
        pos = _cell_pairs(p0, p1, runs, cells, st, weight, (half_ptr, half_nbr, half_q), d2,
                          pos)
    return half_ptr, half_nbr[:pos], half_q[:pos]


@njit(cache=True)
def _grid_rows_once(cells, weight, fill, nbr, q):
    """Every unordered pair within d_max of one set sorted by cell (:data:`Cells`), tested
    once and written into both its rows with its quantized default weight: row p's edges go
    to ``nbr``/``q`` from ``fill[p]`` on, which ends at the row's end (room must be there).

    Cells of side >= d_max, row-major over the G gridded axes (at least 3 cells each, so the
    offsets -1, 0, 1 are distinct cells, also when wrapping). A sample meets the later samples
    of its own cell, the next cell on the last axis, and, for every offset of the other axes
    that is lexicographically positive (:func:`_forward_offsets`), the run of cells -1..1 on
    the last axis: each pair of neighbouring cells from one end only, so each distance and
    weight is computed once."""
    st = _stencil(cells.ncell)
    cand = np.empty(64, np.int64)
    d2 = np.empty(64)
    for c in range(cells.start.shape[0] - 1):
        p0, p1, runs, tests = _cell_stencil(c, cells, st)
        if tests > d2.shape[0]:
            cand = np.empty(2 * tests, np.int64)
            d2 = np.empty(2 * tests)
        _cell_rows(p0, p1, runs, cells, st, weight, (fill, nbr, q), cand, d2)


@njit(cache=True)
def _block_capacity(start, ncell, tiling):
    """Per sorted sample, the samples of the 3**G cells around its own but itself: a bound on
    its number of neighbours (cells of side >= d_max, at least 3 a gridded axis, so the
    block's cells are distinct also when wrapping). Box sums of the cell counts, one axis at
    a time."""
    cells = start.shape[0] - 1
    block = np.empty(cells, np.int64)
    for c in range(cells):
        block[c] = start[c + 1] - start[c]
    stride = 1
    for a in range(ncell.shape[0] - 1, -1, -1):
        k_n = ncell[a]
        summed = block.copy()
        for c in range(cells):
            k = (c // stride) % k_n
            for step in (-1, 1):
                t = k + step
                if t < 0 or t >= k_n:
                    if not tiling:
                        continue
                    t = t + k_n if t < 0 else t - k_n
                summed[c] += block[c + (t - k) * stride]
        block = summed
        stride *= k_n
    capacity = np.empty(start[cells], np.int64)
    for c in range(cells):
        for p in range(start[c], start[c + 1]):
            capacity[p] = block[c] - 1
    return capacity


@njit(cache=True)
def _grid_prepared(x, space, lo, axes, ncell):
    """One set sorted by the cells of ``axes``/``ncell``: ``(perm, cells)``."""
    s = x.shape[0]
    extent = space.extent
    width = extent[axes] / ncell
    start, perm, _ = grid_sort(x, layout(lo[axes], width, ncell, axes, s))
    x3 = np.zeros((3, s))
    x3[:x.shape[1]] = x[perm].T
    period = np.full(3, np.inf)
    if space.tiling:
        period[:x.shape[1]] = extent
    return perm, Cells(x3, period, start, ncell, space.tiling, space.d2_max)


@njit(cache=True)
def _reserved_rows(cells, weight):
    """``(first, last, nbr, quantized)`` of :func:`_grid_rows_once` into rows placed by
    :func:`_block_capacity`, or None where that room would be large (:data:`_ROOM_PER_CELL`,
    :data:`_ROOM_MAX`)."""
    s = cells.x3.shape[1]
    capacity = _block_capacity(cells.start, cells.ncell, cells.tiling)
    if capacity.sum() > min(_ROOM_PER_CELL * 3 ** cells.ncell.shape[0] * s, _ROOM_MAX):
        return None
    first = np.empty(s, np.int64)
    room = 0
    for r in range(s):
        first[r] = room
        room += capacity[r]
    nbr = np.empty(room, np.int32)
    quantized = np.empty(room, np.int32)
    last = first.copy()
    _grid_rows_once(cells, weight, last, nbr, quantized)
    return first, last, nbr, quantized


@njit(cache=True)
def set_rows(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo):
    """The graph of one (s, D) set for its elimination, serially, with quantized default
    weights (``scale``): ``(perm, first, last, nbr, quantized)``, row r (sample ``perm[r]``)
    holding the edges ``first[r]..last[r]-1`` of ``nbr`` (row numbers) and ``quantized``.
    Where :func:`~.grid.grid_layout` finds axes, each pair is tested once: in 1D and 2D the
    rows are placed before any pair is found (:func:`_block_capacity`, with room left between
    them) and every pair is written into both (:func:`_grid_rows_once`); in 3D and where that
    room would be large the pairs are listed once and mirrored. Elsewhere the rows of
    :func:`set_graph`."""
    axes, ncell = grid_layout(extent, d_max, x.shape[0])
    if x.shape[1] <= GRID_MAX_DIM and axes.shape[0] > 0:
        perm, cells = _grid_prepared(x, Space(extent, tiling, d2_max, x.shape[0]), lo, axes,
                                     ncell)
        weight = Weight(d_max, d_min, alpha, scale)
        if ncell.shape[0] < 3:
            rows = _reserved_rows(cells, weight)
            if rows is not None:
                first, last, nbr, quantized = rows
                return perm, first, last, nbr, quantized
        indptr, nbr, quantized = mirror_pairs(*_half_grid_pairs(cells, weight))
        return perm, indptr[:-1], indptr[1:], nbr, quantized
    perm, indptr, nbr, quantized = set_graph(x, extent, tiling, d_max, d2_max, d_min, alpha,
                                             scale, lo)
    return perm, indptr[:-1], indptr[1:], nbr, quantized


@njit(cache=True)
def set_graph(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo):
    """The CSR graph of one (s, D) set, serially, with quantized default weights
    (``scale``): ``(perm, indptr, nbr, quantized)`` as from :func:`sampler.graph.quantized_graph`:
    where :func:`~.grid.grid_layout` finds axes, the grid's pairs listed once and mirrored
    (the sets that need a CSR are large: reserved rows would not pay, see :data:`_ROOM_MAX`),
    else the sweep; above 3D the k-d tree."""
    s = x.shape[0]
    space = Space(extent, tiling, d2_max, s)
    if x.shape[1] > GRID_MAX_DIM:
        return tree_graph(x, space, Weight(d_max, d_min, alpha, np.full(1, scale)), 0)
    axes, ncell = grid_layout(extent, d_max, s)
    if axes.shape[0] > 0:
        perm, cells = _grid_prepared(x, space, lo, axes, ncell)
        indptr, nbr, quantized = mirror_pairs(*_half_grid_pairs(
            cells, Weight(d_max, d_min, alpha, scale)))
        return perm, indptr, nbr, quantized
    return sweep_graph(x, lo, space, d_max, Weight(d_max, d_min, alpha, np.full(1, scale)), 1)
