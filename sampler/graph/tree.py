"""The neighbour graph above 3D: a k-d tree of leaf blocks (numba).

The same graph as the grid and the sweep (every ordered pair within ``d_max`` in the same set,
the same distance floats, so the same edges and weights), found without cells: in 5D-6D
``d_max`` is a third of the box, and the cells around a sample (of any width) hold many times
more samples than its neighbours, in short runs.

Each set's samples are split at the median of the axis of largest spread, level by level,
into blocks of :data:`LEAF_SIZE` samples (the last one of a set shorter): a balanced tree in
heap order whose leaves hold one block or none, so every node's samples are one contiguous
range. Every node keeps the tight bounding box of its samples. The candidate leaves of a
query node (:data:`GROUP_LEVELS` above the leaves) are those whose box lies within ``d_max`` of
its box (one walk of the tree per query node); each of its samples bounds its distance to all
of their boxes at once (a loop that vectorizes) and tests the samples of the leaves within
``d_max``, a whole block at a time (coordinates padded with infinity, a loop of fixed length).
Each pair is tested once, from its lower row: a query node walks only the leaves from its
first on, a sample tests only the samples after it, and every hit is written into both rows
(:func:`~.primitives.mirror_pairs`). Distances are symmetric to the bit
(``fl(a - b) = -fl(b - a)``), and so are the default weights; every row lists its neighbours
in increasing row order, as when each row tested all its candidates.

Bounds are exact, without margins: with ``x`` in ``[lo, hi]`` and ``y`` in ``[lo', hi']``,
``fl(y - x) >= fl(lo' - hi)`` (rounding is monotone), so every per-axis gap, its square and
their sum in axis order are at most the floats of the true distance, ``t_a = |x_a - y_a|`` and
``min(t_a, L_a - t_a)`` when tiling (whose lower bound over two intervals is the smaller of the
least ``t`` and ``L`` less the largest ``t``).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from .primitives import (add_axis_squares, chunk_regions, edge_value, mirror_pairs,
                         prefix_summed, settle, sink_for, sink_with)

__all__ = ["GROUP_LEVELS", "LEAF_SIZE", "Tree", "build_trees", "python_tree_graph", "tree_depth",
           "tree_graph"]

#: Samples per leaf block: one sample's test against a block costs about as much as its
#: box bound and loop set-up; larger blocks test more far samples.
LEAF_SIZE = 16
#: Levels above the leaves of the query nodes, whose samples share one walk of the tree.
GROUP_LEVELS = 1
# Every this many query nodes of a chunk, one counts its pairs to size the chunk's region.
_PROBE_STRIDE = 16

#: The trees of all sets: ``xt`` (D, n) the coordinates in leaf order, transposed; ``xb``
#: (D, K B LEAF_SIZE) the same, set k's block c from (k B + c) LEAF_SIZE on, padded with
#: infinity (never within d_max); ``lo``/``hi`` the nodes' boxes (:func:`build_trees`);
#: ``depth`` the levels of each set's tree; ``node_rows`` the first row of every query node
#: (node t: node t mod 2**level of level depth - GROUP_LEVELS of set t // 2**level's tree),
#: then n.
Tree = namedtuple("Tree", ["xt", "xb", "lo", "hi", "depth", "node_rows"])
# One query node's buffers: its candidate leaves' blocks and boxes, the walk's stack, one
# sample's box bounds and near blocks, one block's squared distances and hits.
_Scratch = namedtuple("_Scratch", ["leaves", "box_lo", "box_hi", "stack", "stack_level",
                                   "bound2", "near", "acc", "cand", "cand_d2"])


@njit(cache=True)
def tree_depth(set_size):
    """Levels L of a set's tree: the smallest L with 2**L >= ceil(s / LEAF_SIZE) blocks."""
    blocks = (set_size + LEAF_SIZE - 1) // LEAF_SIZE
    depth = 0
    while (1 << depth) < blocks:
        depth += 1
    return depth


@njit(cache=True, inline="always")
def _range_bounds(x, perm, a, b, ax):
    """Lowest and highest coordinate ``ax`` of the samples ``perm[a:b]``."""
    low = np.inf
    high = -np.inf
    for r in range(a, b):
        v = x[perm[r], ax]
        low = min(low, v)
        high = max(high, v)
    return low, high


