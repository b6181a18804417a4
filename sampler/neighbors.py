"""Fixed-radius neighbour graphs for sample elimination (numba).

:func:`neighbor_graph` finds every ordered pair (i, j), i != j, of samples of the same set whose
distance is at most ``d_max``. Distances are Euclidean, toroidal (minimum image in the bounds
box) when tiling, evaluated as ``sqrt(sum_a t_a**2)`` with ``t_a = |x_a - y_a|`` (tiling:
``min(t_a, L_a - t_a)``) summed in axis order, so every implementation of that formula gets the
same floats (:mod:`sampler.reference` does).

Two strategies:

- a uniform grid (counting sort by cell) over the G axes that have at least 3 cells of side
  >= d_max: each sample's row from the 3**G cells around its own, whose candidates are
  gathered once per cell and tested by every sample of the cell in one vectorized loop; each
  row is written by one thread, no symmetric writes (one set at a time, :func:`set_rows`
  tests each pair once and writes both rows, placed beforehand);
- when no axis has 3 cells (few samples, so that d_max is a large part of the box), a
  sweep along the first axis: sort each set by x_0 and test only pairs whose x_0 differ by at
  most d_max (circularly when tiling).

Above 3D both give way to a k-d tree of leaf blocks (:mod:`sampler.neighbors_tree`): the
same graph, with rows in leaf order.

Several sets (rows k*s ... k*s + s - 1 of ``points`` form set k) share one graph; samples of
different sets are never neighbours. The graph's rows are the samples in a spatially coherent
order (by cell, or by x_0), which keeps the elimination rounds' memory accesses local.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

from .neighbors_tree import add_axis_squares, add_pair, mirror_pairs, tree_graph

#: Above this many dimensions every graph comes from the k-d tree (:mod:`.neighbors_tree`):
#: the grid's cells no longer follow the d_max ball there (docs/benchmarks.md).
GRID_MAX_DIM = 3
from .weights import quantized_default_weight

# Cells are made this much wider than d_max, so rounding in the cell computation can never
# put two samples within d_max into non-adjacent cells.
_CELL_SLACK = 1.0 + 1e-9
_CELLS_PER_SAMPLE = 2  # more cells than this only costs empty-cell visits
_SHORT_OFFSET_MAX = 32767  # compact graphs store offsets up to this bound as int16


@njit(cache=True, inline="always")
def _distance2(x, a, b, extent, tiling):
    """Squared distance; the distance is its sqrt. 2D and 3D are spelled out (the axis loop
    has a run-time length): the same operations, so the same floats (0 + t*t = t*t)."""
    dim = x.shape[1]
    if dim == 2:
        t0 = abs(x[a, 0] - x[b, 0])
        t1 = abs(x[a, 1] - x[b, 1])
        if tiling:
            t0 = min(t0, extent[0] - t0)
            t1 = min(t1, extent[1] - t1)
        return t0 * t0 + t1 * t1
    if dim == 3:
        t0 = abs(x[a, 0] - x[b, 0])
        t1 = abs(x[a, 1] - x[b, 1])
        t2 = abs(x[a, 2] - x[b, 2])
        if tiling:
            t0 = min(t0, extent[0] - t0)
            t1 = min(t1, extent[1] - t1)
            t2 = min(t2, extent[2] - t2)
        return t0 * t0 + t1 * t1 + t2 * t2
    acc = 0.0
    for ax in range(dim):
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
        quantized[pos] = quantized_default_weight(d, d_max, d_min, alpha, scale)
    else:
        dist[pos] = d


@njit(cache=True, inline="always")
def _cell_id(x, p, set_size, lo, width, ncell, axes, per_set):
    """Sample p's cell: its set's first cell plus the row-major id of its grid cell."""
    c = 0
    for g in range(axes.shape[0]):
        k = int((x[p, axes[g]] - lo[g]) / width[g])
        k = min(max(k, 0), ncell[g] - 1)
        c = c * ncell[g] + k
    return (p // set_size) * per_set + c


@njit(cache=True)
def _count_cells(p0, p1, x, set_size, lo, width, ncell, axes, per_set, cell, count):
    """cell[p] for p in p0..p1-1, each counted in ``count`` (one entry per cell)."""
    for p in range(p0, p1):
        c = _cell_id(x, p, set_size, lo, width, ncell, axes, per_set)
        cell[p] = c
        count[c] += 1


@njit(cache=True)
def stable_offsets(count):
    """Counts -> the places of a stable counting sort, in place: ``count[t, v]`` (chunk t's
    items of value v, chunks contiguous and in order) becomes the position of chunk t's first
    item of value v, that is the number of items of lower values plus those of value v in
    chunks before t. Returns the number of items."""
    at = 0
    for v in range(count.shape[1]):
        for t in range(count.shape[0]):
            c = count[t, v]
            count[t, v] = at
            at += c
    return at


@njit(cache=True)
def _scatter_cells(p0, p1, cell, fill, order):
    """order[fill[c]] = p for p in p0..p1-1 of cell c, ``fill`` advancing (stable)."""
    for p in range(p0, p1):
        c = cell[p]
        order[fill[c]] = p
        fill[c] += 1


@njit(cache=True)
def move_left(values, source, target, size):
    """values[target:target + size] = values[source:source + size] for target <= source (a
    forward copy, safe where the two overlap; one array per loop, so it vectorizes)."""
    for t in range(size):
        values[target + t] = values[source + t]


@njit(cache=True)
def _cell_sizes(ncell, n, set_size):
    """Cells per set and in all: ``(per_set, total)``."""
    per_set = 1
    for g in range(ncell.shape[0]):
        per_set *= ncell[g]
    return per_set, per_set * (n // set_size)


@njit(cache=True)
def _grid_sort(x, set_size, lo, width, ncell, axes):
    """Counting sort of the samples by (set, cell): cell start offsets, the sorted order and
    each sorted sample's cell (serial; :func:`_grid_sort_parallel` for large sets)."""
    n = x.shape[0]
    per_set, total = _cell_sizes(ncell, n, set_size)
    cell = np.empty(n, np.int64)
    count = np.zeros((1, total), np.int64)
    _count_cells(0, n, x, set_size, lo, width, ncell, axes, per_set, cell, count[0])
    start = np.empty(total + 1, np.int64)
    start[total] = stable_offsets(count)
    start[:total] = count[0]
    order = np.empty(n, np.int64)
    _scatter_cells(0, n, cell, count[0], order)
    return start, order, cell[order]


