"""What every neighbour-graph builder shares (numba): the distance, the pair weight, row
offsets, the grouped parameters, the output sinks and the one routine that sizes, runs and
compacts chunked outputs.

Distances are Euclidean, toroidal (minimum image in the box) when tiling, evaluated as
``sqrt(sum_a t_a**2)`` with ``t_a = |x_a - y_a|`` (tiling: ``min(t_a, L_a - t_a)``) summed in
axis order, so every implementation of that formula gets the same floats
(:mod:`sampler.reference` does).

Grouped parameters (numba named tuples, built by the small helpers below):

- :data:`Space` ``(extent, tiling, d2_max, set_size)``: where distances are taken and how
  near a neighbour is; rows ``k * set_size ...`` form set k, and sets never meet;
- :data:`Weight` ``(d_max, d_min, alpha, scale)``: the default weight's parameters, ``scale``
  one float or one per set;
- a sink, the output kind: :data:`Distances`, :data:`Quantized` (row numbers with distances or
  quantized weights) or :data:`Offsets` (row offsets with per-row weight sums), each with the
  per-row ``counts``; the functions of a sink (:func:`sink_parts`, :func:`copy_edges`, ...)
  are chosen by its type when compiled, and hot loops take its arrays as arguments, so that
  numba compiles only the branch of its kind;
- :data:`Chunks` ``(first, end, start, limit, used)``: the rows first..end-1 of each chunk,
  where it stores and how many edges it found.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba
import numpy as np
from numba import njit, types
from numba.extending import overload

from ..weights import quantized_default_weight

__all__ = [
    "CELL_SLACK", "Chunks", "Distances", "Offsets", "Quantized", "Space", "Weight",
    "add_axis_squares", "add_pair", "chunk_regions", "copy_edges", "distance2", "edge_value",
    "edge_values", "even_bounds", "half_weights", "max_degree", "mirror_pairs", "move_left",
    "neighbor_row", "offset", "pair_weight", "parallel_chunks", "prefix_summed",
    "quantized_pair_weight", "set_weight", "settle", "sink_for", "sink_parts", "sink_with",
    "sort_chunks", "space", "squared_threshold", "stable_offsets", "trimmed", "weight",
    "weight_sum",
]

# Cells and sweep windows are made this much wider than d_max, so rounding can never put two
# samples within d_max out of each other's reach.
CELL_SLACK = 1.0 + 1e-9
# Chunk regions get this slack over the probed edge count, and this margin: a denser chunk
# only costs a rerun of that chunk.
_SLACK = 1.1
_MARGIN = 256

Space = namedtuple("Space", ["extent", "tiling", "d2_max", "set_size"])
Weight = namedtuple("Weight", ["d_max", "d_min", "alpha", "scale"])
Distances = namedtuple("Distances", ["counts", "nbr", "dist"])
Quantized = namedtuple("Quantized", ["counts", "nbr", "quantized"])
Offsets = namedtuple("Offsets", ["counts", "nbr", "wsum"])
Chunks = namedtuple("Chunks", ["first", "end", "start", "limit", "used"])


def space(extent: np.ndarray, tiling: bool, d_max: float, set_size: int) -> Space:
    """The :data:`Space` of a search within ``d_max``, numba's types fixed."""
    return Space(np.ascontiguousarray(extent, dtype=np.float64), bool(tiling),
                 squared_threshold(float(d_max)), int(set_size))


def weight(d_max: float, d_min: float, alpha: float, scale) -> Weight:
    """The default weight's :data:`Weight`: ``scale`` a float or an array of one per set."""
    scale = float(scale) if np.ndim(scale) == 0 else np.ascontiguousarray(scale, np.float64)
    return Weight(float(d_max), float(d_min), float(alpha), scale)


def squared_threshold(d_max: float) -> float:
    """The largest float T with sqrt(T) <= d_max: ``acc <= T`` iff ``sqrt(acc) <= d_max``
    (sqrt is monotone and correctly rounded), so the test needs no sqrt."""
    t = d_max * d_max
    while math.sqrt(t) > d_max:
        t = math.nextafter(t, 0.0)
    while math.sqrt(math.nextafter(t, math.inf)) <= d_max:
        t = math.nextafter(t, math.inf)
    return t


def parallel_chunks() -> int:
    """Work items per parallel loop: enough to balance the threads, few enough to be cheap."""
    return 64 * numba.get_num_threads()


def sort_chunks() -> int:
    """Chunks of the parallel counting sorts: one per thread (each chunk counts every cell or
    digit, so more chunks would only cost memory and a longer prefix sum)."""
    return numba.get_num_threads()


