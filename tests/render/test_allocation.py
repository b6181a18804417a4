"""The budget rule's parts on hand-computed values: the per-sample term, the cut of the
items for a budget and for a target, the shrinkage, the filter's noise factor."""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
import mitsuba as mi
import numpy as np
import pytest

from render import allocation as al
from render.splat import noise_factor


@pytest.fixture(autouse=True)
def llvm_variant():
    mi.set_variant("llvm_ad_rgb")


def test_relative_variance_by_hand():
    """Two samples 1 and 3 in every channel: mean 2, sample variance 2, so the term is
    2 / (2^2 + 0.1^2) = 0.49875; a dark pixel (samples 0 and 0.02) is held by the offset:
    2e-4 / (0.01^2 + 0.01) = 0.0198. Catches a biased variance (/ n), a mean-free denominator
    or another offset."""
    sums = mi.Color3f(mi.Float([4.0, 0.02]))
    squares = mi.Color3f(mi.Float([10.0, 0.0004]))
    n = mi.Float([2.0, 2.0])
    v = al.relative_variance(sums, squares, n, mi.Color3f(sums / n))
    np.testing.assert_allclose(np.asarray(v), [2 / 4.01, 2e-4 / (1e-4 + 0.01)], rtol=1e-5)
    assert al.relative_variance(sums, squares, mi.Float([1.0, 1.0]), mi.Color3f(1.0))[0] == 0


def summary(counts: dict, gains: dict | None = None, q: float = 1.0) -> al.Summary:
    """A histogram with ``counts[(bin, level)]`` pixels (and first-item gains)."""
    shape = (al._BINS, al.LEVELS)
    count, gain = np.zeros(shape), np.zeros(shape)
    for (b, level), c in counts.items():
        count[b, level] = c
        gain[b, level] = (gains or {}).get((b, level), 0.0)
    return al.Summary(count=count, gain=gain, error=1.0, q=q, weighted=1.0)


def test_budget_cut_by_hand():
    """100 pixels at 8 spp (level 3) in bin 500 and 100 in bin 400, max_spp 32: each has two
    items, 8 -> 16 (cost 8) at its bin and 16 -> 32 (cost 16) ITEM_STEP bins below. The
    first group's two items and the second group's first (3200 samples in all) lie in bins
    >= 369, just above the second group's second items: the cut for 3200, where both groups
    double. With 3199 only the first group's two items (2400, bins >= 401) fit: only it
    doubles. Nothing fits 7: None; everything fits a large budget: bin 0."""
    s = summary({(500, 3): 100, (400, 3): 100})
    assert al.ITEM_STEP == 32
    assert al.budget_cut(s, 3200, 32) == 369
    assert al.budget_cut(s, 3199, 32) == 401
    assert al.budget_cut(s, 7, 32) is None
    assert al.budget_cut(s, 10**9, 32) == 0


def test_target_cut_by_hand():
    """The same pixels, first-item gains 1.0 (bin 500) and 0.1 (bin 400) in all; the second
    items gain half as much. Lowering the error sum by 1.4 needs the 500 group's two items
    (1.5): cut 468, the highest bin reaching it; by 1.55 also the 400 group's first (1.6):
    cut 400; by 10, more than all items give: 0 (every pixel doubles)."""
    s = summary({(500, 3): 100, (400, 3): 100}, {(500, 3): 1.0, (400, 3): 0.1})
    assert al.target_cut(s, 1.4, 32) == 468
    assert al.target_cut(s, 1.55, 32) == 400
    assert al.target_cut(s, 10.0, 32) == 0
    assert al.target_cut(al.Summary(**{**s.__dict__, "q": 0.5}), 0.7, 32) == 468


def test_shrink_keeps_real_differences_and_removes_noise():
    """Halves that agree (no noise): kappa 1, the estimates unchanged. Halves as far apart as
    the estimates themselves (all spread is noise): kappa 0, one value for all."""
    rng = np.random.default_rng(0)
    u = mi.Float(np.exp(rng.normal(size=4096)).astype(np.float32))
    same, kappa = al.shrink(u, (u, u, u))
    assert kappa == pytest.approx(1.0)
    np.testing.assert_allclose(np.asarray(same), np.asarray(u), rtol=1e-4)
    a, b = (mi.Float(np.exp(rng.normal(size=4096) * np.sqrt(2)).astype(np.float32))
            for _ in range(2))
    flat, kappa = al.shrink(u, (u, a, b))
    assert kappa < 0.1
    assert np.ptp(np.log(np.asarray(flat))) < 0.1 * np.ptp(np.log(np.asarray(u)))


def test_pilot_level_by_hand():
    """min_spp 8, share 1/8: budget 256 -> 32 (the share), 24 -> 8, 12 -> 4 and 4 -> 2
    (half the budget at most), 1.5 -> 1."""
    assert [al.pilot_level(b, 8) for b in (256, 100, 24, 12, 4, 1.5)] == [32, 8, 8, 4, 2, 1]
    assert al.pilot_level(256, 8, share=0.25) == 64
    assert al.DEFAULT_SHARE == 1 / 8 and al.OWN_WEIGHT == 0.5


@pytest.mark.parametrize("rfilter, factor", [
    ("box", 1.0),
    # tent of radius 1: mean weights 1/8, 3/4, 1/8 over the pixels -> (2/64 + 9/16)^2
    ("tent", (2 / 64 + 9 / 16) ** 2),
    # gaussian, stddev 0.5: pixel weights 0.6827, 0.1573 (x2), 0.0013 (x2)
    ("gaussian", 0.26646),
])
def test_noise_factor_by_hand(rfilter, factor):
    assert noise_factor(mi.load_dict({"type": rfilter})) == pytest.approx(factor, rel=1e-3)
