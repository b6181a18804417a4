"""Equal-error analysis on synthetic rows whose answers follow by hand from power laws.

Every curve is ``error = a / samples`` (slope -1 in log-log), so the samples a curve needs to
reach error ``t`` are exactly ``a / t``; seconds are ``samples * cost_per_sample``.
"""

import math

import pytest

from render.experiments import equal_error as ee
from render.experiments import equal_error_report as eer

PIXELS = 16  # res 4
SPPS = (4, 8, 16, 32, 64, 128, 256)
THRESHOLD_LEVELS = (8, 16, 32, 64, 128, 256)  # mean spp of the adaptive points


def row(method, spp_mean, *, a, per_sample=1e-6, seed=0, scene="s", res=4, flip_a=None,
        threshold=None):
    kind, sampler = method.split("-", 1)
    samples = spp_mean * PIXELS
    return {"scene": scene, "res": res, "kind": kind, "sampler": sampler, "method": method,
            "spp": spp_mean if kind == "uniform" else 256,
            "threshold": (threshold or 1.0 / spp_mean) if kind == "adaptive" else None,
            "budget": spp_mean if kind == "budget" else None,
            "seed": seed, "samples": samples, "seconds": samples * per_sample,
            "relmse": a / samples, "flip": (flip_a or a) / samples,
            "missed": 0.0 if kind == "adaptive" else None, "reference_spp": 4096}


def uniform(method, a, **kw):
    return [row(method, s, a=a, **kw) for s in SPPS]


def adaptive(method, a, levels=THRESHOLD_LEVELS, **kw):
    return [row(method, s, a=a, per_sample=2e-6, **kw) for s in levels]


def budget(method, a, budgets=(4, 16, 64, 256), **kw):
    return [row(method, s, a=a, per_sample=1.5e-6, **kw) for s in budgets]


def grid():
    """Uniform elimination a=1, uniform sobol a=0.5 (best uniform), adaptive elimination
    a=0.25, adaptive pmj02 a=0.2 (beats it), adaptive independent a=1."""
    return (uniform("uniform-elimination", 1.0) + uniform("uniform-sobol", 0.5)
            + adaptive("adaptive-elimination", 0.25) + adaptive("adaptive-pmj02", 0.2)
            + adaptive("adaptive-independent", 1.0))


def budget_grid():
    """:func:`grid` and the budget rule: elimination a=0.1, pmj02 a=0.08 (the best)."""
    return grid() + budget("budget-elimination", 0.1) + budget("budget-pmj02", 0.08)


def relmse_headline(rows):
    return [h for h in ee.headline(rows) if h["metric"] == "relmse"]


def curve_of(points, method="uniform-x"):
    rows = [row(method, s, a=1.0) | {"relmse": e} for s, e in points]
    return ee.curves(rows)["s"][method]


def test_power_law_cost_is_exact():
    # Linear interpolation between (400, 1/400) and (1600, 1/1600) gives 1200 samples for
    # the target 1/800, log-log gives the exact 800: catches the wrong interpolation.
    c = curve_of([(s / PIXELS, 1.0 / s) for s in (100, 400, 1600)])
    assert ee.cost_at(c, 1 / 800) == pytest.approx(800, rel=1e-12)
    assert ee.cost_at(c, 1 / 400) == pytest.approx(400, rel=1e-12)  # a measured point
    assert ee.cost_at(c, 1 / 800, "seconds") == pytest.approx(800e-6, rel=1e-12)


def test_never_reached_is_none_not_extrapolated():
    # Extrapolating the power law would answer 3200; the curve stops at 1600 samples.
    c = curve_of([(s / PIXELS, 1.0 / s) for s in (100, 400, 1600)])
    assert ee.cost_at(c, 1 / 3200) is None
    assert ee.reach(c, 1 / 3200).status == "not reached"
    assert ee.reach(c, 1 / 3200).closest == pytest.approx(2.0)  # 1/1600 is 2x the target


