"""The grid's graph for the default weight in compact form (numba): neighbours as offsets
within their set (int16 where every offset fits) and one weight sum per row instead of a
weight per edge; :func:`~.primitives.quantized_pair_weight` recomputes any edge's weight from
the coordinates. Built on the grid (:mod:`.grid`): the same rows, stored another way.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .grid import (GRID_MAX_DIM, Grid, grid_sort_parallel, layout, python_grid_csr,
                   python_grid_layout)
from .primitives import Offsets, parallel_chunks, sort_chunks, space, weight

__all__ = ["compact_graph"]

_SHORT_OFFSET_MAX = 32767  # compact graphs store offsets up to this bound as int16


def compact_graph(points: np.ndarray, set_size: int, lo: np.ndarray, extent: np.ndarray,
                  tiling: bool, d_max: float, d_min: float, alpha: float, scale: float):
    """The grid's graph for the default weight without per-edge weights, or None above
    :data:`~.grid.GRID_MAX_DIM` dimensions and where the grid finds no axes (the other
    builders hold per-edge weights).

    Parameters
    ----------
    points, set_size, lo, extent, tiling, d_max : as for :func:`sampler.graph.neighbor_graph`.
    d_min, alpha : the default weight's other parameters.
    scale : the quantization scale of every set (one float).

    Returns
    -------
    ``(perm, indptr, nbr, wsum, xt)`` or None: row r of the graph is sample ``perm[r]``,
    ``indptr`` its CSR offsets (int32 where they fit), ``nbr`` the neighbours as offsets
    (:func:`~.primitives.offset`; int16 where :func:`_offset_bound` allows, else int32),
    ``wsum[r]`` the sum over row r of ``rint(w_ij * scale)`` and ``xt`` (D, n) the coordinates
    of the rows. Per edge that is 2 bytes instead of the 8 of a row number and a weight.
    """
    x = np.ascontiguousarray(points, dtype=np.float64)
    if x.shape[1] > GRID_MAX_DIM:
        return None
    axes, ncell = python_grid_layout(extent, d_max, set_size)
    if not axes.size:
        return None
    width = extent[axes] / ncell
    # Row numbers fit int32 (half the memory) where there are fewer than 2**31 samples.
    start, perm, cell_of = _compact_sort(x, set_size, lo[axes], width, ncell, axes,
                                         np.empty(0, np.int32 if x.shape[0] < 2**31 else np.int64),
                                         sort_chunks())
    xt = _gather_transposed(x, perm)
    wide = _offset_bound(start, int(np.prod(ncell)), ncell, set_size) > _SHORT_OFFSET_MAX
    indptr = np.zeros(x.shape[0] + 1, np.int64)
    sink = Offsets(indptr[1:], np.empty(0, np.int32 if wide else np.int16),
                   np.empty(x.shape[0], np.int64))
    sink = python_grid_csr(Grid(xt, cell_of, start, ncell), space(extent, tiling, d_max, set_size),
                        weight(d_max, d_min, alpha, np.full(x.shape[0] // set_size, scale)),
                        sink, parallel_chunks())
    del cell_of, start
    if indptr[-1] < 2**31:
        indptr = indptr.astype(np.int32)
    return perm, indptr, sink.nbr, sink.wsum, xt


# Python calls it, compiled functions its callee: numba 0.68 fails to box the arrays of a
# cached function that was loaded as the callee of another one first.
@njit(cache=True)
def _compact_sort(x, set_size, lo, width, ncell, axes, index_like, chunks):
    """:func:`~.grid.grid_sort_parallel`."""
    return grid_sort_parallel(x, layout(lo, width, ncell, axes, set_size), index_like, chunks)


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
    """A bound on |:func:`~.primitives.offset`| of the grid's edges: p's neighbours lie in
    cells whose row-major ids, cyclically in the set, differ from p's by at most
    ``B = 3 stride_0`` (axis 0 moves one row of cells; a wrap on a later axis g moves less
    than ``stride_{g-1}``, and these sum to less than ``2 stride_0``): the most samples in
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
