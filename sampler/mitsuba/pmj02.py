"""Mitsuba 3 sampler ``<sampler type="pmj02">``: progressive multi-jittered (0,2) sequences
(Christensen, Kensler & Kilpatrick 2018) from the tables of :mod:`sampler.mitsuba.pmj02_tables`.

With the lane keys of :mod:`sampler.mitsuba.lanes` (a new ``key`` for every epoch of ``N``
samples) and, for call number ``d`` of a sample, ``h = H(key ^ (d * phi + tag))``, sample number
``i`` of a pixel is, for ``next_2d``::

    t = h >> (32 - log2 TABLES),   j = pi(i mod N, h)
    (x, y) = (owen(T[t][j].x, H(h ^ tag_x)), owen(T[t][j].y, H(h ^ tag_y)))

and for ``next_1d`` the ``x`` alone (a pmj02 sequence is stratified in 1D at every
power-of-two prefix as well).

- ``T[t]`` is one of the family's :data:`~sampler.mitsuba.pmj02_tables.TABLES` pmj02
  sequences (every power-of-two prefix ``2^m`` a (0, m, 2)-net).
- ``pi`` is :func:`~sampler.mitsuba.scrambling.block_permutation`: a hash-keyed
  pseudo-random order of each block ``[2^k, 2^(k+1))``, which maps every block onto itself,
  so the first ``2^m`` samples of a pixel are exactly the first ``2^m`` of ``T[t]``. The order
  inside a block must be unstructured: the tables are built level by level, so point
  ``j >= 4^l`` lies in the stratum of side ``2^-l`` of point ``j mod 4^l``, and an XOR of the
  index (``j ^ c``, which keeps ``j mod 4^l`` up to a fixed map) would pair the strata of two
  calls of a sample (pixel and lens, say) by one fixed map at every sample count: a per-pixel
  error of coupled integrands that does not fall with ``N``.
- ``owen`` is :func:`~sampler.mitsuba.scrambling.owen_scramble` of the 32-bit fixed-point
  coordinate: a nested uniform scramble maps dyadic intervals onto dyadic intervals, so a net
  stays a net. (A toroidal shift ``frac(x + u)`` would not: it splits elementary intervals.)
  The tables are uploaded in digit order (bits reversed), where the scramble is
  :func:`~sampler.mitsuba.scrambling.laine_karras` alone.

A sample number ``i >= N`` is sample ``i mod N`` of epoch ``i // N``, an independent
randomization of the same tables. Samples are 24-bit fractions in ``[0, 1 - 2^-24]``.

Parameters: the table of the sampler class below.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .. import checks
from . import lanes, pmj02_tables
from .lanes import LaneSampler
from .scrambling import (block_permutation, dimension_hash, hash32, laine_karras,
                         reverse_bits_numpy, unit)
from .tables import DeviceTable, device_table

NAME = "pmj02"
_TAG_SEED, _TAG_1D, _TAG_2D, _TAG_X, _TAG_Y = (
    0x632BE5AB, 0x85157AF5, 0x27D4EB2F, 0xD3A2646C, 0xFD7046C5)
#: The coordinate scramble on values in digit order (bit ``p`` = digit of weight
#: ``2^-(p+1)``): Owen's, see :func:`~sampler.mitsuba.scrambling.owen_scramble`.
_scramble = laine_karras
_TABLE_BITS = pmj02_tables.TABLES.bit_length() - 1


class _Tables:
    """The family's sequences as a device table (:mod:`sampler.mitsuba.tables`) in digit
    order (bits reversed, ready for the scramble)."""

    def __init__(self, family: pmj02_tables.TableFamily):
        self.family = family
        self.n = family.sample_count
        self.bits = self.n.bit_length() - 1
        self.points = DeviceTable(reverse_bits_numpy(family.points), mi.UInt32)

    def point(self, table, index):
        """Point ``index`` of sequence ``table`` in digit order (``mi.Vector2u``)."""
        return self.points.entry(mi.Vector2u, table, index)

    def x(self, table, index):
        """The x coordinate alone."""
        return self.points.first(mi.UInt32, table, index)


def _tables(n: int, seed: int) -> _Tables:
    """The device tables of one family, uploaded once per variant and shared."""
    return device_table((NAME, n, seed), lambda: _Tables(pmj02_tables.load(n, seed=seed)))


class Pmj02SamplerBase(LaneSampler):
    """Methods of the ``pmj02`` sampler (see the module docstring). Parameter, type, default
    and meaning of each row:

    .. list-table::

       * - ``sample_count``
         - integer
         - 64
         - The tables' size, at most :data:`~sampler.mitsuba.pmj02_tables.MAX_COUNT`: samples
           per pixel, a power of two (other values are rounded up with a warning).
       * - ``seed``
         - integer
         - 0
         - Selects the table family; the render seed given to ``mi.render``
           only re-randomizes.
    """

    NAME = NAME
    LABEL = "Pmj02Sampler"
    SALT = _TAG_SEED

    def _configure(self, props) -> None:
        self.m_family_seed = self._param(props, "seed", 0, checks.integer)
        self._tables = None

    def _params(self) -> dict:
        return {"seed": self.m_family_seed}

    def _resize(self, n: int) -> None:
        if n > pmj02_tables.MAX_COUNT:
            raise ValueError(f"pmj02 sampler: 'sample_count' must be at most "
                             f"{pmj02_tables.MAX_COUNT}, got {n}")
        if self._tables is None or self._tables.n != n:
            self._tables = _tables(n, self.m_family_seed)

    def family(self) -> pmj02_tables.TableFamily:
        """The tables this sampler serves (numpy arrays)."""
        return self._tables.family

    def _lookup(self, h):
        """Table and permuted index of the current sample for dimension hash ``h``."""
        t = self._tables
        table = h >> (32 - _TABLE_BITS)  # the top bits; the permutation uses the low ones
        return table, block_permutation(self.m_sample & (t.n - 1), h, t.bits)

    def _sample_1d(self, d):
        h = dimension_hash(self.m_key, d, _TAG_1D)
        return unit(dr.brev(_scramble(self._tables.x(*self._lookup(h)), hash32(h ^ _TAG_X))))

    def _sample_2d(self, d):
        h = dimension_hash(self.m_key, d, _TAG_2D)
        p = self._tables.point(*self._lookup(h))
        return mi.Point2f(unit(dr.brev(_scramble(p.x, hash32(h ^ _TAG_X)))),
                          unit(dr.brev(_scramble(p.y, hash32(h ^ _TAG_Y)))))


def sampler_class() -> type:
    """The ``pmj02`` sampler class of the current Mitsuba variant."""
    return lanes.sampler_class(Pmj02SamplerBase)


def register() -> None:
    """Register ``<sampler type="pmj02">`` for the current Mitsuba variant."""
    lanes.register(Pmj02SamplerBase)