def test_cheapest_point_below_target_is_an_upper_bound():
    # Catches extrapolation below the measured range (the power law would say 50).
    c = curve_of([(s / PIXELS, 1.0 / s) for s in (100, 400)])
    r = ee.reach(c, 1 / 50)
    assert (r.cost, r.status) == (100, "at most")


def test_first_crossing_of_a_noisy_curve():
    # The curve dips below 1/300 at 400 samples, rises above it at 800 and falls again:
    # the cost is the first crossing (between 100 and 400), not the last.
    c = curve_of([(100 / PIXELS, 1 / 100), (400 / PIXELS, 1 / 600), (800 / PIXELS, 1 / 200),
                  (1600 / PIXELS, 1 / 1600)])
    cost = ee.cost_at(c, 1 / 300)
    expected = math.exp(math.log(100) + (math.log(1 / 300) - math.log(1 / 100))
                        * (math.log(400) - math.log(100))
                        / (math.log(1 / 600) - math.log(1 / 100)))
    assert cost == pytest.approx(expected, rel=1e-12) and cost < 400


def test_seeds_are_averaged_arithmetically():
    # Three seeds with relMSE 1, 2, 6 (x1e-3): mean 3e-3; the first seed, the median (2e-3)
    # or the geometric mean (2.29e-3) would be bugs.
    rows = [row("uniform-x", 4, a=1.0, seed=i) | {"relmse": e * 1e-3}
            for i, e in enumerate((1, 2, 6))]
    (point,) = ee.curves(rows)["s"]["uniform-x"].points
    assert point.relmse == pytest.approx(3e-3) and point.seeds == 3


def test_points_sorted_by_cost_and_split_by_scene_and_method():
    rows = list(reversed(uniform("uniform-x", 1.0))) + uniform("uniform-x", 1.0, scene="t")
    by_scene = ee.curves(rows)
    assert set(by_scene) == {"s", "t"}
    samples = [p.samples for p in by_scene["s"]["uniform-x"].points]
    assert samples == sorted(samples) and len(samples) == len(SPPS)


def test_best_uniform_ties_go_to_the_first_name():
    # Catches a tie resolved by dict order (the order rows arrive in).
    rows = uniform("uniform-b", 1.0) + uniform("uniform-a", 1.0) + uniform("uniform-c", 2.0)
    assert ee.best_uniform(ee.curves(rows)["s"], 64) == ("uniform-a", 1.0 / (64 * PIXELS))
    assert ee.best_uniform(ee.curves(rows)["s"], 512) is None


def test_speedups_by_hand():
    # Target at 64 spp: uniform-sobol, 0.5 / (64 P). Samples needed = a / target:
    # adaptive-elimination 32 P, uniform-elimination 128 P, uniform-sobol 64 P, pmj02 25.6 P.
    (t64, t256) = ee.speedups(ee.curves(grid())["s"])
    assert t64["best_uniform"] == "uniform-sobol"
    assert t64["target"] == pytest.approx(0.5 / (64 * PIXELS))
    c = t64["costs"]
    assert c["adaptive-elimination"]["samples"].cost == pytest.approx(32 * PIXELS)
    assert c["uniform-elimination"]["samples"].cost == pytest.approx(128 * PIXELS)
    assert c["adaptive-pmj02"]["samples"].cost == pytest.approx(25.6 * PIXELS)
    assert t64["best_budget"] is None and ee.BUDGET not in t64["ratios"]
    r = t64["ratios"]["adaptive-elimination"]
    assert r["uniform-elimination"]["samples"].ratio == pytest.approx(0.25)
    assert r["uniform-elimination"]["seconds"].ratio == pytest.approx(0.5)  # 2x per sample
    assert r["uniform-sobol"]["seconds"].word == "ties"  # 64 P x 2e-6 = 64 P x ... x 1e-6 x 2
    assert r["adaptive-pmj02"]["samples"].word == "loses"
    assert r["adaptive-pmj02"]["samples"].ratio == pytest.approx(1.25)
    assert "adaptive-sobol" not in r  # not measured
    # Target at 256 spp: uniform elimination would need 512 P > 256 P measured.
    assert t256["costs"]["uniform-elimination"]["samples"].cost is None
    assert t256["ratios"]["adaptive-elimination"]["uniform-elimination"]["samples"].word == "wins"