@njit(cache=True, parallel=True)
def _grid_sort_parallel(x, set_size, lo, width, ncell, axes, index_like, chunks):
    """:func:`_grid_sort` on the threads, the order and cells as ``index_like``'s dtype: each
    of ``chunks`` threads counts the cells of a contiguous chunk of samples,
    :func:`stable_offsets` gives each chunk its places within every cell (chunks in order, so
    the sort stays stable: the same result), each thread scatters its chunk, and the sorted
    cells come from ``start``."""
    n = x.shape[0]
    per_set, total = _cell_sizes(ncell, n, set_size)
    chunks = max(1, min(n, chunks))
    cell = np.empty(n, index_like.dtype)
    count = np.zeros((chunks, total), index_like.dtype)  # chunks x cells: small next to n
    for t in prange(chunks):
        _count_cells(t * n // chunks, (t + 1) * n // chunks, x, set_size, lo, width, ncell, axes,
                     per_set, cell, count[t])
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


@njit(cache=True, inline="always")
def _offset(q, p, set_size):
    """Row q as seen from row p of the same set (rows of a set are contiguous): ``q - p``,
    cyclically in the set, in [-set_size // 2, set_size // 2]; :func:`neighbor_row` inverts it."""
    v = q - p
    half = set_size >> 1
    if v > half:
        v -= set_size
    elif v < -half:
        v += set_size
    return v


@njit(cache=True, inline="always")
def neighbor_row(p, offset, set_size):
    """The row at ``offset`` (:func:`_offset`) from row p: the set's rows are
    (p // set_size) * set_size ... + set_size - 1, so at most one wrap."""
    q = p + offset
    first = p - p % set_size
    if q < first:
        q += set_size
    elif q >= first + set_size:
        q -= set_size
    return q


@njit(cache=True, inline="always")
def quantized_pair_weight(xt, a, b, extent, tiling, d_max, d_min, alpha, scale):
    """``rint(w_ab * scale)`` of the default weight between rows a and b of the transposed
    coordinates xt (D, n): the value :func:`_grid_rows` adds to a compact graph's sums (the same
    floats: |x_a - x_b| = |x_b - x_a|, and 0 + t*t = t*t), so it need not be stored."""
    return quantized_default_weight(math.sqrt(_distance2(xt.T, a, b, extent, tiling)),
                                    d_max, d_min, alpha, scale)


@njit(cache=True)
def _weight_sum(d2, hits, d_max, d_min, alpha, scale):
    """``sum_h rint(w(sqrt(d2[h])) * scale)`` of the default weight over the first ``hits``
    squared distances. Its own function: alone, the loop vectorizes (a fifth of the time of
    the same sum inside the row's store loop)."""
    total = 0
    for h in range(hits):
        total += quantized_default_weight(math.sqrt(d2[h]), d_max, d_min, alpha, scale)
    return total


@njit(cache=True)
def _quantized_weights(d2, hits, d_max, d_min, alpha, scale, quantized, pos):
    """quantized[pos + h] = ``rint(w(sqrt(d2[h])) * scale)`` for the first ``hits``."""
    for h in range(hits):
        quantized[pos + h] = quantized_default_weight(math.sqrt(d2[h]), d_max, d_min, alpha,
                                                      scale)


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
    prefixes = 1
    for a in range(g - 1):
        prefixes *= 3
    runs = 0
    for t in range(prefixes):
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
        runs = _last_axis_runs(row, coord[g - 1] - 1, coord[g - 1] + 1, last, tiling, start,
                               run_lo, run_hi, runs)
    return runs


