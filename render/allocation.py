"""Budget and target-error allocation: samples go where they lower the image's relMSE most.

Model. A pixel ``i`` with ``n`` samples has the expected relMSE term ``e_i(n) = v_i / n``,
where ``v_i`` is its term per sample: each RGB channel's sample variance over
``mean^2 + eps^2`` (:data:`render.estimators.EPSILON`), averaged over the channels as relMSE
averages them. For a total of ``N`` samples the allocation with the least mean relMSE is
``n_i ~ sqrt(v_i)`` (Neyman allocation), with the mean ``(mean sqrt v)^2 P / N`` against
uniform rendering's ``mean(v) P / N``: never more (Cauchy-Schwarz), less by the gain
``G = mean(v) / (mean sqrt v)^2``.

Levels. A pixel takes samples in powers of two, each level a prefix of its sequence.
Doubling pixel ``i`` from ``m`` to ``2m`` samples costs ``m`` and lowers its term by
``e_i(m) / 2``: an *item* of gain per sample ``e_i(m) / (2m)``. Along a pixel's chain of
doublings the gain per sample falls by 4 each time, so taking items in falling order of
gain per sample until the budget is spent is the best allocation over powers of two for the
estimated ``v``, and it tends to ``n_i ~ sqrt(v_i)``. A round (:func:`budget_cut`,
:func:`target_cut`) finds the gain-per-sample cut of all items that fit the budget left (or
that reach the target) and doubles each pixel whose *first* item lies above it; the new
samples sharpen the estimates before the next round. Keys are ``log2`` of the gain per sample
in bins of 1/:data:`BINS_PER_OCTAVE` octave, counted per bin and level in one histogram (one
host read a round); the bin at the cut is left out, so a round never overspends. When no first
item fits any more, :func:`fill` gives the budget left to single doublings in falling order
of gain per sample (ties: pixel order) while they fit, so the total never exceeds
``budget x pixels`` and falls short of it by less than the cheapest doubling left.

Estimates that do not decide on one draw. ``v_i`` comes from all of the pixel's samples so
far (its RGB sums and squared sums), over means pooled with the 3 x 3 neighbourhood (a noisy
pixel's denominator steadied); then half of it is replaced by its 3 x 3 neighbourhood mean
(:func:`pooled`): a pixel whose samples happen to agree still takes the level its neighbours
need. ``v / n`` is the error of independent samples; stratified and blue-noise sets have
less, by a factor that varies over the image (smooth regions converge faster). So each
estimate is calibrated by ``q_i = sum d^2 / sum v / n`` over the 5 x 5 pixels around it
(:func:`calibration`), with ``d`` the relative change of a pixel's mean over its last level,
whose square estimates the error of the mean before it (``e(n/2) - e(n)``, which is
``e(n)`` for independent samples): the prediction follows the sampler. The spread of the
estimates that their noise explains is then taken out (:func:`shrink`, from two
independent half-sample estimates), so pixels alike but for noise take the same levels.

Defensive share. The pilot gives every pixel ``max(min_spp, 2^floor(log2(share x budget)))``
samples (:func:`pilot_level`), so whatever the estimates, no pixel has fewer and the image's
expected error is at most uniform rendering's at the pilot's spp: with errors falling as
``1 / n``, at most ``budget / pilot`` times uniform rendering's at the budget (8 for the default
share 1/8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from .estimators import EPSILON

__all__ = ["BINS_PER_OCTAVE", "DEFAULT_SHARE", "FILL_SHARE", "OWN_WEIGHT", "Estimate",
           "Moments", "Summary", "budget_cut", "calibration", "chosen", "estimate", "fill",
           "neighbourhood_mean", "pilot_level", "pooled", "pooled_all", "relative_variance",
           "shrink", "summarize", "target_cut", "window_sum"]

#: Default defensive share: the part of the budget the pilot spreads uniformly.
DEFAULT_SHARE = 1 / 8
#: Weight of a pixel's own ``v`` in :func:`pooled` (the rest: its 3 x 3 neighbourhood mean).
OWN_WEIGHT = 0.5
#: Histogram bins per octave of gain per sample.
BINS_PER_OCTAVE = 16
#: Octaves of gain per sample the histogram covers (keys outside are clamped to its ends).
KEY_OCTAVES = (-64, 16)
#: Bins between consecutive items of one pixel (gain per sample falls 4x a doubling).
ITEM_STEP = 2 * BINS_PER_OCTAVE
#: Share of the budget below which what is left goes to :func:`fill` at once.
FILL_SHARE = 0.02
#: Levels 2^0 ... 2^16 a histogram keeps apart.
LEVELS = 17
_BINS = (KEY_OCTAVES[1] - KEY_OCTAVES[0]) * BINS_PER_OCTAVE


def pilot_level(budget: float, min_spp: int, share: float = DEFAULT_SHARE) -> int:
    """Samples of the pilot: ``min_spp`` or, where larger, the largest power of two up to
    ``share x budget``; at most the largest power of two up to ``budget / 2`` (half the
    budget stays for the allocation), and at least 1."""
    floor_share = 1 << max(0, math.floor(math.log2(share * budget))) if share * budget >= 1 else 1
    half = 1 << max(0, math.floor(math.log2(budget / 2))) if budget >= 2 else 1
    return max(1, min(max(min_spp, floor_share), half))


def _vector(k: int) -> type:
    """The current variant's Dr.Jit type of ``k`` floats a lane (a pixel's quantities
    gathered together, one load a pixel)."""
    return {1: mi.Float, 2: mi.Vector2f, 3: mi.Vector3f, 4: mi.Vector4f}[k]


def _packed(values: list[mi.Float]) -> mi.Float:
    """``values`` interleaved (pixel-major, one vector a pixel), evaluated."""
    out = dr.ravel(_vector(len(values))(*values)) if len(values) > 1 else mi.Float(values[0])
    dr.eval(out)
    return out


def _unpacked(vector, k: int) -> list[mi.Float]:
    return [vector] if k == 1 else [vector[i] for i in range(k)]


def neighbourhood_mean(values: list[mi.Float], width: int, height: int) -> list[mi.Float]:
    """Mean of each of ``values`` over each pixel's 3 x 3 window (the pixels of it inside the
    grid); up to four values, read together."""
    k = len(values)
    packed = _packed(values)
    pixel = dr.arange(mi.UInt32, width * height)
    y = mi.Int32(pixel // width)
    xx = mi.Int32(pixel) - y * width
    total, count = dr.zeros(_vector(k), width * height), dr.zeros(mi.Float, width * height)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nx, ny = xx + dx, y + dy
            inside = (nx >= 0) & (nx < width) & (ny >= 0) & (ny < height)
            total += dr.gather(_vector(k), packed, mi.UInt32(ny * width + nx), inside)
            count += dr.select(inside, 1.0, 0.0)
    return _unpacked(total / count, k)


def pooled(v: mi.Float, width: int, height: int, own: float = OWN_WEIGHT) -> mi.Float:
    """``own`` of each pixel's ``v`` plus ``1 - own`` of its 3 x 3 neighbourhood mean."""
    return own * v + (1.0 - own) * neighbourhood_mean([v], width, height)[0]


