"""The removal keys: ``w << bits | (s - 1 - m)`` in one int64, for a sample of weight ``w``
and index ``m`` in its set of ``s``, so that one comparison orders by weight, then by lower
index (see :mod:`sampler.elimination` for why the rounds are exact on them).

Each function is compiled and serves both Python and the kernels: one definition of the key
layout.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Quantized pair weights are at most 2**30 (:func:`sampler.weights.quantize`).
_WEIGHT_BITS = 30


@njit(cache=True)
def key_bits(set_size: int) -> int:
    """Bits of the index part of a key: the fewest (at least 1) that hold ``s - 1``."""
    bits = 1
    while (1 << bits) < set_size:
        bits += 1
    return bits


@njit(cache=True)
def keys_fit(max_degree: int, bits: int) -> bool:
    """Whether keys with ``bits`` index bits stay below 2**63 for rows of at most
    ``max_degree`` edges (each edge adds at most 2**30 to a weight)."""
    return max_degree < 2 ** (62 - _WEIGHT_BITS - bits)


@njit(cache=True)
def pack_keys(wsum: np.ndarray, rank: np.ndarray, set_size: int, bits: int) -> np.ndarray:
    """:func:`initial_keys` for compiled callers."""
    for r in range(wsum.shape[0]):
        wsum[r] = (wsum[r] << bits) | (set_size - 1 - rank[r] % set_size)
    return wsum


# Python calls this one, compiled functions its callee pack_keys: numba 0.68 fails to box the
# arrays of a cached function that was loaded as the callee of another one first.
@njit(cache=True)
def initial_keys(wsum: np.ndarray, rank: np.ndarray, set_size: int, bits: int) -> np.ndarray:
    """Keys ``w << bits | (s - 1 - m)`` in place over the row sums ``wsum`` (row r is sample
    m = rank[r] % s)."""
    return pack_keys(wsum, rank, set_size, bits)


__all__ = ["initial_keys", "key_bits", "keys_fit", "pack_keys"]
