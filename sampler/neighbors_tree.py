"""Fixed-radius neighbour graphs above 3D: a k-d tree of leaf buckets (numba).

The same graph as :func:`sampler.neighbors.neighbor_graph` (every ordered pair within
``d_max`` in the same set, the same distance floats, so the same edges and weights), found
without cells: in 5D-6D ``d_max`` is a third of the box, a ball of radius ``d_max`` holds about
5 % of the cube around it, and cells (of any width) around a sample hold 30-40 times more
candidates than neighbours, in short runs.

Each set's samples are split at the median of the axis of largest spread, level by level,
into 2**L leaves of at most :data:`LEAF_SIZE` samples (a balanced tree in heap order, so a
node's samples are one contiguous range). Every node keeps the tight bounding box of its
samples. A leaf's candidate leaves are those whose box lies within ``d_max`` of its own
(one walk of the tree per leaf); a sample tests a candidate leaf only if the leaf's box lies
within ``d_max`` of the sample, and then against all its samples at once (one contiguous run,
vectorized over the run).

Bounds are exact, without margins: with ``x`` in ``[lo, hi]`` and ``y`` in ``[lo', hi']``,
``fl(y - x) >= fl(lo' - hi)`` (rounding is monotone), so every per-axis gap, its square and
their sum in axis order are at most the floats of the true distance, ``t_a = |x_a - y_a|`` and
``min(t_a, L_a - t_a)`` when tiling (whose lower bound over two intervals is the smaller of the
least ``t`` and ``L`` less the largest ``t``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .neighbors import _row_test

#: Most samples per leaf: a sample's test against one leaf costs about as much as this many
#: pair tests would (box bound, loop set-up), and larger leaves test more far samples.
LEAF_SIZE = 16
#: Levels above the leaves of the nodes whose samples share one walk of the tree.
GROUP_LEVELS = 2
# Every this many query nodes of a chunk, one counts its degrees; regions get this slack.
_PROBE_STRIDE = 16
_PROBE_SLACK = 1.15


@njit(cache=True)
def tree_depth(set_size, leaf_size):
    """Levels L of the tree: the smallest L with ceil(s / 2**L) <= ``leaf_size``."""
    depth = 0
    while (set_size + (1 << depth) - 1) >> depth > leaf_size:
        depth += 1
    return depth


@njit(cache=True, inline="always")
def _bound(a, b, alo, ahi, blo, bhi, extent, tiling, d2_max):
    """Whether the boxes alo[a]..ahi[a] and blo[b]..bhi[b] may hold a pair within d_max: the
    squared distance's lower bound, summed in axis order, is at most ``d2_max``."""
    acc = 0.0
    for ax in range(alo.shape[1]):
        near = max(blo[b, ax] - ahi[a, ax], alo[a, ax] - bhi[b, ax], 0.0)
        if tiling:
            far = max(bhi[b, ax] - alo[a, ax], ahi[a, ax] - blo[b, ax])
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
def build_trees(x, set_size, depth):
    """Sort the samples of each set into the leaves of its tree; returns ``(perm, lo, hi)``:
    ``perm`` the samples in leaf order (sets kept in order), ``lo``/``hi`` (K * nodes, D) the
    bounding box of each node (set k's nodes from k * (2**(depth + 1) - 1) on, heap order).

    Node j of level l (heap index 2**l - 1 + j) holds positions floor(j s / 2**l) up to
    floor((j + 1) s / 2**l) of its set, so a node's children split its range; each split puts
    the smaller coordinates of the axis of largest spread first. (Any split gives the same
    graph: the boxes are those of the samples each node ends up with.)"""
    n, dim = x.shape
    n_sets = n // set_size
    nodes = (1 << (depth + 1)) - 1
    perm = np.arange(n)
    for level in range(depth):
        width = 1 << level
        for t in prange(n_sets * width):
            k = t // width
            j = t % width
            a = k * set_size + ((j * set_size) >> level)
            b = k * set_size + (((j + 1) * set_size) >> level)
            best = 0
            spread = -1.0
            for ax in range(dim):
                low = np.inf
                high = -np.inf
                for r in range(a, b):
                    v = x[perm[r], ax]
                    low = min(low, v)
                    high = max(high, v)
                if high - low > spread:
                    spread = high - low
                    best = ax
            keys = np.empty(b - a)
            for r in range(a, b):
                keys[r - a] = x[perm[r], best]
            mid = k * set_size + (((2 * j + 1) * set_size) >> (level + 1))
            _select(keys, perm[a:b], mid - a)
    lo = np.empty((n_sets * nodes, dim))
    hi = np.empty((n_sets * nodes, dim))
    first_leaf = (1 << depth) - 1
    for t in prange(n_sets << depth):
        k = t >> depth
        j = t - (k << depth)
        node = k * nodes + first_leaf + j
        a = k * set_size + ((j * set_size) >> depth)
        b = k * set_size + (((j + 1) * set_size) >> depth)
        for ax in range(dim):
            low = np.inf
            high = -np.inf
            for r in range(a, b):
                v = x[perm[r], ax]
                low = min(low, v)
                high = max(high, v)
            lo[node, ax] = low
            hi[node, ax] = high
    for k in prange(n_sets):
        for node in range(first_leaf - 1, -1, -1):
            left = k * nodes + 2 * node + 1
            for ax in range(dim):
                lo[k * nodes + node, ax] = min(lo[left, ax], lo[left + 1, ax])
                hi[k * nodes + node, ax] = max(hi[left, ax], hi[left + 1, ax])
    return perm, lo, hi


