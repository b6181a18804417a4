"""Fixed-radius neighbour graphs for sample elimination (numba).

:func:`neighbor_graph` finds every ordered pair (i, j), i != j, of samples of the same set whose
distance is at most ``d_max``. Distances are Euclidean, toroidal (minimum image in the bounds
box) when tiling, evaluated as ``sqrt(sum_a t_a**2)`` with ``t_a = |x_a - y_a|`` (tiling:
``min(t_a, L_a - t_a)``) summed in axis order, so every implementation of that formula gets the
same floats (:mod:`sampler.reference` does).

Two strategies:

- a uniform grid (cells of side >= d_max, counting sort, 3**G stencil) over the G axes that
  have at least 4 cells: the right tool in 2D and 3D;
- when no axis has 4 cells (high dimensions, or few samples so that d_max is a large part of
  the box), a sweep along the first axis: sort each set by x_0 and test only pairs whose x_0
  differ by at most d_max (circularly when tiling).

Several sets (rows k*s ... k*s + s - 1 of ``points`` form set k) share one graph; samples of
different sets are never neighbours. The graph's rows are the samples in a spatially coherent
order (by cell, or by x_0), which keeps the elimination rounds' memory accesses local.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from .weights import default_weight_scalar

# Cells are made this much wider than d_max, so rounding in the cell computation can never
# put two samples within d_max into non-adjacent cells.
_CELL_SLACK = 1.0 + 1e-9
_MIN_GRID_CELLS = 4  # with 3 cells per axis a 3-cell stencil prunes nothing
_CELLS_PER_SAMPLE = 2  # more cells than this only costs empty-cell visits


@njit(cache=True, inline="always")
def _distance2(x, a, b, extent, tiling):
    """Squared distance; the distance is its sqrt."""
    acc = 0.0
    for ax in range(x.shape[1]):
        t = abs(x[a, ax] - x[b, ax])
        if tiling:
            t = min(t, extent[ax] - t)
        acc += t * t
    return acc


def squared_threshold(d_max: float) -> float:
    """The largest float T with sqrt(T) <= d_max: ``acc <= T`` iff ``sqrt(acc) <= d_max``
    (sqrt is monotone and correctly rounded), so the test needs no sqrt."""
    t = d_max * d_max
    while math.sqrt(t) > d_max:
        t = math.nextafter(t, 0.0)
    while math.sqrt(math.nextafter(t, math.inf)) <= d_max:
        t = math.nextafter(t, math.inf)
    return t


@njit(cache=True, inline="always")
def _store(pos, q, d, nbr, quantized, dist, default, d_max, d_min, alpha, scale):
    nbr[pos] = q
    if default:
        quantized[pos] = np.int32(np.rint(default_weight_scalar(d, d_max, d_min, alpha) * scale))
    else:
        dist[pos] = d


@njit(cache=True)
def _grid_sort(x, set_size, lo, width, ncell, axes):
    """Counting sort of the samples by (set, cell): cell start offsets and the sorted order."""
    n = x.shape[0]
    per_set = 1
    for g in range(axes.shape[0]):
        per_set *= ncell[g]
    total = per_set * (n // set_size)
    cell = np.empty(n, np.int64)
    for p in range(n):
        c = 0
        for g in range(axes.shape[0]):
            k = int((x[p, axes[g]] - lo[g]) / width[g])
            k = min(max(k, 0), ncell[g] - 1)
            c = c * ncell[g] + k
        cell[p] = (p // set_size) * per_set + c
    start = np.zeros(total + 1, np.int64)
    for p in range(n):
        start[cell[p] + 1] += 1
    for c in range(total):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for p in range(n):
        order[fill[cell[p]]] = p
        fill[cell[p]] += 1
    return start, order


@njit(cache=True, inline="always")
def _decode_cell(c, per_set, ncell, coord):
    """Coordinates of cell c within its set (row-major, axis 0 slowest); returns the set's
    first cell."""
    rest = c % per_set
    for g in range(ncell.shape[0] - 1, -1, -1):
        coord[g] = rest % ncell[g]
        rest //= ncell[g]
    return c - c % per_set


@njit(cache=True, inline="always")
def _next_cell(coord, ncell):
    """Advance cell coordinates by one (odometer); True when they wrap to the next set."""
    for g in range(ncell.shape[0] - 1, -1, -1):
        coord[g] += 1
        if coord[g] < ncell[g]:
            return False
        coord[g] = 0
    return True


@njit(cache=True, inline="always")
def _stencil_cells(base, coord, ncell, offsets, tiling, cells):
    """The 3**G cells around the cell at coord (-1 where the stencil leaves an untiled box).
    No integer division: this runs for every cell."""
    for s in range(offsets.shape[0]):
        nc = 0
        for g in range(ncell.shape[0]):
            k = coord[g] + offsets[s, g]
            if k < 0 or k >= ncell[g]:
                if not tiling:
                    nc = -1
                    break
                k = k + ncell[g] if k < 0 else k - ncell[g]
            nc = nc * ncell[g] + k
        cells[s] = nc if nc < 0 else base + nc


@njit(cache=True)
def _stencil_offsets(ng):
    """All offsets in {-1, 0, 1}**ng, the cell's own first-axis-major."""
    out = np.empty((3**ng, ng), np.int64)
    for s in range(3**ng):
        code = s
        for g in range(ng):
            out[s, g] = code % 3 - 1
            code //= 3
    return out


