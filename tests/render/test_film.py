"""The adaptive renderer through the film: reconstruction filters, variants, AOVs, controls.

Scenes are Mitsuba's own Cornell box (``mi.cornell_box()``: path tracer, gaussian rfilter)
at a few dozen pixels, with the elimination sampler, whose per-lane seeding makes every
sample of a level the sample ``mi.render`` takes for that pixel.
"""

import importlib
import warnings

import render  # noqa: I001  first: it points Dr.Jit at a working libLLVM before drjit loads
import drjit as dr
import mitsuba as mi
import numpy as np
import OpenEXR
import pytest

import sampler
from render.adaptive import adaptive
from render.levels import develop
from render.splat import Group, Splat
from render.frame import Frame

VARIANTS = ["llvm_ad_rgb", "llvm_ad_spectral", "llvm_ad_mono"]
CUDA_VARIANTS = ["cuda_ad_rgb", "cuda_ad_spectral", "cuda_ad_mono"]


def has_cuda() -> bool:
    try:
        return dr.has_backend(dr.JitBackend.CUDA)
    except RuntimeError:
        return False


def use(variant: str) -> None:
    if variant.startswith("cuda") and not has_cuda():
        pytest.skip("no CUDA device: the cuda variants run where a GPU is present")
    mi.set_variant(variant)
    sampler.register()
    render.register()


@pytest.fixture(autouse=True)
def llvm_rgb():
    use("llvm_ad_rgb")


def cornell(width=24, height=16, spp=16, rfilter="gaussian", sampler_type="elimination",
            integrator=None, **film):
    scene = mi.cornell_box()
    scene["sensor"]["film"].update({"width": width, "height": height, **film,
                                    "rfilter": {"type": rfilter}})
    scene["sensor"]["sampler"] = {"type": sampler_type, "sample_count": spp}
    if integrator is not None:
        scene["integrator"] = integrator
    return scene


def adaptive_around(nested: dict, **params) -> dict:
    return {"type": "adaptive", **params, "nested": nested}


@pytest.mark.parametrize("rfilter", ["box", "gaussian", "tent"])
def test_threshold_zero_is_mi_render(rfilter):
    """Catches: samples splatted without the film's filter, at the wrong position (pixel
    corner vs sample), with the wrong sample dimensions, or re-weighted at equal spp."""
    scene = mi.load_dict(cornell(rfilter=rfilter))
    want = np.asarray(mi.render(scene, spp=16, seed=5))
    got = adaptive(scene, threshold=0.0, max_spp=16, min_spp=4, seed=5)
    assert (got.spp == 16).all() and got.passes == 3
    np.testing.assert_allclose(got.image, want, rtol=1e-5, atol=1e-6)


def test_one_level_of_mitsubas_sampler_is_mi_render():
    """Mitsuba's samplers are seeded per pass; one level is seeded as mi.render seeds."""
    scene = mi.load_dict(cornell(sampler_type="independent"))
    want = np.asarray(mi.render(scene, spp=16, seed=9))
    got = adaptive(scene, threshold=0.0, max_spp=16, min_spp=16, seed=9)
    np.testing.assert_allclose(got.image, want, rtol=1e-5, atol=1e-6)


def two_pixels() -> tuple:
    """A 2 x 1 film with the gaussian filter, prepared, and an empty splat of it."""
    film = mi.load_dict({"type": "hdrfilm", "width": 2, "height": 1,
                         "rfilter": {"type": "gaussian"}})
    film.prepare([])
    return film, Splat(film, Frame(film), 4, 4, weight_index=3)


def assert_filtered_means(film, image, a: float, b: float) -> None:
    """Pixel A holds (f0 a + f1 b) / (f0 + f1) and B the mirror: the filter applied to the
    per-pixel means a and b."""
    f0, f1 = (film.rfilter().eval(0.0), film.rfilter().eval(1.0))
    assert image[0, 0, 0] == pytest.approx((f0 * a + f1 * b) / (f0 + f1), rel=1e-5)
    assert image[0, 1, 0] == pytest.approx((f1 * a + f0 * b) / (f0 + f1), rel=1e-5)


