"""The budget and target rules on scenes whose per-pixel variance is known by construction.

:class:`Noise` is a nested integrator that returns ``mu + sigma(x) sqrt(3) (2u - 1)`` in
every channel (uniform noise of standard deviation ``sigma``), with ``sigma`` set by the ray's
side of the image, and ``sigma`` itself as an AOV, so a render carries its exact noise map.
A pixel's expected relMSE term with ``n`` samples is then ``v / n`` with
``v = sigma^2 / (mu^2 + eps^2)``, and any spp map's expected image relMSE is ``mean(v / n)``:
allocations are compared on that, without the noise of one render.
"""

import render  # noqa: I001  first: it points Dr.Jit at a working libLLVM before drjit loads
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from render import allocation
from render.adaptive import adaptive
from render.estimators import EPSILON
from sampler.mitsuba import register

RES = 32
MU = 1.0


@pytest.fixture(autouse=True)
def llvm_variant():
    mi.set_variant("llvm_ad_rgb")
    register()


def Noise(left: float, right: float) -> "mi.SamplingIntegrator":
    """``mu`` plus uniform noise of deviation ``left``/``right`` by the image half."""

    class Integrator(mi.SamplingIntegrator):
        def sample(self, scene, sampler, ray, medium=None, active=True):
            u = sampler.next_1d()
            # A progressive sampler's 1D values are stratified; the fine digits are not.
            u = u * 4096.0 - dr.floor(u * 4096.0)
            sigma = dr.select(ray.o.x > 0.0, mi.Float(right), mi.Float(left))
            value = MU + sigma * np.sqrt(3.0) * (2.0 * u - 1.0)
            return mi.Spectrum(value), True, [sigma]

        def aov_names(self):
            return ["sigma"]

    return Integrator(mi.Properties())


