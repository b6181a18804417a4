"""Mitsuba 3 sampler ``<sampler type="elimination">``: progressive Poisson disk sets per pixel.

Every pixel draws from the same shared set family (:mod:`sampler.mitsuba.sets`): ``next_2d`` call number
``d`` of a sample reads 2D set ``d`` (pixel, lens, light, ...; past the last set the sets are
reused with an independent scramble), ``next_1d`` call number ``d`` reads 1D set ``d`` the same
way. The two calls count separately, so the third ``next_2d`` is always the light sample however
many ``next_1d`` calls come in between.

Per-pixel randomization. With ``key = H(H(H(seed) ^ pixel) ^ epoch)`` (``H`` a 32-bit integer
hash, ``epoch`` below) and ``h = H(key ^ H(d ^ tag))`` per dimension, sample number ``i`` of
dimension ``d`` is::

    x = frac(S[set(d)][pi(i)] + shift(h))

- ``shift(h)`` is a toroidal (Cranley-Patterson) shift in ``[0, 1)^2``. The sets are generated
  with toroidal distances, so a shifted set is still a Poisson disk set of the same quality.
  Its x component is the top 24 bits of ``h``, which the permutation (low bits) does not use;
  y comes from ``H(h ^ tag)``.
- ``pi`` permutes the sample index. ``ordered=True`` (default): for ``i`` in ``[2^k, 2^(k+1))``,
  ``pi(i) = i XOR (h mod 2^k)``, which maps every block ``[2^k, 2^(k+1))`` onto itself, so the
  first ``2^k`` samples of every pixel are exactly the progressive set's first ``2^k`` (a Poisson
  disk set) while the pairing of different dimensions' samples differs per pixel.
  ``ordered=False``: a full hash-keyed bijection of ``[0, N)`` per pixel and dimension, the same
  sets in a random order (the paper's control, Fig. 8).
- In mode ``"joint"`` the pixel, lens and light dimensions share one permutation (keyed on the
  group, not on ``d``) so that their ``i``-th samples stay one 6D sample.

``H`` is the "lowbias32" integer finalizer found by C. Wellons' hash-prospector (two multiply /
xorshift rounds, bias ~0.17 of the ideal avalanche); Mitsuba's ``sample_tea_32`` with its
default 4 rounds is visibly correlated for consecutive inputs.

Lanes (:mod:`sampler.mitsuba.lanes`, shared with ``sobol`` and ``pmj02``): lane ``j`` draws
sample ``sample[j]`` of pixel ``pixel[j]``; ``mi.render``'s ``seed(seed, wavefront_size)`` lays
lanes out as ``pixel * N + sample``. A sample number ``s >= N`` is served as sample ``s % N`` of
epoch ``s // N``: epoch ``e`` is another independent randomization of the same set, so longer
runs stay unbiased (Poisson disk within each epoch of ``N``). ``advance()`` moves every lane to
its next sample number (the scalar variants' per-pixel loop); Mitsuba's multi-pass rendering
(an integrator's ``samples_per_pass`` below the spp) lays lanes out differently, so it raises a
``RuntimeError`` instead of producing wrong samples. The set tables live in a plain holder
object that Dr.Jit does not traverse (they have another size than the wavefront).
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .. import checks
from . import lanes, sets
from .lanes import LaneSampler
from .scrambling import full_permutation, hash32, prefix_permutation, toroidal, unit
from .tables import DeviceTable, device_table

NAME = "elimination"
# Salts that separate the hash streams (arbitrary odd constants).
_TAG_SEED, _TAG_1D, _TAG_2D, _TAG_GROUP = 0x68E31DA4, 0x1B56C4E9, 0x9E3779B9, 0x7F4A7C15
_TAG_Y = 0x297A2D39


class _Tables:
    """The set family's 2D and 1D sets as device tables (:mod:`sampler.mitsuba.tables`)."""

    def __init__(self, family: sets.SetFamily):
        self.family = family
        self.n = family.sample_count
        self.bits = self.n.bit_length() - 1
        self.joint = family.joint_pairs
        self.pairs = DeviceTable(family.pairs, mi.Float)
        self.singles = DeviceTable(family.singles, mi.Float)

    def pair(self, set_index, index):
        """Sample ``index`` of 2D set ``set_index`` as an ``mi.Point2f``."""
        return self.pairs.entry(mi.Point2f, set_index, index)

    def single(self, set_index, index):
        """Sample ``index`` of 1D set ``set_index`` as an ``mi.Float``."""
        return self.singles.first(mi.Float, set_index, index)