def test_each_sample_is_weighted_by_one_over_its_pixels_spp():
    """Two pixels side by side: A with one sample of value a, B with four of value b, all at
    pixel centres. Developed A must be (f0 a + f1 b) / (f0 + f1) (the filter applied to the
    per-pixel means); a plain filter-weighted average would give (f0 a + 4 f1 b) / (f0 + 4 f1).
    Catches a missing 1/spp weight or one taken from the wrong pixel."""
    film, splat = two_pixels()
    a, b = 1.0, 5.0

    def add(pixels, count, values):
        # One pass: ``count`` samples of each pixel, at its centre.
        pixel = mi.UInt32(np.repeat(pixels, count))
        pos = mi.Point2f(mi.Float(pixel) + 0.5, mi.Float(0.5))
        value = mi.Float(np.repeat(values, count))
        splat.add(pixel, pos, [value, value, value, mi.Float(1.0)],
                  [Group(mi.UInt32(pixels), count)], last=False)

    add([0, 1], 1, [a, b])  # level 1: both pixels
    add([1], 1, [b])        # level 2: B only
    add([1], 2, [b])        # level 4: B only
    assert_filtered_means(film, np.asarray(develop(film, [], splat.block(mi.UInt32([1, 4])))),
                          a, b)


def test_a_pass_of_groups_splats_each_group_from_its_own_lanes():
    """One pass of two groups, as the budget rule traces its doublings: A's one sample at
    lane 0, then B's three at lanes 1-3 (a group starting at lane 1). Developed as above from
    the per-pixel means; catches a group read from lane 0 instead of its first lane, or
    weighted by another group's spp."""
    film, splat = two_pixels()
    a, b = 1.0, 5.0
    pixel = mi.UInt32([0, 1, 1, 1])
    pos = mi.Point2f(mi.Float(pixel) + 0.5, mi.Float(0.5))
    value = mi.Float([a, b, b, b])
    # Group counts must be powers of two: B's three samples as groups of one and two.
    groups = [Group(mi.UInt32([0]), 1, 0), Group(mi.UInt32([1]), 1, 1),
              Group(mi.UInt32([1]), 2, 2)]
    splat.add(pixel, pos, [value, value, value, mi.Float(1.0)], groups, last=False)
    assert_filtered_means(film, np.asarray(develop(film, [], splat.block(mi.UInt32([1, 3])))),
                          a, b)


def test_stopped_regions_hold_their_prefix_image():
    """A pixel whose whole filter footprint stopped at 8 spp is exactly the 8-spp uniform
    image there: catches later passes' samples leaking into stopped pixels, or a level's
    samples traced with other sample numbers than the uniform prefix."""
    scene = mi.load_dict(cornell(width=32, height=16))
    low = adaptive(scene, threshold=0.0, max_spp=8, min_spp=8, seed=2)
    mixed = adaptive(scene, threshold=0.02, max_spp=16, min_spp=8, seed=2)
    stopped = mixed.spp == 8
    # Pixels whose whole 5x5 filter footprint stopped at 8 spp see only 8-spp means.
    footprint = np.ones_like(stopped)
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            footprint &= np.roll(np.roll(stopped, dy, 0), dx, 1)
    footprint[:2] = footprint[-2:] = False
    footprint[:, :2] = footprint[:, -2:] = False
    assert footprint.any() and (mixed.spp == 16).any()
    np.testing.assert_allclose(mixed.image[footprint], low.image[footprint], rtol=1e-5,
                               atol=1e-6)


