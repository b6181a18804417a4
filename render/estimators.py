"""Per-pixel error estimates that decide whether a pixel needs the next power-of-two level.

All estimates are *relative* errors of the pixel's luminance mean, so one threshold means
the same thing in bright and dark regions. With ``y_i`` the luminance of the pixel's i-th
sample (in progressive order) and ``N`` the samples taken so far (a power of two),

- ``difference``: the relative difference of the two last power-of-two prefix means,

  .. math:: e = |\\bar y_N - \\bar y_{N/2}| / \\sqrt{\\bar y_N^2 + \\varepsilon^2},
            \\quad \\bar y_K = \\tfrac{1}{K} \\sum_{i<K} y_i.

  With progressively ordered samples each prefix is itself a well-distributed set, so the
  change from ``N/2`` to ``N`` samples tracks the remaining error (Yuksel 2015, Sec. 5.1);
  with unordered samples a prefix is a clumped subset and the estimate is unreliable.

- ``variance``: the standard error of the mean (sample variance of the mean), relative,

  .. math:: e = \\sqrt{s^2 / N} / \\sqrt{\\bar y_N^2 + \\varepsilon^2}, \\quad
            s^2 = \\tfrac{1}{N-1} \\big(\\sum_{i<N} y_i^2 - N \\bar y_N^2\\big).

  It assumes independent samples and so overestimates the error of stratified or blue
  noise sets, but it needs no ordering.

``\\varepsilon`` (:data:`EPSILON`) keeps near-black pixels, whose relative error is
meaningless, from asking for all samples; ``\\varepsilon^2 = 10^{-2}`` is relMSE's offset, so
``e^2`` estimates the pixel's relMSE term. The true per-pixel error that scores the experiment
(:func:`render.metrics.relative_error`) uses the same denominator.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from sampler import checks

__all__ = ["EPSILON", "ESTIMATORS", "check_estimator", "relative_error"]

#: Offset of the relative-error denominator ``sqrt(mean^2 + EPSILON^2)`` (as relMSE's 1e-2).
EPSILON = 0.1

#: Names accepted by ``estimator=``.
ESTIMATORS = ("difference", "variance")


def check_estimator(estimator: str) -> str:
    """Return ``estimator`` if it is one of :data:`ESTIMATORS` (TypeError if not a string,
    ValueError naming the choices if unknown)."""
    return checks.choice("estimator", estimator, ESTIMATORS)


def relative_error(estimator: str, n: int, sum_all: mi.Float, sum_new: mi.Float,
                   sum_sq: mi.Float | None) -> mi.Float:
    """Estimated relative error of each pixel's mean after ``n`` samples (Dr.Jit arrays).

    ``sum_all`` is the luminance sum over all ``n`` samples, ``sum_new`` over the last
    ``n/2`` of them (so ``sum_all - sum_new`` is the ``n/2`` prefix), ``sum_sq`` the sum
    of squared luminances (needed by ``variance`` only). ``n`` is passed opaquely so one
    kernel serves every level.
    """
    n_f = dr.opaque(mi.Float, n)
    mean = sum_all / n_f
    denom = dr.sqrt(mean * mean + EPSILON * EPSILON)
    if estimator == "difference":
        half_mean = (sum_all - sum_new) / (0.5 * n_f)
        return dr.abs(mean - half_mean) / denom
    # dr.select, not dr.maximum: LLVM 23 cannot always select a scalarized fmaximum.
    centred = sum_sq - n_f * mean * mean
    var = dr.select(centred > 0.0, centred, 0.0) / (n_f - 1.0)
    return dr.sqrt(var / n_f) / denom