def test_budget_speedups_by_hand():
    # Target 0.5 / (64 P): budget-elimination needs 0.1 / target = 12.8 P, budget-pmj02
    # 10.24 P (the best budget method), uniform-sobol 64 P, adaptive-elimination 32 P.
    (t64, t256) = ee.speedups(ee.curves(budget_grid())["s"])
    assert t64["best_budget"] == "budget-pmj02"
    r = t64["ratios"]
    assert set(r[ee.BUDGET]) == {"uniform-elimination", "uniform-sobol", "adaptive-elimination"}
    assert r[ee.BUDGET]["uniform-sobol"]["samples"].ratio == pytest.approx(0.2)
    assert r[ee.BUDGET]["adaptive-elimination"]["samples"].ratio == pytest.approx(0.4)
    assert r[ee.BUDGET]["adaptive-elimination"]["seconds"].ratio == pytest.approx(0.3)
    assert set(r["budget-pmj02"]) == {"uniform-sobol"}
    assert r["budget-pmj02"]["uniform-sobol"]["samples"].ratio == pytest.approx(0.16)
    # 256-spp target 0.5 / (256 P): budget-elimination needs 51.2 P, within its 4..256 range.
    assert t256["costs"][ee.BUDGET]["samples"].cost == pytest.approx(51.2 * PIXELS)


def test_budget_headline_and_the_best_budget_method():
    # Catches the best budget method picked by name or by the largest cost, and speedups
    # inverted (other / subject, above 1 when the subject needs fewer).
    h64, h256 = relmse_headline(budget_grid())
    assert h64["best_budget"] == "budget-pmj02"
    assert h64["best_budget_vs_best_uniform"]["samples"]["speedup"] == pytest.approx(6.25)
    assert h64["budget_vs_best_uniform"]["samples"]["speedup"] == pytest.approx(5.0)
    assert h64["budget_vs_threshold"]["samples"] == {"speedup": pytest.approx(2.5),
                                                     "word": "wins"}
    assert h256["budget_vs_best_uniform"]["samples"]["word"] == "wins"


def test_budget_rule_winning_relmse_and_losing_flip_is_said():
    # Budget elimination: relMSE a=0.1 (wins against adaptive elimination's 0.25), FLIP
    # a=0.5 (loses against its 0.25): the verdicts name the trade; with FLIP a=0.1 they don't.
    def text(flip_a):
        rows = grid() + budget("budget-elimination", 0.1, flip_a=flip_a)
        return "\n".join(eer._verdict_lines(ee.curves(rows)["s"]))
    assert "the least mean error against an even noise level" in text(0.5)
    assert "the least mean error against an even noise level" not in text(0.1)


def test_headline_includes_losses():
    # Catches a headline that reports only wins or picks the weakest adaptive rival.
    h64, h256 = relmse_headline(grid())
    assert (h64["scene"], h64["target_spp"], h256["target_spp"]) == ("s", 64, 256)
    assert h64["vs_uniform_elimination"]["samples"]["speedup"] == pytest.approx(4.0)
    assert h64["vs_best_uniform"]["samples"]["speedup"] == pytest.approx(2.0)
    assert h64["vs_best_uniform"]["seconds"]["word"] == "ties"
    assert h64["best_adaptive"] == "adaptive-pmj02"
    assert h64["vs_best_adaptive"]["samples"]["speedup"] == pytest.approx(0.8)
    assert h64["vs_best_adaptive"]["samples"]["word"] == "loses"
    assert h256["vs_uniform_elimination"]["samples"] == {"speedup": None, "word": "wins"}