@njit(cache=True)
def _tree_rows(g0, g1, xt, lo, hi, set_size, depth, group, extent, tiling, d2_max, default,
               d_max, d_min, alpha, scale, counts, nbr, quantized, dist, pos, limit):
    """Rows of the samples of query nodes g0..g1-1 (node t = k 2**(depth - group) + j: node j
    of level depth - group of set k's tree), in leaf order: every q within d_max of p.

    A query node's candidate leaves come from one walk of the tree, pruned by the box-to-box
    bound; each of its samples then bounds its distance to all of them at once (a loop that
    vectorizes) and tests the samples of the leaves within d_max (:func:`_row_test`). xt (D, n):
    the coordinates in leaf order, transposed. counts[p] gets p's degree; hits are stored from
    ``pos`` on while they fit below ``limit``. Returns ``pos`` plus the number of hits (stored
    or not)."""
    nodes = (1 << (depth + 1)) - 1
    first_leaf = (1 << depth) - 1
    level = depth - group
    dim = xt.shape[0]
    leaves = np.empty(1 << depth, np.int64)
    box_lo = np.empty((dim, 1 << depth))
    box_hi = np.empty((dim, 1 << depth))
    bound2 = np.empty(1 << depth)
    near = np.empty(1 << depth, np.int64)
    stack = np.empty(depth + 2, np.int64)
    longest = (set_size + (1 << depth) - 1) >> depth
    cand = np.empty(longest, np.int64)
    cand_d2 = np.empty(longest)
    for t in range(g0, g1):
        k = t >> level
        j = t - (k << level)
        base = k * nodes
        query = base + (1 << level) - 1 + j
        found = 0
        stack[0] = 0
        top = 1
        while top > 0:
            top -= 1
            node = stack[top]
            if not _bound(query, base + node, lo, hi, lo, hi, extent, tiling, d2_max):
                continue
            if node >= first_leaf:
                leaves[found] = node - first_leaf
                for ax in range(dim):
                    box_lo[ax, found] = lo[base + node, ax]
                    box_hi[ax, found] = hi[base + node, ax]
                found += 1
            else:
                stack[top] = 2 * node + 2
                stack[top + 1] = 2 * node + 1
                top += 2
        sc = scale[k]
        for p in range(k * set_size + ((j * set_size) >> level),
                       k * set_size + (((j + 1) * set_size) >> level)):
            bound2[:found] = 0.0
            for ax in range(dim):
                xp = xt[ax, p]
                span = extent[ax]
                for c in range(found):
                    gap = max(box_lo[ax, c] - xp, xp - box_hi[ax, c], 0.0)
                    if tiling:
                        gap = min(gap, span - max(box_hi[ax, c] - xp, xp - box_lo[ax, c]))
                    bound2[c] += gap * gap
            hits = 0
            for c in range(found):
                near[hits] = leaves[c]
                hits += bound2[c] <= d2_max
            first = pos
            for h in range(hits):
                b = near[h]
                pos = _row_test(p, k * set_size + ((b * set_size) >> depth),
                                k * set_size + (((b + 1) * set_size) >> depth), xt, extent,
                                tiling, d2_max, nbr, quantized, dist, default, d_max, d_min,
                                alpha, sc, pos, limit, cand, cand_d2)
            counts[p] = pos - first
    return pos


