"""The viewer page's data, without a browser: which run each view shows, for any kind of
run; the packed arrays; the page of the committed comparison (rows, no images); the CLI;
what the page records of the code and the machine."""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
import base64
import json
import re
import shutil
import zlib
from pathlib import Path

import numpy as np
import pytest

from render import cli
from render.experiments import equal_error, provenance
from render.experiments.viewer import arrays, build_page, collect

ROOT = Path(__file__).resolve().parents[3]


def _row(method, spp, seed, samples, relmse, **extra):
    kind, sampler = method.split("-", 1)
    return {"scene": "dof", "res": 4, "kind": kind, "sampler": sampler, "method": method,
            "spp": spp, "threshold": None, "seed": seed, "samples": samples, "seconds": 0.1,
            "relmse": relmse, "flip": relmse / 10, "missed": None, "reference_spp": 64,
            "image": f"images/{method}-{spp}-{samples}-{seed}.exr", **extra}


@pytest.fixture
def rows(monkeypatch):
    """Uniform renders at 4, 16, 64 spp, adaptive ones at two thresholds and renders of a
    third kind (a mean-spp budget) that the analysis is told about, two seeds each."""
    monkeypatch.setattr(equal_error, "KINDS", (*equal_error.KINDS, "budget"))
    out = []
    for seed in (0, 1):
        out += [_row("uniform-a", s, seed, 16 * s, 0.4 / s + seed * 1e-3, spp_channel=None)
                for s in (4, 16, 64)]
        out += [_row("adaptive-a", 64, seed, 16 * n, e, threshold=t, spp_channel="spp")
                for t, n, e in ((0.1, 12, 0.03), (0.01, 40, 0.009))]
        out += [_row("budget-b", spp, seed, 16 * b, 0.3 / b, budget=b, spp_channel="spp")
                for b, spp in ((8, 16), (40, 64))]
    return out


def test_views_pick_each_methods_nearest_run_whatever_its_kind(rows, tmp_path):
    model = collect.scene_model("dof", rows, tmp_path, arrays.ArrayPack())
    assert [m["name"] for m in model["methods"]] == ["uniform-a", "adaptive-a", "budget-b"]
    views = {v["label"]: v for v in model["views"]}
    samples = [v["label"] for v in model["views"] if v["group"] == "equal samples"]
    assert samples == ["4 spp", "16 spp", "64 spp"]

    def picked(view, method):
        run = model["runs"][views[view]["picks"][method]]
        return run["seed"], run["mean_spp"], run["parameters"].get("budget")

    assert picked("16 spp", "uniform-a") == (0, 16, None)
    assert picked("16 spp", "adaptive-a") == (0, 12, None)  # 12 is nearer 16 than 40 is
    assert picked("16 spp", "budget-b") == (0, 8, 8)  # log scale: 8 is nearer than 40
    assert picked("64 spp", "budget-b") == (0, 40, 40)
    (target,) = [v for v in model["views"] if v["group"] == "equal error"
                 and v["metric"] == "relmse"]
    assert target["target"] == pytest.approx(0.4 / 64 + 0.5e-3)  # the seed mean at 64 spp
    pick = model["runs"][target["picks"]["adaptive-a"]]
    assert pick["relmse"] == 0.009 and pick["seed"] == 0
    assert all(r["note"] == "image file not kept" and r["image"] is None for r in model["runs"])
    assert model["reference"]["note"] == "reference file not kept"
    assert model["parameters"]["budget-b"] == {"spp": [16, 64], "reference_spp": [64],
                                               "budget": [8, 40]}
    assert model["spp_max"] == 64 and model["seeds"] == [0, 1]
    looks = [tuple(map(str, m["style"].values())) for m in model["methods"]]
    assert len(set(looks)) == 3
    assert set(model["curves"]) == {"uniform-a", "adaptive-a", "budget-b"}


