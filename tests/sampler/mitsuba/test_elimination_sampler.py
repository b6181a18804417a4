"""The Mitsuba sampler plugin <sampler type="elimination">."""

import numpy as np
import pytest

import sampler
from sampler.mitsuba import sets
from tests.sampler.mitsuba.conformance import (assert_neighbours_uncorrelated, check_uniform_draws,
                                              render, scene)

import mitsuba as mi  # noqa: E402  (a hard dependency: a broken install must fail, not skip)
import drjit as dr  # noqa: E402  (after mitsuba, which needs sampler's LLVM setup)

N = 64


pytestmark = pytest.mark.usefixtures("llvm_variant")


def make(**params):
    return mi.load_dict({"type": "elimination", "sample_count": N, **params})


def draw(s, pixels, *, calls=("2d", "2d", "2d"), seed=0):
    """Seed ``pixels * N`` lanes as mi.render does; the samples as (pixels, N, dim) arrays."""
    s.seed(seed, pixels * s.sample_count())
    out = []
    for kind in calls:
        v = s.next_2d() if kind == "2d" else s.next_1d()
        a = np.array(v, dtype=np.float64).T if kind == "2d" else np.array(v)[:, None]
        out.append(a.reshape(pixels, s.sample_count(), -1))
    return out




# -- registration, parameters ----------------------------------------------------------------

def test_register_from_dict_and_xml():
    s = mi.load_string(
        '<sampler version="3.0.0" type="elimination"><integer name="sample_count" value="16"/>'
        '<boolean name="ordered" value="false"/><string name="mode" value="joint"/>'
        '<float name="ratio" value="4"/><integer name="seed" value="2"/></sampler>')
    assert s.sample_count() == 16
    assert (s.m_ordered, s.m_mode, s.m_ratio, s.m_family_seed) == (False, "joint", 4.0, 2)
    d = make()
    assert d.sample_count() == N and d.m_ordered and d.m_mode == "union2d"
    assert d.m_ratio == sets.DEFAULT_RATIO


def test_sample_count_rounds_up_with_warning():
    with pytest.warns(RuntimeWarning, match="rounding up to 64"):
        s = make(sample_count=48)
    assert s.sample_count() == 64


@pytest.mark.parametrize("params, word", [
    ({"sample_count": 0}, "sample_count"),
    ({"mode": "dual"}, "mode"),
    ({"ratio": 1.0}, "ratio"),
    ({"ratio": 0.5}, "ratio"),
    ({"ordered": 1}, "ordered"),
])
def test_bad_parameters_raise_at_load_naming_the_parameter(params, word):
    with pytest.raises(Exception, match=f"'{word}'"):
        make(**params)


# -- lanes, seeding, copies ------------------------------------------------------------------