def noise_scene(sampler_type: str, spp: int = 1024) -> "mi.Scene":
    return mi.load_dict({
        "type": "scene",
        "sensor": {"type": "orthographic",
                   "film": {"type": "hdrfilm", "width": RES, "height": RES,
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": sampler_type, "sample_count": spp}},
        "shape": {"type": "rectangle"}})


def render_noise(left: float, right: float, *, sampler_type: str = "pmj02", seed: int = 0,
                 **rule):
    scene = noise_scene(sampler_type)
    result = adaptive(scene, max_spp=1024, seed=seed, integrator=Noise(left, right),
                      sampler=scene.sensors()[0].sampler(), **rule)
    v = result.image[..., 3] ** 2 / (MU**2 + EPSILON**2)
    return result, v


def expected_error(v: np.ndarray, spp: np.ndarray) -> float:
    return float(np.mean(v / spp))


def test_the_allocation_follows_the_optimum():
    """Variance 8x higher on the right: over powers of two the best allocation of 24 spp is
    16 on the left, 32 on the right (the doublings by gain per sample: right 8->16, 16->32,
    left 8->16, then right 32->64 at half the gain of the last); uniform rendering's
    expected error is 20% above its. The allocation from estimates must come within 6% of
    it, each half's mean spp within 15% of the optimum's, and the predicted gain within 10%
    of the true one. A rule of n ~ v (the threshold rule's), a ranking by v / n instead of
    v / n^2, or unpooled 8-sample estimates miss these bounds."""
    result, v = render_noise(1.0, np.sqrt(8.0), budget=24)
    right = v > 2.0
    optimum = np.where(right, 32, 16)
    assert expected_error(v, np.full_like(optimum, 24)) >= 1.19 * expected_error(v, optimum)
    assert expected_error(v, result.spp) <= 1.06 * expected_error(v, optimum)
    assert result.spp[~right].mean() == pytest.approx(16, rel=0.15)
    assert result.spp[right].mean() == pytest.approx(32, rel=0.15)
    truth = expected_error(v, np.full_like(optimum, 24)) / expected_error(v, result.spp)
    assert result.predicted_gain == pytest.approx(truth, rel=0.10)


def test_the_independent_sampler_takes_its_levels_pass_by_pass():
    """A sampler without seed_lanes traces each level in a pass of its own: the same rule,
    the same allocation."""
    result, v = render_noise(1.0, np.sqrt(8.0), sampler_type="independent", budget=24)
    right = v > 2.0
    assert expected_error(v, result.spp) <= 1.06 * expected_error(v, np.where(right, 32, 16))
    assert result.samples <= 24 * RES * RES


@pytest.mark.parametrize("budget", [16, 32])
def test_equal_variance_everywhere_is_uniform_rendering(budget):
    """The same noise everywhere: every pixel takes the budget, and the image is the uniform
    render's, sample for sample; the predicted gain is 1."""
    result, _ = render_noise(2.0, 2.0, budget=budget, seed=3)
    assert (result.spp == budget).all()
    scene = noise_scene("pmj02")
    uniform = adaptive(scene, threshold=0.0, max_spp=budget, seed=3, integrator=Noise(2.0, 2.0),
                       sampler=scene.sensors()[0].sampler())
    np.testing.assert_allclose(result.image, uniform.image, rtol=1e-5, atol=1e-6)
    assert result.predicted_gain == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("budget", [1.0, 2.5, 4.0, 6.3, 13.0, 24.0, 57.7, 100.0])
def test_the_budget_is_never_exceeded_and_spent(budget):
    """Samples <= floor(budget x pixels) for any real budget, and what is left is less than
    the cheapest doubling that was still possible (the last level's rounding)."""
    result, _ = render_noise(1.0, 3.0, budget=budget)
    total = int(np.floor(budget * RES * RES))
    assert result.samples == result.spp.sum() <= total
    open_spp = result.spp[result.spp < 1024]
    assert total - result.samples < (open_spp.min() if open_spp.size else 1)
    assert set(np.unique(result.spp)) <= {2**k for k in range(11)}


def test_the_pilot_is_the_defensive_share():
    """Budget 256 with the default share 1/8: no pixel below 32 spp, whatever the estimates
    say (here inverted: the quietest pixels look the noisiest), so the expected error is at
    most uniform rendering's at 32 spp, 8x uniform's at the budget."""
    original = allocation.pooled_all

    def inverted(values, width, height, own=allocation.OWN_WEIGHT):
        return [1.0 / (p + 1e-3) for p in original(values, width, height, own)]

    allocation.pooled_all = inverted
    try:
        result, v = render_noise(1.0, 8.0, budget=256)
    finally:
        allocation.pooled_all = original
    assert result.spp.min() >= 32
    assert expected_error(v, result.spp) <= expected_error(v, np.full_like(result.spp, 32))
    assert result.spp[v > 2].mean() < result.spp[v < 2].mean()  # the estimate was adversarial
    assert allocation.pilot_level(256, 8) == 32 and allocation.pilot_level(24, 8) == 8
    assert allocation.pilot_level(4, 8) == 2 and allocation.pilot_level(1.5, 8) == 1


def test_pixels_keep_the_prefixes_of_their_sequences():
    """Each pixel that stopped at N spp holds exactly the uniform N-spp image there: the
    doublings of a round, traced in one pass with mixed levels, draw samples [N, 2N) of the
    pixel's own sequence."""
    result, v = render_noise(1.0, 4.0, budget=20, seed=5)
    scene = noise_scene("pmj02")
    for level in np.unique(result.spp):
        uniform = adaptive(scene, threshold=0.0, max_spp=int(level), min_spp=2, seed=5,
                           integrator=Noise(1.0, 4.0), sampler=scene.sensors()[0].sampler())
        at = result.spp == level
        np.testing.assert_allclose(result.image[at], uniform.image[at], rtol=1e-5, atol=1e-6)


def test_the_target_rule_stops_at_its_estimate():
    """The target rule renders until its estimated relMSE reaches the target; on independent
    noise the estimate is unbiased, so the expected error is near the target too, and the
    target costs fewer samples than uniform rendering needs for it."""
    target = 0.01
    result, v = render_noise(0.5, 2.0, sampler_type="independent", target=target)
    assert result.predicted_error <= target
    assert expected_error(v, result.spp) == pytest.approx(target, rel=0.35)
    uniform_spp = np.mean(v) / target
    assert result.samples / (RES * RES) < uniform_spp


@pytest.mark.parametrize("rule", [{"budget": 6.0}, {"target": 0.002}])
def test_both_rules_through_the_integrator(rule):
    """<integrator type="adaptive"> with a budget or a target renders through mi.render with
    the film's filter (Mitsuba's Cornell box, gaussian): the spp channel and last_spp agree,
    the budget holds, the target's estimate is reached, and last_prediction reports them."""
    render.register()
    scene = mi.cornell_box()
    scene["sensor"]["film"].update({"width": 24, "height": 16})
    scene["sensor"]["sampler"] = {"type": "pmj02", "sample_count": 64}
    scene["integrator"] = {"type": "adaptive", **rule, "channels": "spp",
                           "nested": scene["integrator"]}
    scene = mi.load_dict(scene)
    image = np.asarray(mi.render(scene, spp=64))
    integrator = scene.integrator()
    assert (image[..., -1] == integrator.last_spp).all()
    estimated, gain = integrator.last_prediction
    assert gain > 0
    if "budget" in rule:
        assert 0.9 * 6 * 24 * 16 <= integrator.last_samples <= 6 * 24 * 16
    else:
        assert estimated <= 0.002 and integrator.last_spp.max() > 8


def Smooth(sigma: float) -> "mi.SamplingIntegrator":
    """``mu`` plus ``sigma sqrt(3) (2u - 1)`` from the sampler's own 1D value: with a
    stratified sampler its mean converges far faster than independent samples'."""

    class Integrator(mi.SamplingIntegrator):
        def sample(self, scene, sampler, ray, medium=None, active=True):
            value = MU + sigma * 3.0**0.5 * (2.0 * sampler.next_1d() - 1.0)
            return mi.Spectrum(value), True, []

        def aov_names(self):
            return []

    return Integrator(mi.Properties())


def test_the_estimate_follows_the_samplers_convergence():
    """pmj02 on a smooth 1D integrand: the error of a pixel's mean falls as n^-3, far below
    independent samples' v / n (over 200x off at 16 spp). Calibrated by the observed changes
    of the pixels' means, whose square estimates e(n/2) - e(n) = (2^3 - 1) e(n), the estimate
    is within that factor of the true image relMSE (against the exact mean): 4x to 10x."""
    scene = noise_scene("pmj02")
    result = adaptive(scene, budget=16, max_spp=1024, integrator=Smooth(1.0),
                      sampler=scene.sensors()[0].sampler())
    true = float(np.mean((result.image[..., :3] - MU) ** 2 / (MU**2 + EPSILON**2)))
    independent = float(np.mean(1.0 / (MU**2 + EPSILON**2) / result.spp))
    assert independent > 200 * true
    assert 4 * true <= result.predicted_error <= 10 * true
