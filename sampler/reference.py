"""The plain sequential algorithm of the paper's Figure 2, for tests and as a fallback.

    build a kd-tree; assign weights w_i; build a heap on w_i
    while more samples than desired:
        s_j <- pull the top sample from the heap
        for each sample s_i around s_j: w_i -= w_ij; update s_i's heap position

A kd-tree (scipy's cKDTree, periodic when tiling) finds the pairs, a binary heap (heapq, with
lazy deletion: an entry is stale when its weight is no longer the sample's weight) picks the
next sample. Weights are the shared fixed-point integers of :mod:`sampler.weights`, keys are
``(w_i, -i)``: the largest weight goes first, the lower index wins a tie. The loop is
independent of the sign of the pair weights, so it also runs weight functions that can be
negative (magenta noise), where the data-parallel fast path does not apply.
"""

from __future__ import annotations

import heapq

import numpy as np
from scipy.spatial import cKDTree

from . import arguments
from .weights import default_weight, pair_weights, quantization_scale, quantize

# The tree searches slightly beyond d_max; the exact test below decides.
_SEARCH_SLACK = 1.0 + 1e-9


def candidate_pairs(x: np.ndarray, lo: np.ndarray, extent: np.ndarray, tiling: bool,
                    d_max: float):
    """All unordered pairs (i, j) of one set within ``d_max`` and their distances."""
    if tiling:
        y = x - lo
        y = np.where(y >= extent, y - extent, y)  # the tree wants [0, L); x = hi is x = lo
        tree = cKDTree(y, boxsize=extent)
    else:
        tree = cKDTree(x)
    pairs = tree.query_pairs(d_max * _SEARCH_SLACK, output_type="ndarray")
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    acc = np.zeros(len(i))
    for ax in range(x.shape[1]):  # the distance formula of sampler.graph, axis by axis
        t = np.abs(x[i, ax] - x[j, ax])
        if tiling:
            t = np.minimum(t, extent[ax] - t)
        acc = acc + t * t
    d = np.sqrt(acc)
    keep = d <= d_max
    return i[keep], j[keep], d[keep]


def eliminate_stage(coords, ids, target, d_max, d_min, alpha, tiling, lo, extent, weight):
    """One elimination stage on each of K sets: (K, s, D) -> eliminated, survivors.

    ``ids`` (K, s) are the flat indices handed to ``weight``. Returns the eliminated local
    positions in elimination order (K, s - target) and the survivors, ascending (K, target).
    """
    k_sets, s, _ = coords.shape
    eliminated = np.empty((k_sets, s - target), np.int64)
    survivors = np.empty((k_sets, target), np.int64)
    for k in range(k_sets):
        order = _figure2(coords[k], ids[k], s - target, d_max, d_min, alpha, tiling, lo, extent,
                         weight)
        eliminated[k] = order
        alive = np.ones(s, bool)
        alive[order] = False
        survivors[k] = np.flatnonzero(alive)
    return eliminated, survivors


def _figure2(x, ids, count, d_max, d_min, alpha, tiling, lo, extent, weight):
    i, j, d = candidate_pairs(x, lo, extent, tiling, d_max)
    rows = np.concatenate([i, j])  # receives
    cols = np.concatenate([j, i])  # contributes
    dd = np.concatenate([d, d])
    if weight is None:
        w = default_weight(dd, d_max, d_min, alpha)
        scale = quantization_scale(1.0)  # the default weight's bound
    else:
        w = pair_weights(weight, dd, ids[rows], ids[cols], d_max)
        scale = quantization_scale(np.abs(w).max(initial=0.0))
    q = quantize(w, scale)

    around = [[] for _ in range(len(x))]  # around[j]: (i, w_ij) for the i that j contributes to
    total = [0] * len(x)
    for r, c, v in zip(rows.tolist(), cols.tolist(), q.tolist()):
        around[c].append((r, v))
        total[r] += v
    heap = [(-total[p], p) for p in range(len(x))]
    heapq.heapify(heap)
    alive = [True] * len(x)
    order = []
    while len(order) < count:
        neg_w, p = heapq.heappop(heap)
        if not alive[p] or -neg_w != total[p]:
            continue  # stale entry
        alive[p] = False
        order.append(p)
        for r, v in around[p]:
            if alive[r]:
                total[r] -= v
                heapq.heappush(heap, (-total[r], r))
    return np.array(order, np.int64)


def eliminate(points, n, **options):
    """:func:`sampler.eliminate` by the paper alone: Figure 2 for every stage, and its own
    progressive schedule (Sec. 5.1), written apart from the fast path's so that a shared bug
    cannot hide.

    Progressive: after selecting ``n``, eliminate the survivors down to ``n // 2``, ``n // 4``,
    ... (while the set has at least 3 samples), each stage with ``d_max`` grown by
    ``2 ** (1 / dimensions)`` and the first stage's ``r_min``; the output is the last stage's
    survivors, then each stage's eliminated samples from the smallest stage outward, each in
    reverse order of elimination.
    """
    args = arguments.elimination_arguments(points, n, **options)
    k_sets, m, _ = args.x.shape
    out = np.empty((k_sets, args.n), np.int64)
    for k in range(k_sets):
        members = np.arange(m)
        size, d_max, blocks = args.n, args.d_max, []
        while True:
            eliminated, survivors = eliminate_stage(
                args.x[k][members][None], (k * m + members)[None], size, d_max, args.d_min,
                args.alpha, args.tiling, args.lo, args.hi - args.lo, args.weight)
            if len(members) < m:
                blocks.append(members[eliminated[0][::-1]])
            members = members[survivors[0]]
            if not args.progressive or size < 3:
                break
            size, d_max = size // 2, d_max * 2.0 ** (1.0 / args.dim)
        out[k] = np.concatenate([members] + blocks[::-1])
    return out if args.batched else out[0]