def test_seed_is_seed_lanes_with_the_render_layout():
    s, t = make(), make()
    s.seed(7, 3 * N)
    lane = dr.arange(mi.UInt32, 3 * N)
    t.seed_lanes(7, lane // N, lane % N)
    for _ in range(4):
        np.testing.assert_array_equal(np.array(s.next_2d()), np.array(t.next_2d()))
        np.testing.assert_array_equal(np.array(s.next_1d()), np.array(t.next_1d()))


def test_advance_and_epochs():
    """advance() is seed_lanes with sample + 1; sample N starts a new, re-randomized epoch
    whose power-of-two prefixes are again the progressive set's."""
    s, t = make(), make()
    pixel = mi.UInt32([3, 3, 9])
    s.seed_lanes(1, pixel, mi.UInt32([0, N - 1, 5]))
    s.advance()
    t.seed_lanes(1, pixel, mi.UInt32([1, N, 6]))
    np.testing.assert_array_equal(np.array(s.next_2d()), np.array(t.next_2d()))
    t.seed_lanes(1, mi.UInt32(4), dr.arange(mi.UInt32, 2 * N))
    p = np.array(t.next_2d()).T
    assert not np.allclose(p[:N], p[N:])
    for k in (4, 16, 64):
        first, second = (sampler.rho(q.astype(np.float64), tiling=True)[0]
                         for q in (p[:k], p[N:N + k]))
        assert second == pytest.approx(first, abs=1e-5)  # the same set, shifted


def test_clone_continues_fork_restarts():
    s = make()
    s.seed(3, 2 * N)
    s.next_2d()
    c = s.clone()
    np.testing.assert_array_equal(np.array(c.next_2d()), np.array(s.next_2d()))
    np.testing.assert_array_equal(np.array(c.next_1d()), np.array(s.next_1d()))
    f = s.fork()
    assert f.sample_count() == N and f.family() is s.family()
    f.seed(3, 2 * N)
    fresh = make()
    fresh.seed(3, 2 * N)
    np.testing.assert_array_equal(np.array(f.next_2d()), np.array(fresh.next_2d()))


def test_seed_lanes_checks_its_arguments():
    s = make()
    with pytest.raises(TypeError, match="pixel"):
        s.seed_lanes(0, mi.Float([0.0]), mi.UInt32([0]))
    with pytest.raises(ValueError, match="differ in size"):
        s.seed_lanes(0, mi.UInt32([0, 1]), mi.UInt32([0, 1, 2]))


# -- statistics of the served samples ----------------------------------------------------------

@pytest.mark.parametrize("mode, ordered", [("union2d", True), ("union2d", False),
                                           ("joint", True)])
def test_uniform_histograms(mode, ordered):
    """Chi-square over 4096 pixels: every dimension, cross pairings, and 4-sample prefixes."""
    check_uniform_draws(*draw(make(mode=mode, ordered=ordered), 4096,
                              calls=("2d", "2d", "2d", "2d", "1d"), seed=5))


def test_neighbouring_pixels_uncorrelated():
    width = 64
    (a,) = draw(make(), width * width, calls=("2d",), seed=2)
    assert_neighbours_uncorrelated(a.reshape(width, width, N, 2))


def prefix_rho(points, ks):
    return [np.mean([sampler.rho(p[:k], tiling=True)[0] for p in points]) for k in ks]


def test_per_pixel_prefix_rho_ordered_vs_unordered():
    ks = (4, 8, 16, 32, 64)
    pixels = 48
    calls = ("2d",) * 10  # pixel, lens, light, ... and two past the last independent set
    ordered = draw(make(), pixels, calls=calls, seed=1)
    unordered = draw(make(ordered=False), pixels, calls=calls, seed=1)
    for dim in (0, 1, 2, 9):
        good = prefix_rho(ordered[dim], ks)
        bad = prefix_rho(unordered[dim], ks)
        assert min(good) >= 0.60, (dim, good)
        for k, g, u in zip(ks[:-1], good, bad):
            assert u <= g - 0.08 and u <= 0.55, (dim, k, g, u)
        assert bad[-1] == pytest.approx(good[-1], abs=1e-5)  # all 64: the same set
    (one,) = draw(make(), pixels, calls=("1d",), seed=1)
    assert min(prefix_rho(one, ks)) >= 0.5


def test_joint_mode_keeps_6d_samples_together():
    """Per pixel, (pixel, lens, light) of sample i is the joint set's 6D sample, shifted."""
    s = make(mode="joint", sample_count=16)
    a, b, c = draw(s, 8, seed=4)
    six = np.concatenate([a, b, c], axis=2)
    reference = np.concatenate([s.family().pairs[k] for k in range(3)], axis=1)
    for k in (4, 16):
        want = sampler.rho(reference[:k].astype(np.float64), tiling=True)[0]
        for p in six:
            assert sampler.rho(p[:k], tiling=True)[0] == pytest.approx(want, abs=1e-5)


# -- rendering ---------------------------------------------------------------------------------

def test_same_seed_same_image_other_seed_other_image():
    sc = scene({"type": "elimination", "sample_count": 16}, {"type": "direct"})
    a, b, c = render(sc, seed=1), render(sc, seed=1), render(sc, seed=2)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).mean() > 1e-3


