"""`python -m render bench --quick --json`: the benchmark runs and writes its table and
its raw timings."""

import json
import subprocess
import sys

from render.experiments import bench


def test_bench_quick(tmp_path):
    table, raw = tmp_path / "bench.md", tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "render", "bench", "--quick", "--out",
                           str(table), "--json", str(raw)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    text = table.read_text()
    assert "Yardstick" in text and "6D untiled" in text and "peak RSS" in text
    assert raw.is_file(), "--json wrote no file"
    timings = json.loads(raw.read_text())
    assert set(timings) == {"yardstick", *bench.QUICK_CASES}
    assert timings["yardstick"]["best"] > 0


def test_warm_up_runs_the_path_of_a_large_case(monkeypatch):
    """A set above the one-call limit runs the compact stage path; the warm-up before its
    timed runs must run that path too (a warm-up on a small set loads other kernels, whose
    code then counts in the case's peak RSS while its own load counts in its first time)."""
    from sampler import elimination

    sizes = []
    real = elimination._compact_stage

    def spy(coords, *args):
        sizes.append(coords.shape[1])
        return real(coords, *args)

    monkeypatch.setattr(elimination, "_compact_stage", spy)
    m = elimination._ONE_CALL_MAX + 1000
    bench.bench_case(2, m // 3, m, 0, True, False, 1)
    assert len(sizes) == 2 and sizes[1] == m  # the warm-up, then the one timed run
