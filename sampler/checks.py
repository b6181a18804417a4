"""Argument checks shared by the library's public functions: each returns the normalized
value or raises a ValueError/TypeError whose message names the argument."""

from __future__ import annotations

import math
import numbers

import numpy as np


def point_sets(points) -> tuple[np.ndarray, bool]:
    """(M, D) or (K, M, D) finite floats -> ((K, M, D) float64 array, batched?)."""
    try:
        x = np.asarray(points)
    except (ValueError, TypeError) as err:  # ragged nested sequences
        raise ValueError(f"points must be a rectangular (M, D) or (K, M, D) array: {err}")
    if x.dtype.kind not in "fiu" or x.dtype == np.bool_:
        raise TypeError(f"points must be real numbers, got dtype {x.dtype}")
    if x.ndim not in (2, 3):
        raise ValueError(f"points must have shape (M, D) or (K, M, D), got shape {x.shape}")
    if x.size == 0:
        raise ValueError(f"points is empty (shape {x.shape})")
    x = x.astype(np.float64, copy=False)
    if not np.all(np.isfinite(x)):
        raise ValueError("points contain NaN or infinite coordinates")
    batched = x.ndim == 3
    return (x if batched else x[None]), batched


def count(n, m: int) -> int:
    """``n`` as an int with ``0 < n < m``."""
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, numbers.Integral):
        raise TypeError(f"n must be an integer, got {type(n).__name__}")
    n = int(n)
    if not 0 < n < m:
        raise ValueError(f"n must satisfy 0 < n < M = {m} (the number of input points), got {n}")
    return n


def real(name: str, value, *, positive: bool = False) -> float:
    """A finite real number ``>= 0`` (``> 0`` if ``positive``) named ``name`` in errors."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        need = "positive" if positive else "non-negative"
        raise ValueError(f"{name} must be {need} and finite, got {value}")
    return value


def box(bounds, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` of ``((lo...), (hi...))``, default the unit cube."""
    if bounds is None:
        return np.zeros(dim), np.ones(dim)
    try:
        b = np.asarray(bounds, dtype=np.float64)
    except (ValueError, TypeError) as err:
        raise ValueError(f"bounds must be ((lo...), (hi...)) with {dim} numbers each: {err}")
    if b.shape != (2, dim):
        raise ValueError(f"bounds must have shape (2, {dim}) = ((lo...), (hi...)), got {b.shape}")
    if not np.all(np.isfinite(b)):
        raise ValueError("bounds must be finite")
    if np.any(b[1] <= b[0]):
        raise ValueError(f"bounds must have lo < hi on every axis, got lo={b[0]}, hi={b[1]}")
    return b[0], b[1]


def dimensions(dimensions, dim_points: int) -> int:
    """The sampled domain's dimension: ``dimensions`` or the points' ``D``."""
    if dimensions is None:
        return dim_points
    if isinstance(dimensions, (bool, np.bool_)) or not isinstance(dimensions, numbers.Integral):
        raise TypeError(f"dimensions must be an integer, got {type(dimensions).__name__}")
    if not 1 <= dimensions <= dim_points:
        raise ValueError(f"dimensions must be in 1..{dim_points} (the points' D), got {dimensions}")
    return int(dimensions)
