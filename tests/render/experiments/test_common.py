"""The experiments' shared module: sampler registry, Markdown tables, figures, scoring."""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
import mitsuba as mi
import numpy as np
import pytest

from render.experiments import common, metrics

#: The sampler names of the row contract.
ROW_SAMPLERS = ("elimination", "elimination-unordered", "sobol", "pmj02", "independent",
                "stratified", "multijitter", "orthogonal", "ldsampler")


def test_registry_covers_the_row_samplers():
    assert set(ROW_SAMPLERS) <= set(common.SAMPLERS)
    assert common.sampler_plugin("elimination-unordered") == {"type": "elimination",
                                                             "ordered": False}
    plugin = common.sampler_plugin("independent")
    plugin["sample_count"] = 4  # a copy: the registry itself is never changed
    assert common.SAMPLERS["independent"] == {"type": "independent"}


def test_unknown_sampler_lists_the_valid_ones():
    with pytest.raises(ValueError, match="unknown sampler 'halton'; valid samplers: "
                                         "elimination, elimination-unordered"):
        common.sampler_plugin("halton")
    with pytest.raises(TypeError, match="must be a str"):
        common.sampler_plugin(3)


def test_unavailable_samplers():
    import sampler

    mi.set_variant("llvm_ad_rgb")
    sampler.register()
    assert common.unavailable_samplers(["elimination", "independent", "ldsampler"]) == []
    common.SAMPLERS["no-such"] = {"type": "no_such_plugin"}
    try:
        assert common.unavailable_samplers(["independent", "no-such"]) == ["no-such"]
    finally:
        del common.SAMPLERS["no-such"]


def test_markdown_table():
    text = common.markdown_table(["name", "value"], [("a", 1), ("b", "2.5")])
    assert text == "| name | value |\n|---|---:|\n| a | 1 |\n| b | 2.5 |\n"
    assert common.markdown_table(["x", "y"], [], align="ll").splitlines()[1] == "|---|---|"
    with pytest.raises(ValueError, match="a row has 1 cells, the header 2"):
        common.markdown_table(["name", "value"], [("a",)])
    with pytest.raises(ValueError, match="align"):
        common.markdown_table(["name", "value"], [], align="lc")


def test_save_figure_writes_and_closes(tmp_path):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    common.save_figure(fig, tmp_path / "sub" / "f.png")
    assert (tmp_path / "sub" / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)
    assert [p.name for p in (tmp_path / "sub").iterdir()] == ["f.png"]  # no temporary left
    fig, _ = plt.subplots()
    with pytest.raises(Exception):
        common.save_figure(fig, tmp_path / "g.png", dpi="not a number")
    assert not plt.fignum_exists(fig.number) and not list(tmp_path.glob("*g.png*"))


def test_score_is_the_metrics():
    rng = np.random.default_rng(1)
    ref = rng.uniform(0.1, 1.0, (8, 8, 3)).astype(np.float32)
    image = (ref * rng.uniform(0.9, 1.1, ref.shape)).astype(np.float32)
    spp = np.full((8, 8), 4)
    spp[0, 0] = 16
    s = common.score(image, ref, spp, max_spp=16, threshold=0.01)
    assert s == {"relmse": metrics.relmse(image, ref), "flip": metrics.flip(image, ref),
                 "missed": metrics.missed(image, ref, spp, max_spp=16, threshold=0.01)}
    assert 0 < s["missed"] < 1
    assert common.score(image, ref, spp, max_spp=16, threshold=None)["missed"] is None


# --- the metrics on pixels computed by hand --------------------------------------------------

def _grey(*values: float) -> np.ndarray:
    """A (1, N, 3) image of grey pixels: each one's luminance is its value (the Rec. 709
    weights sum to 1)."""
    return np.repeat(np.array(values, dtype=np.float64)[None, :, None], 3, axis=2)


def test_relmse_by_hand():
    """A black reference pixel missed by 0.1 and a white one missed by 0.1: terms
    0.1^2 / (0 + 0.01) = 1 and 0.1^2 / (1 + 0.01), their mean over pixels and channels."""
    got = metrics.relmse(_grey(0.1, 1.1), _grey(0.0, 1.0))
    assert got == pytest.approx((1.0 + 0.01 / 1.01) / 2, rel=1e-12)


def test_true_relative_error_by_hand():
    """|Y - Y_ref| / sqrt(Y_ref^2 + 0.1^2): a dark pixel (reference 0.075, so the denominator
    is 0.125) and a bright one (reference 2.4)."""
    got = metrics.relative_error(_grey(0.1, 3.0), _grey(0.075, 2.4))
    assert got.ravel() == pytest.approx([0.025 / 0.125, 0.6 / np.sqrt(2.4**2 + 0.01)],
                                        rel=1e-12)


def test_missed_pixels_by_hand():
    """Errors 0.2, 0.2, 0.1 and 0.2 (reference 0.075); the second pixel took max_spp, the
    third is under the threshold 0.15: two of four pixels were missed."""
    image, ref = _grey(0.1, 0.1, 0.0875, 0.05), _grey(0.075, 0.075, 0.075, 0.075)
    spp = np.array([[8, 64, 8, 8]])
    assert metrics.missed(image, ref, spp, max_spp=64, threshold=0.15) == 0.5


# --- the reference: its chunks, their seeds, its cache ---------------------------------------

def test_reference_chunks_and_seeds(tmp_path, monkeypatch):
    """600 spp are rounded up to three chunks of 256, rendered with seeds 10000, 10001 and
    10002; the image is their mean. A cached reference is used while the seed and the chunk
    size are those it was made with, and rendered again when either moves."""
    from render.experiments import scenes

    mi.set_variant("llvm_ad_rgb")
    calls = []

    def fake_render(scene, *, spp, seed):
        calls.append((spp, seed))
        return np.full((4, 4, 3), float(seed), dtype=np.float32)

    monkeypatch.setattr(common.mi, "render", fake_render)
    name, xml = scenes.scene_file("dof")
    run = common.reference(xml, name, res=4, spp=600, cache=tmp_path, progress=False)
    assert calls == [(256, 10_000), (256, 10_001), (256, 10_002)]
    assert np.all(run.image == 10_001.0) and np.all(run.spp == 768)
    again = common.reference(xml, name, res=4, spp=600, cache=tmp_path, progress=False)
    assert len(calls) == 3 and np.all(again.image == 10_001.0)  # from the cache
    monkeypatch.setattr(common, "REFERENCE_SEED", 7)
    common.reference(xml, name, res=4, spp=600, cache=tmp_path, progress=False)
    assert calls[3:] == [(256, 7), (256, 8), (256, 9)]
    monkeypatch.setattr(common, "REFERENCE_CHUNK", 512)
    common.reference(xml, name, res=4, spp=600, cache=tmp_path, progress=False)
    assert calls[6:] == [(512, 7), (512, 8)]