@njit(cache=True)
def _grid_cells_range(c0, c1, xs, extent, tiling, d2_max, ncell, start, counts, indptr, nbr,
                      quantized, dist, default, d_max, d_min, alpha, scale, fill):
    """Count (fill=False) or store (fill=True) the neighbours of the samples in cells c0..c1-1
    (xs sorted by cell, ``start`` the cells' offsets)."""
    ng = ncell.shape[0]
    per_set = 1
    for g in range(ng):
        per_set *= ncell[g]
    offsets = _stencil_offsets(ng)
    cells = np.empty(offsets.shape[0], np.int64)
    coord = np.empty(ng, np.int64)
    base = _decode_cell(c0, per_set, ncell, coord)
    for c in range(c0, c1):
        if c > c0 and _next_cell(coord, ncell):
            base += per_set
        if start[c] == start[c + 1]:
            continue
        _stencil_cells(base, coord, ncell, offsets, tiling, cells)
        for p in range(start[c], start[c + 1]):
            pos = indptr[p] if fill else 0
            cnt = 0
            for s in range(cells.shape[0]):
                if cells[s] < 0:
                    continue
                for q in range(start[cells[s]], start[cells[s] + 1]):
                    if q != p and _distance2(xs, p, q, extent, tiling) <= d2_max:
                        if fill:
                            d = math.sqrt(_distance2(xs, p, q, extent, tiling))
                            _store(pos, q, d, nbr, quantized, dist, default, d_max, d_min,
                                   alpha, scale[c // per_set])
                            pos += 1
                        cnt += 1
            if not fill:
                counts[p] = cnt


@njit(cache=True, parallel=True)
def _grid_pass(xs, extent, tiling, d2_max, ncell, start, counts, indptr, nbr, quantized, dist,
               default, d_max, d_min, alpha, scale, fill, chunks):
    """:func:`_grid_cells_range` over all cells, in ``chunks`` parallel chunks."""
    n_cells = start.shape[0] - 1
    chunks = min(n_cells, chunks)
    for k in prange(chunks):
        _grid_cells_range(k * n_cells // chunks, (k + 1) * n_cells // chunks, xs, extent,
                          tiling, d2_max, ncell, start, counts, indptr, nbr, quantized, dist,
                          default, d_max, d_min, alpha, scale, fill)


@njit(cache=True)
def _sweep_range(p0, p1, key0, xs, set_size, extent, tiling, d2_max, d_max, counts, indptr,
                 nbr, dist, fill):
    """Pairs (p, q), q after p along x_0 (circularly when tiling), for p in p0..p1-1; the
    samples are sorted by key0 within each set."""
    span0 = extent[0]
    # With 2 d_max >= L_0 the circular x_0 window covers the whole set: then visit each pair
    # once, from its first sample in sorted order.
    whole = tiling and 2.0 * d_max * _CELL_SLACK >= span0
    for p in range(p0, p1):
        last = (p // set_size + 1) * set_size
        cnt = 0
        pos = indptr[p] if fill else 0
        for step in range(1, set_size):
            q = p + step
            wrapped = q >= last
            if wrapped:
                if not tiling or whole:
                    break
                q -= set_size
            if not whole:
                gap = key0[q] - key0[p] + (span0 if wrapped else 0.0)
                if gap > d_max * _CELL_SLACK:
                    break
            d2 = _distance2(xs, p, q, extent, tiling)
            if d2 <= d2_max:
                if fill:
                    nbr[pos] = q
                    dist[pos] = math.sqrt(d2)
                    pos += 1
                cnt += 1
        if not fill:
            counts[p] = cnt


@njit(cache=True, parallel=True)
def _sweep_half(key0, xs, set_size, extent, tiling, d2_max, d_max, counts, indptr, nbr, dist,
                fill, chunks):
    """:func:`_sweep_range` over all samples, in ``chunks`` parallel chunks."""
    n = xs.shape[0]
    chunks = min(n, chunks)
    for k in prange(chunks):
        _sweep_range(k * n // chunks, (k + 1) * n // chunks, key0, xs, set_size, extent, tiling,
                     d2_max, d_max, counts, indptr, nbr, dist, fill)


@njit(cache=True)
def _symmetrize(set_size, half_ptr, half_nbr, half_dist, default, d_max, d_min, alpha, scale):
    """Full CSR (both directions) from the forward half-pair lists."""
    n = half_ptr.shape[0] - 1
    deg = np.zeros(n, np.int64)
    for p in range(n):
        deg[p] += half_ptr[p + 1] - half_ptr[p]
        for t in range(half_ptr[p], half_ptr[p + 1]):
            deg[half_nbr[t]] += 1
    indptr = np.zeros(n + 1, np.int64)
    for p in range(n):
        indptr[p + 1] = indptr[p] + deg[p]
    nbr = np.empty(indptr[n], np.int32)
    quantized = np.empty(indptr[n] if default else 0, np.int32)
    dist = np.empty(0 if default else indptr[n], np.float64)
    pos = indptr[:-1].copy()
    for p in range(n):
        for t in range(half_ptr[p], half_ptr[p + 1]):
            q = half_nbr[t]
            sc = scale[p // set_size]
            _store(pos[p], q, half_dist[t], nbr, quantized, dist, default, d_max, d_min, alpha,
                   sc)
            pos[p] += 1
            _store(pos[q], p, half_dist[t], nbr, quantized, dist, default, d_max, d_min, alpha,
                   sc)
            pos[q] += 1
    return indptr, nbr, quantized, dist


def parallel_chunks() -> int:
    """Work items per parallel loop: enough to balance the threads, few enough to be cheap."""
    return 64 * numba.get_num_threads()


def grid_layout(extent: np.ndarray, d_max: float, set_size: int):
    """Axes to grid and their cell counts: axes with >= 4 cells of side >= d_max, at most
    about two cells per sample."""
    ncell = np.floor(extent / (d_max * _CELL_SLACK)).astype(np.int64)
    axes, counts, total = [], [], 1
    for ax in np.argsort(-ncell, kind="stable"):
        c = min(int(ncell[ax]), (_CELLS_PER_SAMPLE * set_size) // total)
        if c < _MIN_GRID_CELLS:
            break
        axes.append(int(ax))
        counts.append(c)
        total *= c
    return np.array(axes, np.int64), np.array(counts, np.int64)


def neighbor_graph(points: np.ndarray, set_size: int, lo: np.ndarray, extent: np.ndarray,
                   tiling: bool, d_max: float, *, default: bool, d_min: float = 0.0,
                   alpha: float = 1.0, scale: np.ndarray | None = None):
    """CSR graph of all ordered pairs within ``d_max`` (same set only).

    ``lo``/``extent``: the box (the tiling period, or any box holding the samples).
    Returns ``(perm, indptr, nbr, quantized, dist)``: row r of the graph is sample ``perm[r]``
    (``perm`` keeps the sets in order), ``nbr`` holds row numbers (int32). With ``default``,
    ``quantized`` (int32) holds ``rint(w_ij * scale[set])`` of the default weight and ``dist`` is
    empty; otherwise ``dist`` holds the distances and ``quantized`` is empty.
    """
    x = np.ascontiguousarray(points, dtype=np.float64)
    n = x.shape[0]
    n_sets = n // set_size
    if scale is None:
        scale = np.ones(n_sets)
    axes, ncell = grid_layout(extent, d_max, set_size)
    if axes.size:
        width = extent[axes] / ncell
        start, perm = _grid_sort(x, set_size, lo[axes], width, ncell, axes)
        xs = x[perm]
        counts = np.empty(n, np.int64)
        empty_i, empty_f = np.empty(0, np.int32), np.empty(0, np.float64)
        args = (xs, extent, tiling, squared_threshold(d_max), ncell, start)
        _grid_pass(*args, counts, counts, empty_i, empty_i, empty_f, default, d_max, d_min,
                   alpha, scale, False, parallel_chunks())
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(counts, out=indptr[1:])
        del counts
        nbr = np.empty(indptr[-1], np.int32)
        quantized = np.empty(indptr[-1] if default else 0, np.int32)
        dist = np.empty(0 if default else indptr[-1], np.float64)
        _grid_pass(*args, indptr, indptr, nbr, quantized, dist, default, d_max, d_min, alpha,
                   scale, True, parallel_chunks())
        return perm, indptr, nbr, quantized, dist
    # Sweep: sort every set by x_0 relative to lo (in [0, L_0] when tiling); distances come
    # from the original coordinates, the shifted ones only bound the window.
    key = (x[:, 0] - lo[0]).reshape(n_sets, set_size)
    local = np.argsort(key, axis=1, kind="stable")
    perm = (local + (np.arange(n_sets) * set_size)[:, None]).ravel()
    key0 = key.ravel()[perm]
    xs = x[perm]
    counts = np.empty(n, np.int64)
    empty_i, empty_f = np.empty(0, np.int64), np.empty(0, np.float64)
    d2_max = squared_threshold(d_max)
    _sweep_half(key0, xs, set_size, extent, tiling, d2_max, d_max, counts, counts, empty_i,
                empty_f, False, parallel_chunks())
    half_ptr = np.zeros(n + 1, np.int64)
    np.cumsum(counts, out=half_ptr[1:])
    half_nbr = np.empty(half_ptr[-1], np.int64)
    half_dist = np.empty(half_ptr[-1], np.float64)
    _sweep_half(key0, xs, set_size, extent, tiling, d2_max, d_max, counts, half_ptr, half_nbr,
                half_dist, True, parallel_chunks())
    indptr, nbr, quantized, dist = _symmetrize(set_size, half_ptr, half_nbr, half_dist,
                                               default, d_max, d_min, alpha, scale)
    return perm, indptr, nbr, quantized, dist


@njit(cache=True)
def set_graph(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo, ncell, axes):
    """The graph of one (s, D) set, serially, with quantized default weights (``scale``):
    ``(perm, indptr, nbr, quantized)`` as from :func:`neighbor_graph`. ``ncell``/``axes``
    come from :func:`grid_layout` (no axes: the sweep)."""
    s = x.shape[0]
    scales = np.full(1, scale)
    counts = np.empty(s, np.int64)
    empty_i = np.empty(0, np.int32)
    empty_f = np.empty(0, np.float64)
    if axes.shape[0] > 0:
        return _set_grid_graph(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo, ncell,
                               axes)
    key = x[:, 0] - lo[0]
    perm = np.argsort(key, kind="mergesort")
    key0 = key[perm]
    xs = x[perm]
    empty_l = np.empty(0, np.int64)
    _sweep_range(0, s, key0, xs, s, extent, tiling, d2_max, d_max, counts, counts, empty_l,
                 empty_f, False)
    half_ptr = np.zeros(s + 1, np.int64)
    half_ptr[1:] = np.cumsum(counts)
    half_nbr = np.empty(half_ptr[s], np.int64)
    half_dist = np.empty(half_ptr[s], np.float64)
    _sweep_range(0, s, key0, xs, s, extent, tiling, d2_max, d_max, counts, half_ptr, half_nbr,
                 half_dist, True)
    indptr, nbr, quantized, _ = _symmetrize(s, half_ptr, half_nbr, half_dist, True, d_max, d_min,
                                            alpha, scales)
    return perm, indptr, nbr, quantized


@njit(cache=True)
def _set_grid_graph(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo, ncell, axes):
    """:func:`set_graph` by the grid, serially: each unordered pair is tested once and stored
    in both rows, first into rows sized by their candidate counts, then compacted."""
    s = x.shape[0]
    start, perm = _grid_sort(x, s, lo[axes], extent[axes] / ncell, ncell, axes)
    xs = x[perm]
    n_cells = start.shape[0] - 1
    offsets = _stencil_offsets(ncell.shape[0])
    cells = np.empty(offsets.shape[0], np.int64)
    coord = np.zeros(ncell.shape[0], np.int64)
    neighbors = np.empty((n_cells, offsets.shape[0]), np.int64)
    for c in range(n_cells):
        _stencil_cells(0, coord, ncell, offsets, tiling, neighbors[c])
        _next_cell(coord, ncell)
    cap = np.zeros(s + 1, np.int64)  # row p's slots: cap[p] .. cap[p + 1]
    for c in range(n_cells):
        cells = neighbors[c]
        around = 0
        for nc in cells:
            if nc >= 0:
                around += start[nc + 1] - start[nc]
        for p in range(start[c], start[c + 1]):
            cap[p + 1] = around - 1
    for p in range(s):
        cap[p + 1] += cap[p]
    cursor = cap[:-1].copy()
    nbr_slots = np.empty(cap[s], np.int32)
    q_slots = np.empty(cap[s], np.int32)
    for c in range(n_cells):
        for nc in neighbors[c]:
            if nc < c:  # each pair of cells once (the stencil relation is symmetric)
                continue
            for p in range(start[c], start[c + 1]):
                for q in range(p + 1 if nc == c else start[nc], start[nc + 1]):
                    d2 = _distance2(xs, p, q, extent, tiling)
                    if d2 <= d2_max:
                        v = np.int32(np.rint(default_weight_scalar(math.sqrt(d2), d_max, d_min,
                                                                   alpha) * scale))
                        nbr_slots[cursor[p]] = q
                        q_slots[cursor[p]] = v
                        cursor[p] += 1
                        nbr_slots[cursor[q]] = p
                        q_slots[cursor[q]] = v
                        cursor[q] += 1
    indptr = np.zeros(s + 1, np.int64)
    for p in range(s):
        indptr[p + 1] = indptr[p] + cursor[p] - cap[p]
    nbr = np.empty(indptr[s], np.int32)
    quantized = np.empty(indptr[s], np.int32)
    for p in range(s):
        nbr[indptr[p]:indptr[p + 1]] = nbr_slots[cap[p]:cursor[p]]
        quantized[indptr[p]:indptr[p + 1]] = q_slots[cap[p]:cursor[p]]
    return perm, indptr, nbr, quantized
