"""Sampler conformance checks, in the style of Mitsuba's ``src/samplers/tests/utils.py``.

Each ``check_*`` takes a plugin name (and what it needs) and asserts one property every sampler
plugin of the project must have; ``test_conformance.py`` runs every check on every plugin. The
bug each check catches is named in its docstring. The caller sets the Mitsuba variant and
registers the plugins.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np
import scipy.stats


def make(name: str, sample_count: int, **params) -> mi.Sampler:
    return mi.load_dict({"type": name, "sample_count": sample_count, **params})


def draws(s: mi.Sampler, calls: str) -> list[np.ndarray]:
    """One array per call in ``calls`` (``"1"``: ``next_1d``, ``"2"``: ``next_2d``), shaped
    ``(lanes, dim)``."""
    out = []
    for kind in calls:
        if kind == "2":
            out.append(np.array(s.next_2d(), dtype=np.float64).T)
        else:
            out.append(np.array(s.next_1d(), dtype=np.float64)[:, None])
    return out


def render_draws(s: mi.Sampler, pixels: int, calls: str, seed: int = 0) -> list[np.ndarray]:
    """Seed ``pixels * N`` lanes as ``mi.render`` does; one ``(pixels, N, dim)`` array per
    call."""
    n = s.sample_count()
    s.seed(seed, pixels * n)
    return [a.reshape(pixels, n, -1) for a in draws(s, calls)]


def check_deep_copy_scalar(name: str, sample_count: int = 64) -> None:
    """Scalar variant: ``wavefront_size()`` is 1 after ``seed(s)`` (as Mitsuba's samplers
    report) and a clone continues with the same samples, ``advance()`` included (catches a
    clone that shares or resets state, a counter kept outside the copied state)."""
    s = make(name, sample_count)
    s.seed(0)
    assert s.wavefront_size() == 1
    for _ in range(5):
        s.next_1d(), s.next_2d()
        s.advance()
    s.next_2d()
    c = s.clone()
    for _ in range(10):
        assert c.next_1d() == s.next_1d()
        assert list(c.next_2d()) == list(s.next_2d())
        c.advance(), s.advance()


def check_deep_copy_wavefront(name: str, sample_count: int = 64, pixels: int = 4) -> None:
    """JIT variant: ``wavefront_size()`` is the seeded size; a clone continues with exactly
    the same samples, across ``advance()`` of per-lane seeding too; the original is not
    changed by drawing from the clone (catches aliasing of Dr.Jit state between copies)."""
    s = make(name, sample_count)
    s.seed(3, pixels * sample_count)
    assert s.wavefront_size() == pixels * sample_count
    draws(s, "212")
    c = s.clone()
    for kind in "2121":
        np.testing.assert_array_equal(draws(c, kind)[0], draws(s, kind)[0])
    lane = dr.arange(mi.UInt32, 3 * pixels)
    s.seed_lanes(5, lane % pixels, lane // pixels)
    s.advance()
    draws(s, "2")
    c = s.clone()
    first = draws(c, "2")[0]
    np.testing.assert_array_equal(first, draws(s, "2")[0])
    draws(c, "22")  # advancing the clone must leave the original where it was
    np.testing.assert_array_equal(draws(s.clone(), "1")[0], draws(s, "1")[0])


def check_fork_restarts(name: str, sample_count: int = 16) -> None:
    """``fork()`` keeps the parameters; seeded alike, it draws what a new sampler draws
    (catches a fork that inherits the original's position or another table)."""
    s = make(name, sample_count)
    s.seed(7, 2 * sample_count)
    draws(s, "22")
    f = s.fork()
    assert f.sample_count() == sample_count and str(f) == str(s)
    f.seed(7, 2 * sample_count)
    fresh = make(name, sample_count)
    fresh.seed(7, 2 * sample_count)
    np.testing.assert_array_equal(draws(f, "2")[0], draws(fresh, "2")[0])


def check_kernel_reuse_on_reseed(name: str, seed_type: type) -> None:
    """A new seed, as a Python int or an ``mi.UInt32``, reuses the compiled kernel (Mitsuba's
    ``check_sampler_kernel_hash_wavefront``; catches a seed baked in as a literal)."""
    s = make(name, 16)
    hashes = []
    with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
        for i in range(4):
            s.seed(seed_type(i), 64)
            dr.eval(s.next_1d(), s.next_2d())
            hashes.append(dr.kernel_history([dr.KernelType.JIT])[-1]["hash"])
    assert len(set(hashes)) == 1, hashes


def check_seed_not_evaluated(name: str) -> None:
    """Seeding and drawing launch no kernel: the seed stays a lazy expression until the samples
    are used (catches a host sync or ``dr.eval`` in ``seed``, which costs one kernel launch
    per pass in the adaptive loop)."""
    s = make(name, 16)
    seed = dr.opaque(mi.UInt32, 5) * 3 + 1  # not evaluated yet
    with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
        dr.kernel_history()  # clear
        s.seed(seed, 64)
        value = s.next_2d() + s.next_1d()
        assert dr.kernel_history([dr.KernelType.JIT]) == []
        dr.eval(value)
        assert len(dr.kernel_history([dr.KernelType.JIT])) == 1


def check_uniform_per_pixel(name: str, sample_count: int, res: int, atol: float) -> None:
    """One pixel's ``N`` samples in a ``res``-bin 1D and ``res x res`` 2D histogram are within
    ``atol`` of ``N / bins`` in every bin, for the pixel, lens and a later dimension (Mitsuba's
    ``check_uniform_wavefront_sampler``; a (0,2) sampler has ``atol = 0``)."""
    s = make(name, sample_count)
    for pixel in range(3):
        lane = dr.arange(mi.UInt32, sample_count)
        s.seed_lanes(11, mi.UInt32(pixel) + 0 * lane, lane)
        for values in draws(s, "2122212"):
            cells = np.floor(values * res).astype(int)
            if values.shape[1] == 1:
                hist = np.bincount(cells[:, 0], minlength=res)
            else:
                hist = np.bincount(cells[:, 0] * res + cells[:, 1], minlength=res * res)
            expected = sample_count / hist.size
            assert np.abs(hist - expected).max() <= atol, (pixel, hist)


def check_uniform_over_pixels(name: str, pixels: int = 2048, sample_count: int = 16) -> None:
    """Chi-square over many pixels: every dimension, cross pairings of dimensions and the
    4-sample prefixes are uniform (catches a bias of a scramble, a pairing of dimensions that
    shares one permutation)."""
    check_uniform_draws(*render_draws(make(name, sample_count), pixels, "22221", seed=5))


def check_uniform_draws(a, b, c, d, one) -> None:
    """Four 2D draws and one 1D draw of shape (pixels, samples, dims) pass the chi-square
    tests of uniformity: each 2D draw and its 4-sample prefixes, two cross pairings of
    dimensions, a 2D against the 1D draw, and the 1D draw alone."""
    bins = 16

    def p_value(x, y):
        h, _, _ = np.histogram2d(x.ravel(), y.ravel(), bins=bins, range=[[0, 1], [0, 1]])
        return scipy.stats.chisquare(h.ravel()).pvalue

    for q in (a, b, c, d):
        assert p_value(q[..., 0], q[..., 1]) > 1e-4
        assert p_value(q[:, :4, 0], q[:, :4, 1]) > 1e-4
    assert p_value(a[..., 0], b[..., 0]) > 1e-4  # pixel x against lens x
    assert p_value(b[..., 1], c[..., 0]) > 1e-4  # lens y against light x
    assert p_value(a[..., 0], one[..., 0]) > 1e-4  # pixel x against a 1D dimension
    h, _ = np.histogram(one.ravel(), bins=64, range=(0, 1))
    assert scipy.stats.chisquare(h).pvalue > 1e-4


def check_neighbouring_pixels_uncorrelated(name: str, width: int = 48,
                                           sample_count: int = 16) -> None:
    """Samples and 8-sample estimates of neighbouring pixels are uncorrelated within 5 sigma
    (catches a per-dimension scramble that does not depend on the pixel: every pixel would
    draw the same sequence)."""
    (a,) = render_draws(make(name, sample_count), width * width, "2", seed=2)
    assert_neighbours_uncorrelated(a.reshape(width, width, sample_count, 2))


def assert_neighbours_uncorrelated(grid: np.ndarray) -> None:
    """``grid``: 2D draws of a square of pixels, shape ``(width, width, samples, 2)``; each
    coordinate and an 8-sample estimate of a discontinuous integrand are uncorrelated between
    horizontal and vertical neighbours within 5 sigma."""
    for first, second in ((grid[:, :-1], grid[:, 1:]), (grid[:-1], grid[1:])):
        for axis in (0, 1):
            r = np.corrcoef(first[..., axis].ravel(), second[..., axis].ravel())[0, 1]
            assert abs(r) < 5 / np.sqrt(first[..., axis].size), r
        f = lambda g: (g[:, :, :8, 0] + g[:, :, :8, 1] < 0.7).mean(axis=2)  # noqa: E731
        r = np.corrcoef(f(first).ravel(), f(second).ravel())[0, 1]
        assert abs(r) < 5 / np.sqrt(f(first).size), r


def check_deterministic(name: str) -> None:
    """The same seed gives the same samples, another seed others, and ``seed`` is
    ``seed_lanes`` with ``mi.render``'s lane layout (catches state from an earlier seed)."""
    n = 16
    s, t = make(name, n), make(name, n)
    first = render_draws(s, 3, "2122", seed=7)
    render_draws(s, 3, "22", seed=8)
    again = render_draws(s, 3, "2122", seed=7)
    other = render_draws(t, 3, "2122", seed=8)
    for x, y, z in zip(first, again, other):
        np.testing.assert_array_equal(x, y)
        assert not np.allclose(x, z)
    lane = dr.arange(mi.UInt32, 3 * n)
    t.seed_lanes(7, lane // n, lane % n)
    for x, y in zip(first, draws(t, "2122")):
        np.testing.assert_array_equal(x.reshape(y.shape), y)


def check_advance_is_the_next_sample(name: str) -> None:
    """``advance()`` equals ``seed_lanes`` with ``sample + 1``, across the end of the first
    ``N`` samples too (catches an off-by-one or a stale per-sample key)."""
    n = 16
    s, t = make(name, n), make(name, n)
    pixel = mi.UInt32([3, 3, 9, 0])
    s.seed_lanes(1, pixel, mi.UInt32([0, n - 1, 5, 2 * n - 1]))
    s.advance()
    t.seed_lanes(1, pixel, mi.UInt32([1, n, 6, 2 * n]))
    for x, y in zip(draws(s, "212"), draws(t, "212")):
        np.testing.assert_array_equal(x, y)


def check_scalar_matches_jit(name: str, jit_variant: str, sample_count: int = 8) -> None:
    """``scalar_rgb`` seeds one pixel and advances sample by sample: the same values as one
    JIT lane per sample (catches a scalar path that differs, e.g. in integer wrap-around),
    and ``mi.render`` works in the scalar variant."""
    mi.set_variant(jit_variant)
    s = make(name, sample_count)
    s.seed_lanes(11, mi.UInt32(0), dr.arange(mi.UInt32, sample_count))
    want = draws(s, "212")
    mi.set_variant("scalar_rgb")
    try:
        from sampler.mitsuba import register

        register()
        t = make(name, sample_count)
        t.seed(11)
        got = [[], [], []]
        for _ in range(sample_count):
            got[0].append(list(t.next_2d()))
            got[1].append([t.next_1d()])
            got[2].append(list(t.next_2d()))
            t.advance()
        for g, w in zip(got, want):
            np.testing.assert_allclose(np.array(g), w, atol=1e-6)
        # Mitsuba's scalar render loop forks and clones per thread and block.
        image = render(scene({"type": name, "sample_count": 4}, {"type": "direct"}, res=4))
        assert np.all(np.isfinite(image)) and image.mean() > 0
    finally:
        mi.set_variant(jit_variant)


def probe_dimensions(name: str, module) -> np.ndarray:
    """How often each ``next_2d`` dimension is drawn by the ``path`` integrator (max depth 5)
    on the test scene: the counter must be symbolic loop state."""
    base = module.sampler_class()
    hist = dr.zeros(mi.UInt32, 32)

    class Probe(base):
        def next_2d(self, active=True):
            lane_dim = self.m_dim2 + 0 * self.m_key  # one entry per lane
            dr.scatter_add(hist, 1, dr.minimum(lane_dim, 31), active)
            return base.next_2d(self, active)

    mi.register_sampler(f"{name}_probe", lambda props: Probe(props))
    dr.eval(mi.render(scene({"type": f"{name}_probe", "sample_count": 4},
                            {"type": "path", "max_depth": 5}, res=8)))
    return np.array(hist)


def check_path_bounces_draw_new_dimensions(name: str, module) -> None:
    """Each bounce of the symbolic ``path`` loop draws new dimensions (catches a plain Python
    dimension counter, which repeats the first bounce's dimensions every bounce)."""
    counts = probe_dimensions(name, module)
    lanes = 8 * 8 * 4
    assert counts[0] == counts[1] == lanes  # pixel and lens samples, once per lane
    assert counts[2] > 0 and counts[3] > 0  # first bounce: light, BSDF
    assert counts[4] > 0 and counts[5] > 0  # second bounce: new dimensions
    assert counts[2] >= counts[4]


def scene(sampler_dict: dict, integrator: dict, res: int = 16) -> mi.Scene:
    """Thin-lens camera, rectangular area light, checkerboard floor, diffuse sphere."""
    T = mi.ScalarTransform4f
    return mi.load_dict({
        "type": "scene",
        "integrator": integrator,
        "sensor": {
            "type": "thinlens", "aperture_radius": 0.15, "focus_distance": 4.5, "fov": 40,
            "to_world": T().look_at(origin=[0, 1.2, 5], target=[0, 0.5, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": res, "height": res,
                     "rfilter": {"type": "box"}},
            "sampler": sampler_dict,
        },
        "light": {"type": "rectangle",
                  "to_world": T().translate([0.5, 3, 0.5]).rotate([1, 0, 0], 90).scale(0.8),
                  "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 6}}},
        "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(4),
                  "bsdf": {"type": "diffuse", "reflectance": {
                      "type": "checkerboard", "to_uv": mi.ScalarTransform4f().scale(8)}}},
        "ball": {"type": "sphere", "center": [0, 0.6, 0], "radius": 0.6,
                 "bsdf": {"type": "diffuse",
                          "reflectance": {"type": "rgb", "value": [0.7, 0.3, 0.2]}}},
    })


def render(sc: mi.Scene, seed: int = 0, spp: int = 0) -> np.ndarray:
    """``mi.render`` as an array (``spp = 0``: the sampler's count)."""
    return np.array(mi.render(sc, seed=seed, spp=spp))


def check_render_deterministic_and_no_recompile(name: str) -> None:
    """The same render seed gives the same image, another seed another one, and a new seed
    compiles no new kernel in a full ``path`` render (catches a seed literal in the loop)."""
    sc = scene({"type": name, "sample_count": 16}, {"type": "path", "max_depth": 3})
    a, b = render(sc, seed=1), render(sc, seed=1)
    np.testing.assert_array_equal(a, b)
    with dr.scoped_set_flag(dr.JitFlag.KernelHistory, True):
        dr.kernel_history()  # clear
        c = render(sc, seed=2)
        kernels = dr.kernel_history([dr.KernelType.JIT])
    assert np.abs(a - c).mean() > 1e-3
    assert kernels and all(k["cache_hit"] for k in kernels)


def check_unbiased_against_independent(name: str, integrator: dict, spp: int = 256,
                                       seeds: int = 6) -> None:
    """Image mean and quadrant means agree with ``independent`` within 4.5 sigma (sigma from
    ``seeds`` renders of each; catches a biased scramble or a dimension served twice)."""
    means = {}
    for sampler_name in (name, "independent"):
        sc = scene({"type": sampler_name, "sample_count": spp}, integrator)
        images = np.stack([render(sc, seed=seed)[..., :3] for seed in range(seeds)])
        half = images.shape[1] // 2
        means[sampler_name] = np.stack([images.mean(axis=(1, 2, 3))] + [
            images[:, i:i + half, j:j + half].mean(axis=(1, 2, 3))
            for i in (0, half) for j in (0, half)], axis=1)
    e, i = means[name], means["independent"]
    sigma = np.sqrt(e.var(axis=0, ddof=1) / len(e) + i.var(axis=0, ddof=1) / len(i))
    assert np.all(np.abs(e.mean(axis=0) - i.mean(axis=0)) < 4.5 * sigma + 1e-6), \
        (e.mean(axis=0), i.mean(axis=0), sigma)
