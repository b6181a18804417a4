"""The experiment end to end on a 32 px image, its CLI and its bad-input handling."""

import json
import subprocess
import sys

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
import mitsuba as mi
import numpy as np
import pytest

from render import cli, images
from render.experiments import equal_error, experiment_runs, provenance
from render.experiments import experiment as exp

RES = 32


pytestmark = pytest.mark.usefixtures("llvm_variant")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One small experiment (reference at 256 spp) and the folder it wrote."""
    mi.set_variant("llvm_ad_rgb")
    out = tmp_path_factory.mktemp("exp")
    summary = exp.experiment("dof", res=RES, reference_spp=256, out=out)
    return summary, out


def test_summary_has_every_run_and_field(run):
    summary, out = run
    assert json.loads((out / "summary.json").read_text()) == summary
    assert {k: summary[k] for k in ("scene", "resolution", "max_spp")} == {
        "scene": "dof", "resolution": RES, "max_spp": 64}
    assert summary["threshold"] == exp.DEFAULT_THRESHOLD
    assert set(summary["runs"]) == set(exp.RUN_NAMES)
    for name, r in summary["runs"].items():
        assert set(r) == set(exp.RUN_FIELDS), name
        assert r["seconds"] > 0 and r["seconds_cold"] > 0
        assert r["relmse"] >= 0 and 0 <= r["flip"] <= 1
        if name in exp.ALLOCATED_RUNS:  # no threshold, so no missed pixels; a prediction
            assert r["missed"] is None and r["estimated_relmse"] > 0 and r["predicted_gain"] > 0
        else:
            assert 0 <= r["missed"] <= 1 and r["estimated_relmse"] is None


def test_summary_is_consistent(run):
    summary, _ = run
    runs = summary["runs"]
    assert runs["uniform"]["samples"] == RES * RES * 64
    assert runs["reference"]["samples"] == RES * RES * 256
    assert runs["reference"]["relmse"] == 0 and runs["reference"]["flip"] == 0
    assert runs["uniform"]["missed"] == 0  # nothing stops early
    for name in exp.ADAPTIVE_RUNS:
        assert RES * RES * 8 <= runs[name]["samples"] < runs["uniform"]["samples"], name
        assert runs[name]["relmse"] > 0
    # The budget run spends the threshold run's mean spp, never more.
    assert summary["budget"] == pytest.approx(runs["adaptive_ordered"]["samples"] / RES**2)
    assert 0.9 * runs["adaptive_ordered"]["samples"] <= runs["budget_ordered"]["samples"]
    assert runs["budget_ordered"]["samples"] <= runs["adaptive_ordered"]["samples"]


def test_outputs_are_written(run):
    summary, out = run
    for name in exp.RUN_NAMES:
        assert images.read_exr(out / f"{name}.exr").shape == (RES, RES, 3)
        assert (out / f"{name}.png").stat().st_size > 0
        if name != "reference":
            assert (out / f"{name}_spp.png").is_file() and (out / f"{name}_error.png").is_file()
    assert (out / "comparison.png").is_file()
    readme = (out / "README.md").read_text()
    assert exp.table(summary) in readme
    assert not list(out.glob(".*.tmp"))  # no temporary file left behind


def test_spp_maps_rows_and_viewer_page(run):
    """Adaptive runs keep their spp map as an EXR channel; the summary reads as rows of the
    sweeps' contract, which the equal-error analysis and the viewer page take."""
    summary, out = run
    for name in exp.RUN_NAMES:
        spp = images.read_exr_channel(out / f"{name}.exr", "spp")
        assert (spp is None) == (name not in (*exp.ADAPTIVE_RUNS, *exp.ALLOCATED_RUNS)), name
        if spp is not None:
            assert int(spp.sum()) == summary["runs"][name]["samples"]
    rows = experiment_runs.summary_rows(summary)
    assert [r["method"] for r in rows] == [
        "uniform-elimination", "adaptive-elimination", "adaptive-elimination-unordered",
        "adaptive-independent", "adaptive-ldsampler", "budget-elimination", "target-elimination"]
    assert all(r["reference_spp"] == 256 and r["seed"] == 0 for r in rows)
    curves = equal_error.curves(rows)["dof"]
    assert {m: len(c.points) for m, c in curves.items()} == {r["method"]: 1 for r in rows}
    assert summary["code"] == provenance.code_version() and summary["machine"]
    page = (out / "report.html").read_text()
    for row in rows:
        assert row["method"] in page


