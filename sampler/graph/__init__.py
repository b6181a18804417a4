"""Fixed-radius neighbour graphs for sample elimination (numba).

A graph holds every ordered pair (i, j), i != j, of samples of the same set whose distance is
at most ``d_max`` (:mod:`.primitives` says which floats). Several sets (rows k*s ... k*s + s - 1
of ``points`` form set k) share one graph; samples of different sets are never neighbours.
The graph's rows are the samples in a spatially coherent order, which keeps the elimination
rounds' memory accesses local. One entry point per output kind:

- :func:`neighbor_graph`: row numbers and distances;
- :func:`quantized_graph`: row numbers and quantized default weights;
- :func:`compact_graph`: row offsets and per-row weight sums (the grid only);
- :func:`set_rows`, :func:`set_graph`: one set's graph, serially, from compiled code.

The builders, one module each over :mod:`.primitives`: the uniform grid (:mod:`.grid`, 1D-3D
where some axis has 3 cells of side >= d_max), the sweep along x_0 (:mod:`.sweep`, where none
has), the k-d tree (:mod:`.tree`, above :data:`GRID_MAX_DIM` dimensions), the grid's compact
form (:mod:`.compact`) and the per-set rows (:mod:`.rows`).
"""

from __future__ import annotations

import numpy as np

from .compact import compact_graph
from .grid import GRID_MAX_DIM, Grid, python_grid_csr, python_grid_layout, python_grid_sort
from .primitives import (Distances, Quantized, max_degree, move_left, neighbor_row,
                         parallel_chunks, quantized_pair_weight, sort_chunks, space,
                         squared_threshold, stable_offsets, weight)
from .rows import set_graph, set_rows
from .sweep import python_sweep_graph
from .tree import python_tree_graph

__all__ = [
    "GRID_MAX_DIM", "compact_graph", "max_degree", "move_left", "neighbor_graph", "neighbor_row",
    "parallel_chunks", "quantized_graph", "quantized_pair_weight", "set_graph", "set_rows",
    "sort_chunks", "squared_threshold", "stable_offsets",
]


def neighbor_graph(points: np.ndarray, set_size: int, lo: np.ndarray, extent: np.ndarray,
                   tiling: bool, d_max: float):
    """CSR graph of all ordered pairs within ``d_max`` (same set only), with distances.

    Parameters
    ----------
    points : (n, D) samples, set k in rows ``k * set_size ...``.
    set_size : samples per set.
    lo, extent : the box (the tiling period, or any box holding the samples).
    tiling : whether distances wrap around the box.
    d_max : the neighbour radius.

    Returns
    -------
    ``(perm, indptr, nbr, dist)``: row r of the graph is sample ``perm[r]`` (``perm`` keeps
    the sets in order), ``nbr`` holds row numbers (int32) and ``dist`` the distances.
    """
    return _graph(points, set_size, lo, extent, tiling, d_max, None)


def quantized_graph(points: np.ndarray, set_size: int, lo: np.ndarray, extent: np.ndarray,
                    tiling: bool, d_max: float, d_min: float, alpha: float, scale: np.ndarray):
    """CSR graph of all ordered pairs within ``d_max`` (same set only), with quantized
    default weights.

    Parameters
    ----------
    points, set_size, lo, extent, tiling, d_max : as for :func:`neighbor_graph`.
    d_min, alpha : the default weight's other parameters.
    scale : (K,) the quantization scale of every set.

    Returns
    -------
    ``(perm, indptr, nbr, quantized)``: rows, ``perm``, ``indptr`` and ``nbr`` as from
    :func:`neighbor_graph`; ``quantized`` (int32) holds ``rint(w_ij * scale[set])``.
    """
    return _graph(points, set_size, lo, extent, tiling, d_max,
                  weight(d_max, d_min, alpha, scale))


def _graph(points, set_size, lo, extent, tiling, d_max, w):
    """The graph of the builder that fits, with distances where ``w`` is None, else with the
    quantized weights of :data:`~.primitives.Weight` ``w``."""
    x = np.ascontiguousarray(points, dtype=np.float64)
    where = space(extent, tiling, d_max, set_size)
    if x.shape[1] > GRID_MAX_DIM:
        return python_tree_graph(x, where, w, parallel_chunks())
    axes, ncell = python_grid_layout(where.extent, d_max, set_size)
    if not axes.size:
        return python_sweep_graph(x, lo, where, float(d_max), w, parallel_chunks())
    start, perm, cell_of = python_grid_sort(x, set_size, lo[axes], where.extent[axes] / ncell,
                                            ncell, axes)
    indptr = np.zeros(x.shape[0] + 1, np.int64)
    if w is None:
        sink = Distances(indptr[1:], np.empty(0, np.int32), np.empty(0, np.float64))
    else:
        sink = Quantized(indptr[1:], np.empty(0, np.int32), np.empty(0, np.int32))
    sink = python_grid_csr(Grid(np.ascontiguousarray(x[perm].T), cell_of, start, ncell), where,
                           w, sink, parallel_chunks())
    return perm, indptr, sink.nbr, sink[2]
