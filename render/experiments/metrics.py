"""Image error metrics of the experiment, all against a high-spp reference.

- relMSE (per channel, averaged): ``mean((x - r)^2 / (r^2 + 1e-2))``;
- mean LDR-FLIP (``flip-evaluator``) between the sRGB previews, taken before their 8-bit
  rounding: in smooth gradients rounding alone draws contour lines wherever two images fall
  on either side of a step, which FLIP counts although no render error is visible (it would
  weigh errors below 1/255, where uniform and adaptive differ least, the most);
- the true per-pixel relative error of the luminance, ``|Y - Y_ref| / sqrt(Y_ref^2 + eps^2)``, with
  the estimators' ``eps`` (:data:`render.estimators.EPSILON`), and from it the fraction of
  *missed* pixels: stopped before ``max_spp`` although their true error exceeds the threshold.
"""

from __future__ import annotations

import flip_evaluator
import numpy as np

from ..estimators import EPSILON
from ..images import luminance, to_srgb, to_srgb8

__all__ = ["RELMSE_EPSILON", "flip", "flip_map", "missed", "relative_error", "relmse"]

#: Offset of relMSE's denominator (as in Rousselle et al. 2011 and most later work).
RELMSE_EPSILON = EPSILON**2


def relmse(image: np.ndarray, reference: np.ndarray) -> float:
    """Relative mean squared error of an (H, W, 3) linear image."""
    diff = image.astype(np.float64) - reference
    return float(np.mean(diff * diff / (reference.astype(np.float64) ** 2 + RELMSE_EPSILON)))


def _flip(image: np.ndarray, reference: np.ndarray, rounded: bool) -> tuple:
    """flip-evaluator's ``(error map, mean, parameters)`` of the two sRGB previews."""
    preview = (lambda x: to_srgb8(x).astype(np.float32) / 255.0) if rounded else to_srgb
    return flip_evaluator.evaluate(preview(reference), preview(image), "LDR", applyMagma=False)


def flip(image: np.ndarray, reference: np.ndarray, *, rounded: bool = False) -> float:
    """Mean LDR-FLIP between the sRGB previews of two linear images.

    ``rounded=True`` compares the 8-bit previews (the PNG files) instead.
    """
    return float(_flip(image, reference, rounded)[1])


def flip_map(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(H, W) per-pixel LDR-FLIP error in [0, 1], of which :func:`flip` is the mean."""
    return np.asarray(_flip(image, reference, False)[0], dtype=np.float32)[..., 0]


def relative_error(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(H, W) true relative error of each pixel's luminance."""
    ref_y = luminance(reference)
    return np.abs(luminance(image) - ref_y) / np.sqrt(ref_y * ref_y + EPSILON**2)


def missed(image: np.ndarray, reference: np.ndarray, spp: np.ndarray, *, max_spp: int,
           threshold: float) -> float:
    """Fraction of all pixels that stopped early although their true error exceeds
    ``threshold``."""
    wrong = (spp < max_spp) & (relative_error(image, reference) > threshold)
    return float(np.mean(wrong))
