"""Fixed-radius neighbour graphs above 3D: a k-d tree of leaf blocks (numba).

The same graph as the grid and the sweep of :mod:`sampler.neighbors` (every ordered pair
within ``d_max`` in the same set, the same distance floats, so the same edges and weights),
found without cells: in 5D-6D ``d_max`` is a third of the box, and the cells around a sample
(of any width) hold 30-40 times more samples than its neighbours, in short runs.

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
(:func:`mirror_pairs`). Distances are symmetric to the bit (``fl(a - b) = -fl(b - a)``), and
so are the default weights; every row lists its neighbours in increasing row order, as when
each row tested all its candidates.

Bounds are exact, without margins: with ``x`` in ``[lo, hi]`` and ``y`` in ``[lo', hi']``,
``fl(y - x) >= fl(lo' - hi)`` (rounding is monotone), so every per-axis gap, its square and
their sum in axis order are at most the floats of the true distance, ``t_a = |x_a - y_a|`` and
``min(t_a, L_a - t_a)`` when tiling (whose lower bound over two intervals is the smaller of the
least ``t`` and ``L`` less the largest ``t``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .weights import quantized_default_weight

#: Samples per leaf block: one sample's test against a block costs about as much as its
#: box bound and loop set-up; larger blocks test more far samples.
LEAF_SIZE = 16
#: Levels above the leaves of the query nodes, whose samples share one walk of the tree.
GROUP_LEVELS = 1
# Every this many query nodes of a chunk, one counts its pairs; regions get this slack.
_PROBE_STRIDE = 16
_PROBE_SLACK = 1.15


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
def add_axis_squares(acc, row, xp, q0, m, span, tiling, first):
    """One axis's terms of the squared distances from a sample at coordinate ``xp`` to the
    samples q0..q0+m-1 of ``row`` (one axis of transposed coordinates): acc[k] += t_k**2,
    t_k = |xp - row[q0 + k]| (tiling: min(t_k, span - t_k)), assigned instead when ``first``
    (0 + t*t = t*t, so the same floats as a sum started at zero). Called axis by axis, it sums
    in axis order: the floats of every distance in :mod:`sampler.neighbors`. The loop over k
    vectorizes where m is not a small constant."""
    for k in range(m):
        t = abs(xp - row[q0 + k])
        if tiling:
            t = min(t, span - t)
        acc[k] = t * t if first else acc[k] + t * t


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
    bounding box of each node (set k's nodes from k * (2**(depth + 1) - 1) on, heap order:
    node j of level l at 2**l - 1 + j, its samples from :func:`_start`); an empty leaf's box
    is empty (lo = inf, hi = -inf). Each split puts the smaller coordinates of the axis of
    largest spread first (any split gives the same graph: the boxes are those of the samples
    each node ends up with)."""
    n, dim = x.shape
    n_sets = n // set_size
    nodes = (1 << (depth + 1)) - 1
    perm = np.arange(n)
    for level in range(depth):
        width = 1 << level
        for t in prange(n_sets * width):
            a = _start(t, level, set_size)
            b = _end(t, level, set_size)
            mid = _start(2 * t + 1, level + 1, set_size)
            if mid <= a or mid >= b:
                continue
            best = 0
            spread = -1.0
            for ax in range(dim):
                low, high = _range_bounds(x, perm, a, b, ax)
                if high - low > spread:
                    spread = high - low
                    best = ax
            keys = np.empty(b - a)
            for r in range(a, b):
                keys[r - a] = x[perm[r], best]
            _select(keys, perm[a:b], mid - a)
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
def _tree_rows(g0, g1, xt, xb, lo, hi, set_size, depth, extent, tiling, d2_max, default, d_max,
               d_min, alpha, scale, counts, nbr, quantized, dist, pos, limit):
    """Rows of the samples of query nodes g0..g1-1 (node t: node t mod 2**level of level
    depth - GROUP_LEVELS of set t // 2**level's tree), in leaf order: every q > p within
    d_max (the half of the pairs that :func:`mirror_pairs` completes), in increasing q.

    xt (D, n): the coordinates in leaf order, transposed; xb (D, K B LEAF_SIZE): the same, set
    k's block c from (k B + c) LEAF_SIZE on, padded with infinity (never within d_max). A hit's
    squared distance is summed in axis order (the same floats as everywhere). counts[p] gets
    p's number of such q; hits are stored from ``pos`` on while they fit below ``limit`` (a
    block's hits all or none, and none after the first that does not fit). Returns ``pos``
    plus the number of hits (stored or not)."""
    group = min(GROUP_LEVELS, depth)
    level = depth - group
    nodes = (1 << (depth + 1)) - 1
    first_leaf = (1 << depth) - 1
    blocks = (set_size + LEAF_SIZE - 1) // LEAF_SIZE
    dim = xt.shape[0]
    leaves = np.empty(1 << depth, np.int64)
    box_lo = np.empty((dim, 1 << depth))
    box_hi = np.empty((dim, 1 << depth))
    bound2 = np.empty(1 << depth)
    near = np.empty(1 << depth, np.int64)
    stack = np.empty(depth + 2, np.int64)
    stack_level = np.empty(depth + 2, np.int64)
    acc = np.empty(LEAF_SIZE)
    cand = np.empty(LEAF_SIZE, np.int64)
    cand_d2 = np.empty(LEAF_SIZE)
    for t in range(g0, g1):
        k = t >> level
        base = k * nodes
        query = base + (1 << level) - 1 + (t - (k << level))
        # Leaves from the query node's first on: node j of level l holds the leaves from
        # j 2**(depth - l) to (j + 1) 2**(depth - l) - 1.
        first = (t - (k << level)) << group
        found = 0
        stack[0] = 0
        stack_level[0] = 0
        top = 1
        while top > 0:
            top -= 1
            node = stack[top]
            node_level = stack_level[top]
            below = depth - node_level
            if (node + 2 - (1 << node_level)) << below <= first:
                continue
            if not _bound(query, base + node, lo, hi, lo, hi, extent, tiling, d2_max):
                continue
            if node >= first_leaf:
                leaves[found] = ((node - first_leaf) * blocks) >> depth  # its block
                for ax in range(dim):
                    box_lo[ax, found] = lo[base + node, ax]
                    box_hi[ax, found] = hi[base + node, ax]
                found += 1
            else:
                stack[top] = 2 * node + 2
                stack[top + 1] = 2 * node + 1
                stack_level[top] = node_level + 1
                stack_level[top + 1] = node_level + 1
                top += 2
        sc = scale[k]
        for p in range(_start(t, level, set_size), _end(t, level, set_size)):
            bound2[:found] = 0.0
            for ax in range(dim):
                xp = xt[ax, p]
                span = extent[ax]
                for c in range(found):
                    gap = max(box_lo[ax, c] - xp, xp - box_hi[ax, c], 0.0)
                    if tiling:
                        gap = min(gap, span - max(box_hi[ax, c] - xp, xp - box_lo[ax, c]))
                    bound2[c] += gap * gap
            own = (p - k * set_size) // LEAF_SIZE  # p's block: only q > p from it on
            n_near = 0
            for c in range(found):
                near[n_near] = leaves[c]
                n_near += (bound2[c] <= d2_max) & (leaves[c] >= own)
            row = pos
            for h in range(n_near):
                q0 = k * set_size + near[h] * LEAF_SIZE
                slot = (k * blocks + near[h]) * LEAF_SIZE
                for ax in range(dim):
                    add_axis_squares(acc, xb[ax], xt[ax, p], slot, LEAF_SIZE, extent[ax],
                                     tiling, ax == 0)
                low = acc[0]
                for i in range(1, LEAF_SIZE):
                    low = min(low, acc[i])
                if low > d2_max:  # most blocks: no hit, nothing to compact
                    continue
                hits = 0
                for i in range(LEAF_SIZE):
                    cand[hits] = q0 + i
                    cand_d2[hits] = acc[i]
                    hits += (acc[i] <= d2_max) & (q0 + i > p)
                if pos + hits <= limit:
                    for i in range(hits):
                        nbr[pos + i] = cand[i]
                        if default:
                            quantized[pos + i] = quantized_default_weight(
                                math.sqrt(cand_d2[i]), d_max, d_min, alpha, sc)
                        else:
                            dist[pos + i] = math.sqrt(cand_d2[i])
                pos += hits
            counts[p] = pos - row
    return pos