@njit(cache=True, inline="always")
def distance2(x, a, b, extent, tiling):
    """Squared distance of rows a and b of x; the distance is its sqrt. 2D and 3D are spelled
    out (the axis loop has a run-time length): the same operations, so the same floats
    (0 + t*t = t*t)."""
    dim = x.shape[1]
    if dim == 2:
        t0 = abs(x[a, 0] - x[b, 0])
        t1 = abs(x[a, 1] - x[b, 1])
        if tiling:
            t0 = min(t0, extent[0] - t0)
            t1 = min(t1, extent[1] - t1)
        return t0 * t0 + t1 * t1
    if dim == 3:
        t0 = abs(x[a, 0] - x[b, 0])
        t1 = abs(x[a, 1] - x[b, 1])
        t2 = abs(x[a, 2] - x[b, 2])
        if tiling:
            t0 = min(t0, extent[0] - t0)
            t1 = min(t1, extent[1] - t1)
            t2 = min(t2, extent[2] - t2)
        return t0 * t0 + t1 * t1 + t2 * t2
    acc = 0.0
    for ax in range(dim):
        t = abs(x[a, ax] - x[b, ax])
        if tiling:
            t = min(t, extent[ax] - t)
        acc += t * t
    return acc


@njit(cache=True, inline="always")
def add_axis_squares(acc, row, xp, q0, m, span, tiling, first):
    """One axis's terms of the squared distances from a sample at coordinate ``xp`` to the
    samples q0..q0+m-1 of ``row`` (one axis of transposed coordinates): acc[k] += t_k**2,
    t_k = |xp - row[q0 + k]| (tiling: min(t_k, span - t_k)), assigned instead when ``first``
    (0 + t*t = t*t, so the same floats as a sum started at zero). Called axis by axis, it sums
    in axis order, as :func:`distance2` does. The loop over k vectorizes where m is not a
    small constant."""
    for k in range(m):
        t = abs(xp - row[q0 + k])
        if tiling:
            t = min(t, span - t)
        acc[k] = t * t if first else acc[k] + t * t


@njit(cache=True, inline="always")
def pair_weight(weight, d2):
    """``rint(w * scale)`` of the default weight at squared distance ``d2`` (scalar scale)."""
    return quantized_default_weight(math.sqrt(d2), weight.d_max, weight.d_min, weight.alpha,
                                    weight.scale)


@njit(cache=True, inline="always")
def set_weight(weight, k):
    """The :data:`Weight` of set k of a weight with one scale per set."""
    return Weight(weight.d_max, weight.d_min, weight.alpha, weight.scale[k])


@njit(cache=True, inline="always")
def edge_value(weight, k, d2):
    """The value an edge of set k at squared distance ``d2`` stores: the distance without a
    weight (None: numba compiles that branch alone), else its quantized weight, as a float
    (numba types both branches there; the integer, below 2**31, is exact)."""
    if weight is None:
        return math.sqrt(d2)
    return float(pair_weight(set_weight(weight, k), d2))


@njit(cache=True)
def weight_sum(d2, hits, weight):
    """``sum_h rint(w(sqrt(d2[h])) * scale)`` over the first ``hits`` squared distances. Its
    own function: alone, the loop vectorizes."""
    total = 0
    for h in range(hits):
        total += pair_weight(weight, d2[h])
    return total


@njit(cache=True, inline="always")
def offset(q, p, set_size):
    """Row q as seen from row p of the same set (rows of a set are contiguous): ``q - p``,
    cyclically in the set, in [-set_size // 2, set_size // 2]; :func:`neighbor_row` inverts it."""
    v = q - p
    half = set_size >> 1
    if v > half:
        v -= set_size
    elif v < -half:
        v += set_size
    return v


@njit(cache=True, inline="always")
def neighbor_row(p, offset, set_size):
    """The row at ``offset`` (:func:`offset`) from row p: the set's rows are
    (p // set_size) * set_size ... + set_size - 1, so at most one wrap."""
    q = p + offset
    first = p - p % set_size
    if q < first:
        q += set_size
    elif q >= first + set_size:
        q -= set_size
    return q


@njit(cache=True, inline="always")
def quantized_pair_weight(xt, a, b, extent, tiling, d_max, d_min, alpha, scale):
    """``rint(w_ab * scale)`` of the default weight between rows a and b of the transposed
    coordinates xt (D, n): the value the grid adds to a compact graph's sums (the same
    floats: |x_a - x_b| = |x_b - x_a|, and 0 + t*t = t*t), so it need not be stored."""
    return quantized_default_weight(math.sqrt(distance2(xt.T, a, b, extent, tiling)),
                                    d_max, d_min, alpha, scale)