def test_new_seed_does_not_recompile():
    sc = scene({"type": "elimination", "sample_count": 16}, {"type": "path", "max_depth": 3})
    render(sc, seed=1)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history()  # clear
        render(sc, seed=2)
        kernels = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert kernels and all(k["cache_hit"] for k in kernels)


@pytest.mark.parametrize("integrator", [{"type": "direct"}, {"type": "path", "max_depth": 4}])
def test_unbiased_against_independent(integrator):
    """Image mean and quadrant means at 256 spp agree with `independent` within 4.5 sigma
    (sigma from 6 seeds of each)."""
    spp = 256
    means = {}
    for name in ("elimination", "independent"):
        sc = scene({"type": name, "sample_count": spp}, integrator)
        images = np.stack([render(sc, seed=seed)[..., :3] for seed in range(6)])
        half = images.shape[1] // 2
        means[name] = np.stack([images.mean(axis=(1, 2, 3))] + [
            images[:, i:i + half, j:j + half].mean(axis=(1, 2, 3))
            for i in (0, half) for j in (0, half)], axis=1)
    e, i = means["elimination"], means["independent"]
    sigma = np.sqrt(e.var(axis=0, ddof=1) / len(e) + i.var(axis=0, ddof=1) / len(i))
    assert np.all(np.abs(e.mean(axis=0) - i.mean(axis=0)) < 4.5 * sigma + 1e-6), \
        (e.mean(axis=0), i.mean(axis=0), sigma)


def test_render_spp_override_uses_a_set_of_that_size():
    sc = scene({"type": "elimination", "sample_count": 16}, {"type": "direct"}, res=4)
    image = render(sc, spp=32)
    assert np.all(np.isfinite(image)) and image.mean() > 0
    used = sc.sensors()[0].sampler()
    assert used.sample_count() == 32 and used.family().sample_count == 32


def test_samples_per_pass_is_a_clear_error():
    sc = scene({"type": "elimination", "sample_count": 16},
               {"type": "direct", "samples_per_pass": 4}, res=4)
    with pytest.raises(Exception) as info:
        render(sc)
    chain, error = [], info.value
    while error is not None:  # mi.render wraps the sampler's error: look at the causes
        chain.append(str(error))
        error = error.__cause__
    assert any("samples_per_pass" in m and "not supported" in m for m in chain), chain


def test_wavefront_not_a_multiple_of_spp_is_a_clear_error():
    s = make(sample_count=16)
    with pytest.raises(RuntimeError, match="samples_per_pass"):
        s.seed(0, 24)
    s.seed(0, 1)  # what mi.render calls to reset the sensor's sampler: one lane, accepted


def test_small_sample_counts():
    for n in (1, 2, 4):
        s = make(sample_count=n)
        (a,) = draw(s, 3, calls=("2d",))
        assert a.shape == (3, n, 2) and np.all((a >= 0) & (a < 1))


def test_scalar_variant_matches_llvm_sequence():
    """scalar_rgb seeds one pixel and advances sample by sample: the same values as one
    llvm lane per sample."""
    s = make(sample_count=8)
    s.seed_lanes(11, mi.UInt32(0), dr.arange(mi.UInt32, 8))
    want = [np.array(s.next_2d()).T, np.array(s.next_1d()), np.array(s.next_2d()).T]
    mi.set_variant("scalar_rgb")
    try:
        sampler.register()
        t = mi.load_dict({"type": "elimination", "sample_count": 8})
        t.seed(11)
        got = []
        for _ in range(8):
            got.append((list(t.next_2d()), t.next_1d(), list(t.next_2d())))
            t.advance()
        np.testing.assert_allclose([g[0] for g in got], want[0], atol=1e-6)
        np.testing.assert_allclose([g[1] for g in got], want[1], atol=1e-6)
        np.testing.assert_allclose([g[2] for g in got], want[2], atol=1e-6)
        image = np.array(mi.render(scene({"type": "elimination", "sample_count": 4},
                                          {"type": "direct"}, res=4)))
        assert np.all(np.isfinite(image)) and image.mean() > 0
    finally:
        mi.set_variant("llvm_ad_rgb")