@njit(cache=True, inline="always")
def _last_axis_runs(row, k0, k1, last, tiling, start, run_lo, run_hi, runs):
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
def _grid_rows(p0, p1, xt, cell_of, start, ncell, extent, tiling, d2_max, default, d_max,
               d_min, alpha, scale, set_size, counts, nbr, quantized, dist, pos, limit, wsum):
    """Rows p0..p1-1 of the graph (rows sorted by cell): every q within d_max of p, from the
    3**G cells around p's cell (:func:`_cell_runs`; cells of side >= d_max), in that order.

    The candidates' coordinates are gathered once per cell, then each sample of the cell
    tests them all in one loop that vectorizes: squared distances summed axis by axis (xt
    (D, n) the coordinates transposed; the same floats as :func:`_distance2`), hits compacted
    branch-free (a third of the tests hit, at random: a branch would mispredict), weights
    summed in a loop of their own. Rows of set k (p in k * set_size ...) quantize with
    scale[k]. counts[p] gets p's degree; a row's hits are stored from ``pos`` on if they fit
    below ``limit``: row numbers and, for the default weight, quantized weights (else
    distances); with a non-empty ``wsum`` (default weight only) the hits are stored as
    :func:`_offset` within their set and their weights summed into ``wsum[p]`` instead.
    Returns ``pos`` plus the number of hits (stored or not)."""
    dim = xt.shape[0]
    g = ncell.shape[0]
    most_runs = 2
    for a in range(g - 1):
        most_runs *= 3
    run_lo = np.empty(most_runs, np.int64)
    run_hi = np.empty(most_runs, np.int64)
    coord = np.empty(g, np.int64)
    most = 0  # the most candidates of a cell of these rows (sorted by cell): the buffers' size
    for c in range(cell_of[p0] if p1 > p0 else 0, cell_of[p1 - 1] + 1 if p1 > p0 else 0):
        runs = _cell_runs(c, start, ncell, tiling, coord, run_lo, run_hi)
        m = 0
        for r in range(runs):
            m += run_hi[r] - run_lo[r]
        most = max(most, m)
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
            sc = scale[p // set_size]
            if default and wsum.shape[0] > 0:
                for h in range(hits):
                    nbr[pos + h] = _offset(hit[h], p, set_size)
                wsum[p] = _weight_sum(hit_d2, hits, d_max, d_min, alpha, sc)
            else:
                for h in range(hits):
                    nbr[pos + h] = hit[h]
                if default:
                    _quantized_weights(hit_d2, hits, d_max, d_min, alpha, sc, quantized, pos)
                else:
                    for h in range(hits):
                        dist[pos + h] = math.sqrt(hit_d2[h])
        pos += hits
    return pos


@njit(cache=True)
def _window_squared_distances(xt, p, q0, q1, extent, tiling, buf):
    """buf[:q1-q0] = squared distances from p to q0..q1-1, axis by axis over the transposed
    coordinates xt (D, n): the loop over q vectorizes; same floats as _distance2."""
    for ax in range(xt.shape[0]):
        add_axis_squares(buf, xt[ax], xt[ax, p], q0, q1 - q0, extent[ax], tiling, ax == 0)


@njit(cache=True)
def _sweep_range(p0, p1, key0, xt, set_size, extent, tiling, d2_max, d_max, counts, nbr, dist,
                 pos, limit):
    """Pairs (p, q), q after p along x_0 (circularly when tiling), for p in p0..p1-1; the
    samples are sorted by key0 within each set, xt (D, n) their coordinates transposed.
    counts[p] gets p's number of pairs; the pairs go to nbr/dist from ``pos`` on while below
    ``limit``. Returns ``pos`` plus the number of pairs (stored or not)."""
    span0 = extent[0]
    reach = d_max * _CELL_SLACK
    # With 2 d_max >= L_0 the circular x_0 window covers the whole set: then visit each pair
    # once, from its first sample in sorted order.
    whole = tiling and 2.0 * reach >= span0
    buf = np.empty(set_size, np.float64)
    for p in range(p0, p1):
        first = (p // set_size) * set_size
        last = first + set_size
        keys = key0[first:last]
        if whole:
            end, wrap_end = last, first
        else:
            end = first + np.searchsorted(keys, key0[p] + reach, side="right")
            wrap_end = first
            if tiling:  # the window continues past L_0 at the start of the set
                wrap_end = first + np.searchsorted(keys, key0[p] + reach - span0, side="right")
        start = pos
        for q0, q1 in ((p + 1, end), (first, min(wrap_end, p))):
            if q1 <= q0:
                continue
            _window_squared_distances(xt, p, q0, q1, extent, tiling, buf)
            for k in range(q1 - q0):
                if buf[k] <= d2_max:
                    if pos < limit:
                        nbr[pos] = q0 + k
                        dist[pos] = math.sqrt(buf[k])
                    pos += 1
        counts[p] = pos - start
    return pos


@njit(cache=True, parallel=True)
def _sweep_chunks(key0, xt, set_size, extent, tiling, d2_max, d_max, counts, nbr, dist, region,
                  used):
    """:func:`_sweep_range` in parallel chunks of samples, chunk k storing into
    region[k]..region[k+1]; used[k] = its number of pairs (more than fits: rerun)."""
    n = xt.shape[1]
    chunks = region.shape[0] - 1
    for k in prange(chunks):
        used[k] = _sweep_range(k * n // chunks, (k + 1) * n // chunks, key0, xt, set_size,
                               extent, tiling, d2_max, d_max, counts, nbr, dist, region[k],
                               region[k + 1]) - region[k]


@njit(cache=True)
def _sweep_pairs(key0, xt, set_size, extent, tiling, d2_max, d_max, chunks):
    """Forward half pairs of the sweep as (half_ptr, half_nbr, half_dist), in one pass over
    the windows: chunk buffers sized from the pair counts of a sample of rows (a second pass
    only where a chunk overflows)."""
    n = xt.shape[1]
    chunks = max(1, min(n, chunks))
    counts = np.zeros(n, np.int64)
    probe = np.unique(np.linspace(0, n - 1, min(n, 1024)).astype(np.int64))
    empty_i = np.empty(0, np.int64)
    empty_f = np.empty(0, np.float64)
    total = 0
    for p in probe:
        total += _sweep_range(p, p + 1, key0, xt, set_size, extent, tiling, d2_max, d_max,
                              counts, empty_i, empty_f, 0, 0)
    per_chunk = int(1.25 * total / probe.shape[0] * n / chunks) + 256
    region = np.arange(chunks + 1) * per_chunk
    used = np.zeros(chunks, np.int64)
    nbr = np.empty(region[chunks], np.int64)
    dist = np.empty(region[chunks], np.float64)
    _sweep_chunks(key0, xt, set_size, extent, tiling, d2_max, d_max, counts, nbr, dist, region,
                  used)
    if np.any(used > per_chunk):  # a denser chunk than the probe saw: exact regions
        region[1:] = np.cumsum(used)
        nbr = np.empty(region[chunks], np.int64)
        dist = np.empty(region[chunks], np.float64)
        _sweep_chunks(key0, xt, set_size, extent, tiling, d2_max, d_max, counts, nbr, dist,
                      region, used)
    half_ptr = np.zeros(n + 1, np.int64)
    half_ptr[1:] = np.cumsum(counts)
    half_nbr = np.empty(half_ptr[n], np.int64)
    half_dist = np.empty(half_ptr[n], np.float64)
    at = 0
    for k in range(chunks):
        half_nbr[at:at + used[k]] = nbr[region[k]:region[k] + used[k]]
        half_dist[at:at + used[k]] = dist[region[k]:region[k] + used[k]]
        at += used[k]
    return half_ptr, half_nbr, half_dist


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


@njit(cache=True)
def max_degree(indptr):
    """The largest row length of a CSR graph (0 for none)."""
    most = 0
    for r in range(indptr.shape[0] - 1):
        most = max(most, indptr[r + 1] - indptr[r])
    return most


def parallel_chunks() -> int:
    """Work items per parallel loop: enough to balance the threads, few enough to be cheap."""
    return 64 * numba.get_num_threads()


def sort_chunks() -> int:
    """Chunks of the parallel counting sorts: one per thread (each chunk counts every cell or
    digit, so more chunks would only cost memory and a longer prefix sum)."""
    return numba.get_num_threads()


@njit(cache=True)
def grid_layout(extent, d_max, set_size):
    """Axes to grid and their cell counts: axes with >= 3 cells of side >= d_max, at most
    about two cells per sample; axes with more cells first (ties: lower axis first)."""
    cells = np.floor(extent / (d_max * _CELL_SLACK))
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


@njit(cache=True)
def _layout(extent, d_max, set_size):
    """:func:`grid_layout` for Python callers: once the cached grid_layout has been loaded as
    the callee of another cached function, numba 0.68 fails to box its arrays when Python
    calls it directly."""
    return grid_layout(extent, d_max, set_size)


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
    if x.shape[1] > GRID_MAX_DIM:
        return tree_graph(x, set_size, extent, tiling, squared_threshold(d_max), default, d_max,
                          d_min, alpha, scale, parallel_chunks())
    axes, ncell = _layout(extent, d_max, set_size)
    if axes.size:
        width = extent[axes] / ncell
        start, perm, cell_of = _grid_sort(x, set_size, lo[axes], width, ncell, axes)
        indptr, nbr, quantized, dist = _grid_graph(
            np.ascontiguousarray(x[perm].T), cell_of, start, ncell, extent, tiling,
            squared_threshold(d_max), default, d_max, d_min, alpha, scale, set_size,
            parallel_chunks())
        return perm, indptr, nbr, quantized, dist
    # Sweep: sort every set by x_0 relative to lo (in [0, L_0] when tiling); distances come
    # from the original coordinates, the shifted ones only bound the window.
    key = (x[:, 0] - lo[0]).reshape(n_sets, set_size)
    local = np.argsort(key, axis=1, kind="stable")
    perm = (local + (np.arange(n_sets) * set_size)[:, None]).ravel()
    key0 = key.ravel()[perm]
    xt = np.ascontiguousarray(x[perm].T)
    half_ptr, half_nbr, half_dist = _sweep_pairs(key0, xt, set_size, extent, tiling,
                                                 squared_threshold(d_max), d_max,
                                                 parallel_chunks())
    indptr, nbr, quantized, dist = _symmetrize(set_size, half_ptr, half_nbr, half_dist,
                                               default, d_max, d_min, alpha, scale)
    return perm, indptr, nbr, quantized, dist


def compact_graph(points: np.ndarray, set_size: int, lo: np.ndarray, extent: np.ndarray,
                  tiling: bool, d_max: float, d_min: float, alpha: float, scale: float):
    """The grid's graph for the default weight without per-edge weights, or None above
    :data:`GRID_MAX_DIM` dimensions and where the grid finds no axes (:func:`neighbor_graph`
    then uses the k-d tree or sweeps).

    Returns ``(perm, indptr, nbr, wsum, xt)``: rows, ``perm`` and ``indptr`` as from
    :func:`neighbor_graph` (int32 where they fit); ``nbr`` the neighbours as offsets
    (:func:`_offset`; int16 where :func:`_offset_bound` allows, else int32), ``wsum[r]`` the
    sum over row r of ``rint(w_ij * scale)`` and ``xt`` (D, n) the coordinates of the rows,
    from which :func:`quantized_pair_weight` recomputes any edge's weight. Per edge that is
    2 bytes instead of the 8 of an int32 row number and an int32 weight.
    """
    x = np.ascontiguousarray(points, dtype=np.float64)
    if x.shape[1] > GRID_MAX_DIM:
        return None
    axes, ncell = _layout(extent, d_max, set_size)
    if not axes.size:
        return None
    width = extent[axes] / ncell
    # Row numbers fit int32 (half the memory) where there are fewer than 2**31 samples.
    start, perm, cell_of = _compact_sort(x, set_size, lo[axes], width, ncell, axes,
                                         np.empty(0, np.int32 if x.shape[0] < 2**31 else np.int64),
                                         sort_chunks())
    xt = _gather_transposed(x, perm)
    wide = _offset_bound(start, int(np.prod(ncell)), ncell, set_size) > _SHORT_OFFSET_MAX
    wsum = np.empty(x.shape[0], np.int64)
    indptr, nbr = _compact_csr(
        xt, cell_of, start, ncell, extent, tiling, squared_threshold(d_max), d_max, d_min, alpha,
        np.full(x.shape[0] // set_size, scale), set_size, parallel_chunks(),
        np.empty(0, np.int32 if wide else np.int16), wsum)
    del cell_of, start
    if indptr[-1] < 2**31:
        indptr = indptr.astype(np.int32)
    return perm, indptr, nbr, wsum, xt


# Python calls these two, compiled functions their callees: numba 0.68 fails to box the
# arrays of a cached function that was loaded as the callee of another one first.
@njit(cache=True)
def _compact_sort(x, set_size, lo, width, ncell, axes, index_like, chunks):
    """:func:`_grid_sort_parallel`."""
    return _grid_sort_parallel(x, set_size, lo, width, ncell, axes, index_like, chunks)


@njit(cache=True)
def _compact_csr(xt, cell_of, start, ncell, extent, tiling, d2_max, d_max, d_min, alpha, scale,
                 set_size, chunks, nbr_like, wsum):
    """:func:`_grid_csr` of a compact graph: ``(indptr, nbr)``."""
    indptr, nbr, _, _ = _grid_csr(xt, cell_of, start, ncell, extent, tiling, d2_max, True, d_max,
                                  d_min, alpha, scale, set_size, chunks, nbr_like, wsum)
    return indptr, nbr


@njit(cache=True, parallel=True)
def _gather_transposed(x, perm):
    """``x[perm].T`` as a C-contiguous (D, n) array, without the (n, D) temporary."""
    xt = np.empty((x.shape[1], perm.shape[0]))
    for r in prange(perm.shape[0]):
        for ax in range(x.shape[1]):
            xt[ax, r] = x[perm[r], ax]
    return xt


@njit(cache=True)
def _offset_bound(start, per_set, ncell, set_size):
    """A bound on |:func:`_offset`| of the grid's edges: p's neighbours lie in cells whose
    row-major ids, cyclically in the set, differ from p's by at most ``B = 3 stride_0``
    (axis 0 moves one row of cells; a wrap on a later axis g moves less than
    ``stride_{g-1}``, and these sum to less than ``2 stride_0``): the most samples in
    2 B + 1 cyclically consecutive cells of a set, at most ``set_size``."""
    window = 3 * (per_set // ncell[0])
    if 2 * window + 1 >= per_set:
        return set_size
    most = 0
    for k in range(start.shape[0] // per_set):
        first = k * per_set
        for c in range(per_set):
            a = c - window
            b = c + window + 1  # cells a..b-1, cyclically
            if a < 0:
                inside = start[first + b] - start[first] + start[first + per_set] \
                    - start[first + a + per_set]
            elif b > per_set:
                inside = start[first + per_set] - start[first + a] + start[first + b - per_set] \
                    - start[first]
            else:
                inside = start[first + b] - start[first + a]
            most = max(most, inside)
    return most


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


@njit(cache=True, inline="always")
def _forward_runs(c, start, ncell, tiling, prefixes, coord, stride, run_lo, run_hi):
    """The runs of samples that the samples of cell c meet besides their own cell (see
    :func:`_grid_rows_once`) into run_lo/run_hi; returns their number."""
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
        run_lo[runs], run_hi[runs] = start[row0 + k], start[row0 + k + 1]
        runs += 1
    for r in range(prefixes.shape[0]):
        row = 0
        inside = True
        for a in range(g - 1):
            k = coord[a] + prefixes[r, a]
            if k < 0 or k >= ncell[a]:
                inside = tiling
                k = k + ncell[a] if k < 0 else k - ncell[a]
            row += k * stride[a]
        if not inside:
            continue
        runs = _last_axis_runs(row, coord[g - 1] - 1, coord[g - 1] + 1, last, tiling, start,
                               run_lo, run_hi, runs)
    return runs


@njit(cache=True, inline="always")
def _hits(p, p1, runs, run_lo, run_hi, x3, period, d2_max, cand, pos, d2):
    """The samples within d_max that sample p meets (the later ones of its cell, up to p1,
    then the runs of :func:`_forward_runs`): their rows into ``cand`` from ``pos`` on, their
    squared distances into ``d2`` from 0 on; returns ``pos`` plus their number."""
    period0, period1, period2 = period[0], period[1], period[2]
    # Each test stores its candidate and keeps it iff it hits (branch-free: a third hit, at
    # random); p's coordinates in locals, since the stores could alias them.
    x0, x1, x2 = x3[0, p], x3[1, p], x3[2, p]
    first = pos
    for r in range(-1, runs):
        q0, q1 = (p + 1, p1) if r < 0 else (run_lo[r], run_hi[r])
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
def _cell_pairs(p0, p1, runs, run_lo, run_hi, x3, period, d2_max, d_max, d_min, alpha, scale,
                half_ptr, half_nbr, half_q, d2, pos):
    """The pairs of :func:`_half_grid_pairs` found from the samples p0..p1-1 of one cell,
    stored from ``pos`` on (room for every test); returns the new ``pos``."""
    for p in range(p0, p1):
        first = pos
        pos = _hits(p, p1, runs, run_lo, run_hi, x3, period, d2_max, half_nbr, pos, d2)
        for h in range(pos - first):
            half_q[first + h] = quantized_default_weight(math.sqrt(d2[h]), d_max, d_min, alpha,
                                                         scale)
        half_ptr[p + 1] = pos
    return pos


@njit(cache=True)
def _cell_rows(p0, p1, runs, run_lo, run_hi, x3, period, d2_max, d_max, d_min, alpha, scale,
               fill, nbr, q, cand, d2):
    """The pairs of :func:`_grid_rows_once` found from the samples p0..p1-1 of one cell,
    each written into both its rows at ``fill`` (advanced)."""
    for p in range(p0, p1):
        h = _hits(p, p1, runs, run_lo, run_hi, x3, period, d2_max, cand, 0, d2)
        at = fill[p]  # in a local: the stores of add_pair could alias fill[p]
        for k in range(h):
            w = quantized_default_weight(math.sqrt(d2[k]), d_max, d_min, alpha, scale)
            at = add_pair(p, cand[k], w, at, fill, nbr, q)
        fill[p] = at


@njit(cache=True)
def _stencil(ncell):
    """What a forward traversal of the grid needs: ``(stride, prefixes, run_lo, run_hi,
    coord)``, the row-major strides, :func:`_forward_offsets` of the leading axes and the
    buffers of :func:`_forward_runs`."""
    g = ncell.shape[0]
    stride = np.empty(g, np.int64)
    acc_stride = 1
    for a in range(g - 1, -1, -1):
        stride[a] = acc_stride
        acc_stride *= ncell[a]
    prefixes = _forward_offsets(g - 1)
    run_lo = np.empty(2 * prefixes.shape[0] + 1, np.int64)
    run_hi = np.empty(2 * prefixes.shape[0] + 1, np.int64)
    return stride, prefixes, run_lo, run_hi, np.empty(g, np.int64)


@njit(cache=True, inline="always")
def _cell_stencil(c, start, ncell, tiling, prefixes, coord, stride, run_lo, run_hi):
    """Cell c of a forward traversal: ``(p0, p1, runs, tests)``, its samples p0..p1-1, the
    number of runs of :func:`_forward_runs` and how many samples one of them tests at most
    (:func:`_hits`); no runs for an empty cell."""
    p0, p1 = start[c], start[c + 1]
    if p0 == p1:
        return p0, p1, 0, 0
    runs = _forward_runs(c, start, ncell, tiling, prefixes, coord, stride, run_lo, run_hi)
    tests = p1 - p0
    for r in range(runs):
        tests += run_hi[r] - run_lo[r]
    return p0, p1, runs, tests


@njit(cache=True)
def _half_grid_pairs(x3, period, start, ncell, d2_max, d_max, d_min, alpha, scale, tiling):
    """The pairs of :func:`_grid_rows_once` listed once, each in the row it is found from:
    ``(half_ptr, half_nbr, half_q)`` (for :func:`mirror_pairs`; the buffers grow as
    needed). Where reserving rows does not pay (3D, clustered and large sets:
    :func:`_grid_set_rows`)."""
    n = x3.shape[1]
    stride, prefixes, run_lo, run_hi, coord = _stencil(ncell)
    half_ptr = np.zeros(n + 1, np.int64)
    cap = 16 * n + 64
    half_nbr = np.empty(cap, np.int32)
    half_q = np.empty(cap, np.int32)
    d2 = np.empty(64)  # one row's tests
    pos = 0
    for c in range(start.shape[0] - 1):
        p0, p1, runs, tests = _cell_stencil(c, start, ncell, tiling, prefixes, coord, stride,
                                            run_lo, run_hi)
        if tests > d2.shape[0]:
            d2 = np.empty(2 * tests)
        if pos + (p1 - p0) * tests > cap:
            cap = max(2 * cap, pos + (p1 - p0) * tests)
            grown_nbr = np.empty(cap, np.int32)
            grown_q = np.empty(cap, np.int32)
            grown_nbr[:pos] = half_nbr[:pos]
            grown_q[:pos] = half_q[:pos]
            half_nbr, half_q = grown_nbr, grown_q
        pos = _cell_pairs(p0, p1, runs, run_lo, run_hi, x3, period, d2_max, d_max, d_min, alpha,
                          scale, half_ptr, half_nbr, half_q, d2, pos)
    return half_ptr, half_nbr[:pos], half_q[:pos]


@njit(cache=True)
def _grid_rows_once(x3, period, start, ncell, d2_max, d_max, d_min, alpha, scale, tiling, fill,
                    nbr, q):
    """Every unordered pair within d_max of one set sorted by cell, tested once and written
    into both its rows with its quantized default weight: row p's edges go to ``nbr``/``q``
    from ``fill[p]`` on, which ends at the row's end (room must be there). Serial.

    ``x3`` (3, s): the coordinates transposed, axes beyond D zero; ``period`` (3,): the
    tiling period per axis, inf where not tiling and beyond D, so that ``min(t, L - t)`` is
    ``t`` there and the squared distance ``t_0**2 + t_1**2 + t_2**2`` has exactly the floats
    of :func:`_distance2` (adding 0 changes nothing). Cells of side >= d_max,
    row-major over the G gridded axes (at least 3 cells each, so the offsets -1, 0, 1 are
    distinct cells, also when wrapping). A sample meets the later samples of its own cell,
    the next cell on the last axis, and, for every offset of the other axes that is
    lexicographically positive (:func:`_forward_offsets`), the run of cells -1..1 on the last
    axis: each pair of neighbouring cells from one end only, so each distance and weight is
    computed once."""
    stride, prefixes, run_lo, run_hi, coord = _stencil(ncell)
    cand = np.empty(64, np.int64)
    d2 = np.empty(64)
    for c in range(start.shape[0] - 1):
        p0, p1, runs, tests = _cell_stencil(c, start, ncell, tiling, prefixes, coord, stride,
                                            run_lo, run_hi)
        if tests > d2.shape[0]:
            cand = np.empty(2 * tests, np.int64)
            d2 = np.empty(2 * tests)
        _cell_rows(p0, p1, runs, run_lo, run_hi, x3, period, d2_max, d_max, d_min, alpha, scale,
                   fill, nbr, q, cand, d2)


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


#: In 1D and 2D rows get :func:`_block_capacity` while that is at most this many edges per
#: sample and block cell (uniform sets reserve 5-10: cells of about d_max hold a few
#: samples); beyond (clustered sets, whose bound nears s per row), and in 3D, where the 27
#: cells hold 6.4 times the d_max ball (arrays of that size cost more in page faults and
#: cache misses than the mirror saves), the pairs are listed once and mirrored.
_ROOM_PER_CELL = 16
#: ... and while the room is at most this many entries: two int32 arrays of at most 128 KiB,
#: below glibc's default mmap threshold. Larger ones are fresh mappings whose page faults
#: cost more than the mirror saves (a 2D set of 5120: 3.6 or 4.3 ms a progressive call by
#: the allocator's state, against 3.8 ms mirrored).
_ROOM_MAX = 32768


@njit(cache=True)
def _grid_prepared(x, extent, tiling, lo, axes, ncell):
    """One set sorted by the cells of ``axes``/``ncell`` for the forward traversals:
    ``(start, perm, x3, period)`` (:func:`_grid_rows_once` says what x3 and period hold)."""
    s = x.shape[0]
    width = extent[axes] / ncell
    start, perm, _ = _grid_sort(x, s, lo[axes], width, ncell, axes)
    x3 = np.zeros((3, s))
    x3[:x.shape[1]] = x[perm].T
    period = np.full(3, np.inf)
    if tiling:
        period[:x.shape[1]] = extent
    return start, perm, x3, period


@njit(cache=True)
def _grid_set_rows(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo, axes, ncell):
    """:func:`set_rows` on the grid of ``axes``/``ncell``."""
    s = x.shape[0]
    start, perm, x3, period = _grid_prepared(x, extent, tiling, lo, axes, ncell)
    if ncell.shape[0] < 3:
        capacity = _block_capacity(start, ncell, tiling)
        if capacity.sum() <= min(_ROOM_PER_CELL * 3 ** ncell.shape[0] * s, _ROOM_MAX):
            first = np.empty(s, np.int64)
            room = 0
            for r in range(s):
                first[r] = room
                room += capacity[r]
            nbr = np.empty(room, np.int32)
            quantized = np.empty(room, np.int32)
            last = first.copy()
            _grid_rows_once(x3, period, start, ncell, d2_max, d_max, d_min, alpha, scale,
                            tiling, last, nbr, quantized)
            return perm, first, last, nbr, quantized
    indptr, nbr, quantized = mirror_pairs(*_half_grid_pairs(
        x3, period, start, ncell, d2_max, d_max, d_min, alpha, scale, tiling))
    return perm, indptr[:-1], indptr[1:], nbr, quantized


@njit(cache=True)
def set_rows(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo):
    """The graph of one (s, D) set for its elimination, serially, with quantized default
    weights (``scale``): ``(perm, first, last, nbr, quantized)``, row r (sample ``perm[r]``)
    holding the edges ``first[r]..last[r]-1`` of ``nbr`` (row numbers) and ``quantized``.
    Where :func:`grid_layout` finds axes, each pair is tested once: in 1D and 2D the rows
    are placed before any pair is found (:func:`_block_capacity`, with room left between
    them) and every pair is written into both (:func:`_grid_rows_once`); in 3D and where
    that room would be large the pairs are listed once and mirrored (:data:`_ROOM_PER_CELL`,
    :data:`_ROOM_MAX`).
    Elsewhere the rows of :func:`set_graph`."""
    axes, ncell = grid_layout(extent, d_max, x.shape[0])
    if x.shape[1] <= GRID_MAX_DIM and axes.shape[0] > 0:
        return _grid_set_rows(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo, axes,
                              ncell)
    perm, indptr, nbr, quantized = set_graph(x, extent, tiling, d_max, d2_max, d_min, alpha,
                                             scale, lo)
    return perm, indptr[:-1], indptr[1:], nbr, quantized


@njit(cache=True)
def set_graph(x, extent, tiling, d_max, d2_max, d_min, alpha, scale, lo):
    """The CSR graph of one (s, D) set, serially, with quantized default weights
    (``scale``): ``(perm, indptr, nbr, quantized)`` as from :func:`neighbor_graph`: where
    :func:`grid_layout` finds axes, the grid's pairs listed once and mirrored (the sets that
    need a CSR are large: reserved rows would not pay, see :data:`_ROOM_MAX`), else the
    sweep; above 3D the k-d tree."""
    s = x.shape[0]
    scales = np.full(1, scale)
    if x.shape[1] > GRID_MAX_DIM:
        perm, indptr, nbr, quantized, _ = tree_graph(x, s, extent, tiling, d2_max, True, d_max,
                                                     d_min, alpha, scales, 0)
        return perm, indptr, nbr, quantized
    axes, ncell = grid_layout(extent, d_max, s)
    if axes.shape[0] > 0:
        start, perm, x3, period = _grid_prepared(x, extent, tiling, lo, axes, ncell)
        indptr, nbr, quantized = mirror_pairs(*_half_grid_pairs(
            x3, period, start, ncell, d2_max, d_max, d_min, alpha, scale, tiling))
        return perm, indptr, nbr, quantized
    key = x[:, 0] - lo[0]
    perm = np.argsort(key, kind="mergesort")
    key0 = key[perm]
    xt = np.ascontiguousarray(x[perm].T)
    # Serially: count, then store exactly.
    counts = np.empty(s, np.int64)
    total = _sweep_range(0, s, key0, xt, s, extent, tiling, d2_max, d_max, counts,
                         np.empty(0, np.int64), np.empty(0, np.float64), 0, 0)
    half_nbr = np.empty(total, np.int64)
    half_dist = np.empty(total, np.float64)
    _sweep_range(0, s, key0, xt, s, extent, tiling, d2_max, d_max, counts, half_nbr, half_dist,
                 0, total)
    half_ptr = np.zeros(s + 1, np.int64)
    half_ptr[1:] = np.cumsum(counts)
    indptr, nbr, quantized, _ = _symmetrize(s, half_ptr, half_nbr, half_dist, True, d_max, d_min,
                                            alpha, scales)
    return perm, indptr, nbr, quantized


@njit(cache=True, parallel=True)
def _grid_chunks(region, used, xt, cell_of, start, ncell, extent, tiling, d2_max, default, d_max,
                 d_min, alpha, scale, set_size, counts, nbr, quantized, dist, wsum):
    """:func:`_grid_rows` in parallel chunks of rows, chunk k storing into
    region[k]..region[k+1]; used[k] = its number of pairs (more than fits: rerun)."""
    n = xt.shape[1]
    chunks = region.shape[0] - 1
    for k in prange(chunks):
        used[k] = _grid_rows(k * n // chunks, (k + 1) * n // chunks, xt, cell_of, start, ncell,
                             extent, tiling, d2_max, default, d_max, d_min, alpha, scale,
                             set_size, counts, nbr, quantized, dist, region[k], region[k + 1],
                             wsum) - region[k]


@njit(cache=True)
def _grid_graph(xt, cell_of, start, ncell, extent, tiling, d2_max, default, d_max, d_min, alpha,
                scale, set_size, chunks):
    """CSR of the grid's rows (:func:`_grid_csr`) with int32 row numbers and, for the
    default weight, the quantized weight of every edge."""
    return _grid_csr(xt, cell_of, start, ncell, extent, tiling, d2_max, default, d_max, d_min,
                     alpha, scale, set_size, chunks, np.empty(0, np.int32), np.empty(0, np.int64))


@njit(cache=True)
def _grid_csr(xt, cell_of, start, ncell, extent, tiling, d2_max, default, d_max, d_min, alpha,
              scale, set_size, chunks, nbr_like, wsum):
    """CSR of the grid's rows, in one pass: chunk regions sized from the degrees of a sample
    of rows (``chunks`` > 0: in parallel, else one serial chunk), a second pass only where a
    chunk overflows, then the chunks moved together in place. ``nbr`` has the dtype of
    ``nbr_like``; a non-empty ``wsum`` makes the graph compact (:func:`_grid_rows`)."""
    n = xt.shape[1]
    chunks = max(1, min(n, chunks))
    indptr = np.zeros(n + 1, np.int64)
    counts = indptr[1:]  # the degrees, prefix-summed in place at the end
    empty_i = np.empty(0, np.int32)
    empty_f = np.empty(0, np.float64)
    probe = np.unique(np.linspace(0, n - 1, min(n, max(32, n // 64))).astype(np.int64))
    total = 0
    for p in probe:
        total += _grid_rows(p, p + 1, xt, cell_of, start, ncell, extent, tiling, d2_max, default,
                            d_max, d_min, alpha, scale, set_size, counts, nbr_like[:0], empty_i,
                            empty_f, 0, 0, wsum[:0])
    # Degrees vary little (Poisson counts of the same mean): 5% slack, so the arrays, which
    # keep their slack, stay close to the graph's size; a denser chunk only costs a rerun.
    per_chunk = int(1.05 * total / probe.shape[0] * n / chunks) + 256
    region = np.arange(chunks + 1) * per_chunk
    used = np.zeros(chunks, np.int64)
    for _ in range(2):  # the second only where a chunk was denser than the probe saw
        size = region[chunks]
        nbr = np.empty(size, nbr_like.dtype)
        quantized = np.empty(size if default and wsum.shape[0] == 0 else 0, np.int32)
        dist = np.empty(0 if default else size, np.float64)
        if chunks > 1:
            _grid_chunks(region, used, xt, cell_of, start, ncell, extent, tiling, d2_max, default,
                         d_max, d_min, alpha, scale, set_size, counts, nbr, quantized, dist, wsum)
        else:
            used[0] = _grid_rows(0, n, xt, cell_of, start, ncell, extent, tiling, d2_max, default,
                                 d_max, d_min, alpha, scale, set_size, counts, nbr, quantized,
                                 dist, 0, size, wsum)
        if not np.any(used > np.diff(region)):
            break
        region[1:] = np.cumsum(used)
    at = 0
    for k in range(chunks):  # regions start at or after their compacted place: move left
        move_left(nbr, region[k], at, used[k])
        if quantized.shape[0] > 0:
            move_left(quantized, region[k], at, used[k])
        elif not default:
            move_left(dist, region[k], at, used[k])
        at += used[k]
    for p in range(n):
        indptr[p + 1] += indptr[p]
    return (indptr, nbr[:at], quantized[:min(at, quantized.shape[0])],
            dist[:0 if default else at])
