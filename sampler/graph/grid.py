"""The uniform grid's neighbour graph (numba): a counting sort of the samples by cell over
the G axes that have at least 3 cells of side >= d_max, then each sample's row from the 3**G
cells around its own, whose candidates are gathered once per cell and tested by every sample
of the cell in one vectorized loop; each row is written by one thread, no symmetric writes.
The rows are the samples sorted by (set, cell), which keeps the rounds' memory accesses local.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from .primitives import (CELL_SLACK, add_axis_squares, chunk_regions, edge_value, even_bounds,
                         offset, prefix_summed, set_weight, settle, sink_parts, sink_with,
                         stable_offsets, weight_sum)

__all__ = ["GRID_MAX_DIM", "Grid", "Layout", "cell_runs_last_axis", "grid_csr", "grid_layout",
           "grid_sort", "grid_sort_parallel", "layout", "python_grid_csr", "python_grid_layout",
           "python_grid_sort"]

#: Above this many dimensions every graph comes from the k-d tree (:mod:`.tree`): the grid's
#: cells no longer follow the d_max ball there (docs/benchmarks.md).
GRID_MAX_DIM = 3
_CELLS_PER_SAMPLE = 2  # more cells than this only costs empty-cell visits

#: How samples map to cells: the box's ``lo`` and cell ``width`` on the gridded ``axes``,
#: ``ncell`` cells on each, ``per_set`` cells per set of ``set_size`` samples.
Layout = namedtuple("Layout", ["lo", "width", "ncell", "axes", "per_set", "set_size"])
#: The sorted rows: ``xt`` (D, n) their coordinates transposed, ``cell_of`` each row's cell,
#: ``start`` each cell's first row, ``ncell`` the cells per gridded axis.
Grid = namedtuple("Grid", ["xt", "cell_of", "start", "ncell"])


@njit(cache=True)
def layout(lo, width, ncell, axes, set_size):
    """The :data:`Layout` of cells of ``width`` from ``lo`` on ``axes``."""
    per_set = 1
    for g in range(ncell.shape[0]):
        per_set *= ncell[g]
    return Layout(lo, width, ncell, axes, per_set, set_size)


@njit(cache=True)
def grid_layout(extent, d_max, set_size):
    """Axes to grid and their cell counts: axes with >= 3 cells of side >= d_max, at most
    about two cells per sample; axes with more cells first (ties: lower axis first)."""
    cells = np.floor(extent / (d_max * CELL_SLACK))
    cap = _CELLS_PER_SAMPLE * set_size
    order = np.argsort(-cells, kind="mergesort")
    axes = np.empty(cells.shape[0], np.int64)
    counts = np.empty(cells.shape[0], np.int64)
    total = 1
    used = 0
    for ax in order:
        c = int(min(cells[ax], cap // total))
        if c < 3:  # fewer: the stencil would visit a cell twice
            break
        axes[used] = ax
        counts[used] = c
        total *= c
        used += 1
    return axes[:used].copy(), counts[:used].copy()


@njit(cache=True, inline="always")
def _cell_id(x, p, lay):
    """Sample p's cell: its set's first cell plus the row-major id of its grid cell."""
    c = 0
    for g in range(lay.axes.shape[0]):
        k = int((x[p, lay.axes[g]] - lay.lo[g]) / lay.width[g])
        k = min(max(k, 0), lay.ncell[g] - 1)
        c = c * lay.ncell[g] + k
    return (p // lay.set_size) * lay.per_set + c


@njit(cache=True)
def _count_cells(p0, p1, x, lay, cell, count):
    """cell[p] for p in p0..p1-1, each counted in ``count`` (one entry per cell)."""
    for p in range(p0, p1):
        c = _cell_id(x, p, lay)
        cell[p] = c
        count[c] += 1


@njit(cache=True)
def _scatter_cells(p0, p1, cell, fill, order):
    """order[fill[c]] = p for p in p0..p1-1 of cell c, ``fill`` advancing (stable)."""
    for p in range(p0, p1):
        c = cell[p]
        order[fill[c]] = p
        fill[c] += 1


@njit(cache=True)
def grid_sort(x, lay):
    """Counting sort of the samples by (set, cell): cell start offsets, the sorted order and
    each sorted sample's cell (serial; :func:`grid_sort_parallel` for large sets)."""
    n = x.shape[0]
    total = lay.per_set * (n // lay.set_size)
    cell = np.empty(n, np.int64)
    count = np.zeros((1, total), np.int64)
    _count_cells(0, n, x, lay, cell, count[0])
    start = np.empty(total + 1, np.int64)
    start[total] = stable_offsets(count)
    start[:total] = count[0]
    order = np.empty(n, np.int64)
    _scatter_cells(0, n, cell, count[0], order)
    return start, order, cell[order]


@njit(cache=True, parallel=True)
def grid_sort_parallel(x, lay, index_like, chunks):
    """:func:`grid_sort` on the threads, the order and cells as ``index_like``'s dtype: each
    of ``chunks`` threads counts the cells of a contiguous chunk of samples,
    :func:`stable_offsets` gives each chunk its places within every cell (chunks in order, so
    the sort stays stable: the same result), each thread scatters its chunk, and the sorted
    cells come from ``start``."""
    n = x.shape[0]
    total = lay.per_set * (n // lay.set_size)
    chunks = max(1, min(n, chunks))
    cell = np.empty(n, index_like.dtype)
    count = np.zeros((chunks, total), index_like.dtype)  # chunks x cells: small next to n
    for t in prange(chunks):
        _count_cells(t * n // chunks, (t + 1) * n // chunks, x, lay, cell, count[t])
    start = np.empty(total + 1, np.int64)
    start[total] = stable_offsets(count)
    start[:total] = count[0]
    order = np.empty(n, index_like.dtype)
    for t in prange(chunks):
        _scatter_cells(t * n // chunks, (t + 1) * n // chunks, cell, count[t], order)
    cell_of = cell  # reused: the sorted cells, one run per cell
    for t in prange(chunks):
        for c in range(t * total // chunks, (t + 1) * total // chunks):
            for r in range(start[c], start[c + 1]):
                cell_of[r] = c
    return start, order, cell_of


@njit(cache=True)
def _cell_runs(c, start, ncell, tiling, coord, run_lo, run_hi):
    """The rows of the 3**G cells around cell c (row-major over the G gridded axes, the last
    fastest; at least 3 cells per axis, so the offsets -1, 0, 1 are distinct cells, also when
    wrapping) as runs of consecutive rows into run_lo/run_hi; returns their number. Offsets of
    the first G - 1 axes in increasing order, each a run of cells -1..1 on the last axis
    (split where it wraps: the part below 0 first, then above, then the rest)."""
    g = ncell.shape[0]
    per_set = 1
    for a in range(g):
        per_set *= ncell[a]
    rest = c % per_set
    first_cell = c - rest  # the set's first cell
    for a in range(g - 1, -1, -1):
        coord[a] = rest % ncell[a]
        rest //= ncell[a]
    last = ncell[g - 1]
    runs = 0
    for t in range(3 ** (g - 1)):
        row = first_cell
        stride = last
        rest = t
        inside = True
        for a in range(g - 2, -1, -1):
            k = coord[a] + rest % 3 - 1
            rest //= 3
            if k < 0 or k >= ncell[a]:
                inside = inside and tiling
                k = k + ncell[a] if k < 0 else k - ncell[a]
            row += k * stride
            stride *= ncell[a]
        if not inside:
            continue
        runs = cell_runs_last_axis(row, coord[g - 1] - 1, coord[g - 1] + 1, last, tiling, start,
                                   run_lo, run_hi, runs)
    return runs


@njit(cache=True, inline="always")
def cell_runs_last_axis(row, k0, k1, last, tiling, start, run_lo, run_hi, runs):
    """Append the rows of cells k0..k1 (k0 >= -1, k1 <= last) of the line of ``last`` cells
    along the last gridded axis that starts at cell ``row`` to run_lo/run_hi from ``runs`` on,
    as runs of consecutive rows in the order of the cells (a wrapped cell first if it is
    k0 = -1, then k1 = last); cells outside are dropped unless ``tiling``. Returns the runs."""
    if k0 < 0:
        if tiling:  # wraps below: cell last - 1, then from 0 on
            run_lo[runs], run_hi[runs] = start[row + last - 1], start[row + last]
            runs += 1
        k0 = 0
    if k1 >= last:
        if tiling:  # wraps above: cell 0
            run_lo[runs], run_hi[runs] = start[row], start[row + 1]
            runs += 1
        k1 = last - 1
    run_lo[runs], run_hi[runs] = start[row + k0], start[row + k1 + 1]
    return runs + 1


@njit(cache=True)
def _most_candidates(p0, p1, grid, tiling, coord, run_lo, run_hi):
    """The most candidates of a cell of rows p0..p1-1 (sorted by cell): the buffers' size."""
    most = 0
    if p1 <= p0:
        return 0
    for c in range(grid.cell_of[p0], grid.cell_of[p1 - 1] + 1):
        runs = _cell_runs(c, grid.start, grid.ncell, tiling, coord, run_lo, run_hi)
        m = 0
        for r in range(runs):
            m += run_hi[r] - run_lo[r]
        most = max(most, m)
    return most


@njit(cache=True)
def _grid_rows(p0, p1, grid, space, weight, sink, pos, limit):
    """Rows p0..p1-1 of the graph into ``sink`` from ``pos`` on while they fit below
    ``limit`` (:func:`_fill_rows`); returns ``pos`` plus the number of hits (stored or not)."""
    nbr, values, wsum = sink_parts(sink)
    return _fill_rows((p0, p1, pos, limit), grid, space, weight, sink.counts, nbr, values, wsum)


@njit(cache=True)
def _fill_rows(span, grid, space, weight, counts, nbr, values, wsum):
    """Rows p0..p1-1 of ``span = (p0, p1, pos, limit)`` (rows sorted by cell): every q within
    d_max of p, from the 3**G cells around p's cell (:func:`_cell_runs`; cells of side
    >= d_max), in that order.

    The candidates' coordinates are gathered once per cell, then each sample of the cell
    tests them all in one loop that vectorizes: squared distances summed axis by axis (the
    same floats as :func:`~.primitives.distance2`), hits compacted branch-free (a third of the
    tests hit, at random: a branch would mispredict). counts[p] gets p's degree; a row's hits
    are stored from ``pos`` on if they fit below ``limit``: row numbers with ``values``
    (:func:`~.primitives.edge_value`), or offsets with their weight sum in ``wsum[p]``. The
    arrays of :func:`~.primitives.sink_parts` are arguments here, so that numba compiles only
    the store of the sink's kind (it drops the branches of arguments that are None). Gathering
    and storing stay in this loop: a helper taking arrays counts references at every call.
    Returns ``pos`` plus the number of hits (stored or not)."""
    p0, p1, pos, limit = span
    xt, cell_of = grid.xt, grid.cell_of  # locals: no tuple lookups in the loops
    extent, tiling, d2_max, set_size = space
    dim = xt.shape[0]
    g = grid.ncell.shape[0]
    most_runs = 2 * 3 ** (g - 1)
    coord = np.empty(g, np.int64)
    run_lo = np.empty(most_runs, np.int64)
    run_hi = np.empty(most_runs, np.int64)
    most = _most_candidates(p0, p1, grid, tiling, coord, run_lo, run_hi)
    start, ncell = grid.start, grid.ncell
    cand_x = np.empty((dim, most))
    cand = np.empty(most, np.int64)
    d2 = np.empty(most)
    hit = np.empty(most, np.int64)
    hit_d2 = np.empty(most)
    m = 0
    c = -1
    for p in range(p0, p1):
        if cell_of[p] != c:
            c = cell_of[p]
            runs = _cell_runs(c, start, ncell, tiling, coord, run_lo, run_hi)
            m = 0
            for r in range(runs):
                for q in range(run_lo[r], run_hi[r]):
                    cand[m] = q
                    m += 1
            for ax in range(dim):
                for k in range(m):
                    cand_x[ax, k] = xt[ax, cand[k]]
        for ax in range(dim):
            add_axis_squares(d2, cand_x[ax], xt[ax, p], 0, m, extent[ax], tiling, ax == 0)
        hits = 0
        for k in range(m):
            hit[hits] = cand[k]
            hit_d2[hits] = d2[k]
            hits += (d2[k] <= d2_max) & (cand[k] != p)
        counts[p] = hits
        if pos + hits <= limit:
            if wsum is None:  # row numbers and values
                if values is not None:
                    for h in range(hits):
                        nbr[pos + h] = hit[h]
                        values[pos + h] = edge_value(weight, p // set_size, hit_d2[h])
            else:  # offsets and the row's weight sum
                for h in range(hits):
                    nbr[pos + h] = offset(hit[h], p, set_size)
                wsum[p] = weight_sum(hit_d2, hits, set_weight(weight, p // set_size))
        pos += hits
    return pos


@njit(cache=True, parallel=True)
def _grid_chunks(grid, space, weight, sink, chunks):
    """:func:`_grid_rows` of every chunk of rows in parallel, each storing from its start
    below its limit and counting its edges into ``used``."""
    used = chunks.used  # a local: numba drops stores into a tuple's array inside prange
    for k in prange(used.shape[0]):
        at = chunks.start[k]
        used[k] = _grid_rows(chunks.first[k], chunks.end[k], grid, space, weight, sink, at,
                             chunks.limit[k]) - at


@njit(cache=True)
def grid_csr(grid, space, weight, sink, chunks):
    """The grid's rows into ``sink`` (:func:`~.primitives.sink_with` gives its per-edge
    arrays) in ``chunks`` parallel chunks, sized from the degrees of a sample of rows
    (:func:`~.primitives.chunk_regions`, :func:`~.primitives.settle`); returns the sink, its
    ``counts`` prefix-summed in place (so that the array it views from its second entry on
    becomes the CSR's ``indptr``)."""
    n = grid.xt.shape[1]
    chunks = max(1, min(n, chunks))
    probe = np.unique(np.linspace(0, n - 1, min(n, max(32, n // 64))).astype(np.int64))
    empty = sink_with(sink, 0)
    total = 0
    for p in probe:
        total += _grid_rows(p, p + 1, grid, space, weight, empty, 0, 0)
    plan = chunk_regions(even_bounds(n, chunks),
                         np.full(chunks, total / probe.shape[0] * n / chunks))
    sink = sink_with(sink, plan.limit[chunks - 1])
    _grid_chunks(grid, space, weight, sink, plan)
    sink, again = settle(sink, plan)
    if again.used.shape[0] > 0:
        _grid_chunks(grid, space, weight, sink, again)
    return prefix_summed(sink)


# Python calls these, compiled functions their callees: numba 0.68 fails to box the arrays of
# a cached function that was loaded as the callee of another one first.
@njit(cache=True)
def python_grid_layout(extent, d_max, set_size):
    """:func:`grid_layout`."""
    return grid_layout(extent, d_max, set_size)


@njit(cache=True)
def python_grid_sort(x, set_size, lo, width, ncell, axes):
    """:func:`grid_sort` of the cells of ``width`` from ``lo`` on ``axes``."""
    return grid_sort(x, layout(lo, width, ncell, axes, set_size))


@njit(cache=True)
def python_grid_csr(grid, space, weight, sink, chunks):
    """:func:`grid_csr`."""
    return grid_csr(grid, space, weight, sink, chunks)