@njit(cache=True, parallel=True)
def _tree_chunks(q0, q1, start, limit, used, xt, lo, hi, set_size, depth, group, extent,
                 tiling, d2_max, default, d_max, d_min, alpha, scale, counts, nbr, quantized,
                 dist):
    """:func:`_tree_rows` of query nodes q0[c]..q1[c]-1 for every task c, in parallel, task
    c storing from start[c] on below limit[c]; used[c] = its number of pairs (more than
    fits: those past the first row that did not fit are not stored)."""
    for c in prange(q0.shape[0]):
        used[c] = _tree_rows(q0[c], q1[c], xt, lo, hi, set_size, depth, group, extent, tiling,
                             d2_max, default, d_max, d_min, alpha, scale, counts, nbr,
                             quantized, dist, start[c], limit[c]) - start[c]


@njit(cache=True)
def _move(nbr, quantized, dist, default, src, dst, m):
    """Move m stored pairs from position src to dst (overlapping ranges allowed)."""
    step = 1 if dst <= src else -1
    first = 0 if step == 1 else m - 1
    for i in range(m):
        t = first + step * i
        nbr[dst + t] = nbr[src + t]
        if default:
            quantized[dst + t] = quantized[src + t]
        else:
            dist[dst + t] = dist[src + t]


@njit(cache=True, inline="always")
def _query_start(t, set_size, level):
    """The first row of query node t (node t mod 2**level of level ``level`` of set
    t // 2**level), or of the set after the last node."""
    k = t >> level
    return k * set_size + (((t - (k << level)) * set_size) >> level)


@njit(cache=True)
def _probe_rate(q0, q1, stride, xt, lo, hi, set_size, depth, group, extent, tiling, d2_max,
                default, d_max, d_min, alpha, scale, counts):
    """The mean degree of the samples of every ``stride``-th query node of q0..q1-1 (counted,
    not stored)."""
    level = depth - group
    empty_i = np.empty(0, np.int32)
    empty_f = np.empty(0, np.float64)
    hits = 0
    samples = 0
    for t in range(q0, q1, stride):
        hits += _tree_rows(t, t + 1, xt, lo, hi, set_size, depth, group, extent, tiling,
                           d2_max, default, d_max, d_min, alpha, scale, counts, empty_i,
                           empty_i, empty_f, 0, 0)
        samples += _query_start(t + 1, set_size, level) - _query_start(t, set_size, level)
    return hits / max(samples, 1)