@dataclass
class Moments:
    """A pixel's RGB sums and squared sums over its samples, and the same before its last
    level (flat arrays over the sampled grid, one ``mi.Color3f`` each)."""

    sums: mi.Color3f
    squares: mi.Color3f
    sums_before: mi.Color3f
    squares_before: mi.Color3f
    spp: mi.UInt32


def relative_variance(sums: mi.Color3f, squares: mi.Color3f, n: mi.Float,
                      mean: mi.Color3f) -> mi.Float:
    """The relMSE term per sample of pixels with RGB ``sums`` and ``squares`` over ``n``
    samples: each channel's sample variance over ``mean^2 + eps^2``, averaged over the
    channels (0 where ``n < 2``). ``mean`` is the mean the denominator uses."""
    v = mi.Float(0.0)
    for c in range(3):
        centred = squares[c] - sums[c] * sums[c] / n
        # dr.select, not dr.maximum: LLVM 23 cannot always select a scalarized fmaximum.
        var = dr.select((n >= 2.0) & (centred > 0.0), centred / (n - 1.0), 0.0)
        v += var / (mean[c] * mean[c] + EPSILON * EPSILON)
    return v / 3.0


def pooled_all(values: list[mi.Float], width: int, height: int,
               own: float = OWN_WEIGHT) -> list[mi.Float]:
    """:func:`pooled` of each of ``values`` (up to four), read together: one kernel packs
    them, one reads what depends on the pooled values."""
    means = neighbourhood_mean(values, width, height)
    return [own * v + (1.0 - own) * mean for v, mean in zip(values, means)]


