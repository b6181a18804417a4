"""The per-pixel error estimates on pixels whose samples are chosen, computed by hand.

Two pixels of four luminance samples each, in progressive order:

- bright: ``y = 1.5, 1.5, 0.5, 0.5``: mean 1, first-half mean 1.5, ``sum y^2 = 5``;
- dark: ``y = 0.1, 0.1, 0.05, 0.05``: mean 0.075, first-half mean 0.1, ``sum y^2 = 0.025``,
  and ``0.075^2 + 0.1^2 = 0.125^2``, so the offset decides its denominator.

The offset ``0.1`` is written out, not read from the module: moving
:data:`render.estimators.EPSILON` must fail these tests.
"""

import math

import numpy as np
import pytest

from render import estimators

SAMPLES = {"bright": [1.5, 1.5, 0.5, 0.5], "dark": [0.1, 0.1, 0.05, 0.05],
           "flat": [0.2, 0.2, 0.2, 0.2]}
#: By hand: |mean - first-half mean| / sqrt(mean^2 + 0.1^2).
DIFFERENCE = {"bright": 0.5 / math.sqrt(1.0 + 0.01), "dark": 0.025 / 0.125, "flat": 0.0}
#: By hand: s^2 = (sum y^2 - N mean^2) / (N - 1), then sqrt(s^2 / N) / sqrt(mean^2 + 0.1^2):
#: bright s^2 = (5 - 4) / 3, dark s^2 = (0.025 - 4 * 0.075^2) / 3 = 0.0025 / 3.
VARIANCE = {"bright": math.sqrt(1 / 12) / math.sqrt(1.0 + 0.01),
            "dark": math.sqrt(0.0025 / 12) / 0.125, "flat": 0.0}


def estimate(mi, estimator: str) -> dict[str, float]:
    """``relative_error`` of every pixel of :data:`SAMPLES` after its four samples."""
    names = list(SAMPLES)
    y = np.array([SAMPLES[n] for n in names])
    sum_all, sum_new, sum_sq = y.sum(axis=1), y[:, 2:].sum(axis=1), (y * y).sum(axis=1)
    e = estimators.relative_error(estimator, 4, mi.Float(sum_all), mi.Float(sum_new),
                                  mi.Float(sum_sq))
    return dict(zip(names, np.array(e, dtype=np.float64)))


@pytest.mark.parametrize("estimator, expected", [("difference", DIFFERENCE),
                                                 ("variance", VARIANCE)])
def test_estimates_by_hand(llvm_variant, estimator, expected):
    got = estimate(llvm_variant, estimator)
    assert got["bright"] == pytest.approx(expected["bright"], rel=1e-5)
    assert got["dark"] == pytest.approx(expected["dark"], rel=1e-5)


def test_a_pixel_whose_samples_agree_has_no_error(llvm_variant):
    """In float32 ``sum y^2 - N mean^2`` of equal samples can fall just below 0: the variance
    estimate clamps it, so the pixel's error is 0, not NaN."""
    assert estimate(llvm_variant, "difference")["flat"] == 0.0
    assert estimate(llvm_variant, "variance")["flat"] == 0.0


def test_the_offset_is_relmse_s():
    """``e^2`` of a pixel is its relMSE term: the offset squared is relMSE's 1e-2."""
    assert estimators.EPSILON ** 2 == pytest.approx(1e-2)