@njit(cache=True, parallel=True)
def _tree_probe(chunks, stride, xt, lo, hi, set_size, depth, group, extent, tiling, d2_max,
                default, d_max, d_min, alpha, scale, counts):
    """:func:`_probe_rate` of every chunk of query nodes, in parallel: untiled, chunks near
    the faces of the box have far fewer neighbours than central ones."""
    queries = (xt.shape[1] // set_size) << (depth - group)
    rate = np.empty(chunks)
    for k in prange(chunks):
        rate[k] = _probe_rate(k * queries // chunks, (k + 1) * queries // chunks, stride, xt,
                              lo, hi, set_size, depth, group, extent, tiling, d2_max, default,
                              d_max, d_min, alpha, scale, counts)
    return rate


@njit(cache=True)
def _run_tasks(q0, q1, start, limit, used, xt, lo, hi, set_size, depth, group, extent, tiling,
               d2_max, default, d_max, d_min, alpha, scale, counts, nbr, quantized, dist):
    """:func:`_tree_chunks`, serially for a single task (also inside another parallel loop)."""
    if q0.shape[0] == 1:
        used[0] = _tree_rows(q0[0], q1[0], xt, lo, hi, set_size, depth, group, extent, tiling,
                             d2_max, default, d_max, d_min, alpha, scale, counts, nbr,
                             quantized, dist, start[0], limit[0]) - start[0]
    else:
        _tree_chunks(q0, q1, start, limit, used, xt, lo, hi, set_size, depth, group, extent,
                     tiling, d2_max, default, d_max, d_min, alpha, scale, counts, nbr,
                     quantized, dist)


@njit(cache=True)
def tree_graph(x, set_size, extent, tiling, d2_max, default, d_max, d_min, alpha, scale,
               chunks, leaf_size=LEAF_SIZE, group_levels=GROUP_LEVELS):
    """``(perm, indptr, nbr, quantized, dist)`` as from
    :func:`sampler.neighbors.neighbor_graph`, by the k-d trees: rows in leaf order, in one
    pass over chunks of query nodes (``chunks`` > 0: in parallel, else one serial chunk),
    each storing into a region sized from the degrees of a sample of its own query nodes (a
    second pass only where a chunk overflows), then moved together in place."""
    n = x.shape[0]
    depth = tree_depth(set_size, leaf_size)
    group = min(group_levels, depth)
    level = depth - group
    perm, lo, hi = build_trees(x, set_size, depth)
    xt = np.ascontiguousarray(x[perm].T)
    queries = (n // set_size) << level
    chunks = max(1, min(queries, chunks))
    counts = np.zeros(n, np.int64)
    stride = max(1, min(queries // chunks, _PROBE_STRIDE))
    if chunks > 1:
        rate = _tree_probe(chunks, stride, xt, lo, hi, set_size, depth, group, extent, tiling,
                           d2_max, default, d_max, d_min, alpha, scale, counts)
    else:
        rate = np.full(1, _probe_rate(0, queries, stride, xt, lo, hi, set_size, depth, group,
                                      extent, tiling, d2_max, default, d_max, d_min, alpha,
                                      scale, counts))
    region = np.zeros(chunks + 1, np.int64)
    for k in range(chunks):
        rows = (_query_start((k + 1) * queries // chunks, set_size, level)
                - _query_start(k * queries // chunks, set_size, level))
        region[k + 1] = region[k] + int(_PROBE_SLACK * rate[k] * rows) + 256
    q0 = np.arange(chunks) * queries // chunks
    q1 = np.arange(1, chunks + 1) * queries // chunks
    used = np.zeros(chunks, np.int64)
    size = region[chunks]
    nbr = np.empty(size, np.int32)
    quantized = np.empty(size if default else 0, np.int32)
    dist = np.empty(0 if default else size, np.float64)
    _run_tasks(q0, q1, region[:-1], region[1:], used, xt, lo, hi, set_size, depth, group,
               extent, tiling, d2_max, default, d_max, d_min, alpha, scale, counts, nbr,
               quantized, dist)
    final = np.zeros(chunks + 1, np.int64)
    final[1:] = np.cumsum(used)
    # A chunk stores its pairs in row order until one does not fit (and none after it), so
    # a chunk that overflowed has its query nodes up to ``resume`` stored (``kept`` pairs).
    resume = q1.copy()
    kept = used.copy()
    for k in range(chunks):
        if used[k] > region[k + 1] - region[k]:
            kept[k] = 0
            t = q0[k]
            while True:
                rows = counts[_query_start(t, set_size, level):
                              _query_start(t + 1, set_size, level)].sum()
                if kept[k] + rows > region[k + 1] - region[k]:
                    break
                kept[k] += rows
                t += 1
            resume[k] = t
    if final[chunks] > size:  # more pairs than room: copy into exact arrays
        old_nbr, old_quantized, old_dist = nbr, quantized, dist
        nbr = np.empty(final[chunks], np.int32)
        quantized = np.empty(final[chunks] if default else 0, np.int32)
        dist = np.empty(0 if default else final[chunks], np.float64)
        for k in range(chunks):
            nbr[final[k]:final[k] + kept[k]] = old_nbr[region[k]:region[k] + kept[k]]
            if default:
                quantized[final[k]:final[k] + kept[k]] = \
                    old_quantized[region[k]:region[k] + kept[k]]
            else:
                dist[final[k]:final[k] + kept[k]] = old_dist[region[k]:region[k] + kept[k]]
    else:
        # In place: chunks moving left in increasing order, those moving right in decreasing
        # order, so that none overwrites pairs not yet moved.
        for k in range(chunks):
            if final[k] <= region[k]:
                _move(nbr, quantized, dist, default, region[k], final[k], kept[k])
        for k in range(chunks - 1, -1, -1):
            if final[k] > region[k]:
                _move(nbr, quantized, dist, default, region[k], final[k], kept[k])
    redo = np.flatnonzero(resume < q1)
    if redo.shape[0] > 0:  # the rest of the chunks that overflowed, in their final place
        _run_tasks(resume[redo], q1[redo], final[redo] + kept[redo], final[redo + 1],
                   np.empty(redo.shape[0], np.int64), xt, lo, hi, set_size, depth, group,
                   extent, tiling, d2_max, default, d_max, d_min, alpha, scale, counts, nbr,
                   quantized, dist)
    at = final[chunks]
    indptr = np.zeros(n + 1, np.int64)
    indptr[1:] = np.cumsum(counts)
    return perm, indptr, nbr[:at], quantized[:at if default else 0], dist[:0 if default else at]
