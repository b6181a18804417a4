"""``python -m render image SCENE.xml``: a user's scene file rendered with our plugins."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from render import cli

ROOM = Path(__file__).resolve().parents[2] / "scenes" / "room.xml"


def channels(path: Path) -> dict[str, np.ndarray]:
    with OpenEXR.File(str(path)) as exr:
        return {name: np.array(c.pixels) for name, c in exr.channels().items()}


def test_adaptive_render_of_a_shipped_scene_file(tmp_path):
    """The whole command in a fresh process, on a scene file the tests did not write: -D
    sets its parameters, the EXR holds the colour and spp channels, the PNG its preview."""
    out = tmp_path / "renders" / "room.exr"
    env = {**os.environ, "PYTHONPATH": str(ROOM.parents[1])}
    done = subprocess.run(
        [sys.executable, "-m", "render", "image", str(ROOM), "-o", str(out), "--adaptive",
         "--spp", "16", "--seed", "2", "-D", "res=24", "-D", "spp=4"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    exr = channels(out)
    assert exr["RGB"].shape == (24, 24, 3) and np.isfinite(exr["RGB"]).all()
    spp = exr["spp"]
    assert set(np.unique(np.round(spp))) <= {8, 16} and spp.max() == pytest.approx(16)
    samples = int(np.round(spp).sum())
    assert f"{samples:,} samples" in done.stdout and "mean" in done.stdout
    png = out.with_suffix(".png")
    assert png.is_file() and png.stat().st_size > 0
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temp files


@pytest.mark.parametrize("rule, value", [("--budget", "6"), ("--target", "0.02")])
def test_budget_and_target_rules_from_the_command_line(rule, value, tmp_path, capsys):
    """--budget spends at most 6 spp on average (and nearly all of it), --target stops at an
    estimated relMSE of at most 0.02; both print their estimate and predicted gain."""
    out = tmp_path / "b.exr"
    assert cli.main(["image", str(ROOM), "-o", str(out), "--adaptive", rule, value,
                     "--spp", "64", "-D", "res=16"]) == 0
    spp = np.round(channels(out)["spp"])
    printed = capsys.readouterr().out
    assert "estimated relMSE" in printed and "predicted gain" in printed
    if rule == "--budget":
        assert 0.9 * 6 * 256 <= spp.sum() <= 6 * 256
    else:
        estimated = float(printed.split("estimated relMSE ")[1].split(",")[0])
        assert estimated <= 0.02 and spp.min() >= 8
    with pytest.raises(SystemExit):  # the rules exclude each other
        cli.main(["image", str(ROOM), "--adaptive", "--budget", "6", "--threshold", "0.01"])


def test_uniform_render_and_defines(tmp_path, capsys):
    out = tmp_path / "u.exr"
    assert cli.main(["image", str(ROOM), "-o", str(out), "-D", "res=12", "-D", "spp=4"]) == 0
    assert channels(out)["RGB"].shape == (12, 12, 3)
    assert "576 samples" in capsys.readouterr().out  # 12 x 12 pixels x 4 spp


@pytest.mark.parametrize("argv, message", [
    (["image", "missing.xml"], "does not exist"),
    (["image", "BAD"], "does not load"),
    (["image", str(ROOM), "--variant", "llvm_ad_rgbx"], "unknown variant"),
    (["image", str(ROOM), "-D", "res=abc"], "does not load"),
    (["image", str(ROOM), "-D", "=3"], "name=value"),
    (["image", str(ROOM), "--adaptive", "--spp", "48", "-D", "res=8"], "power of two"),
    (["image", str(ROOM), "--time-limit", "2"], "needs --adaptive"),
    (["image", str(ROOM), "--budget", "8"], "--budget needs --adaptive"),
    (["image", str(ROOM), "--adaptive", "--budget", "0", "-D", "res=8"], "budget must be >= 1"),
    (["image", str(ROOM), "--adaptive", "--budget", "nan", "-D", "res=8"], "budget must be >= 1"),
    (["image", str(ROOM), "--adaptive", "--budget", "32", "--spp", "16", "-D", "res=8"],
     "must not exceed max_spp"),
    (["image", str(ROOM), "--adaptive", "--target", "0", "-D", "res=8"], "target must be"),
    (["image", str(ROOM), "-o", "out.png"], ".exr"),
])
def test_bad_input_is_one_message_and_status_2(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.xml").write_text("<scene version='3.0.0'><shape type='nothing'/>")
    argv = [str(tmp_path / "bad.xml") if a == "BAD" else a for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and message in err[0]
    assert not list(tmp_path.glob("*.exr"))


def test_bad_number_exits_with_status_2(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["image", str(ROOM), "--spp", "many"])
    assert exit_info.value.code == 2
    assert "invalid int value: 'many'" in capsys.readouterr().err
