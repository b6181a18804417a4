"""The compact grid graph of large sets (row offsets, weights recomputed from coordinates)
holds exactly the graph and the weights of the stored one, and the elimination on it selects
what the reference selects."""

import numpy as np
import pytest

import sampler
from sampler import graph as graphs, reference
from sampler.graph import compact as compact_module
from sampler.graph.grid import python_grid_layout, python_grid_sort
from sampler.weights import d_min_default, quantization_scale, r_max


def _parameters(points, set_size, n, tiling):
    """``lo, extent, d_max, d_min, scale`` of eliminating sets of ``set_size`` of ``points``
    to ``n`` with the default weight (the unit cube when tiled, else the points' box)."""
    dim = points.shape[1]
    d_max = 2 * r_max(dim, n)
    d_min = d_min_default(d_max, n, set_size, 0.65, 1.5)
    lo, extent = np.zeros(dim), np.ones(dim)
    if not tiling:
        lo, extent = points.min(axis=0), np.ptp(points, axis=0)
    return lo, extent, d_max, d_min, float(quantization_scale(1.0))


def _graphs(points, set_size, tiling, dim):
    """Stored and compact graphs of ``points`` (K * s, D) with the default weight."""
    lo, extent, d_max, d_min, scale = _parameters(points, set_size, set_size // 3, tiling)
    stored = graphs.quantized_graph(points, set_size, lo, extent, tiling, d_max, d_min, 8.0,
                                    np.full(len(points) // set_size, scale))
    compact = graphs.compact_graph(points, set_size, lo, extent, tiling, d_max, d_min, 8.0, scale)
    return stored, compact, (extent, tiling, d_max, d_min, 8.0, scale)


def _decoded(indptr, nbr, set_size):
    rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    return rows, np.array([graphs.neighbor_row(r, o, set_size) for r, o in zip(rows, nbr)])


@pytest.mark.parametrize("tiling", [True, False])
@pytest.mark.parametrize("dim, set_size, k_sets", [(2, 6000, 2), (3, 4000, 1), (3, 3000, 2)])
def test_compact_graph_is_the_stored_graph(dim, set_size, k_sets, tiling):
    """Same rows, same neighbours (offsets decoded, wrapping in the right set), the row sums
    and every edge's recomputed weight equal to the stored quantized weights. Catches a wrong
    wrap of an offset, a weight recomputed with other floats or another scale, a row sum that
    a rerun of an overflowing chunk counts twice."""
    points = np.random.default_rng(dim).random((k_sets * set_size, dim))
    (perm, indptr, nbr, q), compact, weight_args = _graphs(points, set_size, tiling, dim)
    c_perm, c_indptr, c_nbr, wsum, xt = compact
    np.testing.assert_array_equal(c_perm, perm)
    np.testing.assert_array_equal(c_indptr, indptr)
    assert c_nbr.dtype == np.int16
    rows, decoded = _decoded(c_indptr, c_nbr, set_size)
    np.testing.assert_array_equal(decoded, nbr)
    assert np.all(rows // set_size == decoded // set_size)
    np.testing.assert_array_equal(wsum, np.bincount(rows, q, len(perm)).astype(np.int64))
    again = [graphs.quantized_pair_weight(xt, r, j, *weight_args) for r, j in zip(rows, nbr)]
    np.testing.assert_array_equal(again, q)
    np.testing.assert_array_equal(xt, points[perm].T)


@pytest.mark.parametrize("dim", [4, 6])
def test_no_compact_graph_above_three_dimensions(dim):
    """Above 3D the k-d tree builds every graph: the compact grid graph declines, so that
    ``fast_stage`` falls back to :func:`neighbor_graph`. Catches a 6D stage that takes the
    grid again (the same output, several times slower)."""
    points = np.random.default_rng(dim).random((3000, dim))
    assert graphs.compact_graph(points, 3000, np.zeros(dim), np.ones(dim), True,
                                   2 * r_max(dim, 1000), 0.0, 8.0, 1.0) is None


@pytest.mark.parametrize("tiling", [True, False])
@pytest.mark.parametrize("dim, set_size", [(2, 20000), (3, 8000), (3, 3000)])
def test_offset_bound_holds(dim, set_size, tiling, monkeypatch):
    """The bound that picks int16 offsets is at least every edge's |offset| (with int32
    offsets forced, so nothing is cut). Catches a bound that forgets a wrap or a row of cells."""
    monkeypatch.setattr(compact_module, "_SHORT_OFFSET_MAX", -1)
    points = np.random.default_rng(dim + 10).random((set_size, dim))
    _, compact, _ = _graphs(points, set_size, tiling, dim)
    perm, indptr, nbr, _, _ = compact
    assert nbr.dtype == np.int32
    lo, extent = np.zeros(dim), np.ones(dim)
    if not tiling:
        lo, extent = points.min(axis=0), np.ptp(points, axis=0)
    axes, ncell = python_grid_layout(extent, 2 * r_max(dim, set_size // 3), set_size)
    start, _, _ = compact_module._compact_sort(points, set_size, lo[axes], extent[axes] / ncell,
                                               ncell, axes, np.empty(0, np.int64), 2)
    bound = compact_module._offset_bound(start, int(np.prod(ncell)), ncell, set_size)
    assert 0 < np.abs(nbr).max() <= bound


@pytest.mark.parametrize("wide", [False, True])
@pytest.mark.parametrize("tiling", [True, False])
def test_large_sets_match_the_reference(tiling, wide, monkeypatch):
    """Two sets big enough for the compact path and its parallel rounds, with int16 and with
    int32 offsets: the reference's selection and order. Catches rounds that confuse the
    sets of rows, push a removed sample's weight with the wrong sign or pair, or read the
    eliminated index wrongly from a key."""
    if wide:
        monkeypatch.setattr(compact_module, "_SHORT_OFFSET_MAX", -1)
    points = np.random.default_rng(7).random((2, 20000, 2))
    fast = sampler.eliminate(points, 6000, tiling=tiling, progressive=True)
    np.testing.assert_array_equal(fast, reference.eliminate(points, 6000, tiling=tiling,
                                                            progressive=True))


@pytest.mark.parametrize("tiling", [True, False])
def test_parallel_push_is_the_serial_push(tiling):
    """The push by row blocks of alternating parity (used from 32768 removed samples on, too
    many for a reference run) subtracts exactly what the serial push does, in two sets.
    Catches blocks that skip or repeat removed samples, or split a set at the wrong rows."""
    from sampler import keys, maxima, round_args

    set_size, k_sets = 15000, 2
    points = np.random.default_rng(3).random((k_sets * set_size, 2))
    _, (perm, indptr, nbr, wsum, xt), weight_args = _graphs(points, set_size, tiling, 2)
    bits = keys.key_bits(set_size)
    key = keys.initial_keys(wsum, perm, set_size, bits)
    rows, decoded = _decoded(indptr, nbr, set_size)
    best = np.full(len(key), -1)
    np.maximum.at(best, rows, key[decoded])
    fresh = np.flatnonzero(key > best).astype(np.int32)  # local maxima: pairwise non-adjacent
    extent, tiling, *weight = weight_args
    graph = round_args.offset_graph(indptr, nbr, set_size, xt, extent, tiling)
    parts = maxima.push_parts(graph)
    assert parts >= 4 and len(fresh) > 500
    done = np.zeros(k_sets, np.bool_)
    serial, parallel = key.copy(), key.copy()
    floor = np.zeros(k_sets, np.int64)
    blocker = np.full(len(key), -1, np.int32)
    maxima._push(fresh, 0, len(fresh), graph, round_args.Weight(*weight),
                 round_args.State(serial, blocker, floor, done, set_size, bits))
    maxima._push_parallel(fresh, parts, graph, round_args.Weight(*weight),
                          round_args.State(parallel, blocker, floor, done, set_size, bits))
    assert np.any(serial != key)
    np.testing.assert_array_equal(parallel, serial)


@pytest.mark.parametrize("tiling", [True, False])
@pytest.mark.parametrize("dim, set_size, n",
                         [(2, 30000, 10000), (2, 30000, 27000), (3, 20000, 6000)])
def test_floor_keeps_the_order(dim, set_size, n, tiling):
    """The rounds' floor (keys below it frozen) changes nothing in the removal order: no
    floor, the default floor (well below T: it freezes samples, so fewer are removed) and a
    floor far above T (every set thaws, repeatedly) give the same eliminated samples in the
    same order, two sets at once. Catches a thaw that keeps the frozen keys' stale values or
    activates removed samples, a frozen key that is removed, and a floor that is never set."""
    from sampler import floor, keys, order, round_args

    k_sets = 2
    points = np.random.default_rng(dim + n).random((k_sets * set_size, dim))
    lo, extent, d_max, d_min, scale = _parameters(points, set_size, n, tiling)
    perm, indptr, nbr, wsum, xt = graphs.compact_graph(points, set_size, lo, extent, tiling,
                                                       d_max, d_min, 8.0, scale)
    bits = keys.key_bits(set_size)
    start = keys.initial_keys(wsum, perm, set_size, bits)
    count = set_size - n
    graph = round_args.offset_graph(indptr, nbr, set_size, xt, extent, tiling)
    weight = round_args.Weight(d_max, d_min, 8.0, scale)
    orders, removed = [], []
    for share in (0.0, floor.FLOOR_SHARE, 1e3):
        key = start.copy()
        floor.compact_rounds(key, graph, weight, count, bits, 0, share)
        orders.append(order.removal_order(key, set_size, count, bits, 2))
        removed.append(np.count_nonzero(key >= 0))
    for eliminated, survivors in orders[1:]:
        np.testing.assert_array_equal(eliminated, orders[0][0])
        np.testing.assert_array_equal(survivors, orders[0][1])
    assert removed[1] < removed[0]


def test_removal_order_sorts_the_keys():
    """``removal_order`` (its radix sort) lists each set's ``count`` largest removal keys in
    decreasing order, read as positions, then the rest ascending, for keys of every size
    up to 2**62 and unremoved rows (-1). Catches a digit pass that drops bits, stops before
    the largest key's top digit, or is not stable."""
    from sampler import keys, order

    set_size, count, k_sets = 5000, 3000, 2
    bits = keys.key_bits(set_size)
    rng = np.random.default_rng(11)
    key = np.full(k_sets * set_size, -1, np.int64)
    expected = []
    for k in range(k_sets):
        removed = rng.permutation(set_size)[:count + 700]
        weights = rng.integers(0, 2 ** rng.integers(1, 62 - bits, len(removed)), dtype=np.int64)
        weights[:5] = 0
        key[k * set_size + removed] = (weights << bits) | (set_size - 1 - removed)
        expected.append(removed[np.argsort(-key[k * set_size + removed])][:count])
    eliminated, survivors = order.removal_order(key, set_size, count, bits, 3)
    np.testing.assert_array_equal(eliminated, np.array(expected))
    for k in range(k_sets):
        np.testing.assert_array_equal(survivors[k], np.setdiff1d(np.arange(set_size), expected[k]))


@pytest.mark.parametrize("chunks", [1, 2, 3, 7])
@pytest.mark.parametrize("index", [np.int32, np.int64])
def test_parallel_cell_sort_is_stable(chunks, index):
    """The parallel counting sort of the grid (``_compact_sort``) orders the samples by (set,
    cell) and, within a cell, by index, as a stable sort does, with chunk boundaries inside the
    runs of samples of one cell (3 x 3 cells per set, ~110 samples each); the serial
    ``python_grid_sort`` agrees. Catches chunks scattered out of order, a chunk's samples reversed,
    offsets counted chunk by chunk instead of cell by cell, and wrong sorted cells."""
    rng = np.random.default_rng(5)
    set_size, k_sets = 1000, 2
    points = rng.random((k_sets * set_size, 2))
    lo, width, ncell, axes = np.zeros(2), np.full(2, 1 / 3), np.array([3, 3]), np.array([1, 0])
    grid = np.minimum((points[:, axes] - lo) / width, 2).astype(np.int64)
    cell = np.arange(k_sets * set_size) // set_size * 9 + grid[:, 0] * 3 + grid[:, 1]
    order = np.argsort(cell, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(cell, minlength=9 * k_sets))])
    for got in (compact_module._compact_sort(points, set_size, lo, width, ncell, axes,
                                            np.empty(0, index), chunks),
                python_grid_sort(points, set_size, lo, width, ncell, axes)):
        np.testing.assert_array_equal(got[0], start)
        np.testing.assert_array_equal(got[1], order)
        np.testing.assert_array_equal(got[2], cell[order])


@pytest.mark.parametrize("chunks", [1, 2, 3, 7])
def test_parallel_digit_pass_is_stable(chunks):
    """One parallel radix pass (``_digit_pass_parallel``) moves the keys by their digit and,
    among keys of one digit, keeps their order (chunk boundaries inside those runs: 4 digits
    for 5000 keys), as the serial pass does; the parallel sort of 70000 keys (above the size
    from which it runs) is ``np.sort``. Catches chunks scattered out of order or reversed,
    whose sort is then wrong."""
    from sampler import order

    rng = np.random.default_rng(9)
    source = rng.integers(0, 2**40, 5000) << order._DIGIT_BITS | rng.integers(0, 4, 5000)
    expected = source[np.argsort(source & ((1 << order._DIGIT_BITS) - 1), kind="stable")]
    for passed, rows in ((order._digit_pass_parallel, chunks),
                         (order._digit_pass, 1)):
        target = np.empty_like(source)
        passed(source, target, 0, np.empty((rows, 1 << order._DIGIT_BITS), np.int64))
        np.testing.assert_array_equal(target, expected)
    keys = rng.integers(0, 2 ** rng.integers(1, 62, 70000), dtype=np.int64)
    assert len(keys) >= order._PARALLEL_SORT_MIN
    expected = np.sort(keys)
    np.testing.assert_array_equal(order._sorted_keys(keys, chunks), expected)


@pytest.mark.parametrize("share", [0.0, 0.75])
def test_parallel_rounds_are_the_serial_rounds(share):
    """The rounds with their parallel parts (local maxima and the split of the active list,
    the push, the count of pending removals: each from 32768 samples on) give the removal keys
    of the serial rounds, in two sets of 60000 (7 chunks: boundaries anywhere). Catches a
    chunk's run of fresh, active or pending samples lost or moved out of order, and counts of
    a chunk left out of the stop test."""
    from sampler import floor, keys, round_args

    set_size, k_sets, n = 60000, 2, 20000
    points = np.random.default_rng(4).random((k_sets * set_size, 2))
    lo, extent, d_max, d_min, scale = _parameters(points, set_size, n, True)
    perm, indptr, nbr, wsum, xt = graphs.compact_graph(points, set_size, lo, extent, True,
                                                       d_max, d_min, 8.0, scale)
    bits = keys.key_bits(set_size)
    start = keys.initial_keys(wsum, perm, set_size, bits)
    graph = round_args.offset_graph(indptr, nbr, set_size, xt, extent, True)
    weight = round_args.Weight(d_max, d_min, 8.0, scale)
    removed = []
    for chunks in (0, 7):
        key = start.copy()
        floor.compact_rounds(key, graph, weight, set_size - n, bits, chunks, share)
        removed.append(key)
    assert np.count_nonzero(removed[0] >= 0) > 2 * 32768
    np.testing.assert_array_equal(removed[1], removed[0])


@pytest.mark.parametrize("chunks", [2, 7])
def test_parallel_pending_count_is_the_serial_count(chunks):
    """The count of pending removals in parallel chunks (from 32768 pending on) counts, keeps
    (in order) and marks done what the serial count does and what its definition says: a key
    counts when it is above its set's live maximum; a set is done at ``count``. Catches a
    chunk's counts left out, kept runs lost or reordered, and sets marked done wrongly."""
    from sampler import rounds_numba

    rng = np.random.default_rng(6)
    set_size, k_sets = 30000, 3
    key = rng.integers(0, 2**40, k_sets * set_size)
    removed = rng.random(len(key)) < 0.6
    key[removed] = ~key[removed]
    pending = np.flatnonzero(removed).astype(np.int32)
    assert len(pending) >= 32768
    live_max = np.array([2**39, 2**39 + 2**38, 2**38])
    above = ~key[pending] > live_max[pending // set_size]
    counted = np.array([5, 0, 0]) + np.bincount(pending[above] // set_size, minlength=k_sets)
    count = counted[0]  # set 0 gets done, set 1 (fewer above) not, set 2 was done
    assert counted[1] < count
    for rows in (0, chunks):
        got, tally, done = pending.copy(), np.array([5, 0, 0]), np.array([False, False, True])
        kept, finished = rounds_numba._count_pending(got, len(got), key, live_max, tally, count,
                                                     done, set_size, rows,
                                                     np.empty(max(1, rows), np.int64))
        np.testing.assert_array_equal(got[:kept], pending[~above])
        np.testing.assert_array_equal(tally, counted)
        np.testing.assert_array_equal(done, [True, False, True])
        assert finished


@pytest.mark.parametrize("key_max, k_sets, n", [(0, 1, 3 * 10**6), (1, 1, 3 * 10**6),
                                                (65535, 1, 3 * 10**6), (65536, 1, 3 * 10**6),
                                                (2**40 + 123, 1, 3 * 10**6), (2**40, 3, 90000),
                                                (2**62 - 1, 5, 10**7), (12345, 70000, 10**7),
                                                (2**40, 1, 20000), (2**40, 2, 7)])
def test_key_bins_hold_every_key(key_max, k_sets, n):
    """Every key up to ``key_max`` falls in one of the bins, as many bins as the budget allows
    (at most 2**16 in all, one per 8 samples) and no coarser than they need (a bin wider than
    needed only weakens the bound)."""
    from sampler import rounds_numba

    shift, bins = rounds_numba._key_bins(np.int64(key_max), k_sets, n)
    budget = min(rounds_numba._KEY_BINS, n // 8)
    assert key_max >> shift < bins
    assert shift == 0 or key_max >> (shift - 1) >= bins
    assert bins * k_sets <= budget or bins == 1
    assert bins * 2 * k_sets > budget


def test_count_waits_only_where_no_set_can_finish():
    """The rounds skip the count of pending removals only where no set not done has
    ``count`` removed keys in its live maximum's bin or above: never where the count
    itself would finish a set (keys above the live maximum inside its bin included), and
    always where only keys below that bin would make ``count`` (the old test, ``count``
    removals in all, counted every round). Catches the live maximum's own bin left out,
    done sets or sets without a live maximum (-1) taken wrongly, and no skipping at all."""
    from sampler import rounds_numba

    rng = np.random.default_rng(11)
    k_sets, count = 3, 50
    shift, bins = rounds_numba._key_bins(np.int64(2**40), k_sets, 10**6)
    removed = [rng.integers(0, 2**40, 400) for _ in range(k_sets)]
    removed_bins = np.zeros((k_sets, bins), np.int64)
    for k, keys in enumerate(removed):
        np.add.at(removed_bins[k], keys >> shift, 1)

    def may_finish(live_max, done):
        return rounds_numba._may_finish(removed_bins, shift, np.array(live_max, np.int64),
                                        np.array(done), count)

    def above(k, value):  # what the count would count: removed keys above the live maximum
        return int(np.sum(removed[k] > value))

    not_done = [False] * k_sets
    # Set 0's live maximum just below its 50th largest removed key, in the same bin.
    top = np.sort(removed[0])[::-1]
    live = top[count - 1] - 1
    assert top[count - 1] >> shift == live >> shift and above(0, live) >= count
    high = [live, 2**41, 2**41]  # sets 1 and 2: nothing above their live maximum
    assert may_finish(high, not_done)
    assert not may_finish(high, [True, False, False])  # set 0 done: nothing can finish
    # Every set's live maximum above all but 49 of its removed keys, a bin below the 50th:
    # 400 removed keys in each set, but the count would finish none.
    lows = [((np.sort(keys)[::-1][count - 1] >> shift) + 1) << shift for keys in removed]
    assert all(above(k, lows[k]) < count for k in range(k_sets))
    assert not may_finish(lows, not_done)
    # No live maximum (-1: every live key frozen): every removed key counts.
    assert may_finish([lows[0], -1, lows[2]], not_done)
    assert not may_finish([lows[0], -1, lows[2]], [False, True, False])
