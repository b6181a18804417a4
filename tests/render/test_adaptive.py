"""The adaptive renderer on small images (32 px): exactness, levels, compaction, bad input."""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM before drjit loads
import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from render.experiments import scenes
from render.adaptive import adaptive
from render.levels import dilate
from render.estimators import EPSILON, relative_error

RES = 32


pytestmark = pytest.mark.usefixtures("llvm_variant")


@pytest.fixture(scope="module")
def dof_xml():
    return scenes.scene_file("dof")[1]


@pytest.fixture(scope="module")
def scene(dof_xml):
    mi.set_variant("llvm_ad_rgb")
    """The default scene at 32 px with the elimination sampler (64 samples per pixel)."""
    from sampler.mitsuba import register

    register()
    return scenes.load(scenes.with_sampler(dof_xml, {"type": "elimination"}), res=RES, spp=64)


def test_threshold_zero_is_the_uniform_image(scene):
    uniform = np.asarray(mi.render(scene, spp=64, seed=3))
    result = adaptive(scene, threshold=0.0, seed=3)
    assert (result.spp == 64).all()
    np.testing.assert_allclose(result.image, uniform, rtol=1e-5, atol=1e-6)


def test_infinite_threshold_traces_min_spp_everywhere(scene):
    result = adaptive(scene, threshold=float("inf"), min_spp=4)
    assert (result.spp == 4).all()
    assert result.samples == RES * RES * 4
    assert result.passes == 1


def test_spp_map_sums_to_samples_and_levels_are_powers_of_two(scene):
    result = adaptive(scene, threshold=0.01)
    assert result.spp.sum() == result.samples == sum(result.wavefronts)
    assert set(np.unique(result.spp)) <= {8, 16, 32, 64}
    assert 8 * RES * RES < result.samples < 64 * RES * RES


def test_pixels_that_stop_early_hold_their_prefix_means(scene):
    """A pixel stopped at level N is the mean of samples [0, N) of its sequence."""
    result = adaptive(scene, threshold=0.01, seed=1)
    for level in (8, 16, 32):
        prefix = adaptive(scene, threshold=0.0, max_spp=level, min_spp=8, seed=1)
        stopped = result.spp == level
        assert stopped.any()
        np.testing.assert_allclose(result.image[stopped], prefix.image[stopped], rtol=1e-5,
                                   atol=1e-6)


def test_compaction_traces_only_the_active_pixels(scene, dof_xml):
    """Count the lanes the nested integrator really receives in each pass."""
    nested = scene.integrator()
    traced = []

    class Counting(mi.SamplingIntegrator):
        def sample(self, scene, sampler, ray, medium=None, active=True):
            traced.append(dr.width(ray.o.x))
            return nested.sample(scene, sampler, ray, medium, active)

    result = adaptive(scene, threshold=0.01, integrator=Counting(mi.Properties()))
    assert traced == list(result.wavefronts)
    # Pass k traces exactly the pixels that reached level 8 * 2^k, each with 8 * 2^(k-1) samples.
    for k, lanes in enumerate(traced[1:], start=1):
        level = 8 * 2 ** (k - 1)
        assert lanes == (result.spp > level).sum() * level
    assert traced[1] < traced[0] and traced[-1] < traced[0] * 4


def test_independent_sampler_adapts_too(dof_xml):
    scene = scenes.load(dof_xml, res=RES, spp=64)
    result = adaptive(scene, threshold=0.01)
    assert result.samples < 64 * RES * RES and np.isfinite(result.image).all()
    assert result.image.mean() == pytest.approx(
        np.asarray(mi.render(scene, spp=64)).mean(), rel=0.05)


def test_dilation_takes_on_neighbours_of_kept_pixels_only_among_active():
    width = height = 5
    active = mi.UInt32([p for p in range(25) if p != 13])  # pixel (3, 2) stopped earlier
    keep = dr.zeros(mi.Bool, 24)
    dr.scatter(keep, True, mi.UInt32(12))  # active[12] is pixel 12 = (2, 2)
    out = np.asarray(dilate(keep, active, width, height, radius=1))
    kept = {int(p) for p, k in zip(np.asarray(active), out) if k}
    assert kept == {6, 7, 8, 11, 12, 16, 17, 18}
    assert np.asarray(dilate(keep, active, width, height, radius=0)).sum() == 1


