"""The one-set graphs of the compiled schedule: :func:`set_rows` (each pair tested once and
written into both rows, room reserved per row) and :func:`set_graph` hold exactly the edges
and quantized weights of the parallel grid graph, which the other graph tests check against
brute force."""

import numpy as np
import pytest

from sampler import graph
from sampler.weights import d_min_default, quantization_scale, r_max


def _edges(perm, first, last, nbr, q):
    """(sample, neighbour sample, weight) of every edge, sorted."""
    rows = np.concatenate([np.full(b - a, r) for r, (a, b) in enumerate(zip(first, last))]
                          + [np.empty(0, np.int64)]).astype(np.int64)
    at = np.concatenate([np.arange(a, b) for a, b in zip(first, last)]
                        + [np.empty(0, np.int64)]).astype(np.int64)
    edges = np.stack([perm[rows], perm[nbr[at]], q[at]], axis=1)
    return edges[np.lexsort(edges.T[::-1])]


def _check(x, n, tiling, *, extent=None):
    s, dim = x.shape
    d_max = 2 * r_max(dim, n)
    d_min = d_min_default(d_max, n, s, 0.65, 1.5)
    scale = float(quantization_scale(1.0))
    if tiling:
        lo, extent = np.zeros(dim), np.ones(dim) if extent is None else extent
    else:
        lo, extent = x.min(axis=0), np.ptp(x, axis=0)
    perm, indptr, nbr, q = graph.quantized_graph(x, s, lo, extent, tiling, d_max, d_min, 8.0,
                                                 np.full(1, scale))
    want = _edges(perm, indptr[:-1], indptr[1:], nbr, q)
    d2 = graph.squared_threshold(d_max)
    args = (x, extent, tiling, d_max, d2, d_min, 8.0, scale, lo)
    perm, first, last, nbr, q = graph.set_rows(*args)
    assert np.array_equal(np.sort(perm), np.arange(s))
    assert np.all(first[1:] >= last[:-1]) and np.all(last >= first)  # rows do not overlap
    np.testing.assert_array_equal(_edges(perm, first, last, nbr, q), want)
    perm, indptr, nbr, q = graph.set_graph(*args)
    np.testing.assert_array_equal(_edges(perm, indptr[:-1], indptr[1:], nbr, q), want)
    return len(want), first, last


@pytest.mark.parametrize("tiling", [True, False])
@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("m", [12, 64, 320, 2000])
def test_rows_hold_the_grid_graph(dim, m, tiling):
    """Catches a block bound that misses a wrapped or clipped neighbour cell (a row then
    overflows into the next), a pair written into one row only, a wrong weight."""
    x = np.random.default_rng(dim * 10_000 + m).random((m, dim))
    edges, first, last = _check(x, max(1, m // 5), tiling)
    assert m < 64 or edges > 0
    if dim == 3:  # the 27 cells would reserve 6.4 times the edges: listed once and mirrored
        assert np.array_equal(first[1:], last[:-1])


@pytest.mark.parametrize("tiling", [True, False])
def test_three_cells_an_axis_and_a_box_longer_than_wide(tiling):
    """Three cells on an axis, the wrap's -1 and +1 the same distance away: they are still
    distinct cells, counted once each. A box twice as long as wide grids its axes unequally."""
    rng = np.random.default_rng(5)
    x = rng.random((40, 2))
    _check(x, 4, tiling)
    x = rng.random((500, 2)) * [2.0, 1.0]
    _check(x, 100, tiling, extent=np.array([2.0, 1.0]))


def test_clustered_set_falls_back_to_the_exact_rows():
    """A set whose samples crowd one cell would reserve nearly s per row: it gets the exact
    CSR rows instead (no gaps), with the same edges."""
    rng = np.random.default_rng(3)
    x = rng.random((900, 2))
    x[::2] = 0.5 + 1e-4 * rng.random((450, 2))
    _, first, last = _check(x, 180, True)
    assert np.array_equal(first[1:], last[:-1])
    _, first, last = _check(rng.random((320, 2)), 64, True)
    assert np.any(first[1:] > last[:-1])  # uniform: the reserved rows, with room left
    _, first, last = _check(rng.random((5120, 2)), 1024, True)
    assert np.array_equal(first[1:], last[:-1])  # a room of ~280K entries: mirrored
