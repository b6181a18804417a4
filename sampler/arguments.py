"""The arguments of :func:`sampler.eliminate`, checked and normalized once for the fast path
(:mod:`sampler.elimination`) and the reference (:mod:`sampler.reference`).

Besides the checks (:mod:`sampler.checks`) it derives the first stage's radii: the default
``d_max = 2 r_max(dimensions, n, volume(bounds))`` (eq. 2/3) and ``d_min = 2 r_min`` (eq. 5).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from . import checks
from .weights import d_min_default, r_max


#: The keyword options of :func:`sampler.eliminate` (see there) and their defaults.
OPTIONS = {"progressive": False, "tiling": True, "bounds": None, "alpha": 8.0, "beta": 0.65,
           "gamma": 1.5, "d_max": None, "dimensions": None, "weight": None}


def elimination_arguments(points, n, **options) -> SimpleNamespace:
    """The arguments of :func:`sampler.eliminate` (``options``: any of :data:`OPTIONS`),
    checked and normalized: ``x`` (K, M, D), ``batched``, ``n``, ``lo``, ``hi``, ``tiling``,
    ``progressive``, ``alpha``, ``d_max`` (the first stage's), ``d_min`` (eq. 5), ``dim``
    (the sampled domain's) and ``weight``."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise TypeError(f"unexpected keyword argument {unknown[0]!r}")
    options = {**OPTIONS, **options}
    progressive, tiling, bounds, alpha, beta, gamma, d_max, dimensions, weight = (
        options[name] for name in OPTIONS)
    x, batched = checks.point_sets(points)
    k_sets, m, dim_points = x.shape
    n = checks.count(n, m)
    lo, hi = checks.box(bounds, dim_points)
    tiling = checks.boolean("tiling", tiling)
    progressive = checks.boolean("progressive", progressive)
    outside = _outside(x, lo, hi)
    if tiling and outside:
        raise ValueError("points lie outside bounds; tiling needs every point inside the box")
    if outside and d_max is None:
        raise ValueError("points lie outside bounds, whose volume sets r_max and d_max; pass "
                         "bounds that hold the points, or d_max")
    alpha = checks.real("alpha", alpha, strict=True)
    beta = checks.real("beta", beta)
    gamma = checks.real("gamma", gamma)
    dim = checks.domain_dimension(dimensions, dim_points)
    weight = checks.function("weight", weight, optional=True)
    extent = hi - lo
    if d_max is None:
        d_max = 2.0 * r_max(dim, n, float(np.prod(extent)))
    else:
        d_max = checks.real("d_max", d_max, strict=True)
    d_min = d_min_default(d_max, n, m, beta, gamma)
    if d_min >= d_max and weight is None:
        raise ValueError(f"beta={beta:g} makes the weight-limit distance 2 r_min >= d_max: every "
                         f"pair weight would be 0 (use beta < {1 / (1 - (n / m) ** gamma):.3g})")
    return SimpleNamespace(x=x, batched=batched, n=n, lo=lo, hi=hi, tiling=tiling,
                           progressive=progressive, alpha=alpha, d_max=d_max, d_min=d_min,
                           dim=dim, weight=weight)


def _outside(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether a point lies outside the box: when the smallest and largest coordinates lie
    within every axis's bounds (as in the unit cube), two reductions settle it."""
    if x.min() >= lo.max() and x.max() <= hi.min():
        return False
    return bool(np.any(x < lo) or np.any(x > hi))


__all__ = ["OPTIONS", "elimination_arguments"]