@pytest.mark.parametrize("rfilter", ["box", "gaussian"])
def test_more_channels_than_one_packet(rfilter):
    """An RGBA film (five channels: sums padded to eight floats a pixel) renders the pixels of
    the RGB film, with the same error estimates. Catches: a padded pixel read or written
    with the channel count as its stride (the weight, the colour or the luminance the
    estimate uses taken from another pixel's floats)."""
    rgb = adaptive(mi.load_dict(cornell(rfilter=rfilter)), threshold=0.05, max_spp=16,
                   min_spp=2, seed=3)
    rgba = adaptive(mi.load_dict(cornell(rfilter=rfilter, pixel_format="rgba")),
                    threshold=0.05, max_spp=16, min_spp=2, seed=3)
    assert len(np.unique(rgb.spp)) > 1
    np.testing.assert_array_equal(rgba.spp, rgb.spp)
    assert rgba.image.shape == (*rgb.image.shape[:2], 4)
    np.testing.assert_allclose(rgba.image[..., :3], rgb.image, rtol=1e-5, atol=1e-6)
    scene = mi.load_dict(cornell(rfilter=rfilter, pixel_format="rgba"))
    want = np.asarray(mi.render(scene, spp=16, seed=3))
    got = adaptive(scene, threshold=0.0, max_spp=16, min_spp=2, seed=3).image
    assert 0 < want[..., 3].mean() < 1
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("variant", VARIANTS + CUDA_VARIANTS)
def test_every_variant_matches_mi_render(variant):
    """Catches: a spectrum not converted as the film does (spectral: to sRGB with the sampled
    wavelengths; mono: one channel), the wavelength sample missing from the dimensions."""
    use(variant)
    scene = mi.load_dict(cornell(width=16, height=12, spp=8))
    want = np.asarray(mi.render(scene, spp=8, seed=1))
    got = adaptive(scene, threshold=0.0, max_spp=8, min_spp=4, seed=1)
    assert got.image.shape == want.shape
    np.testing.assert_allclose(got.image, want, rtol=1e-5, atol=1e-6)
    # And adaptively, through the integrator plugin, with AOVs and the spp channel, without
    # a warning.
    nested = {"type": "aov", "aovs": "dd:depth", "inner": {"type": "path"}}
    scene = mi.load_dict(cornell(width=16, height=12, spp=8, integrator=adaptive_around(
        nested, threshold=0.05, min_spp=2, channels="spp")))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        image = np.asarray(mi.render(scene))
    # The film's colour channels, the inner integrator's RGBA, the depth, the spp.
    assert image.shape == (*want.shape[:2], want.shape[2] + 4 + 1 + 1)
    assert np.isfinite(image).all()
    np.testing.assert_allclose(image[..., -1], scene.integrator().last_spp, rtol=1e-6)


def test_polarized_variant_renders_the_intensity():
    use("llvm_ad_spectral_polarized")
    scene = mi.load_dict(cornell(width=16, height=12, spp=8))
    want = np.asarray(mi.render(scene, spp=8, seed=1))
    got = adaptive(scene, threshold=0.0, max_spp=8, min_spp=4, seed=1)
    np.testing.assert_allclose(got.image, want, rtol=1e-5, atol=1e-6)


def test_scalar_variant_is_refused_naming_the_jit_variants():
    mi.set_variant("scalar_rgb")
    render.register()
    with pytest.raises(Exception, match="llvm_.*cuda_"):
        mi.load_dict(adaptive_around({"type": "path"}))


def aov_scene(**params):
    return cornell(width=16, height=12, integrator=adaptive_around(
        {"type": "aov", "aovs": "dd:depth,nn:sh_normal", "inner": {"type": "path"}},
        **params))


def test_adaptive_around_aov_keeps_every_aov_channel():
    """Catches AOVs dropped (only 3 channels) or shifted against the film's channel names."""
    scene = mi.load_dict(aov_scene(threshold=0.0))
    uniform = mi.load_dict(cornell(width=16, height=12, integrator={
        "type": "aov", "aovs": "dd:depth,nn:sh_normal", "inner": {"type": "path"}}))
    got = np.asarray(mi.render(scene, spp=16, seed=4))
    mi.render(uniform, spp=16, seed=4)
    # Compare with every channel of the film of the uniform render (what lands in its EXR).
    want = np.asarray(uniform.sensors()[0].film().bitmap())
    assert got.shape == want.shape == (12, 16, 3 + 4 + 1 + 3)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)


