"""Hash-based per-pixel randomization shared by the Mitsuba samplers.

All functions but :func:`reverse_bits_numpy` use Dr.Jit operators only, so they work on
``mi.UInt32`` of any backend and on Python ``int`` (scalar variants).
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

MASK32 = 0xFFFFFFFF
_TAG_PERM = 0x3C6EF372


def hash32(x):
    """Avalanching 32-bit integer hash ("lowbias32", a bijection of ``[0, 2^32)``).

    Written with Dr.Jit operators only, so it works on ``mi.UInt32`` of any backend and on
    Python ``int`` (scalar variants); the masks make Python's unbounded ints wrap like uint32.
    """
    x = x ^ (x >> 16)
    x = (x * 0x7FEB352D) & MASK32
    x = x ^ (x >> 15)
    x = (x * 0x846CA68B) & MASK32
    return x ^ (x >> 16)


def dimension_hash(key, d, tag: int):
    """``H(key ^ (d * phi + tag))``: the hash of dimension ``d`` of a sample with key ``key``.

    The Weyl step ``d * phi + tag`` (``phi`` odd) is a bijection of ``d``, so dimensions get
    distinct inputs that differ in many bits, and one hash per dimension suffices (``key`` is
    itself a hash output).
    """
    return hash32(key ^ ((d * 0x9E3779B1 + tag) & MASK32))


def unit(h):
    """The top 24 bits of ``h`` as a float in ``[0, 1 - 2^-24]``."""
    return mi.Float(h >> 8) * (1.0 / (1 << 24))


def toroidal(value, shift):
    """``frac(value + shift)`` for both in ``[0, 1)``; exact, always ``< 1``."""
    u = value + shift
    return dr.select(u >= 1, u - 1, u)


def prefix_permutation(i, h, bits: int):
    """``i XOR (h mod 2^k)`` for ``i`` in ``[2^k, 2^(k+1))`` (0 stays 0).

    The high bit ``2^k`` of ``i`` is found by smearing ``i`` to ``2^(k+1) - 1``; ``bits`` is
    ``log2(N)``, the number of smear steps needed for ``i < N``.
    """
    return i ^ (h & (_smear(i, bits) >> 1))


def full_permutation(i, h, bits: int):
    """A hash-keyed bijection of ``[0, 2^bits)``: three rounds of xor key, multiply by an odd
    key (bijective modulo ``2^bits``) and xorshift by half the width (bijective as well)."""
    return _mix(i, h, (1 << bits) - 1, max(1, (bits + 1) // 2))


def block_permutation(i, h, bits: int):
    """A hash-keyed bijection of ``[0, 2^bits)`` that maps every block ``[2^k, 2^(k+1))`` onto
    itself (0 stays 0): the low ``k`` bits of ``i`` go through :func:`full_permutation`'s
    rounds of width ``k``, keyed by ``h`` and ``k``.

    Like :func:`prefix_permutation`, the first ``2^m`` indices map onto themselves, but inside
    a block the order is a pseudo-random one rather than an XOR: an XOR keeps the pairs
    ``{2l, 2l + 1}``, the quadruples and so on, so two dimensions permuted by XORs pair index
    ``j`` with ``j ^ c`` everywhere; in tables built level by level, where point ``j >= 4^l``
    lies in the stratum of side ``2^-l`` of point ``j mod 4^l``, that pairs the strata of the
    two dimensions by one fixed map at every sample count.
    """
    mask = _smear(i, bits) >> 1
    width = _count_bits(mask)
    return (i & ~mask & MASK32) | _mix(i & mask, h ^ mask, mask, (width + 1) >> 1)


def _mix(i, h, mask, shift):
    """Three rounds of xor key, multiply by an odd key and xorshift on the bits of ``mask``
    (``2^k - 1``); each step is a bijection of ``[0, 2^k)`` for any ``shift >= 1`` (and
    ``k = 0``, where ``shift`` may be 0, leaves only 0)."""
    for _ in range(3):
        h = hash32(h ^ _TAG_PERM)
        i = i ^ (h & mask)
        i = (i * (h | 1)) & mask
        i = i ^ (i >> shift)
    return i


def _smear(i, bits: int):
    """``i`` with every bit below its highest set bit set (``2^(k+1) - 1`` for ``i`` in
    ``[2^k, 2^(k+1))``); ``bits`` bounds the width of ``i``."""
    step = 1
    while step < bits:
        i = i | (i >> step)
        step *= 2
    return i


def _count_bits(x):
    """Number of set bits (``mi.UInt32`` or ``int``)."""
    return x.bit_count() if isinstance(x, int) else dr.popcnt(x)


def laine_karras(x, seed):
    """A seed-keyed bijection of ``[0, 2^32)`` in which bit ``k`` of the result depends only on
    bits ``0..k`` of ``x``: an addition, a multiplication by an odd number and
    ``x ^= x * even`` carry upwards only (the permutation of Laine & Karras 2011, "Stratified
    sampling for stochastic transparency", with two of their multiplier constants and, as in
    Burley 2020, an odd multiplier taken from the seed). Three multiplications, not the
    four-constant form: they are the cost of the scramble, which the samplers call once per
    coordinate (docs/samplers.md, "Cost").
    """
    x = (x + seed) & MASK32
    x = x ^ ((x * 0x6C50B47C) & MASK32)
    x = (x * ((seed >> 16) | 1)) & MASK32
    return x ^ ((x * 0xB82F1E52) & MASK32)


def owen_scramble(v, seed):
    """Nested uniform (Owen) scramble of the 32-bit fraction ``v`` (bit 31 = 1/2).

    With the bits reversed ("digit order": bit ``p`` holds the digit of weight ``2^-(p+1)``),
    :func:`laine_karras` flips each digit depending only on the digits above it, i.e. it swaps
    the two halves of every dyadic interval by a random choice per interval (Burley 2020,
    "Practical Hash-based Owen Scrambling"). The top ``a`` bits of the result are a bijection
    of the top ``a`` bits of ``v``, so dyadic intervals map onto dyadic intervals: a
    (0, m, 2)-net stays one. Applied to a sample *index* the same map permutes every aligned
    block of ``2^m`` indices onto an aligned block of ``2^m``. Samplers that hold values in
    digit order already call ``dr.brev(laine_karras(digits, seed))`` and save a reversal.
    """
    return dr.brev(laine_karras(dr.brev(v), seed))


def reverse_bits_numpy(a: np.ndarray) -> np.ndarray:
    """``dr.brev`` of every element of a ``uint32`` numpy array (digit order of tables)."""
    a = a.astype(np.uint32)
    for shift, mask in ((1, 0x55555555), (2, 0x33333333), (4, 0x0F0F0F0F), (8, 0x00FF00FF),
                        (16, 0x0000FFFF)):
        mask = np.uint32(mask)
        a = ((a >> np.uint32(shift)) & mask) | ((a & mask) << np.uint32(shift))
    return a