def _decode(script: str) -> np.ndarray:
    kind, shape, text = re.fullmatch(r'<script type="application/octet-stream" id="a\d+" '
                                     r'data-kind="(\w+)" data-shape="([\d,]+)">(.*)</script>',
                                     script).groups()
    data = zlib.decompress(base64.b64decode(text))
    return np.frombuffer(data, arrays.TYPES[kind]).reshape(tuple(map(int, shape.split(","))))


def test_arrays_round_trip_as_half_floats_and_integers():
    pack = arrays.ArrayPack()
    image = np.array([[[0.5, 1e-3, 3.0], [1e6, -2.0, np.nan]]], dtype=np.float32)
    spp = np.array([[8, 65536], [1, 256]], dtype=np.uint32)
    assert (pack.add(image, "f16"), pack.add(spp, "u32")) == ("a0", "a1")
    first, second = pack.html().splitlines()
    assert np.array_equal(_decode(first), np.array(
        [[[0.5, 1e-3, 3.0], [arrays.HALF_MAX, -2.0, 0.0]]], dtype=np.float16))
    assert np.array_equal(_decode(second), spp) and pack.nbytes == len(first) + len(second)
    with pytest.raises(ValueError, match="kind"):
        pack.add(spp, "f64")
    with pytest.raises(ValueError, match="non-negative"):
        pack.add(-spp.astype(np.int64), "u32")
    table = arrays.colour_table("magma")
    assert len(table) == 256 and table[0] == [0, 0, 4] and table[-1] == [252, 253, 191]


def _page_data(page: str) -> dict:
    text = re.search(r'<script type="application/json" id="viewer-data">(.*?)</script>',
                     page, re.DOTALL).group(1)
    return json.loads(text.replace("<\\/", "</"))


def test_the_committed_comparison_builds_a_page_without_its_images():
    """results/compare keeps rows and JSON, not EXRs: the page shows curves and tables and
    says that the images were not kept."""
    folder = ROOT / "results" / "compare"
    rows = json.loads((folder / "rows.json").read_text())
    page = build_page(folder)
    assert re.search(r'\b(src|href)="(?!data:)', page) is None  # nothing to fetch
    data = _page_data(page)
    means = json.loads((folder / "compare.json").read_text())["means"]
    assert [s["name"] for s in data["scenes"]] == list(dict.fromkeys(r["scene"] for r in rows))
    for scene in data["scenes"]:
        assert sorted(m["name"] for m in scene["methods"]) == sorted(means[scene["name"]])
        for method, points in scene["curves"].items():
            assert sorted(p["samples"] for p in points) == pytest.approx(
                sorted(means[scene["name"]][method]["samples"]))
        assert all(r["note"] == "image file not kept" for r in scene["runs"])
        assert {v["group"] for v in scene["views"]} == {"equal samples", "equal error"}


def test_cli_view_writes_the_page_and_refuses_a_folder_without_results(tmp_path, capsys):
    assert cli.main(["view", str(tmp_path), "--no-open"]) == 2
    assert "holds neither rows.json" in capsys.readouterr().err
    rows = ROOT / "results" / "compare" / "rows.json"
    shutil.copy(rows, tmp_path)
    assert cli.main(["view", str(tmp_path), "--no-open"]) == 0
    assert f"wrote {tmp_path / 'report.html'}" in capsys.readouterr().out
    page_rows = _page_data((tmp_path / "report.html").read_text())["rows"]
    assert page_rows == len(json.loads(rows.read_text()))


def test_code_version_and_machine(monkeypatch, tmp_path):
    code = (r"git [0-9a-f]{40}(, uncommitted changes)?" if (ROOT / ".git").exists()
            else r"sample-elimination \S+")
    assert re.match(code + r", mitsuba \S+, drjit \S+$", provenance.code_version())
    assert re.search(r", \d+ cores, \d+ GiB, ", provenance.machine())
    monkeypatch.setattr(provenance, "ROOT", tmp_path)  # an installation, not a checkout
    assert provenance.code_version.__wrapped__().startswith("sample-elimination ")
