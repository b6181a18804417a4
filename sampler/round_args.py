"""The grouped arguments of the round kernels: numba named tuples, each built by one helper.

The tuples are flat (no tuple inside a tuple): numba's parallel loops do not take nested ones.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

# The default pair weight's parameters (:func:`sampler.graph.quantized_pair_weight`): the
# graphs' tuple, so that both layers pass one type.
from .graph.primitives import Weight

#: A CSR graph of the rounds: row r's edges ``indptr[r]..indptr[r+1]-1``. Either ``nbr`` holds
#: row numbers and ``q_transposed[e]`` what row r contributes to ``nbr[e]`` (``relative`` 0),
#: or the graph is compact (:func:`sampler.graph.compact_graph`: ``relative`` the set
#: size, ``nbr`` offsets, see :func:`~sampler.graph.neighbor_row`) and the contributions
#: are recomputed from the transposed coordinates ``xt`` in the box ``extent`` (``tiling``).
Graph = namedtuple("Graph", ["indptr", "nbr", "q_transposed", "relative", "xt", "extent",
                             "tiling"])

#: The rounds' state: per row its ``key`` (removed: ``~key < 0``) and ``blocker`` (the last
#: neighbour that beat it, -1: none), per set its ``floor`` (keys below it are frozen) and
#: whether it is ``done``; ``set_size`` rows a set, ``bits`` index bits a key.
State = namedtuple("State", ["key", "blocker", "floor", "done", "set_size", "bits"])


@njit(cache=True)
def row_graph(indptr, nbr, q_transposed):
    """:data:`Graph` of row numbers ``nbr`` with the contributions ``q_transposed``."""
    return Graph(indptr, nbr, q_transposed, 0, np.empty((0, 0)), np.empty(0), False)


@njit(cache=True)
def offset_graph(indptr, nbr, set_size, xt, extent, tiling):
    """:data:`Graph` of a compact graph: offsets ``nbr`` within sets of ``set_size`` rows, the
    contributions recomputed from ``xt`` (D, n) in the box ``extent``."""
    return Graph(indptr, nbr, np.empty(0, np.int32), set_size, xt, extent, tiling)


__all__ = ["Graph", "State", "Weight", "offset_graph", "row_graph"]
