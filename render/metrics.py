"""Image error metrics of the experiment, all against a high-spp reference.

- relMSE (per channel, averaged): ``mean((x - r)^2 / (r^2 + 1e-2))``;
- mean LDR-FLIP (``flip-evaluator``) between the sRGB previews;
- the true per-pixel relative error of the luminance, ``|Y - Y_ref| / sqrt(Y_ref^2 + eps^2)``, with
  the estimators' ``eps`` (:data:`render.estimators.EPSILON`), and from it the fraction of
  *missed* pixels: stopped before ``max_spp`` although their true error exceeds the threshold.
"""

from __future__ import annotations

import flip_evaluator
import numpy as np

from .estimators import EPSILON
from .images import luminance, to_srgb8

#: Offset of relMSE's denominator (as in Rousselle et al. 2011 and most later work).
RELMSE_EPSILON = EPSILON**2


def relmse(image: np.ndarray, reference: np.ndarray) -> float:
    """Relative mean squared error of an (H, W, 3) linear image."""
    diff = image.astype(np.float64) - reference
    return float(np.mean(diff * diff / (reference.astype(np.float64) ** 2 + RELMSE_EPSILON)))


def flip(image: np.ndarray, reference: np.ndarray) -> float:
    """Mean LDR-FLIP between the 8-bit sRGB previews of two linear images."""
    test = to_srgb8(image).astype(np.float32) / 255.0
    ref = to_srgb8(reference).astype(np.float32) / 255.0
    _, mean, _ = flip_evaluator.evaluate(ref, test, "LDR", applyMagma=False)
    return float(mean)


def relative_error(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(H, W) true relative error of each pixel's luminance."""
    ref_y = luminance(reference)
    return np.abs(luminance(image) - ref_y) / np.sqrt(ref_y * ref_y + EPSILON**2)


def missed(image: np.ndarray, reference: np.ndarray, spp: np.ndarray, *, max_spp: int,
           threshold: float) -> float:
    """Fraction of all pixels that stopped early although their true error exceeds ``threshold``."""
    wrong = (spp < max_spp) & (relative_error(image, reference) > threshold)
    return float(np.mean(wrong))