@pytest.mark.parametrize("estimator", ["difference", "variance"])
def test_estimator_formulas(estimator):
    rng = np.random.default_rng(0)
    y = rng.random((10, 16))
    n = 16
    s_all, s_new, s_sq = y.sum(1), y[:, 8:].sum(1), (y * y).sum(1)
    got = np.asarray(relative_error(estimator, n, mi.Float(s_all), mi.Float(s_new),
                                    mi.Float(s_sq)))
    mean = y.mean(1)
    denom = np.sqrt(mean**2 + EPSILON**2)
    if estimator == "difference":
        want = np.abs(mean - y[:, :8].mean(1)) / denom
    else:
        want = np.sqrt(y.var(1, ddof=1) / n) / denom
    np.testing.assert_allclose(got, want, rtol=1e-4)


@pytest.mark.parametrize("kwargs, match", [
    ({"threshold": -0.1}, "threshold"),
    ({"threshold": float("nan")}, "threshold"),
    ({"threshold": 0.1, "max_spp": 48}, "max_spp"),
    ({"threshold": 0.1, "min_spp": 1}, "min_spp"),
    ({"threshold": 0.1, "min_spp": 128}, "min_spp"),
    ({"threshold": 0.1, "estimator": "guess"}, "estimator"),
    ({"threshold": 0.1, "dilation": -1}, "dilation"),
    ({"threshold": 0.1, "sensor": 3}, "sensor"),
    ({"threshold": 0.1, "max_spp": 128}, "sample_count"),
])
def test_bad_input_names_the_parameter(scene, kwargs, match):
    with pytest.raises(ValueError, match=match):
        adaptive(scene, **kwargs)


def test_threshold_type_is_checked(scene):
    with pytest.raises(TypeError, match="threshold"):
        adaptive(scene, threshold="0.1")


def test_integrator_plugin_wraps_the_nested_integrator(scene):
    xml = scenes.with_sampler(scenes.scene_file("dof")[1], {"type": "elimination"})
    xml = xml.replace('<integrator type="direct">',
                      '<integrator type="adaptive"><float name="threshold" value="0"/>'
                      '<integrator type="direct">', 1)
    xml = xml.replace("</integrator>", "</integrator></integrator>", 1)
    wrapped = scenes.load(xml, res=RES, spp=64)
    image = np.asarray(mi.render(wrapped, seed=2))
    np.testing.assert_allclose(image, np.asarray(mi.render(scene, spp=64, seed=2)), rtol=1e-5,
                               atol=1e-6)
    assert (wrapped.integrator().last_spp == 64).all()

    levels = []
    wrapped.integrator().set_callback(lambda i, spp, active, samples: levels.append(spp))
    mi.render(wrapped, spp=16)
    assert levels == [8, 16]
    # spp above the sampler's count overrides it, as with mi.render's own integrators.
    wrapped.integrator().set_callback(None)
    mi.render(wrapped, spp=128)
    assert (wrapped.integrator().last_spp == 128).all()
    with pytest.raises(ValueError, match="sensor must be an index below 1"):
        wrapped.integrator().render(wrapped, sensor=3)


def test_integrator_plugin_checks_its_parameters():
    with pytest.raises(Exception, match="nested integrator"):
        mi.load_dict({"type": "adaptive"})
    for name, value in [("threshold", -1.0), ("min_spp", 3), ("estimator", "guess"),
                        ("dilation", -1)]:
        with pytest.raises(Exception, match=name):
            mi.load_dict({"type": "adaptive", name: value, "nested": {"type": "direct"}})


SCENE_WITH_TEXTURE = """<scene version="3.0.0">
  <default name="res" value="16"/>
  <default name="spp" value="4"/>
  <integrator type="direct"/>
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="$res"/>
      <rfilter type="box"/></film>
    <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
    <transform name="to_world"><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
  </sensor>
  <emitter type="constant"/>
  <shape type="rectangle"><bsdf type="diffuse">
    <texture type="bitmap" name="reflectance"><string name="filename" value="tex.png"/></texture>
  </bsdf></shape>
</scene>"""


def test_scene_file_resolves_assets_next_to_it(tmp_path, monkeypatch):
    """A user's scene names its textures relative to itself, whatever the working directory."""
    folder = tmp_path / "scene"
    folder.mkdir()
    (folder / "mine.xml").write_text(SCENE_WITH_TEXTURE)
    texture = np.full((4, 4, 3), 0.5, dtype=np.float32)
    mi.Bitmap(texture).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.UInt8, True).write(
        str(folder / "tex.png"))
    monkeypatch.chdir(tmp_path)
    name, xml = scenes.scene_file(str(folder / "mine.xml"))
    image = adaptive(scenes.load(xml, res=16, spp=4), threshold=float("inf"), min_spp=2,
                     max_spp=4).image
    assert name == "mine" and image.shape == (16, 16, 3) and image.mean() > 0.05