@dataclass
class Estimate:
    """Per-pixel estimates of one round (flat over the sampled grid, lazy).

    ``error``: the predicted relMSE term at the pixel's spp (pooled and calibrated ``v /
    n``); ``alloc``: the same after :func:`shrink` (what the decisions use); ``spp``: its
    samples; ``key``: the histogram bin of its first item (``-1``: at ``max_spp``).
    """

    error: mi.Float
    alloc: mi.Float
    spp: mi.Float
    key: mi.Int32


#: Radius of the window of :func:`calibration` (5 x 5 pixels), and the range of its factor.
CALIBRATION_RADIUS = 2
CALIBRATION_RANGE = (0.001, 4.0)


def window_sum(values: list[mi.Float], width: int, height: int,
               radius: int) -> list[mi.Float]:
    """Sum of each of ``values`` (up to four) over each pixel's (2 radius + 1)^2 window inside
    the grid: a row pass then a column pass, each over the values packed together."""
    k = len(values)
    pixel = dr.arange(mi.UInt32, width * height)
    y = mi.Int32(pixel // width)
    xx = mi.Int32(pixel) - y * width
    for step, coord, size in ((1, xx, width), (width, y, height)):
        packed = _packed(values)
        total = dr.zeros(_vector(k), width * height)
        for d in range(-radius, radius + 1):
            inside = (coord + d >= 0) & (coord + d < size)
            total += dr.gather(_vector(k), packed, mi.UInt32(mi.Int32(pixel) + d * step),
                               inside)
        values = _unpacked(total, k)
    return values


def calibration(difference: mi.Float, error: mi.Float, width: int, height: int) -> mi.Float:
    """Each pixel's factor from independent samples' error to its sampler's: the observed
    squared changes of the means over the predicted errors, summed over its window, within
    :data:`CALIBRATION_RANGE` (1 where the window predicts no error)."""
    observed, predicted = window_sum([difference, error], width, height, CALIBRATION_RADIUS)
    low, high = CALIBRATION_RANGE
    return dr.select(predicted > 0.0, dr.clip(observed / predicted, low, high), 1.0)


#: Floor added to ``v`` before the logarithms of :func:`shrink`, relative to its image mean
#: (a pixel without variance would otherwise be -inf).
LOG_FLOOR = 1e-3


def shrink(u: mi.Float, raw: tuple[mi.Float, mi.Float, mi.Float]) -> tuple[mi.Float, float]:
    """``u`` shrunk towards its geometric mean in log space by the part of its spread that
    the estimates' noise does not explain (one host read), and that part ``kappa``.

    ``raw``: each pixel's unpooled ``v`` from all its samples, and from the halves before and
    in its last level, two independent estimates. With ``t = log(v + f)``, their noise is
    ``N = mean((t_lower - t_upper)^2) / 4`` (a half has twice the noise variance of the
    whole); ``kappa = max(0, 1 - N / var(t))`` (James-Stein): 0 where the pixels differ by
    noise alone, so equal variance everywhere renders uniformly; near 1 where real differences
    dominate. Taken from unpooled estimates, ``kappa`` errs low for the pooled ``u`` (whose
    noise is less): more shrinkage, never less.
    """
    whole, lower, upper = raw
    floor = LOG_FLOOR * dr.mean(whole)
    t = dr.log(whole + floor)
    noise = dr.log(lower + floor) - dr.log(upper + floor)
    stats = [dr.mean(t), dr.mean(t * t), dr.mean(noise * noise)]
    dr.eval(stats)
    mean, square, noise_sq = (float(x[0]) for x in stats)
    spread = square - mean * mean
    kappa = max(0.0, 1.0 - 0.25 * noise_sq / spread) if spread > 0 else 0.0
    floor_u = LOG_FLOOR * dr.mean(u)
    t_u = dr.log(u + floor_u)
    mean_u = dr.mean(t_u)
    # Opaque: a new kappa each round must not make a new kernel.
    kappa_t = dr.opaque(mi.Float, kappa)
    return dr.exp(mean_u + kappa_t * (t_u - mean_u)) - floor_u, kappa


def estimate(m: Moments, *, width: int, height: int, max_spp: int) -> Estimate:
    """The round's :class:`Estimate` of every pixel from its :class:`Moments`.

    ``v`` of all the pixel's samples over its pooled means (a noisy pixel's denominator
    steadied), pooled, calibrated and shrunk (:func:`shrink`, whose noise comes from ``v`` of
    the halves before and in the last level, each over its own means).
    """
    n = mi.Float(m.spp)
    half = 0.5 * n
    own = [m.sums[c] / n for c in range(3)]
    means = pooled_all(own, width, height)
    u = relative_variance(m.sums, m.squares, n, mi.Color3f(means))
    d2 = mi.Float(0.0)
    for c in range(3):
        change = own[c] - dr.select(n >= 2.0, m.sums_before[c] / half, own[c])
        d2 += change * change / (means[c] * means[c] + EPSILON * EPSILON)
    (u,) = pooled_all([u], width, height)
    u *= calibration(d2 / 3.0, u / n, width, height)
    upper = mi.Color3f(m.sums - m.sums_before), mi.Color3f(m.squares - m.squares_before)
    raw = [relative_variance(sums, squares, count, mi.Color3f(sums / count))
           for sums, squares, count in ((m.sums, m.squares, n),
                                        (m.sums_before, m.squares_before, half),
                                        (*upper, half))]
    alloc, _ = shrink(u, tuple(raw))
    gain = alloc / (2.0 * n * n)  # the first item's gain per sample
    low, high = KEY_OCTAVES
    # A pixel without an estimate (one sample) goes first; log2(0) = -inf clamps to the bottom.
    octave = dr.select(m.spp < 2, float(high), dr.log2(gain))
    octave = dr.select(dr.isnan(octave), float(low), octave)
    key = mi.Int32(dr.clip((octave - low) * BINS_PER_OCTAVE, 0.0, _BINS - 1.0))
    return Estimate(u / n, alloc / n, n, dr.select(m.spp < max_spp, key, -1))


@dataclass(frozen=True)
class Summary:
    """One round's histogram and sums, read to the host.

    ``count[b, l]`` and ``gain[b, l]``: pixels with first-item bin ``b`` at spp ``2^l``, and
    the sum of their first items' gains; ``error``: sum of the estimates; ``q``: the factor
    from the estimates to the developed image's error (1 here; the film filter's
    :func:`render.splat.noise_factor` is the caller's); ``weighted``: sum of ``error x spp``,
    for the predicted gain.
    """

    count: np.ndarray
    gain: np.ndarray
    error: float
    q: float
    weighted: float


def summarize(est: Estimate) -> Summary:
    """The :class:`Summary` of ``est`` (one read of the histogram and the sums)."""
    has_item = est.key >= 0
    slot = mi.UInt32(dr.maximum(est.key, 0)) * LEVELS + dr.log2i(mi.UInt32(est.spp))
    half = _BINS * LEVELS
    hist = dr.zeros(mi.Float, 2 * half)
    dr.scatter_add(hist, 1.0, slot, has_item)
    dr.scatter_add(hist, est.alloc * 0.5, slot + half, has_item)
    totals = [dr.sum(est.error), dr.sum(est.error * est.spp), dr.sum(est.alloc)]
    dr.eval(hist, totals)
    host = hist.numpy().astype(np.float64)
    error, weighted, alloc = (float(t[0]) for t in totals)
    shape = (_BINS, LEVELS)
    # The shrunk estimates rank the items; their gains count at the unshrunk estimates' sum.
    scale = error / alloc if alloc > 0 else 0.0
    return Summary(count=host[:half].reshape(shape), gain=host[half:].reshape(shape) * scale,
                   error=error, q=1.0, weighted=weighted)


def _items(per_bin: np.ndarray, max_level: int, value: callable) -> np.ndarray:
    """Sum over every pixel's chain of items of ``value(per_bin[:, l], l, j)``, by the bin
    of item ``j`` (``ITEM_STEP`` bins below the first per step, clamped at bin 0)."""
    out = np.zeros(_BINS)
    for level in range(min(max_level, LEVELS)):
        column = per_bin[:, level]
        if not column.any():
            continue
        for j in range(max_level - level):
            shift = j * ITEM_STEP
            part = value(column, level, j)
            if shift < _BINS:
                out[:_BINS - shift] += part[shift:]
                out[0] += part[:shift].sum()
            else:
                out[0] += part.sum()
    return out


def budget_cut(summary: Summary, remaining: float, max_spp: int) -> int | None:
    """Lowest bin ``b`` such that every item in bins ``>= b`` fits ``remaining`` samples:
    the pixels whose first item lies there double this round (None: no first item fits)."""
    max_level = max_spp.bit_length() - 1
    cost = _items(summary.count, max_level, lambda c, level, j: c * float(2 ** (level + j)))
    above = np.cumsum(cost[::-1])[::-1]  # cost of every item in bins >= b
    fits = np.flatnonzero(above <= remaining)
    if not fits.size or not summary.count[fits.min():].any():
        return None
    return int(fits.min())


def target_cut(summary: Summary, reduction: float, max_spp: int) -> int:
    """Highest bin ``b`` such that the items in bins ``>= b`` lower the (calibrated) error sum
    by ``reduction``: the pixels whose first item lies there double (0: every pixel)."""
    max_level = max_spp.bit_length() - 1
    gain = _items(summary.gain * summary.q, max_level, lambda g, level, j: g * 0.5 ** j)
    above = np.cumsum(gain[::-1])[::-1]
    enough = np.flatnonzero(above >= reduction)
    return int(enough.max()) if enough.size else 0


def chosen(est: Estimate, cut: int) -> mi.Bool:
    """The pixels whose first item lies at or above bin ``cut`` (lazy)."""
    return est.key >= dr.opaque(mi.Int32, cut)


def fill(est: Estimate, remaining: int) -> mi.UInt32:
    """Pixels that double with the ``remaining`` samples: single doublings in falling order
    of first-item gain per sample (ties: pixel order), each taken if it still fits, so what
    is left is less than the cheapest doubling still open. Passes over the candidates that
    fit take the longest fitting run in that order, until none fits (one read each)."""
    candidates = dr.compress(est.key >= 0)
    taken = []
    while dr.width(candidates):
        cost = dr.gather(mi.Float, est.spp, candidates)
        fits = cost <= dr.opaque(mi.Float, float(remaining))
        candidates = dr.gather(mi.UInt32, candidates, dr.compress(fits))
        if dr.width(candidates) == 0:
            break
        cost = dr.gather(mi.Float, est.spp, candidates)
        order = dr.argsort(dr.gather(mi.Float, est.alloc, candidates) / cost, descending=True)
        ordered = dr.gather(mi.UInt32, candidates, order)
        cost = mi.UInt64(dr.gather(mi.Float, cost, order))
        spent = dr.prefix_sum(cost) + cost  # inclusive, exact in 64-bit integers
        fits = spent <= dr.opaque(mi.UInt64, remaining)
        run = dr.compress(fits)
        taken.append(dr.gather(mi.UInt32, ordered, run))
        remaining -= int(dr.gather(mi.UInt64, spent, mi.UInt32(dr.width(run) - 1))[0])
        candidates = dr.gather(mi.UInt32, ordered, dr.compress(~fits))
    if not taken:
        return mi.UInt32()
    out = dr.zeros(mi.UInt32, sum(dr.width(t) for t in taken))
    offset = 0
    for t in taken:
        dr.scatter(out, t, offset + dr.arange(mi.UInt32, dr.width(t)))
        offset += dr.width(t)
    return out