@njit(cache=True, inline="always")
def _start(t, level, set_size):
    """The first row of node t mod 2**level of level ``level`` of set t // 2**level's tree
    (or the end of that set for the node after its last): node j holds the blocks from
    floor(j B / 2**level) on (B blocks), so children split their parent's range."""
    k = t >> level
    j = t - (k << level)
    blocks = (set_size + LEAF_SIZE - 1) // LEAF_SIZE
    return k * set_size + min(set_size, LEAF_SIZE * ((j * blocks) >> level))


@njit(cache=True, inline="always")
def _end(t, level, set_size):
    """The row after the last of node t (as for :func:`_start`)."""
    if (t + 1) % (1 << level):
        return _start(t + 1, level, set_size)
    return ((t >> level) + 1) * set_size


@njit(cache=True, inline="always")
def _bound(a, b, lo, hi, extent, tiling, d2_max):
    """Whether the boxes lo[a]..hi[a] and lo[b]..hi[b] may hold a pair within d_max: the
    squared distance's lower bound, summed in axis order, is at most ``d2_max``."""
    acc = 0.0
    for ax in range(lo.shape[1]):
        near = max(lo[b, ax] - hi[a, ax], lo[a, ax] - hi[b, ax], 0.0)
        if tiling:
            far = max(hi[b, ax] - lo[a, ax], hi[a, ax] - lo[b, ax])
            near = min(near, extent[ax] - far)
        acc += near * near
        if acc > d2_max:
            return False
    return True