def test_spp_and_error_channels_land_in_the_film(tmp_path):
    scene = mi.load_dict(aov_scene(threshold=0.03, channels="spp, error"))
    image = np.asarray(mi.render(scene, spp=16))
    integrator = scene.integrator()
    assert image.shape[2] == 3 + 4 + 1 + 3 + 2
    np.testing.assert_allclose(image[..., -2], integrator.last_spp, rtol=1e-6)
    assert len(np.unique(integrator.last_spp)) > 1
    assert (image[..., -1] >= 0).all() and image[..., -1].max() > 0.03
    film = scene.sensors()[0].film()
    path = tmp_path / "out.exr"
    film.write(str(path))
    with OpenEXR.File(str(path)) as exr:
        channels = {name: np.array(c.pixels) for name, c in exr.channels().items()}
    assert {"spp", "error", "dd.T", "nn.Y"} <= set(channels)
    np.testing.assert_allclose(channels["spp"], integrator.last_spp, rtol=1e-6)
    assert "spp" not in mi.load_dict(aov_scene(threshold=0.03)).integrator().aov_names()


def test_aov_around_adaptive_works():
    """The aov integrator renders its nested integrators with their own render(): the
    adaptive image comes through as the colour channels."""
    nested = adaptive_around({"type": "path"}, threshold=0.02)
    scene = mi.load_dict(cornell(width=16, height=12, integrator={
        "type": "aov", "aovs": "dd:depth", "a": nested}))
    alone = mi.load_dict(cornell(width=16, height=12, integrator=nested))
    got = np.asarray(mi.render(scene, spp=16, seed=3))
    want = np.asarray(mi.render(alone, spp=16, seed=3))
    assert got.shape == (12, 16, 4)
    np.testing.assert_allclose(got[..., :3], want, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("film", [
    {"crop_width": 10, "crop_height": 6, "crop_offset_x": 7, "crop_offset_y": 3},
    {"sample_border": True},
])
def test_crop_window_and_sample_border_match_mi_render(film):
    """Catches: the crop offset ignored (the wrong part of the image), border pixels not
    sampled (edges darker than mi.render's)."""
    scene = mi.load_dict(cornell(width=24, height=16, **film))
    want = np.asarray(mi.render(scene, spp=8, seed=6))
    got = adaptive(scene, threshold=0.0, max_spp=8, min_spp=4, seed=6)
    assert got.image.shape == want.shape and got.spp.shape == want.shape[:2]
    np.testing.assert_allclose(got.image, want, rtol=1e-5, atol=1e-6)


def test_second_sensor_of_a_scene():
    scene = cornell(width=16, height=12)
    second = dict(scene["sensor"])
    second["to_world"] = mi.ScalarTransform4f().look_at(origin=[0.5, 0, 3.9], target=[0, 0, 0],
                                                       up=[0, 1, 0])
    second["film"] = {**scene["sensor"]["film"], "width": 20, "height": 10}
    scene["sensor2"] = second
    scene = mi.load_dict(scene)
    want = np.asarray(mi.render(scene, sensor=1, spp=8, seed=2))
    got = adaptive(scene, threshold=0.0, max_spp=8, min_spp=8, seed=2, sensor=1)
    assert want.shape == (10, 20, 3)
    np.testing.assert_allclose(got.image, want, rtol=1e-5, atol=1e-6)


def test_callback_gets_a_preview_and_can_stop():
    scene = mi.load_dict(cornell())
    calls = []

    def callback(level, spp, active, samples, preview):
        calls.append((level, spp, active, samples, np.asarray(preview())))
        return level < 1

    result = adaptive(scene, threshold=0.0, max_spp=16, min_spp=4, callback=callback)
    assert [c[:2] for c in calls] == [(0, 4), (1, 8)]
    assert calls[-1][3] == result.samples == 24 * 16 * 8
    np.testing.assert_allclose(calls[-1][4], result.image, rtol=1e-6)
    first = adaptive(scene, threshold=0.0, max_spp=4, min_spp=4)
    np.testing.assert_allclose(calls[0][4], first.image, rtol=1e-6)


def test_time_limit_stops_starting_levels():
    scene = mi.load_dict(cornell())
    result = adaptive(scene, threshold=0.0, max_spp=16, min_spp=4, time_limit=1e-9)
    assert result.passes == 1 and (result.spp == 4).all()
    assert adaptive(scene, threshold=0.0, max_spp=16, min_spp=4, time_limit=0).passes == 3


def test_integrator_plugin_controls():
    scene = mi.load_dict(cornell(integrator=adaptive_around({"type": "path"}, threshold=0.0,
                                                            min_spp=4, max_spp=8)))
    mi.render(scene, spp=16)
    assert (scene.integrator().last_spp == 8).all()  # max_spp caps the render's spp
    scene = mi.load_dict(cornell(integrator=adaptive_around({"type": "path"}, threshold=0.0,
                                                            min_spp=4, time_limit=1e-9)))
    mi.render(scene, spp=16)
    assert (scene.integrator().last_spp == 4).all()


@pytest.mark.parametrize("kwargs, error, match", [
    ({"time_limit": -1.0}, ValueError, "time_limit"),
    ({"time_limit": "1"}, TypeError, "time_limit"),
    ({"channels": ("spp", "depth")}, ValueError, "channels"),
    ({"channels": "spp"}, TypeError, "channels"),
    ({"max_spp": 2**17, "min_spp": 8}, ValueError, "up to 65536"),
])
def test_bad_controls_name_the_parameter(kwargs, error, match):
    scene = mi.load_dict(cornell())
    with pytest.raises(error, match=match):
        adaptive(scene, threshold=0.1, **kwargs)


def test_plugin_refuses_bad_properties():
    for name, value in [("time_limit", -1.0), ("channels", "spp,depth"), ("max_spp", 12)]:
        with pytest.raises(Exception, match=name):
            mi.load_dict(adaptive_around({"type": "path"}, **{name: value}))


@pytest.mark.parametrize("rfilter", ["box", "gaussian"])
def test_long_passes_traced_in_chunks_are_the_same_samples(rfilter, monkeypatch):
    """A pass longer than MAX_LANES lanes is traced in chunks of samples (what keeps 2^16 spp
    within memory): catches chunks that repeat or skip sample numbers."""
    adaptive_module = importlib.import_module("render.trace")

    scene = mi.load_dict(cornell(width=8, height=6, rfilter=rfilter))
    want = np.asarray(mi.render(scene, spp=16, seed=7))
    monkeypatch.setattr(adaptive_module, "MAX_LANES", 8 * 6 * 2)  # 2 samples a pixel a chunk
    estimates, whole = {}, {}
    got = adaptive(scene, threshold=0.0, max_spp=16, min_spp=4, seed=7, estimates=estimates)
    assert got.wavefronts == (8 * 6 * 4, 8 * 6 * 4, 8 * 6 * 8)
    np.testing.assert_allclose(got.image, want, rtol=1e-5, atol=1e-6)
    # The estimates too: the upper half of a level is that of the whole pass, not of a chunk.
    monkeypatch.undo()
    adaptive(scene, threshold=0.0, max_spp=16, min_spp=4, seed=7, estimates=whole)
    assert sorted(estimates) == sorted(whole) == [4, 8]
    for level in whole:
        assert whole[level][1].max() > 0
        np.testing.assert_allclose(estimates[level][1], whole[level][1], rtol=1e-5, atol=1e-7)


def test_chunks_of_a_mitsuba_sampler_are_seeded_apart(monkeypatch):
    """With per-pass seeding, two chunks of one pass must not draw the same numbers."""
    adaptive_module = importlib.import_module("render.trace")

    scene = mi.load_dict(cornell(width=8, height=6, sampler_type="independent"))
    monkeypatch.setattr(adaptive_module, "MAX_LANES", 8 * 6 * 4)
    seen = []

    class Recording(mi.SamplingIntegrator):
        def sample(self, scene, sampler, ray, medium=None, active=True):
            seen.append(ray.d.x.numpy().copy())
            return mi.Spectrum(0.0), mi.Bool(True), []

    adaptive(scene, threshold=0.0, max_spp=8, min_spp=8, seed=1,
             integrator=Recording(mi.Properties()))
    assert len(seen) == 2 and not np.allclose(seen[0], seen[1])