def test_reference_is_cached(run, capsys):
    _, out = run
    (cached,) = (out / "cache").glob("reference-*.exr")
    before = cached.stat().st_mtime_ns
    xml = exp.scenes.scene_file("dof")[1]
    exp.reference(xml, "dof", res=RES, spp=256, cache=out / "cache")
    assert "cached" in capsys.readouterr().out
    assert cached.stat().st_mtime_ns == before


def test_damaged_cache_is_rendered_again(tmp_path):
    xml = exp.scenes.scene_file("dof")[1]
    first = exp.reference(xml, "dof", res=8, spp=256, cache=tmp_path)
    (cached,) = tmp_path.glob("reference-*.exr")
    cached.write_bytes(b"not an exr")
    again = exp.reference(xml, "dof", res=8, spp=256, cache=tmp_path)
    assert again.image.shape == first.image.shape == (8, 8, 3)
    assert images.read_exr(cached).shape == (8, 8, 3)


@pytest.mark.parametrize("argv, message", [
    (["experiment", "--scene", "no_such_scene"], "unknown scene"),
    (["experiment", "--res", "0"], "res"),
    (["experiment", "--threshold", "-1"], "threshold"),
    (["experiment", "--spp", "48"], "max_spp"),
])
def test_cli_bad_input_exits_2(argv, message, capsys):
    assert cli.main(argv) == 2
    assert message in capsys.readouterr().err


def test_cli_invalid_scene_file_and_unwritable_output(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    for text, message in [
        ("<scene version='3.0.0'><sensor type='perspective'/><shape type='no_such'/></scene>",
         "does not load"),
        ("<scene version='3.0.0'><shape type='sphere'/></scene>", "no <sensor>"),
        ("<scene version='3.0.0'><sensor", "invalid scene XML"),
    ]:
        bad.write_text(text)
        assert cli.main(["experiment", "--scene", str(bad), "--res", "8",
                         "--out", str(tmp_path / "o")]) == 2
        assert message in capsys.readouterr().err
    assert cli.main(["experiment", "--scene", str(tmp_path / "missing.xml")]) == 2
    assert "cannot be read" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert cli.main(["experiment", "--res", "8", "--out", str(blocker / "sub")]) == 2
    assert "cannot be written" in capsys.readouterr().err


def test_python_m_render_exit_code():
    done = subprocess.run([sys.executable, "-m", "render", "experiment", "--res", "-3"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "res" in done.stderr


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_interrupted_write_leaves_no_file(tmp_path, error):
    target = tmp_path / "image.png"
    with pytest.raises(error):
        with images.atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise error()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("threshold, errors, scale", [
    (0.05, [0.0, 0.06, 0.14, 0.3], [0.0, 0.3, 0.7, 1.0]),  # the scale's top: 4 x 0.05 = 0.2
    (0.0, [0.0, 0.0012, 0.0028, 0.1], [0.0, 0.3, 0.7, 1.0]),  # 4 x the floor 1e-3 = 0.004
])
def test_error_maps_span_four_times_the_threshold(tmp_path, threshold, errors, scale):
    """The error map's colours by hand: pixels of true relative errors ``errors`` against a
    grey reference of 0.075 (whose denominator sqrt(0.075^2 + 0.1^2) is 0.125) sit at
    ``scale`` of the magma map, from 0 to 4 x the threshold (a threshold below 1e-3 counts as
    1e-3); the spp map is log2 from 1 to max_spp (4 of 64 spp: 2/6 of viridis)."""
    from matplotlib import colormaps
    from matplotlib import image as mpl_image

    from render.experiments.common import Run

    ref = np.full((1, 4, 3), 0.075, dtype=np.float32)
    image = np.repeat((0.075 + 0.125 * np.array(errors))[None, :, None], 3, axis=2)
    run = Run(image.astype(np.float32), np.array([[4, 4, 64, 64]]), 1.0, 1.0)
    exp.write_run_images(tmp_path, "adaptive_ordered", run, ref, max_spp=64,
                         threshold=threshold)

    def colours(name):
        return np.round(mpl_image.imread(tmp_path / name)[0, :, :3] * 255).astype(int)

    magma = np.round(colormaps["magma"](np.array(scale))[:, :3] * 255).astype(int)
    assert (colours("adaptive_ordered_error.png") == magma).all()
    viridis = np.round(colormaps["viridis"](np.array([2 / 6, 2 / 6, 1.0, 1.0]))[:, :3] * 255)
    assert (colours("adaptive_ordered_spp.png") == viridis.astype(int)).all()
    assert exp.error_map_top(threshold) == pytest.approx(4 * max(threshold, 1e-3))