@njit(cache=True)
def _select(keys, idx, kth):
    """Reorder ``keys`` and ``idx`` alike so that keys[:kth] <= keys[kth] <= keys[kth + 1:]
    (quickselect, Hoare partition around the median of three)."""
    left = 0
    right = keys.shape[0] - 1
    while right > left:
        a = keys[left]
        b = keys[(left + right) // 2]
        c = keys[right]
        pivot = max(min(a, b), min(max(a, b), c))
        i = left
        j = right
        while i <= j:
            while keys[i] < pivot:
                i += 1
            while keys[j] > pivot:
                j -= 1
            if i <= j:
                keys[i], keys[j] = keys[j], keys[i]
                idx[i], idx[j] = idx[j], idx[i]
                i += 1
                j -= 1
        if kth <= j:
            right = j
        elif kth >= i:
            left = i
        else:
            break


@njit(cache=True, parallel=True)
def _split(x, perm, set_size, depth):
    """Sort ``perm`` into the leaves level by level: each split puts the smaller coordinates
    of the axis of largest spread first (any split gives the same graph: the boxes are those
    of the samples each node ends up with)."""
    for level in range(depth):
        for t in prange((x.shape[0] // set_size) << level):
            a = _start(t, level, set_size)
            b = _end(t, level, set_size)
            mid = _start(2 * t + 1, level + 1, set_size)
            if mid <= a or mid >= b:
                continue
            best = 0
            spread = -1.0
            for ax in range(x.shape[1]):
                low, high = _range_bounds(x, perm, a, b, ax)
                if high - low > spread:
                    spread = high - low
                    best = ax
            keys = np.empty(b - a)
            for r in range(a, b):
                keys[r - a] = x[perm[r], best]
            _select(keys, perm[a:b], mid - a)


@njit(cache=True, parallel=True)
def build_trees(x, set_size, depth):
    """Sort the samples of each set into the leaves of its tree; returns ``(perm, lo, hi)``:
    ``perm`` the samples in leaf order (sets kept in order), ``lo``/``hi`` (K * nodes, D) the
    bounding box of each node (set k's nodes from k * (2**(depth + 1) - 1) on, heap order:
    node j of level l at 2**l - 1 + j, its samples from :func:`_start`); an empty leaf's box
    is empty (lo = inf, hi = -inf)."""
    n, dim = x.shape
    n_sets = n // set_size
    nodes = (1 << (depth + 1)) - 1
    perm = np.arange(n)
    _split(x, perm, set_size, depth)
    lo = np.empty((n_sets * nodes, dim))
    hi = np.empty((n_sets * nodes, dim))
    first_leaf = (1 << depth) - 1
    for t in prange(n_sets << depth):
        node = (t >> depth) * nodes + first_leaf + (t & ((1 << depth) - 1))
        a = _start(t, depth, set_size)
        b = _end(t, depth, set_size)
        for ax in range(dim):
            lo[node, ax], hi[node, ax] = _range_bounds(x, perm, a, b, ax)
    for k in prange(n_sets):
        for node in range(first_leaf - 1, -1, -1):
            left = k * nodes + 2 * node + 1
            for ax in range(dim):
                lo[k * nodes + node, ax] = min(lo[left, ax], lo[left + 1, ax])
                hi[k * nodes + node, ax] = max(hi[left, ax], hi[left + 1, ax])
    return perm, lo, hi


@njit(cache=True)
def _scratch(depth, dim):
    """Empty :data:`_Scratch` buffers for trees of ``depth`` levels in ``dim`` dimensions."""
    return _Scratch(np.empty(1 << depth, np.int64), np.empty((dim, 1 << depth)),
                    np.empty((dim, 1 << depth)), np.empty(depth + 2, np.int64),
                    np.empty(depth + 2, np.int64), np.empty(1 << depth),
                    np.empty(1 << depth, np.int64), np.empty(LEAF_SIZE),
                    np.empty(LEAF_SIZE, np.int64), np.empty(LEAF_SIZE))


@njit(cache=True)
def _candidate_leaves(t, tree, space, s):
    """The leaves from query node t's first on whose boxes lie within d_max of its box: their
    blocks into ``s.leaves``, their boxes into ``s.box_lo``/``s.box_hi``; returns how
    many. Node j of level l holds the leaves from j 2**(depth - l) to
    (j + 1) 2**(depth - l) - 1."""
    depth = tree.depth
    group = min(GROUP_LEVELS, depth)
    level = depth - group
    first_leaf = (1 << depth) - 1
    blocks = (space.set_size + LEAF_SIZE - 1) // LEAF_SIZE
    k = t >> level
    base = k * ((1 << (depth + 1)) - 1)
    query = base + (1 << level) - 1 + (t - (k << level))
    first = (t - (k << level)) << group
    found = 0
    s.stack[0] = 0
    s.stack_level[0] = 0
    top = 1
    while top > 0:
        top -= 1
        node = s.stack[top]
        node_level = s.stack_level[top]
        if (node + 2 - (1 << node_level)) << (depth - node_level) <= first:
            continue
        if not _bound(query, base + node, tree.lo, tree.hi, space.extent, space.tiling,
                      space.d2_max):
            continue
        if node >= first_leaf:
            s.leaves[found] = ((node - first_leaf) * blocks) >> depth  # its block
            for ax in range(tree.lo.shape[1]):
                s.box_lo[ax, found] = tree.lo[base + node, ax]
                s.box_hi[ax, found] = tree.hi[base + node, ax]
            found += 1
        else:
            s.stack[top] = 2 * node + 2
            s.stack[top + 1] = 2 * node + 1
            s.stack_level[top] = node_level + 1
            s.stack_level[top + 1] = node_level + 1
            top += 2
    return found


@njit(cache=True, inline="always")
def _near_blocks(p, found, tree, space, s):
    """The candidate blocks (:func:`_candidate_leaves`) whose boxes lie within d_max of
    sample p, from p's own block on, into ``s.near``; returns how many. The bounds of all
    boxes at once, axis by axis (the loop vectorizes)."""
    s.bound2[:found] = 0.0
    for ax in range(tree.xt.shape[0]):
        xp = tree.xt[ax, p]
        span = space.extent[ax]
        for c in range(found):
            gap = max(s.box_lo[ax, c] - xp, xp - s.box_hi[ax, c], 0.0)
            if space.tiling:
                gap = min(gap, span - max(s.box_hi[ax, c] - xp, xp - s.box_lo[ax, c]))
            s.bound2[c] += gap * gap
    own = (p % space.set_size) // LEAF_SIZE  # p's block: only q > p from it on
    n_near = 0
    for c in range(found):
        s.near[n_near] = s.leaves[c]
        n_near += (s.bound2[c] <= space.d2_max) & (s.leaves[c] >= own)
    return n_near


@njit(cache=True, inline="always")
def _block_hits(p, q0, slot, tree, space, s):
    """The samples q > p of the block of rows q0.. (at ``slot`` in ``tree.xb``) within d_max
    of p: their rows into ``s.cand``, their squared distances (summed in axis order, the same
    floats as everywhere) into ``s.cand_d2``; returns how many."""
    acc = s.acc
    for ax in range(tree.xt.shape[0]):
        add_axis_squares(acc, tree.xb[ax], tree.xt[ax, p], slot, LEAF_SIZE, space.extent[ax],
                         space.tiling, ax == 0)
    low = acc[0]
    for i in range(1, LEAF_SIZE):
        low = min(low, acc[i])
    if low > space.d2_max:  # most blocks: no hit, nothing to compact
        return 0
    hits = 0
    for i in range(LEAF_SIZE):
        s.cand[hits] = q0 + i
        s.cand_d2[hits] = acc[i]
        hits += (acc[i] <= space.d2_max) & (q0 + i > p)
    return hits


@njit(cache=True)
def _tree_rows(r0, r1, tree, space, weight, sink, pos, limit):
    """Rows r0..r1-1 (samples in leaf order): every q > p within d_max (the half of the pairs
    that :func:`~.primitives.mirror_pairs` completes), in increasing q, one walk of the tree
    per query node. counts[p] gets p's number of such q; hits are stored from ``pos`` on
    while they fit below ``limit`` (a block's hits all or none, and none after the first that
    does not fit). Returns ``pos`` plus the number of hits (stored or not)."""
    if r1 <= r0:
        return pos
    s = _scratch(tree.depth, tree.xt.shape[0])
    node_rows = tree.node_rows
    nbr, values = sink[1], sink[2]  # row numbers and distances or weights
    blocks = (space.set_size + LEAF_SIZE - 1) // LEAF_SIZE
    for t in range(np.searchsorted(node_rows, r0, side="right") - 1, node_rows.shape[0] - 1):
        if node_rows[t] >= r1:
            break
        found = _candidate_leaves(t, tree, space, s)
        k = node_rows[t] // space.set_size  # the node's set
        for p in range(max(node_rows[t], r0), min(node_rows[t + 1], r1)):
            n_near = _near_blocks(p, found, tree, space, s)
            row = pos
            for h in range(n_near):
                block = s.near[h]
                hits = _block_hits(p, k * space.set_size + block * LEAF_SIZE,
                                   (k * blocks + block) * LEAF_SIZE, tree, space, s)
                if hits > 0 and pos + hits <= limit:
                    for i in range(hits):
                        nbr[pos + i] = s.cand[i]
                        values[pos + i] = edge_value(weight, k, s.cand_d2[i])
                pos += hits
            sink.counts[p] = pos - row
    return pos


@njit(cache=True)
def _spread_order(tasks):
    """0..tasks-1 in bit-reversed (van der Corput) order: every run of consecutive entries
    holds tasks from the whole range. prange gives each thread one run of iterations, and
    pairs tested from their lower row leave later tasks less work."""
    bits = 0
    while (1 << bits) < tasks:
        bits += 1
    order = np.empty(tasks, np.int64)
    at = 0
    for k in range(1 << bits):
        r = 0
        for b in range(bits):
            r |= ((k >> b) & 1) << (bits - 1 - b)
        if r < tasks:
            order[at] = r
            at += 1
    return order


@njit(cache=True, parallel=True)
def _tree_chunks(tree, space, weight, sink, chunks):
    """:func:`_tree_rows` of every chunk in parallel, each storing from its start below its
    limit and counting its pairs into ``used``. The chunks run in :func:`_spread_order`
    (each stores into its own region: the result is the same)."""
    used = chunks.used  # a local: numba drops stores into a tuple's array inside prange
    order = _spread_order(used.shape[0])
    for j in prange(used.shape[0]):
        k = order[j]
        at = chunks.start[k]
        used[k] = _tree_rows(chunks.first[k], chunks.end[k], tree, space, weight, sink, at,
                             chunks.limit[k]) - at


@njit(cache=True)
def _run(tree, space, weight, sink, chunks):
    """:func:`_tree_chunks`, serially for a single chunk (also inside another parallel
    loop)."""
    if chunks.used.shape[0] > 1:
        _tree_chunks(tree, space, weight, sink, chunks)
    elif chunks.used.shape[0] == 1:
        at = chunks.start[0]
        chunks.used[0] = _tree_rows(chunks.first[0], chunks.end[0], tree, space, weight, sink,
                                    at, chunks.limit[0]) - at


@njit(cache=True)
def _probe(q0, q1, tree, space, weight, sink):
    """The expected pairs of the rows of query nodes q0..q1-1 (each pair once, from its lower
    row): their rows times the mean count of the samples of every :data:`_PROBE_STRIDE`-th
    node (counted into an empty ``sink``, not stored)."""
    rows = tree.node_rows
    hits = 0
    samples = 0
    for t in range(q0, q1, max(1, min(q1 - q0, _PROBE_STRIDE))):
        hits += _tree_rows(rows[t], rows[t + 1], tree, space, weight, sink, 0, 0)
        samples += rows[t + 1] - rows[t]
    return hits / max(samples, 1) * (rows[q1] - rows[q0])


@njit(cache=True, parallel=True)
def _probe_chunks(nodes, tree, space, weight, sink):
    """:func:`_probe` of the chunks of query nodes ``nodes[k]..nodes[k+1]-1``, in parallel:
    untiled, chunks near the faces of the box have far fewer neighbours than central ones."""
    expected = np.empty(nodes.shape[0] - 1)
    for k in prange(nodes.shape[0] - 1):
        expected[k] = _probe(nodes[k], nodes[k + 1], tree, space, weight, sink)
    return expected


@njit(cache=True)
def _trees(x, set_size):
    """``(perm, tree)``: the :data:`Tree` of every set of ``x``."""
    depth = tree_depth(set_size)
    perm, lo, hi = build_trees(x, set_size, depth)
    xt = np.ascontiguousarray(x[perm].T)
    blocks = (set_size + LEAF_SIZE - 1) // LEAF_SIZE
    xb = np.full((x.shape[1], (x.shape[0] // set_size) * blocks * LEAF_SIZE), np.inf)
    for k in range(x.shape[0] // set_size):
        xb[:, k * blocks * LEAF_SIZE:k * blocks * LEAF_SIZE + set_size] = \
            xt[:, k * set_size:(k + 1) * set_size]
    level = depth - min(GROUP_LEVELS, depth)
    queries = (x.shape[0] // set_size) << level
    node_rows = np.empty(queries + 1, np.int64)
    for t in range(queries):
        node_rows[t] = _start(t, level, set_size)
    node_rows[queries] = x.shape[0]
    return perm, Tree(xt, xb, lo, hi, depth, node_rows)


@njit(cache=True)
def tree_graph(x, space, weight, chunks):
    """The k-d trees' CSR graph of the (n, D) samples ``x``: ``(perm, indptr, nbr, values)``,
    rows in leaf order, values the distances without a weight (None), else the quantized
    default weights. ``chunks`` chunks of query nodes (in parallel where more than one), each
    sized from the pair counts of every :data:`_PROBE_STRIDE`-th of its own query nodes; the
    graph holds each pair once, in the row of its lower end, until
    :func:`~.primitives.mirror_pairs` writes it into both rows."""
    n = x.shape[0]
    perm, tree = _trees(x, space.set_size)
    queries = tree.node_rows.shape[0] - 1
    chunks = max(1, min(queries, chunks))
    nodes = np.arange(chunks + 1) * queries // chunks
    half_ptr = np.zeros(n + 1, np.int64)
    sink = sink_for(weight, half_ptr[1:])
    if chunks > 1:
        expected = _probe_chunks(nodes, tree, space, weight, sink)
    else:
        expected = np.full(1, _probe(0, queries, tree, space, weight, sink))
    plan = chunk_regions(tree.node_rows[nodes], expected)
    sink = sink_with(sink, plan.limit[chunks - 1])
    _run(tree, space, weight, sink, plan)
    sink, again = settle(sink, plan)
    _run(tree, space, weight, sink, again)
    sink = prefix_summed(sink)  # half_ptr's rows' ends
    indptr, nbr, values = mirror_pairs(half_ptr, sink.nbr, sink[2])
    return perm, indptr, nbr, values


# Python calls it, compiled functions its callee: numba 0.68 fails to box the arrays of a
# cached function that was loaded as the callee of another one first.
@njit(cache=True)
def python_tree_graph(x, space, weight, chunks):
    """:func:`tree_graph`."""
    return tree_graph(x, space, weight, chunks)
