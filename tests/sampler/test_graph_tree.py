"""The k-d tree graph above 3D has exactly the pairs, distances and weights of the brute
force formula (scipy's pairs, distances summed axis by axis as everywhere).

Bugs each case catches: a box bound above a pair's true float distance (a pair lost, at a
tie or across the wrap), a wrong minimum-image bound (tiled pairs across the faces lost), the
last, short block of a set or an empty leaf mishandled (tiny and odd set sizes), pairs across
sets, lost or doubled pairs where a chunk's region overflows (clusters: degrees far above the
probed ones), a wrong quantized weight, and the serial path (``set_graph``) differing.
Each pair is tested once and written into both rows: every row must list its neighbours in
increasing row order (the order of the tree's leaves, which the rounds and their outputs were
pinned with), which catches a mirror that writes a row's own pairs before those from lower
rows.
"""

import numpy as np
import pytest

from sampler import r_max
from sampler.graph import neighbor_graph, quantized_graph, set_graph, squared_threshold
from sampler.graph.tree import _spread_order
from sampler.reference import candidate_pairs
from sampler.weights import default_weight_scalar, quantization_scale


def _box(x, tiling):
    dim = x.shape[-1]
    if tiling:
        return np.zeros(dim), np.ones(dim)
    flat = x.reshape(-1, dim)
    return flat.min(axis=0), np.ptp(flat, axis=0)


def _expected(x, set_size, lo, extent, tiling, d_max):
    """Sorted (i, j, d) of all ordered pairs within d_max, flat indices, set by set."""
    rows, cols, dists = [], [], []
    for k in range(x.shape[0] // set_size):
        i, j, d = candidate_pairs(x[k * set_size:(k + 1) * set_size], lo, extent, tiling, d_max)
        rows += [i + k * set_size, j + k * set_size]
        cols += [j + k * set_size, i + k * set_size]
        dists += [d, d]
    i, j, d = (np.concatenate(a) for a in (rows, cols, dists))
    order = np.lexsort((j, i))
    return i[order], j[order], d[order]


def _edges(perm, indptr, nbr, values):
    i = perm[np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))]
    j = perm[nbr]
    order = np.lexsort((j, i))
    return i[order], j[order], values[order]


def _assert_rows_ascending(indptr, nbr):
    rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    same_row = rows[1:] == rows[:-1]
    assert np.all(np.diff(nbr.astype(np.int64))[same_row] > 0)


def _check(x, set_size, tiling, d_max):
    lo, extent = _box(x, tiling)
    want_i, want_j, want_d = _expected(x, set_size, lo, extent, tiling, d_max)
    perm, indptr, nbr, dist = neighbor_graph(x, set_size, lo, extent, tiling, d_max)
    assert np.array_equal(np.sort(perm), np.arange(len(x)))
    _assert_rows_ascending(indptr, nbr)
    i, j, d = _edges(perm, indptr, nbr, dist)
    np.testing.assert_array_equal(i, want_i)
    np.testing.assert_array_equal(j, want_j)
    np.testing.assert_array_equal(d, want_d)  # the same floats, not close ones
    d_min, alpha, scale = 0.3 * d_max, 8.0, quantization_scale(1.0)
    n_sets = len(x) // set_size
    perm, indptr, nbr, quantized = quantized_graph(x, set_size, lo, extent, tiling, d_max, d_min,
                                                   alpha, np.full(n_sets, scale))
    _assert_rows_ascending(indptr, nbr)
    i, j, q = _edges(perm, indptr, nbr, quantized)
    np.testing.assert_array_equal(i, want_i)
    np.testing.assert_array_equal(j, want_j)
    want_q = [np.rint(default_weight_scalar(v, d_max, d_min, alpha) * scale) for v in want_d]
    np.testing.assert_array_equal(q, np.array(want_q, np.int32))
    if n_sets == 1:  # the serial path of the one-call schedule
        perm, indptr, nbr, quantized = set_graph(x, extent, tiling, d_max,
                                                 squared_threshold(d_max), d_min, alpha, scale,
                                                 lo)
        _assert_rows_ascending(indptr, nbr)
        i, j, q = _edges(perm, indptr, nbr, quantized)
        np.testing.assert_array_equal(i, want_i)
        np.testing.assert_array_equal(q, np.array(want_q, np.int32))
    return len(i)


