"""The exact elimination rounds of :mod:`sampler.elimination` on Dr.Jit arrays.

One implementation for the ``drjit.llvm`` (CPU) and ``drjit.cuda`` (GPU) array types, picked
by ``backend``. Each round is a few data-parallel kernels over the rows (samples) and the
edges (ordered neighbour pairs) of the CSR graph:

- ``m_r = max { key_j : j neighbour of r }`` by ``scatter_reduce(Max)`` (removed keys are -1),
  so the local maxima are the live rows with ``key_r > m_r``;
- ``L_k = max { key_r : r live in set k }`` and ``c_k = #{ removed r in k : removal_r > L_k }``
  (``scatter_reduce`` Max and Add); set k is done once ``c_k >= count``;
- the local maxima of sets not done are removed with their current key, and every live row
  pulls the contributions of its just-removed neighbours: ``w_r -= sum q_e`` over its edges
  to them (``scatter_reduce(Add)`` on int64, exact in any order).

Keys are the int64 ``w << bits | (s - 1 - m)`` of :func:`sampler.keys.key_bits`, so this is
the numba ``rounds_on_keys`` step for step and returns the same removal keys. Scalars are
opaque and state lives in arrays, so a round's kernels compile once and are reused by every
later round (and call); the only host synchronisation is one read of the stop flag a round.
"""

from __future__ import annotations

import importlib

import numpy as np

from . import checks

try:
    import drjit as dr
except ImportError as error:
    raise ImportError("backend='llvm' or 'cuda' needs Dr.Jit, which the library does not "
                      "install: pip install 'sample-elimination[mitsuba]'") from error

BACKENDS = ("llvm", "cuda")


def array_module(backend: str):
    """The ``drjit.llvm`` or ``drjit.cuda`` module; RuntimeError where that device is absent."""
    checks.choice("backend", backend, BACKENDS)
    if not dr.has_backend(dr.JitBackend.LLVM if backend == "llvm" else dr.JitBackend.CUDA):
        raise RuntimeError(f"backend={backend!r} needs Dr.Jit's {backend.upper()} backend, "
                           "which found no usable device here (use backend='llvm' or 'numba')")
    return importlib.import_module(f"drjit.{backend}")


def rounds(indptr: np.ndarray, nbr: np.ndarray, q: np.ndarray, rank: np.ndarray,
           set_size: int, count: int, bits: int, *, backend: str = "llvm") -> np.ndarray:
    """Rounds of local-maximum removal until each set has ``count`` keys above its live max.

    Same contract as :func:`sampler.rounds_numba.rounds`: row r of the CSR graph
    (``indptr``, ``nbr``) is sample ``rank[r]`` (flat index k * s + m), ``q[e]`` the quantized
    weight that ``nbr[e]`` contributes to its row (the transpose is not needed: rows pull).
    Returns, per row, the key at removal, -1 if not removed.
    """
    t = array_module(backend)
    Int64, UInt32, Bool = t.Int64, t.UInt32, t.Bool
    n = len(indptr) - 1
    k_sets = n // set_size
    n_edges = int(indptr[-1])
    size = dr.opaque(Int64, set_size)
    shift = dr.opaque(Int64, bits)
    need = dr.opaque(UInt32, count)

    nbr_d = UInt32(np.asarray(nbr, np.uint32))
    q_d = Int64(t.Int32(np.asarray(q, np.int32)))
    rank_d = Int64(np.asarray(rank, np.int64))
    set_of = UInt32(rank_d // size)
    # The row of every edge: count the row starts at each edge position, then prefix-sum.
    row = dr.zeros(UInt32, n_edges)
    if n_edges:  # Dr.Jit refuses to scatter into an empty array
        inner = UInt32(np.asarray(indptr[1:-1], np.uint32))
        dr.scatter_reduce(dr.ReduceOp.Add, row, UInt32(1), inner,
                          inner < dr.opaque(UInt32, n_edges))
        row = dr.cumsum(row)

    weight_sum = dr.zeros(Int64, n)
    dr.scatter_reduce(dr.ReduceOp.Add, weight_sum, q_d, row)
    key = (weight_sum << shift) | (size - 1 - rank_d % size)  # live keys; -1 once removed
    removal = dr.full(Int64, -1, n)
    done = dr.zeros(Bool, k_sets)
    dr.eval(key, removal, done, set_of, row, nbr_d, q_d)
    while True:
        active = (key >= 0) & ~dr.gather(Bool, done, set_of)
        edge_active = dr.gather(Bool, active, row)
        nbr_max = dr.full(Int64, -1, n)
        dr.scatter_reduce(dr.ReduceOp.Max, nbr_max, dr.gather(Int64, key, nbr_d, edge_active),
                          row, edge_active)
        top = active & (key > nbr_max)
        # Each set's largest live key; rows removed above it are sequential removals.
        live_max = dr.full(Int64, -1, k_sets)
        dr.scatter_reduce(dr.ReduceOp.Max, live_max, key, set_of, active)
        counted = dr.zeros(UInt32, k_sets)
        above = (removal > dr.gather(Int64, live_max, set_of)) & dr.gather(Bool, ~done, set_of)
        dr.scatter_reduce(dr.ReduceOp.Add, counted, UInt32(1), set_of, above)
        done = done | (counted >= need)
        dr.eval(done)
        fresh = top & ~dr.gather(Bool, done, set_of)
        removal = dr.select(fresh, key, removal)
        key = dr.select(fresh, -1, key)
        # Local maxima are pairwise non-adjacent: no removed row pulls from another one.
        pull = dr.gather(Bool, fresh, nbr_d) & dr.gather(Bool, key >= 0, row)
        loss = dr.zeros(Int64, n)
        dr.scatter_reduce(dr.ReduceOp.Add, loss, q_d, row, pull)
        key = dr.select(key >= 0, key - (loss << shift), key)
        stop = dr.all(done)
        dr.eval(key, removal, stop)
        if stop[0]:  # the round's one host synchronisation
            break
    return removal.numpy().astype(np.int64, copy=False)


__all__ = ["BACKENDS", "array_module", "rounds"]
