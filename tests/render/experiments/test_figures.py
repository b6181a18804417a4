"""`python -m render figures --quick`: every output exists and the numbers hang together."""

import json

import numpy as np

import pytest

from render.experiments import figure_notes, figures

PNGS = ["fig03_dart_vs_elimination.png", "fig05_radial_spectra.png", "fig06_rho_2d.png",
        "fig07_rho_dimensions.png", "fig10_progressive.png", "fig12_importance.png",
        "fig13_magenta.png", "fig14_timing.png"]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    return out, figures.run(out, quick=True, seed=1)


def test_outputs_exist(quick):
    out, results = quick
    for name in PNGS:
        assert (out / name).stat().st_size > 5000, name
    assert json.loads((out / "figures.json").read_text())["fig6"]["n"] == 128
    notes = (out / "README.md").read_text()
    assert all(f"`{name}`" in notes for name in PNGS)
    assert not list(out.glob("*.tmp*"))


def test_numbers_are_consistent(quick):
    _, r = quick
    f3 = r["fig3"]
    assert f3["dart throwing"]["trials"] + f3["dart_failures"] == f3["trials"]
    # Dart throwing at elimination's r matches its rho but has a smaller mean radius (Sec. 4).
    assert f3["dart throwing"]["rho_hat"] < f3["elimination beta=0.65"]["rho_hat"]
    assert f3["dart throwing"]["rho"] >= 0.99 * f3["elimination beta=0.65"]["rho"]
    f6 = r["fig6"]
    # M/N = 1 is white noise: mean NN distance 0.5 / sqrt(N), so rho_hat = 0.25 / 0.537 = 0.47.
    assert 0.43 < f6["beta=0.65"]["rho_hat"][0] < 0.50 < 0.75 < f6["beta=0.65"]["rho_hat"][-1]
    assert f6["beta=0.65"]["rho"][-1] > f6["beta=0"]["rho"][-1]  # weight limiting helps at M/N=10
    assert all(p["rho"] > 0.5 for p in r["fig10"]["prefixes"].values())
    assert all(r["fig12"][k]["count_density_correlation"] > 0.8
               for k in ("uniform", "rejection", "jittered"))
    assert all(s is None or s > 0 for row in r["table1"]["samples_per_second"].values()
               for s in row.values())


def test_only_reruns_the_named_parts(quick):
    """`only` reruns one part and keeps the others' numbers from figures.json (catches a run
    that drops or recomputes the other parts, or writes a README without them)."""
    out, _ = quick
    before = json.loads((out / "figures.json").read_text())
    again = figures.run(out, quick=True, seed=2, only=["fig10"])
    after = json.loads((out / "figures.json").read_text())
    assert list(after) == list(before)
    assert all(after[k] == before[k] for k in before if k != "fig10")
    assert again["fig3"] == before["fig3"]
    assert after["fig10"] != before["fig10"]  # another seed: other prefixes
    assert "## Table 1" in (out / "README.md").read_text()


def test_only_rejects_bad_requests(tmp_path):
    with pytest.raises(ValueError, match="unknown figure names"):
        figures.run(tmp_path, quick=True, only=["fig99"])
    with pytest.raises(ValueError, match="does not exist"):
        figures.run(tmp_path, quick=True, only=["fig10"])
    with pytest.raises(ValueError, match="budget_s must be positive"):
        figures.run(tmp_path, quick=True, budget_s=0.0)


class _Clock:
    """A stand-in for ``time`` whose ``perf_counter`` returns the given readings in turn."""

    def __init__(self, readings):
        self.readings = iter(readings)

    def perf_counter(self):
        return next(self.readings)


@pytest.mark.parametrize("readings, best, calls", [
    ([0.0, 0.5, 1.0, 1.2, 2.0, 2.3], 0.2, 3),  # short: the best of three calls
    ([0.0, 1.5], 1.5, 1),                        # long: one call, no repeats
    ([0.0, 0.5, 1.0, 2.5, 3.0, 4.5], 0.5, 3),    # the first call decides, a slow repeat not
    ([0.0, 1.0], 1.0, 1),                        # 1 s is long: no repeats
    ([0.0, 0.99, 1.0, 2.0, 2.0, 3.0], 0.99, 3),  # just under 1 s: repeated
])
def test_table1_cells_take_the_best_of_short_calls(monkeypatch, readings, best, calls):
    inputs = []
    monkeypatch.setattr(figures, "eliminate", lambda x, n: inputs.append((x.copy(), n)))
    monkeypatch.setattr(figures, "time", _Clock(readings))
    rng = np.random.default_rng(0)
    assert figures._timed_cell(rng, 10, 3) == pytest.approx(best)
    assert len(inputs) == calls
    assert all(x.shape == (30, 3) and n == 10 for x, n in inputs)
    assert len({x.tobytes() for x, _ in inputs}) == calls  # new inputs every call


def test_table1_rates_keep_two_digits_below_ten_thousand():
    assert [figure_notes._thousands(r) for r in (450, 5_900, 28_000)] == ["0.45K", "5.9K", "28K"]


@pytest.mark.parametrize("budget, timed", [(13.01, {1_000: 1.0, 10_000: 2.0}),
                                           (12.99, {1_000: 1.0})])
def test_table1_skips_a_cell_predicted_over_the_budget(monkeypatch, budget, timed):
    """A cell's time is predicted as 13 times the previous N's (ten times the samples, 30%
    more for log N): after a 1 s cell a budget of 13.01 s times the next one (2 s, so the
    cell after it, predicted at 26 s, is skipped), 12.99 s skips it and every larger one."""
    cells = []
    monkeypatch.setattr(figures, "eliminate", lambda x, n: None)
    monkeypatch.setattr(figures, "_timed_cell",
                        lambda rng, n, dim: cells.append(n) or {1_000: 1.0, 10_000: 2.0}[n])
    sizes = (1_000, 10_000, 100_000)
    seconds = figures._table1_seconds(np.random.default_rng(0), sizes, (2,), budget)
    assert cells == list(timed)
    assert seconds == {2: {n: timed.get(n) for n in sizes}}


def test_the_cli_states_table1_s_default_budget(capsys):
    from render import cli

    with pytest.raises(SystemExit):
        cli.main(["figures", "--help"])
    assert f"(default {figures.TABLE1_BUDGET_S:g})" in " ".join(capsys.readouterr().out.split())