@njit(cache=True)
def stable_offsets(count):
    """Counts -> the places of a stable counting sort, in place: ``count[t, v]`` (chunk t's
    items of value v, chunks contiguous and in order) becomes the position of chunk t's first
    item of value v, that is the number of items of lower values plus those of value v in
    chunks before t. Returns the number of items."""
    at = 0
    for v in range(count.shape[1]):
        for t in range(count.shape[0]):
            c = count[t, v]
            count[t, v] = at
            at += c
    return at


@njit(cache=True)
def move_left(values, source, target, size):
    """values[target:target + size] = values[source:source + size] for target <= source (a
    forward copy, safe where the two overlap; one array per loop, so it vectorizes)."""
    for t in range(size):
        values[target + t] = values[source + t]


@njit(cache=True)
def max_degree(indptr):
    """The largest row length of a CSR graph (0 for none)."""
    most = 0
    for r in range(indptr.shape[0] - 1):
        most = max(most, indptr[r + 1] - indptr[r])
    return most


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


@njit(cache=True)
def mirror_pairs(half_ptr, half_nbr, half_w):
    """The CSR graph ``(indptr, nbr, w)`` of every ordered pair from each pair once: row p
    of ``half_ptr``/``half_nbr`` holds the q of pairs (p, q) listed only there, ``half_w``
    their symmetric values (weights or distances, any dtype). Row r of the result lists the
    pairs written into it from rows p < r in increasing p, then its own q in their order,
    then those from rows p > r: the rows are sorted where the half rows are and every q > p."""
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