@njit(cache=True)
def _spread_order(tasks):
    """0..tasks-1 in bit-reversed (van der Corput) order: every run of consecutive entries
    holds tasks from the whole range. prange gives each thread one run of iterations, and
    pairs tested from their lower row leave later tasks less work (untiled 6D: the first
    half of the rows holds 55% of the pairs)."""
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
def _tree_chunks(q0, q1, start, limit, used, xt, xb, lo, hi, set_size, depth, extent,
                 tiling, d2_max, default, d_max, d_min, alpha, scale, counts, nbr, quantized,
                 dist):
    """:func:`_tree_rows` of query nodes q0[c]..q1[c]-1 for every task c, in parallel, task
    c storing from start[c] on below limit[c]; used[c] = its number of pairs (more than
    fits: those past the first row that did not fit are not stored). The tasks run in
    :func:`_spread_order` (each stores into its own region: the result is the same)."""
    order = _spread_order(q0.shape[0])
    for i in prange(q0.shape[0]):
        c = order[i]
        used[c] = _tree_rows(q0[c], q1[c], xt, xb, lo, hi, set_size, depth, extent, tiling,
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


@njit(cache=True)
def _probe_rate(q0, q1, stride, xt, xb, lo, hi, set_size, depth, extent, tiling, d2_max,
                default, d_max, d_min, alpha, scale, counts):
    """The mean number of pairs (each once, from its lower row) of the samples of every
    ``stride``-th query node of q0..q1-1 (counted, not stored)."""
    level = depth - min(GROUP_LEVELS, depth)
    empty_i = np.empty(0, np.int32)
    empty_f = np.empty(0, np.float64)
    hits = 0
    samples = 0
    for t in range(q0, q1, stride):
        hits += _tree_rows(t, t + 1, xt, xb, lo, hi, set_size, depth, extent, tiling,
                           d2_max, default, d_max, d_min, alpha, scale, counts, empty_i,
                           empty_i, empty_f, 0, 0)
        samples += _end(t, level, set_size) - _start(t, level, set_size)
    return hits / max(samples, 1)


@njit(cache=True, parallel=True)
def _tree_probe(chunks, stride, xt, xb, lo, hi, set_size, depth, extent, tiling, d2_max,
                default, d_max, d_min, alpha, scale, counts):
    """:func:`_probe_rate` of every chunk of query nodes, in parallel: untiled, chunks near
    the faces of the box have far fewer neighbours than central ones."""
    queries = (xt.shape[1] // set_size) << (depth - min(GROUP_LEVELS, depth))
    rate = np.empty(chunks)
    for k in prange(chunks):
        rate[k] = _probe_rate(k * queries // chunks, (k + 1) * queries // chunks, stride, xt, xb,
                              lo, hi, set_size, depth, extent, tiling, d2_max, default,
                              d_max, d_min, alpha, scale, counts)
    return rate


@njit(cache=True)
def _run_tasks(q0, q1, start, limit, used, xt, xb, lo, hi, set_size, depth, extent, tiling,
               d2_max, default, d_max, d_min, alpha, scale, counts, nbr, quantized, dist):
    """:func:`_tree_chunks`, serially for a single task (also inside another parallel loop)."""
    if q0.shape[0] == 1:
        used[0] = _tree_rows(q0[0], q1[0], xt, xb, lo, hi, set_size, depth, extent, tiling,
                             d2_max, default, d_max, d_min, alpha, scale, counts, nbr,
                             quantized, dist, start[0], limit[0]) - start[0]
    else:
        _tree_chunks(q0, q1, start, limit, used, xt, xb, lo, hi, set_size, depth, extent,
                     tiling, d2_max, default, d_max, d_min, alpha, scale, counts, nbr,
                     quantized, dist)


@njit(cache=True)
def tree_graph(x, set_size, extent, tiling, d2_max, default, d_max, d_min, alpha, scale,
               chunks):
    """``(perm, indptr, nbr, quantized, dist)`` as from
    :func:`sampler.neighbors.neighbor_graph`, by the k-d trees: rows in leaf order, in one
    pass over chunks of query nodes (``chunks`` > 0: in parallel, else one serial chunk),
    each storing into a region sized from the pair counts of every :data:`_PROBE_STRIDE`-th of its
    own query nodes; then every chunk moves in place to its final offset, and the chunks that
    overflowed run again from their first query node not stored. That graph holds each pair
    once, in the row of its lower end; :func:`mirror_pairs` writes it into both rows."""
    n = x.shape[0]
    depth = tree_depth(set_size)
    level = depth - min(GROUP_LEVELS, depth)
    perm, lo, hi = build_trees(x, set_size, depth)
    xt = np.ascontiguousarray(x[perm].T)
    n_sets = n // set_size
    blocks = (set_size + LEAF_SIZE - 1) // LEAF_SIZE
    xb = np.full((x.shape[1], n_sets * blocks * LEAF_SIZE), np.inf)
    for k in range(n_sets):
        xb[:, k * blocks * LEAF_SIZE:k * blocks * LEAF_SIZE + set_size] = \
            xt[:, k * set_size:(k + 1) * set_size]
    queries = (n // set_size) << level
    chunks = max(1, min(queries, chunks))
    counts = np.zeros(n, np.int64)
    stride = max(1, min(queries // chunks, _PROBE_STRIDE))
    if chunks > 1:
        rate = _tree_probe(chunks, stride, xt, xb, lo, hi, set_size, depth, extent, tiling,
                           d2_max, default, d_max, d_min, alpha, scale, counts)
    else:
        rate = np.full(1, _probe_rate(0, queries, stride, xt, xb, lo, hi, set_size, depth,
                                      extent, tiling, d2_max, default, d_max, d_min, alpha,
                                      scale, counts))
    region = np.zeros(chunks + 1, np.int64)
    for k in range(chunks):
        rows = (_end((k + 1) * queries // chunks - 1, level, set_size)
                - _start(k * queries // chunks, level, set_size))
        region[k + 1] = region[k] + int(_PROBE_SLACK * rate[k] * rows) + 256
    q0 = np.arange(chunks) * queries // chunks
    q1 = np.arange(1, chunks + 1) * queries // chunks
    used = np.zeros(chunks, np.int64)
    size = region[chunks]
    nbr = np.empty(size, np.int32)
    quantized = np.empty(size if default else 0, np.int32)
    dist = np.empty(0 if default else size, np.float64)
    _run_tasks(q0, q1, region[:-1], region[1:], used, xt, xb, lo, hi, set_size, depth,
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
                rows = counts[_start(t, level, set_size):_end(t, level, set_size)].sum()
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
                   np.empty(redo.shape[0], np.int64), xt, xb, lo, hi, set_size, depth,
                   extent, tiling, d2_max, default, d_max, d_min, alpha, scale, counts, nbr,
                   quantized, dist)
    at = final[chunks]
    half_ptr = np.zeros(n + 1, np.int64)
    half_ptr[1:] = np.cumsum(counts)
    if default:
        indptr, nbr, quantized = mirror_pairs(half_ptr, nbr[:at], quantized[:at])
    else:
        indptr, nbr, dist = mirror_pairs(half_ptr, nbr[:at], dist[:at])
    return perm, indptr, nbr, quantized, dist


@njit(cache=True)
def mirror_pairs(half_ptr, half_nbr, half_w):
    """The CSR graph ``(indptr, nbr, w)`` of every ordered pair from each pair once: row p
    of ``half_ptr``/``half_nbr`` holds the q of pairs (p, q) listed only there, ``half_w``
    their symmetric values (weights or distances, any dtype). Where every q > p (the tree),
    row r of the result lists the p < r of the pairs (p, r) in increasing p, then its own q
    in their order: the rows are sorted where the half rows are."""
    n = half_ptr.shape[0] - 1
    indptr = np.zeros(n + 1, np.int64)
    for t in range(half_ptr[n]):
        indptr[half_nbr[t] + 1] += 1
    for p in range(n):
        indptr[p + 1] += indptr[p] + half_ptr[p + 1] - half_ptr[p]
    nbr = np.empty(indptr[n], np.int32)
    w = np.empty(indptr[n], half_w.dtype)
    fill = indptr[:-1].copy()
    for p in range(n):
        at = fill[p]  # in a local: the stores of add_pair could alias fill[p]
        for t in range(half_ptr[p], half_ptr[p + 1]):
            at = add_pair(p, half_nbr[t], half_w[t], at, fill, nbr, w)
        fill[p] = at  # a later row's pair (p' > p, q = p) goes after row p's own
    return indptr, nbr, w


@njit(cache=True, inline="always")
def add_pair(p, j, v, at, fill, nbr, w):
    """Pair (p, j) of value ``v`` into row p at ``at`` and into row j at ``fill[j]``
    (advanced); returns ``at + 1``. The one symmetric write of every graph that lists each
    pair once."""
    nbr[at] = j
    w[at] = v
    back = fill[j]
    nbr[back] = p
    w[back] = v
    fill[j] = back + 1
    return at + 1
