"""What the adaptive renderer's threshold means, checked on the recorded estimates.

The elimination sampler draws sample ``s`` of pixel ``p`` from ``(seed, p, s)`` alone, so a
pixel's estimate at level ``N`` is the same number in every run that brings the pixel to
``N``: runs with other thresholds or dilations can be compared pixel by pixel.
"""

import render  # noqa: I001  first: it points Dr.Jit at a working libLLVM before drjit loads
import mitsuba as mi
import numpy as np
import pytest

from render.adaptive import adaptive
from render.plan import DEFAULT_THRESHOLD
from render.experiments import scenes
from sampler.mitsuba import register
from tests.conftest import VARIANTS

RES = 20
MAX_SPP = 64


@pytest.fixture(autouse=True)
def llvm_variant():
    mi.set_variant("llvm_ad_rgb")


@pytest.fixture(scope="module")
def scene():
    mi.set_variant("llvm_ad_rgb")
    register()
    xml = scenes.with_sampler(scenes.scene_file("dof")[1], {"type": "elimination"})
    return scenes.load(xml, res=RES, spp=MAX_SPP)


def run(scene, threshold, dilation):
    estimates = {}
    result = adaptive(scene, threshold=threshold, dilation=dilation, seed=7,
                      max_spp=MAX_SPP, estimates=estimates)
    return result.spp.ravel(), estimates


def chebyshev_dilation(pixels: np.ndarray, within: np.ndarray) -> set:
    """The pixels of ``within`` at Chebyshev distance <= 1 of a pixel of ``pixels``."""
    hot = np.zeros((RES + 2, RES + 2), bool)
    hot[1 + pixels // RES, 1 + pixels % RES] = True
    grown = np.zeros_like(hot)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            grown[1:-1, 1:-1] |= hot[1 + dy:RES + 1 + dy, 1 + dx:RES + 1 + dx]
    return {int(p) for p in within if grown[1 + p // RES, 1 + p % RES]}


@pytest.fixture(scope="module")
def runs(scene):
    return {dilation: run(scene, DEFAULT_THRESHOLD, dilation) for dilation in (0, 1)}


def test_a_pixel_goes_on_exactly_when_its_estimate_reaches_the_threshold(runs):
    """dilation=0: at every level N the pixels that took more than N samples are those whose
    estimate at N was >= threshold (not err**2, not >, not the neighbours)."""
    spp, estimates = runs[0]
    assert sorted(estimates) == [8, 16, 32]
    for level, (pixels, err) in estimates.items():
        went_on = set(np.flatnonzero(spp > level).tolist())
        assert went_on == set(pixels[err >= DEFAULT_THRESHOLD].tolist()), level
        assert 0 < len(went_on) < len(pixels), level  # the threshold splits the level
    assert set(estimates[8][0].tolist()) == set(range(RES * RES))


def test_dilation_takes_on_exactly_the_neighbours_of_hot_pixels(runs):
    """dilation=1, first level: the set that goes on contains the dilation=0 set and lies in
    its 3x3 dilation; at every level it is exactly the level's pixels within one pixel
    (Chebyshev) of a pixel whose estimate is >= threshold."""
    spp0, _ = runs[0]
    spp1, estimates = runs[1]
    first0 = set(np.flatnonzero(spp0 > 8).tolist())
    first1 = set(np.flatnonzero(spp1 > 8).tolist())
    assert first0 < first1 <= chebyshev_dilation(np.array(sorted(first0)), np.arange(RES * RES))
    for level, (pixels, err) in estimates.items():
        want = chebyshev_dilation(pixels[err >= DEFAULT_THRESHOLD], pixels)
        assert set(np.flatnonzero(spp1 > level).tolist()) == want, level


@pytest.mark.parametrize("dilation", [0, 1])
def test_halving_the_threshold_never_lowers_the_samples(runs, scene, dilation):
    spp, _ = runs[dilation]
    lower, _ = run(scene, DEFAULT_THRESHOLD / 2, dilation)
    assert np.all(lower >= spp)
    assert lower.sum() > spp.sum()


@pytest.mark.parametrize("variant", VARIANTS, indirect=True)
def test_every_variant_takes_the_same_samples(variant):
    """The adaptive loop on each available variant: the LLVM run's spp map, and its image up
    to float rounding (the per-pixel samples are integer hashes, the same everywhere)."""
    xml = scenes.with_sampler(scenes.scene_file("dof")[1], {"type": "elimination"})
    got = adaptive(scenes.load(xml, res=RES, spp=MAX_SPP), threshold=DEFAULT_THRESHOLD,
                   seed=7, max_spp=MAX_SPP)
    mi.set_variant("llvm_ad_rgb")
    register()
    want = adaptive(scenes.load(xml, res=RES, spp=MAX_SPP), threshold=DEFAULT_THRESHOLD,
                    seed=7, max_spp=MAX_SPP)
    np.testing.assert_allclose(got.image, want.image, rtol=1e-4, atol=1e-5)
    assert np.mean(got.spp == want.spp) > 0.99  # a pixel at the threshold may go either way