@pytest.mark.parametrize("dim", [4, 5, 6])
@pytest.mark.parametrize("m", [1, 2, 15, 16, 17, 100, 3000])
@pytest.mark.parametrize("tiling", [True, False])
def test_random_sets(dim, m, tiling):
    x = np.random.default_rng(dim * 1000 + m).random((m, dim))
    _check(x, m, tiling, 2 * r_max(dim, max(1, m // 3)))


@pytest.mark.parametrize("tiling", [True, False])
def test_several_sets(tiling):
    x = np.random.default_rng(1).random((3 * 700, 6))
    assert _check(x, 700, tiling, 2 * r_max(6, 230)) > 0


@pytest.mark.parametrize("tiling", [True, False])
def test_clusters_overflow_the_probed_degrees(tiling):
    rng = np.random.default_rng(2)
    x = rng.random((6000, 5))
    x[::7] = 0.5 + 1e-3 * rng.random((len(x[::7]), 5))  # one dense cluster among sparse points
    x[3::11] = 1e-4 * rng.random((len(x[3::11]), 5))  # another at a corner (wraps when tiled)
    assert _check(x, len(x), tiling, 2 * r_max(5, 2000)) > 0


@pytest.mark.parametrize("tiling", [True, False])
def test_lattice_ties_and_faces(tiling):
    """A 5**4 lattice in [0, 1]^4 (faces included) with d_max exactly its spacing: every pair
    at distance d_max is a tie the bounds must not cut; when tiled, x = 0 and x = 1 coincide."""
    axis = np.linspace(0.0, 1.0, 5)
    x = np.stack(np.meshgrid(*[axis] * 4, indexing="ij"), -1).reshape(-1, 4)
    x = np.concatenate([x, x[:40]])  # duplicates: distance 0
    assert _check(x, len(x), tiling, 0.25) > len(x)


def test_block_whose_only_hit_is_a_tie():
    """Two leaf blocks along x_0; sample 0 is exactly d_max (its squared distance equal to the
    threshold) from the one sample of the far block within reach, every other sample of that
    block is farther: the block test must keep a block whose nearest sample is a tie (a
    block skipped when its least squared distance is not below the threshold loses it)."""
    t = 0.3  # squared_threshold(sqrt(t * t)) == t * t: the tie is at the threshold itself
    d_max = float(np.sqrt(t * t))
    assert squared_threshold(d_max) == t * t
    near = np.zeros((16, 4))
    near[:, 1] = np.arange(16) * 1e-3  # all but sample 0 just beyond d_max of the far sample
    far = np.zeros((16, 4))
    far[:, 0] = t + 0.3
    far[0, 0] = t
    x = np.concatenate([near, far])
    assert _check(x, len(x), False, d_max) > 0


@pytest.mark.parametrize("tasks", [1, 2, 3, 7, 64, 94, 128, 1000])
def test_spread_order_spans_the_tasks(tasks):
    """The parallel tasks' order is a permutation (a lost or doubled task loses or doubles
    rows), and each half of it holds tasks from both halves of the rows (a thread given the
    first half of the rows would get most of the pairs)."""
    order = _spread_order(tasks)
    np.testing.assert_array_equal(np.sort(order), np.arange(tasks))
    if tasks >= 4:
        for half in (order[:tasks // 2], order[tasks // 2:]):
            low = np.count_nonzero(half < tasks // 2)
            assert abs(low - len(half) / 2) <= 1