def test_flipped_numbers_flip_the_headline():
    # Adaptive elimination now worse than uniform elimination: the words must follow.
    rows = uniform("uniform-elimination", 0.25) + adaptive("adaptive-elimination", 1.0)
    (h64, _) = relmse_headline(rows)
    assert h64["vs_uniform_elimination"]["samples"]["word"] == "loses"
    assert h64["vs_uniform_elimination"]["samples"]["speedup"] == pytest.approx(0.25)


def test_report_writes_figures_and_tables(tmp_path):
    rows = grid() + uniform("uniform-elimination", 1.0, scene="t")
    text = eer.report(rows, tmp_path)
    assert (tmp_path / "equal_error_s.png").stat().st_size > 10_000
    assert (tmp_path / "equal_error_t.png").is_file()
    assert "### Scene `s`" in text and "### Scene `t`" in text
    assert "| adaptive-elimination | 512.0 |" not in text  # costs are formatted in K
    assert "| not reached (best 2.000x) |" in text  # uniform-elimination at 256 spp
    assert "| `uniform-elimination` (the paper's claim) | 0.25 (wins)" in text
    assert "| `uniform-sobol` (best uniform) | 0.50 (wins)" in text
    assert "`budget-elimination` was measured: no ratios." in text  # scene t
    assert "against `adaptive-pmj02`: loses on samples (ratio 1.25)" in text
    assert "1/1.05 to 1.05" in text  # the tolerance is stated
    assert "`uniform-elimination`: wins on samples (the other does not reach" in text


@pytest.mark.parametrize("lo, hi, expected", [
    (50, 5e3, [50, 100, 200, 500, 1e3, 2e3, 5e3]),  # decades alone: only 2 labels
    (0.012, 0.047, [0.015, 0.02, 0.03]),  # under a decade: the dense set, not a linear axis
    (1e-4, 1e-1, [1e-4, 1e-3, 1e-2, 1e-1]),
    (0.0105, 0.011, [0.0105, 0.011]),
])
def test_log_ticks_are_few_and_round(lo, hi, expected):
    # Catches crowded or missing tick labels on the figures' log axes.
    assert eer.log_ticks(lo, hi) == pytest.approx(expected)


@pytest.mark.parametrize("change, error", [
    (lambda r: r.pop("relmse"), ValueError),
    (lambda r: r.update(method="uniform-other"), ValueError),
    (lambda r: r.update(kind="progressive", method="progressive-elimination"), ValueError),
    (lambda r: r.update(relmse=0.0), ValueError),
    (lambda r: r.update(seconds=math.nan), ValueError),
    (lambda r: r.update(samples="many"), TypeError),
])
def test_bad_rows(change, error):
    rows = uniform("uniform-elimination", 1.0)
    change(rows[0])
    with pytest.raises(error):
        ee.curves(rows)


def test_duplicate_seed_and_mixed_resolutions_are_refused():
    # Catches a sweep stored twice being averaged as if it had twice the seeds.
    with pytest.raises(ValueError, match="seed listed twice"):
        ee.curves(uniform("uniform-x", 1.0) + uniform("uniform-x", 1.0))
    with pytest.raises(ValueError, match="resolutions"):
        ee.curves(uniform("uniform-x", 1.0) + uniform("uniform-y", 1.0, res=8))


def test_bad_axis_metric_target():
    c = curve_of([(4, 0.1), (8, 0.05)])
    for kwargs in ({"axis": "pixels"}, {"metric": "mse"}):
        with pytest.raises(ValueError):
            ee.reach(c, 0.07, **kwargs)
    for target in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            ee.cost_at(c, target)


# ---- end to end: a small grid rendered for real ------------------------------------------

