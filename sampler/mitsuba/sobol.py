"""Mitsuba 3 sampler ``<sampler type="sobol">``: Owen-scrambled Sobol' (0,2)-sequences padded
per 2D dimension pair (Burley 2020, "Practical Hash-based Owen Scrambling").

Every ``next_2d`` (pixel, lens, light, ...) serves the first two Sobol' dimensions, every
``next_1d`` the first, each with its own randomization. With the lane keys of
:mod:`sampler.mitsuba.lanes` and, for call number ``d`` of a sample,
``h = H(pixel_key ^ (d * phi + tag))``, sample number ``i`` of a pixel is::

    j = owen(i, h)                                   (the index shuffle)
    x = owen(sobol_0(j), H(h ^ tag_x)),  y = owen(sobol_1(j), H(h ^ tag_y))

- ``sobol_0(j)`` is the van der Corput radical inverse (``j`` with its 32 bits reversed),
  ``sobol_1(j)`` the second Sobol' dimension (primitive polynomial ``x + 1``: its generator
  matrix is Pascal's triangle mod 2, so output digit ``p`` (from the top) is the XOR of the
  index bits ``k`` with ``p & k == p``; :func:`sobol_1_digits` computes that superset sum in 5
  steps). Both are computed and scrambled in digit order (bits reversed), which saves the
  reversals before each scramble.
  Together they are a (0, 2)-sequence: every aligned block of ``2^m`` consecutive indices
  ``[c 2^m, (c + 1) 2^m)`` is a (0, m, 2)-net.
- ``owen`` is :func:`~sampler.mitsuba.scrambling.owen_scramble`. On the coordinates it is a
  nested uniform scramble, which maps dyadic intervals onto dyadic intervals and so keeps every
  net a net. On the index it flips each bit depending only on the bits above it, so the first
  ``2^m`` sample numbers of a pixel map onto one aligned block of ``2^m`` Sobol' indices: every
  power-of-two prefix of every pixel's sequence, in every dimension pair, is a (0, m, 2)-net
  (and every 1D dimension has one sample in each interval of length ``2^-m``).
- Each dimension pair has its own index shuffle, so different pairs are decorrelated
  ("padding", Burley Sec. 4) while each keeps its stratification.

Samples are 24-bit fractions (``[0, 1 - 2^-24]``), exact as floats. Sample numbers are not
wrapped at ``sample_count``: the sequence continues with the same property up to ``2^32``
samples per pixel, so ``sample_count`` only sets ``mi.render``'s lane layout.

Parameters: the table of the sampler class below.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .. import checks
from . import lanes
from .lanes import LaneSampler
from .scrambling import MASK32, dimension_hash, hash32, laine_karras, owen_scramble, unit

NAME = "sobol"
_TAG_SEED, _TAG_1D, _TAG_2D, _TAG_X, _TAG_Y = (
    0x2545F491, 0x4F1BBCDD, 0x94D049BB, 0xBF58476D, 0x1CE4E5B9)
#: The coordinate scramble on values in digit order (bit ``p`` = digit of weight
#: ``2^-(p+1)``): Owen's, see :func:`~sampler.mitsuba.scrambling.owen_scramble`.
_scramble = laine_karras
#: Bits ``p`` without bit ``b`` of ``p``, for ``b = 0..4`` (see :func:`sobol_1_digits`).
_SUPERSET_MASKS = (0x55555555, 0x33333333, 0x0F0F0F0F, 0x00FF00FF, 0x0000FFFF)


def sobol_1_digits(index):
    """Second Sobol' dimension of ``index`` in digit order (``dr.brev`` of it is the 32-bit
    fraction).

    Digit ``p`` is the XOR of the index bits ``k`` with ``binom(k, p)`` odd, i.e.
    ``p & k == p`` (Lucas): a superset sum over the 5 bits of ``p``, which is, for
    ``b = 0..4``, ``z ^= (z >> 2^b) & mask_b`` (``mask_b``: the positions without bit ``b``).
    The first dimension, van der Corput, is the index itself in digit order.
    """
    z = index
    for b, mask in enumerate(_SUPERSET_MASKS):
        z = z ^ ((z >> (1 << b)) & mask)
    return z


def _salt(seed: int) -> int:
    return hash32((seed & MASK32) ^ _TAG_SEED)


class SobolSamplerBase(LaneSampler):
    """Methods of the ``sobol`` sampler (see the module docstring); its parameters, with their
    types and defaults:

    .. list-table::

       * - ``sample_count``
         - integer
         - 64
         - ``mi.render``'s lane layout (the sequence goes on past it): samples per pixel, a
           power of two (other values are rounded up with a warning).
       * - ``seed``
         - integer
         - 0
         - Mixed into every pixel key, besides the render seed.
    """

    NAME = NAME
    LABEL = "SobolSampler"

    def _configure(self, props) -> None:
        self.m_sequence_seed = self._param(props, "seed", 0, checks.integer)

    def _seed_salt(self) -> int:
        return _salt(self.m_sequence_seed)

    def _params(self) -> dict:
        return {"seed": self.m_sequence_seed}

    def _sample_key(self, sample):
        """One key for the whole sequence: sample numbers past ``sample_count`` continue it."""
        return self.m_pixel_key

    def _index(self, h):
        return owen_scramble(self.m_sample, h)

    def _sample_1d(self, d):
        """Dimension ``d``: van der Corput of the shuffled index, Owen-scrambled."""
        h = dimension_hash(self.m_key, d, _TAG_1D)
        return unit(dr.brev(_scramble(self._index(h), hash32(h ^ _TAG_X))))

    def _sample_2d(self, d):
        """Pair ``d``: Sobol' dimensions 0 and 1 of the shuffled index, Owen-scrambled."""
        h = dimension_hash(self.m_key, d, _TAG_2D)
        j = self._index(h)
        return mi.Point2f(unit(dr.brev(_scramble(j, hash32(h ^ _TAG_X)))),
                          unit(dr.brev(_scramble(sobol_1_digits(j), hash32(h ^ _TAG_Y)))))


def sampler_class() -> type:
    """The ``sobol`` sampler class of the current Mitsuba variant."""
    return lanes.sampler_class(SobolSamplerBase)


def register() -> None:
    """Register ``<sampler type="sobol">`` for the current Mitsuba variant."""
    lanes.register(SobolSamplerBase)