@njit(cache=True)
def half_weights(half_ptr, half_dist, weight, set_size):
    """The quantized default weight of every listed pair of distance ``half_dist`` (row p's
    pairs with its set's scale), for :func:`mirror_pairs`."""
    quantized = np.empty(half_dist.shape[0], np.int32)
    for p in range(half_ptr.shape[0] - 1):
        w = set_weight(weight, p // set_size)
        for t in range(half_ptr[p], half_ptr[p + 1]):
            quantized[t] = quantized_default_weight(half_dist[t], w.d_max, w.d_min, w.alpha,
                                                    w.scale)
    return quantized


def _sink_class(sink):
    """The named-tuple class of a numba sink type (None for other types)."""
    return getattr(sink, "instance_class", None)


def sink_parts(sink):
    """``(nbr, values, wsum)`` of a sink: its per-edge values (distances or weights) and its
    per-row weight sums, None for what its kind lacks. Compiled code only."""
    raise NotImplementedError


@overload(sink_parts)
def _sink_parts(sink):
    kind = _sink_class(sink)
    if kind is Distances:
        return lambda sink: (sink.nbr, sink.dist, None)
    if kind is Quantized:
        return lambda sink: (sink.nbr, sink.quantized, None)
    if kind is Offsets:
        return lambda sink: (sink.nbr, None, sink.wsum)
    return None


def sink_with(sink, size):
    """A sink of the kind of ``sink`` with the same per-row arrays and fresh per-edge arrays
    of ``size`` entries (same dtypes). Compiled code only."""
    raise NotImplementedError


@overload(sink_with)
def _sink_with(sink, size):
    kind = _sink_class(sink)
    if kind is Distances:
        return lambda sink, size: Distances(sink.counts, np.empty(size, sink.nbr.dtype),
                                            np.empty(size, sink.dist.dtype))
    if kind is Quantized:
        return lambda sink, size: Quantized(sink.counts, np.empty(size, sink.nbr.dtype),
                                            np.empty(size, sink.quantized.dtype))
    if kind is Offsets:
        return lambda sink, size: Offsets(sink.counts, np.empty(size, sink.nbr.dtype),
                                          sink.wsum)
    return None


def copy_edges(source, target, src, dst, m):
    """Per-edge arrays: ``target[dst:dst + m] = source[src:src + m]`` (forward, so a move
    left within one sink is safe). Compiled code only."""
    raise NotImplementedError


@njit(cache=True)
def _copy(a, b, src, dst, m):
    for t in range(m):
        b[dst + t] = a[src + t]


@overload(copy_edges)
def _copy_edges(source, target, src, dst, m):
    kind = _sink_class(source)
    if kind is Distances:
        def impl(source, target, src, dst, m):
            _copy(source.nbr, target.nbr, src, dst, m)
            _copy(source.dist, target.dist, src, dst, m)
        return impl
    if kind is Quantized:
        def impl(source, target, src, dst, m):
            _copy(source.nbr, target.nbr, src, dst, m)
            _copy(source.quantized, target.quantized, src, dst, m)
        return impl
    if kind is Offsets:
        return lambda source, target, src, dst, m: _copy(source.nbr, target.nbr, src, dst, m)
    return None


def trimmed(sink, size):
    """The sink with its per-edge arrays cut to their first ``size`` entries. Compiled code
    only."""
    raise NotImplementedError


@overload(trimmed)
def _trimmed(sink, size):
    kind = _sink_class(sink)
    if kind is Distances:
        return lambda sink, size: Distances(sink.counts, sink.nbr[:size], sink.dist[:size])
    if kind is Quantized:
        return lambda sink, size: Quantized(sink.counts, sink.nbr[:size],
                                            sink.quantized[:size])
    if kind is Offsets:
        return lambda sink, size: Offsets(sink.counts, sink.nbr[:size], sink.wsum)
    return None


@njit(cache=True)
def prefix_summed(sink):
    """The sink with its ``counts`` prefix-summed in place: the array that ``counts`` views
    from its second entry on becomes the CSR's ``indptr``."""
    counts = sink.counts
    for p in range(1, counts.shape[0]):
        counts[p] += counts[p - 1]
    return sink


@njit(cache=True)
def even_bounds(n, count):
    """Row boundaries of ``count`` chunks of n rows as equal as can be (count + 1 entries)."""
    return np.arange(count + 1) * n // count


@njit(cache=True)
def chunk_regions(bounds, expected):
    """:data:`Chunks` of rows ``bounds[k]..bounds[k+1]-1`` for every k, chunk k storing from
    its region's start below its limit, the regions sized from ``expected[k]`` (its probed
    number of edges) with the one slack and margin of all builders."""
    count = expected.shape[0]
    region = np.zeros(count + 1, np.int64)
    for k in range(count):
        region[k + 1] = region[k] + int(_SLACK * expected[k]) + _MARGIN
    return Chunks(bounds[:-1].copy(), bounds[1:].copy(), region[:-1], region[1:],
                  np.zeros(count, np.int64))


@njit(cache=True)
def _stored_prefix(counts, first, end, room):
    """``(row, kept)``: the rows first..row-1 whose edges (``counts``) fit in ``room`` entries
    together, the first row that does not, and their number of edges."""
    kept = 0
    row = first
    while row < end and kept + counts[row] <= room:
        kept += counts[row]
        row += 1
    return row, kept


@njit(cache=True)
def settle(sink, chunks):
    """After every chunk ran into its region: ``(sink, again)``, the stored edges moved
    together in row order (in place, or into exact arrays where some chunk found more edges
    than its region holds) and ``again`` the :data:`Chunks` of the rows still to store. Every
    builder stores a chunk's rows in order while their edges fit (a row's edges end at or
    below the limit), so a chunk that overflowed kept the rows of :func:`_stored_prefix`; it
    resumes from the next one, at its exact place in the returned sink."""
    count = chunks.used.shape[0]
    final = np.zeros(count + 1, np.int64)
    final[1:] = np.cumsum(chunks.used)
    room = chunks.limit - chunks.start
    over = np.flatnonzero(chunks.used > room)
    resume = chunks.end.copy()
    kept = chunks.used.copy()
    for k in over:
        resume[k], kept[k] = _stored_prefix(sink.counts, chunks.first[k], chunks.end[k],
                                            room[k])
    target = sink_with(sink, final[count]) if over.shape[0] > 0 else sink
    for k in range(count):  # in place, regions start at or after their compacted place
        copy_edges(sink, target, chunks.start[k], final[k], kept[k])
    again = Chunks(resume[over], chunks.end[over], final[over] + kept[over], final[over + 1],
                   np.zeros(over.shape[0], np.int64))
    return trimmed(target, final[count]), again


def edge_values(weight, half_ptr, half_dist, set_size):
    """The values of listed pairs of distances ``half_dist``: the distances themselves without
    a weight (None), else their quantized weights (:func:`half_weights`). Compiled code
    only."""
    raise NotImplementedError


@overload(edge_values)
def _edge_values(weight, half_ptr, half_dist, set_size):
    if isinstance(weight, types.NoneType):
        return lambda weight, half_ptr, half_dist, set_size: half_dist
    return lambda weight, half_ptr, half_dist, set_size: half_weights(half_ptr, half_dist,
                                                                      weight, set_size)


def sink_for(weight, counts):
    """An empty sink for the kind of graph ``weight`` asks for: :data:`Distances` without
    a weight (None), else :data:`Quantized`; int32 row numbers, per-row ``counts``. Compiled
    code only."""
    raise NotImplementedError


@overload(sink_for)
def _sink_for(weight, counts):
    if isinstance(weight, types.NoneType):
        return lambda weight, counts: Distances(counts, np.empty(0, np.int32),
                                                np.empty(0, np.float64))
    return lambda weight, counts: Quantized(counts, np.empty(0, np.int32),
                                            np.empty(0, np.int32))