def _wrap(d, count: int, first: int):
    """Set of dimension ``d``: ``d`` itself below ``count``, else cycling over sets
    ``first .. count - 1`` (the joint sets are never reused as independent ones)."""
    return dr.select(d < count, d, first + (d - first) % (count - first))


class EliminationSamplerBase(LaneSampler):
    """Methods of the sampler; :func:`sampler_class` puts them on a subclass of the variant's
    ``mi.Sampler`` (seeding, counters and copies: :class:`~sampler.mitsuba.lanes.LaneSampler`).
    Its parameters, from XML or a dict (name, type, default, meaning):

    .. list-table::

       * - ``sample_count``
         - integer
         - 64
         - The size of the progressive sets: samples per pixel, a power of two (other values
           are rounded up with a warning).
       * - ``seed``
         - integer
         - 0
         - Selects the set family; the render seed given to ``mi.render``
           only re-randomizes.
       * - ``ordered``
         - boolean
         - true
         - Progressive order; false: a random per-pixel order of the
           same sets (the paper's control).
       * - ``mode``
         - string
         - ``union2d``
         - ``union2d`` (independent 2D sets) or ``joint`` (pixel,
           lens and light as one 6D set).
       * - ``ratio``
         - float
         - :data:`~sampler.mitsuba.sets.DEFAULT_RATIO`
         - Candidates per sample M/N of the elimination, > 1.
    """

    NAME = NAME
    LABEL = "EliminationSampler"
    SALT = _TAG_SEED

    def _configure(self, props) -> None:
        self.m_family_seed = self._param(props, "seed", 0, checks.integer)
        self.m_ordered = self._param(props, "ordered", True, checks.boolean)
        self.m_mode = self._param(props, "mode", "union2d", checks.choice, sets.MODES)
        self.m_ratio = self._param(props, "ratio", sets.DEFAULT_RATIO, checks.real, low=1.0,
                                   strict=True)
        self._tables = None

    def _params(self) -> dict:
        return {"seed": self.m_family_seed, "ordered": self.m_ordered, "mode": self.m_mode,
                "ratio": self.m_ratio}

    def _resize(self, n: int) -> None:
        if self._tables is None or self._tables.n != n:
            self._tables = _tables(n, self.m_family_seed, self.m_mode, self.m_ratio)

    def family(self) -> sets.SetFamily:
        """The shared sets this sampler serves (numpy arrays)."""
        return self._tables.family

    # -- samples -----------------------------------------------------------------------------

    def _index(self, h):
        """Permuted set index of the current sample, keyed by ``h``."""
        t = self._tables
        index = self.m_sample & (t.n - 1)
        if self.m_ordered:
            return prefix_permutation(index, h, t.bits)
        return full_permutation(index, h, t.bits)

    def _sample_1d(self, d):
        """Sample of 1D set ``d``, scrambled per pixel."""
        t = self._tables
        h = hash32(self.m_key ^ hash32(d ^ _TAG_1D))
        value = t.single(_wrap(d, t.singles.rows, 0), self._index(h))
        return toroidal(value, unit(h))

    def _sample_2d(self, d):
        """Sample of 2D set ``d``, scrambled per pixel."""
        t = self._tables
        h = hash32(self.m_key ^ hash32(d ^ _TAG_2D))
        if t.joint:
            group = dr.select(d < t.joint, 0, d)
            group_hash = hash32(self.m_key ^ hash32(group ^ _TAG_GROUP))
        else:
            group_hash = h
        p = t.pair(_wrap(d, t.pairs.rows, t.joint), self._index(group_hash))
        return mi.Point2f(toroidal(p.x, unit(h)), toroidal(p.y, unit(hash32(h ^ _TAG_Y))))


def _tables(n: int, seed: int, mode: str, ratio: float) -> _Tables:
    """The device tables of one set family, uploaded once per variant and shared by every
    sampler (and every clone and fork) that serves it."""
    return device_table((NAME, n, seed, mode, ratio),
                        lambda: _Tables(sets.load(n, seed=seed, mode=mode, ratio=ratio)))


def sampler_class() -> type:
    """The ``elimination`` sampler class of the current Mitsuba variant."""
    return lanes.sampler_class(EliminationSamplerBase)


def register() -> None:
    """Register ``<sampler type="elimination">`` for the current Mitsuba variant."""
    lanes.register(EliminationSamplerBase)
