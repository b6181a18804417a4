"""`python -m render compare`: the estimate hook it relies on, and a --quick run's outputs."""

import render  # noqa: I001  first: it points Dr.Jit at a working libLLVM before drjit loads
import json

import mitsuba as mi
import numpy as np
import pytest

from render.adaptive import adaptive
from render.experiments import compare, scenes, sweep
from render.estimators import EPSILON
from render.images import luminance


pytestmark = pytest.mark.usefixtures("llvm_variant")


@pytest.mark.parametrize("plugin", [{"type": "elimination"}, {"type": "independent"}])
def test_recorded_estimates_are_the_difference_of_prefix_means(plugin):
    """estimates[N] is |Y_N - Y_N/2| / sqrt(Y_N^2 + eps^2) of the very images one gets with
    max_spp = N and N/2 (same seed, same samples), for every pixel at threshold 0."""
    xml = scenes.scene_file("dof")[1]
    scene = scenes.load(scenes.with_sampler(xml, plugin), res=24, spp=64)
    estimates = {}
    common = {"threshold": 0.0, "min_spp": 4, "seed": 5, "dilation": 0}
    image8 = adaptive(scene, max_spp=8, estimates=estimates,
                      sampler=mi.load_dict({**plugin, "sample_count": 64}), **common).image
    image4 = adaptive(scene, max_spp=4,
                      sampler=mi.load_dict({**plugin, "sample_count": 64}), **common).image
    pixels, err = estimates[4]
    assert sorted(estimates) == [4] and np.array_equal(pixels, np.arange(24 * 24))
    # The level-4 estimate needs the level-2 prefix, which is not an image of its own here;
    # check it at level 8 instead, from a run that goes to 16.
    estimates16 = {}
    adaptive(scene, max_spp=16, estimates=estimates16,
             sampler=mi.load_dict({**plugin, "sample_count": 64}), **common)
    y8, y4 = luminance(image8).ravel(), luminance(image4).ravel()
    expected = np.abs(y8 - y4) / np.sqrt(y8**2 + EPSILON**2)
    np.testing.assert_allclose(estimates16[8][1], expected, rtol=2e-3, atol=1e-5)


def _row(method, spp, threshold, seed, relmse, samples):
    kind, sampler = method.split("-", 1)
    return {"scene": "dof", "res": 4, "kind": kind, "sampler": sampler, "method": method,
            "spp": spp, "threshold": threshold, "seed": seed, "samples": samples,
            "seconds": 0.1, "relmse": relmse, "flip": relmse / 10,
            "missed": None if threshold is None else 0.01 * seed, "reference_spp": 64}


def test_means_average_seeds_per_point():
    rows = [_row("uniform-elimination", 8, None, seed, 0.2 + seed, 128) for seed in (0, 1)]
    rows += [_row("uniform-elimination", 4, None, seed, 0.4 + seed, 64) for seed in (0, 1)]
    rows += [_row("adaptive-elimination", 16, t, seed, t + seed, 100 + seed)
             for t in (0.5, 0.1) for seed in (0, 1)]
    m = compare.means(rows)["dof"]
    assert m["uniform-elimination"]["spp"] == [4, 8]
    assert m["uniform-elimination"]["relmse"] == pytest.approx([0.9, 0.7])
    assert m["adaptive-elimination"]["threshold"] == [0.1, 0.5]
    assert m["adaptive-elimination"]["relmse"] == pytest.approx([0.6, 1.0])
    assert m["adaptive-elimination"]["samples"] == [100.5, 100.5]
    assert m["adaptive-elimination"]["missed"] == [0.005, 0.005]
    assert m["adaptive-elimination"]["seeds"] == 2


def test_quick_comparison_outputs(quick_compare):
    tmp_path, rows = quick_compare
    grid = sweep.jobs(sweep.load_config(compare.QUICK_CONFIG))
    assert len(rows) == len(grid) and {r["method"] for r in rows} == {j.method for j in grid}
    assert json.loads((tmp_path / "rows.json").read_text()) == rows
    saved = json.loads((tmp_path / "compare.json").read_text())
    per_method = saved["means"]["dof"]
    assert {h["scene"] for h in saved["headline"]} == {"dof"}
    for name, p in per_method.items():
        if p["kind"] == "uniform":
            assert p["relmse"][-1] < p["relmse"][0], name  # errors fall with samples
            assert all(n >= s * 32 * 32 for s, n in zip(p["spp"], p["samples"]))
        elif p["kind"] == "adaptive":  # a higher threshold stops pixels sooner
            assert p["samples"] == sorted(p["samples"], reverse=True), name
            assert all(0 <= m <= 1 for m in p["missed"])
        else:  # a larger budget buys more samples, never more than budget x pixels
            assert p["kind"] == "budget" and p["samples"] == sorted(p["samples"]), name
            assert all(n <= b * 32 * 32 for b, n in zip(p["budget"], p["samples"])), name
    readme = (tmp_path / "README.md").read_text()
    assert "## Verdict" in readme and "![dof](dof.png)" in readme
    assert "## Equal-error comparison" in readme and (tmp_path / "equal_error_dof.png").is_file()
    assert (tmp_path / "dof.png").stat().st_size > 10000
    assert (tmp_path / "report.html").stat().st_size > 10000  # the viewer page
    (tmp_path / "README.md").unlink()
    again = compare.compare("dof", out=tmp_path, quick=True, report_only=True)
    assert again == rows and (tmp_path / "README.md").read_text() == readme