def render_rows(scene_name="dof", *, res=32, samplers=("elimination", "independent"),
                spps=(4, 16, 64), thresholds=(0.002, 0.01, 0.03, 0.1), budgets=(6, 24),
                seeds=(0, 1), reference_spp=2048, cache=None):
    """Rows of the sweep's format for a small grid: plain ``mi.render`` at each spp and
    :func:`render.adaptive.adaptive` (max_spp the largest spp) at each threshold and each
    budget, per sampler and seed, all with the adaptive renderer's box filter.

    ``seconds`` is the faster of two renders after a compiling one (as the sweep does, with
    fewer repeats).
    """
    import time

    import mitsuba as mi
    import numpy as np

    from render.adaptive import adaptive
    from render.experiments import metrics, scenes
    from render.experiments.experiment import reference
    from sampler.mitsuba import register

    register()
    name, xml = scenes.scene_file(scene_name)
    xml = scenes.with_rfilter(xml, "box")
    ref = reference(xml, name, res=res, spp=reference_spp, cache=cache).image

    def timed(render_fn):
        render_fn()  # compiles the kernels
        best, out = float("inf"), None
        for _ in range(2):
            t0 = time.perf_counter()
            out = render_fn()
            best = min(best, time.perf_counter() - t0)
        return out, best

    rows = []
    for sampler in samplers:
        scene = scenes.load(scenes.with_sampler(xml, {"type": sampler}), res=res, spp=max(spps))
        base = {"scene": name, "res": res, "sampler": sampler, "reference_spp": reference_spp}
        for seed in seeds:
            for spp in spps:
                image, seconds = timed(
                    lambda: np.asarray(mi.render(scene, spp=spp, seed=seed), dtype=np.float32))
                rows.append(base | {"kind": "uniform", "method": f"uniform-{sampler}",
                                    "spp": spp, "threshold": None, "seed": seed,
                                    "samples": spp * res * res, "seconds": seconds,
                                    "relmse": metrics.relmse(image, ref),
                                    "flip": metrics.flip(image, ref), "missed": None})
            plugin = mi.load_dict({"type": sampler, "sample_count": max(spps)})
            for threshold in thresholds:
                result, seconds = timed(lambda: adaptive(
                    scene, threshold=threshold, max_spp=max(spps), seed=seed, sampler=plugin))
                rows.append(base | {
                    "kind": "adaptive", "method": f"adaptive-{sampler}", "spp": max(spps),
                    "threshold": threshold, "seed": seed, "samples": result.samples,
                    "seconds": seconds, "relmse": metrics.relmse(result.image, ref),
                    "flip": metrics.flip(result.image, ref),
                    "missed": metrics.missed(result.image, ref, result.spp, max_spp=max(spps),
                                             threshold=threshold)})
            for b in budgets:
                result, seconds = timed(lambda: adaptive(
                    scene, budget=b, max_spp=max(spps), seed=seed, sampler=plugin))
                rows.append(base | {
                    "kind": "budget", "method": f"budget-{sampler}", "spp": max(spps),
                    "threshold": None, "budget": b, "seed": seed, "samples": result.samples,
                    "seconds": seconds, "relmse": metrics.relmse(result.image, ref),
                    "flip": metrics.flip(result.image, ref), "missed": None})
    return rows


def test_end_to_end_on_rendered_rows(tmp_path):
    import json

    import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    rows = render_rows(cache=tmp_path / "cache")
    json.dumps(rows)  # rows are JSON-serializable, as the sweep stores them
    text = eer.report(rows, tmp_path)
    assert (tmp_path / "equal_error_dof.png").stat().st_size > 20_000
    assert "### Scene `dof`" in text and "`uniform-elimination` (the paper's claim" in text
    by_method = ee.curves(rows)["dof"]
    uniform_errors = [p.relmse for p in by_method["uniform-elimination"].points]
    assert uniform_errors[-1] < uniform_errors[0] / 8  # 64x the samples
    adaptive_samples = [p.samples for p in by_method["adaptive-elimination"].points]
    assert len(set(adaptive_samples)) == 4  # the thresholds span a range of costs
    (h64,) = relmse_headline(rows)  # no 256 spp target: the grid stops at 64 spp
    for key in ("vs_uniform_elimination", "vs_best_uniform", "vs_best_adaptive"):
        for axis in ee.AXES:
            speedup = h64[key][axis]["speedup"]
            assert speedup is None or 0 < speedup < 100
    assert h64["best_adaptive"] == "adaptive-independent"
    budget_samples = [p.samples for p in by_method["budget-elimination"].points]
    assert all(s <= b * 32 * 32 for s, b in zip(budget_samples, (6, 24)))
    assert budget_samples[0] > 0.9 * 6 * 32 * 32  # the budget is spent, not left over
    assert h64["best_budget"] in ("budget-elimination", "budget-independent")
    assert h64["budget_vs_threshold"] is not None


