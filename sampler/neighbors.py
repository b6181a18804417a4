"""Fixed-radius neighbour graphs for sample elimination (numba).

:func:`neighbor_graph` finds every ordered pair (i, j), i != j, of samples of the same set whose
distance is at most ``d_max`` and returns it in CSR form (row i lists the j that contribute to
i). Distances are Euclidean, toroidal (minimum image in the bounds box) when tiling, and are
evaluated as ``sqrt(sum_a t_a**2)`` with ``t_a = |x_a - y_a|`` (``min(t_a, L_a - t_a)`` when
tiling) summed in axis order, so any implementation using that formula gets the same floats.

Two strategies:

- a uniform grid (cells of side >= d_max, counting sort, 3**G stencil) over the G axes that
  have at least 4 cells: optimal in 2D and 3D;
- when no axis has 4 cells (high dimensions or few samples: d_max is a large fraction of the
  box), a sweep along the first axis: sort each set by x_0 and test only pairs whose x_0 differ
  by at most d_max (circularly when tiling).

Several sets (``points`` of shape (K * s, D), set k in rows k*s ... k*s + s - 1) share one
graph; samples of different sets are never neighbours.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .weights import default_weight_scalar

# Cells are made this much wider than d_max, so rounding in the cell computation can never
# put two samples within d_max into non-adjacent cells.
_CELL_SLACK = 1.0 + 1e-9
_MIN_GRID_CELLS = 4  # 3 cells per axis and a 3-cell stencil prune nothing


@njit(cache=True, inline="always")
def _distance(x, a, b, extent, tiling):
    acc = 0.0
    for ax in range(x.shape[1]):
        t = abs(x[a, ax] - x[b, ax])
        if tiling:
            t = min(t, extent[ax] - t)
        acc += t * t
    return math.sqrt(acc)


@njit(cache=True, inline="always")
def _store(p, q, d, pos, nbr, val_i, val_f, default, d_max, d_min, alpha, scale):
    nbr[pos] = q
    if default:
        val_i[pos] = np.int64(np.rint(default_weight_scalar(d, d_max, d_min, alpha) * scale))
    else:
        val_f[pos] = d


@njit(cache=True)
def _grid_cells(x, set_size, lo, width, ncell, axes):
    """Cell of every sample (set-major) and the samples sorted by cell (counting sort)."""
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
    return cell, start, order


@njit(cache=True, parallel=True)
def _grid_pass(x, set_size, extent, tiling, d_max, lo, width, ncell, axes, stencil, start,
               order, counts, indptr, nbr, val_i, val_f, default, d_min, alpha, scale, fill):
    """Count (fill=False) or store (fill=True) each sample's neighbours via the grid."""
    n = x.shape[0]
    ng = axes.shape[0]
    per_set = 1
    for g in range(ng):
        per_set *= ncell[g]
    for p in prange(n):
        own = np.empty(ng, np.int64)
        for g in range(ng):
            k = int((x[p, axes[g]] - lo[g]) / width[g])
            own[g] = min(max(k, 0), ncell[g] - 1)
        base = (p // set_size) * per_set
        set_id = p // set_size
        cnt = 0
        pos = indptr[p] if fill else 0
        for s in range(stencil.shape[0]):
            c = 0
            inside = True
            for g in range(ng):
                k = own[g] + stencil[s, g]
                if tiling:
                    k = (k + ncell[g]) % ncell[g]
                elif k < 0 or k >= ncell[g]:
                    inside = False
                    break
                c = c * ncell[g] + k
            if not inside:
                continue
            for t in range(start[base + c], start[base + c + 1]):
                q = order[t]
                if q == p:
                    continue
                d = _distance(x, p, q, extent, tiling)
                if d <= d_max:
                    if fill:
                        _store(p, q, d, pos, nbr, val_i, val_f, default, d_max, d_min, alpha,
                               scale[set_id])
                        pos += 1
                    cnt += 1
        if not fill:
            counts[p] = cnt


@njit(cache=True, parallel=True)
def _sweep_half(key0, xs, set_size, extent, tiling, d_max, counts, indptr, nbr, dist, fill):
    """Pairs (p, q), q after p along x_0 (circularly when tiling); samples sorted by key0."""
    n = xs.shape[0]
    span0 = extent[0]
    # With 2 d_max >= L_0 the circular x_0 window covers the whole set: then visit each pair
    # once, from its first sample in sorted order.
    whole = tiling and 2.0 * d_max * _CELL_SLACK >= span0
    for p in prange(n):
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
            d = _distance(xs, p, q, extent, tiling)
            if d <= d_max:
                if fill:
                    nbr[pos] = q
                    dist[pos] = d
                    pos += 1
                cnt += 1
        if not fill:
            counts[p] = cnt


@njit(cache=True)
def _full_degrees(n, half_ptr, half_nbr, perm):
    deg = np.zeros(n, np.int64)
    for p in range(n):
        deg[perm[p]] += half_ptr[p + 1] - half_ptr[p]
        for t in range(half_ptr[p], half_ptr[p + 1]):
            deg[perm[half_nbr[t]]] += 1
    return deg


@njit(cache=True)
def _symmetrize(indptr, set_size, half_ptr, half_nbr, half_dist, perm, nbr, val_i, val_f,
                default, d_max, d_min, alpha, scale):
    """Full CSR (both directions, original order) from the forward half-pair lists."""
    n = indptr.shape[0] - 1
    pos = indptr[:-1].copy()
    for p in range(n):
        a = perm[p]
        for t in range(half_ptr[p], half_ptr[p + 1]):
            b = perm[half_nbr[t]]
            d = half_dist[t]
            _store(a, b, d, pos[a], nbr, val_i, val_f, default, d_max, d_min, alpha,
                   scale[a // set_size])
            pos[a] += 1
            _store(b, a, d, pos[b], nbr, val_i, val_f, default, d_max, d_min, alpha,
                   scale[b // set_size])
            pos[b] += 1


def grid_layout(extent: np.ndarray, d_max: float, set_size: int, tiling: bool):
    """Axes to grid and their cell counts: only axes with >= 4 cells, total cells <= 4 per sample."""
    ncell = np.floor(extent / (d_max * _CELL_SLACK)).astype(np.int64)
    axes, counts, total = [], [], 1
    for ax in np.argsort(-ncell, kind="stable"):
        c = int(ncell[ax])
        if c < _MIN_GRID_CELLS:
            break
        c = min(c, max(_MIN_GRID_CELLS, (4 * set_size) // total))
        if c < _MIN_GRID_CELLS:
            break
        axes.append(int(ax))
        counts.append(c)
        total *= c
    return np.array(axes, np.int64), np.array(counts, np.int64)


def neighbor_graph(points: np.ndarray, set_size: int, lo: np.ndarray, extent: np.ndarray,
                   tiling: bool, d_max: float, *, default: bool, d_min: float = 0.0,
                   alpha: float = 1.0, scale_of_degree=None):
    """CSR graph of all pairs within ``d_max`` (same set only).

    Returns ``(indptr, nbr, values)``; ``values`` (int64, one per pair) holds the quantized
    default weight ``rint(w_ij * scale)`` when ``default`` (``scale_of_degree(max_degree_per_set)``
    gives the per-set scale), else the float64 distance bit pattern (use ``values.view(float)``).
    ``lo``/``extent`` describe the box (the tiling period, or a box holding all samples).
    """
    x = np.ascontiguousarray(points, dtype=np.float64)
    n = x.shape[0]
    if scale_of_degree is None:
        scale_of_degree = _unit_scale
    axes, ncell = grid_layout(extent, d_max, set_size, tiling)
    if axes.size:
        width = extent[axes] / ncell
        _, start, order = _grid_cells(x, set_size, lo[axes], width, ncell, axes)
        stencil = np.stack(np.meshgrid(*([np.arange(-1, 2)] * axes.size), indexing="ij"),
                           -1).reshape(-1, axes.size).astype(np.int64)
        counts = np.empty(n, np.int64)
        dummy_i = np.empty(0, np.int64)
        args = (x, set_size, extent, tiling, d_max, lo[axes], width, ncell, axes, stencil,
                start, order)
        _grid_pass(*args, counts, dummy_i, dummy_i, dummy_i, dummy_i.view(np.float64), default,
                   d_min, alpha, np.ones(n // set_size), False)
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(counts, out=indptr[1:])
        maxdeg = counts.reshape(-1, set_size).max(axis=1)
        scale = np.asarray(scale_of_degree(maxdeg), np.float64)
        nbr = np.empty(indptr[-1], np.int64)
        values = np.empty(indptr[-1], np.int64)
        _grid_pass(*args, counts, indptr, nbr, values, values.view(np.float64), default, d_min,
                   alpha, scale, True)
        return indptr, nbr, values
    # Sweep: sort every set by x_0 relative to lo (in [0, L_0] when tiling); distances are
    # computed from the original coordinates, the shifted ones only bound the window.
    key = (x[:, 0] - lo[0]).reshape(-1, set_size)
    local = np.argsort(key, axis=1, kind="stable")
    perm = (local + (np.arange(n // set_size) * set_size)[:, None]).ravel()
    key0 = key.ravel()[perm]
    xs = x[perm]
    counts = np.empty(n, np.int64)
    empty = np.empty(0, np.int64)
    _sweep_half(key0, xs, set_size, extent, tiling, d_max, counts, empty, empty,
                empty.view(np.float64), False)
    half_ptr = np.zeros(n + 1, np.int64)
    np.cumsum(counts, out=half_ptr[1:])
    half_nbr = np.empty(half_ptr[-1], np.int64)
    half_dist = np.empty(half_ptr[-1], np.float64)
    _sweep_half(key0, xs, set_size, extent, tiling, d_max, counts, half_ptr, half_nbr,
                half_dist, True)
    deg = _full_degrees(n, half_ptr, half_nbr, perm)
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(deg, out=indptr[1:])
    scale = np.asarray(scale_of_degree(deg.reshape(-1, set_size).max(axis=1)), np.float64)
    nbr = np.empty(indptr[-1], np.int64)
    values = np.empty(indptr[-1], np.int64)
    _symmetrize(indptr, set_size, half_ptr, half_nbr, half_dist, perm, nbr, values,
                values.view(np.float64), default, d_max, d_min, alpha, scale)
    return indptr, nbr, values


def _unit_scale(maxdeg):
    return np.ones(len(maxdeg))