def test_best_adaptive_rival_that_reaches_no_target_is_the_closest():
    # Target 0.5 / (256 P) (uniform sobol at 256 spp); the rivals stop at 128 spp: pmj02 ends
    # 1.6x above the target, independent 8x. Catches a pick by name (independent sorts first)
    # that would call the farthest rival the best one.
    levels = THRESHOLD_LEVELS[:-1]
    rows = (uniform("uniform-elimination", 1.0) + uniform("uniform-sobol", 0.5)
            + adaptive("adaptive-elimination", 0.25, levels) + adaptive("adaptive-pmj02", 0.4, levels)
            + adaptive("adaptive-independent", 2.0, levels))
    h256 = ee.headline(rows)[1]
    assert h256["best_adaptive"] == "adaptive-pmj02"
    assert h256["vs_best_adaptive"]["samples"]["speedup"] is None


def test_best_uniform_counts_only_samplers_that_took_the_spp():
    """Catches a target set by a sampler that rounded 64 spp up (Mitsuba's orthogonal takes
    121): its lower error was bought with more samples, so it is no error "at 64 spp"."""
    rounded = [{**r, "samples": r["samples"] * 121 / 64, "relmse": r["relmse"] / 2}
               for r in uniform("uniform-orthogonal", 1.0)]
    rows = uniform("uniform-a", 1.0) + rounded
    assert ee.best_uniform(ee.curves(rows)["s"], 64) == ("uniform-a", 1.0 / (64 * PIXELS))


def test_best_uniform_counts_float_noise_as_the_same_samples():
    """Sample counts within 1e-9 relative of the fewest (seed means of float sums) took the
    spp; one that took 1e-4 more did not, however low its error."""
    noisy = [{**r, "samples": r["samples"] * (1 + 1e-10), "relmse": r["relmse"] / 2}
             for r in uniform("uniform-b", 1.0)]
    more = [{**r, "samples": r["samples"] * (1 + 1e-4), "relmse": r["relmse"] / 4}
            for r in uniform("uniform-c", 1.0)]
    rows = uniform("uniform-a", 1.0) + noisy + more
    method, error = ee.best_uniform(ee.curves(rows)["s"], 64)
    assert method == "uniform-b" and error == pytest.approx(0.5 / (64 * PIXELS))


@pytest.mark.parametrize("samples_ratio, seconds_ratio, words", [
    (1.049, 1.099, ("ties", "ties")),
    (1.051, 1.101, ("loses", "loses")),
    (1.051, 1.099, ("loses", "ties")),
])
def test_ties_are_five_percent_in_samples_and_ten_in_seconds(samples_ratio, seconds_ratio,
                                                             words):
    """Adaptive elimination needs ``samples_ratio`` times uniform elimination's samples at the
    64-spp target (error a / samples with a = samples_ratio against a = 1) and, at its cost per
    sample, ``seconds_ratio`` times its seconds: a tie within 1/1.05 to 1.05 in samples and
    1/1.10 to 1.10 in seconds."""
    rows = uniform("uniform-elimination", 1.0) + [
        row("adaptive-elimination", s, a=samples_ratio,
            per_sample=1e-6 * seconds_ratio / samples_ratio) for s in THRESHOLD_LEVELS]
    (t64, _) = ee.speedups(ee.curves(rows)["s"])
    verdict = t64["ratios"]["adaptive-elimination"]["uniform-elimination"]
    assert verdict["samples"].ratio == pytest.approx(samples_ratio)
    assert verdict["seconds"].ratio == pytest.approx(seconds_ratio)
    assert (verdict["samples"].word, verdict["seconds"].word) == words
