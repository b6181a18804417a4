"""Sampler comparison: a sweep (:mod:`.sweep`) of uniform and adaptive renders, and its report.

``python -m render compare [--scene NAME] [--out DIR] [--quick]`` runs the sweep of the shipped
config :data:`CONFIG` (``--quick``: :data:`QUICK_CONFIG`) against the cached ``independent``
reference, then :func:`report` writes, from the rows alone (so ``--report-only`` redraws it
from the store without rendering):

1. *Convergence*: relMSE and FLIP of plain ``mi.render`` at each spp of the config, per
   sampler, averaged over seeds. Samplers that need square sample counts round them up; the
   tables and plots use the samples they took.
2. *Adaptive cost*: :func:`render.adaptive.adaptive`'s threshold rule per sampler over the
   config's thresholds: relMSE against camera samples traced (the whole curve, not one
   point), and the *missed* pixels (stopped early although their true error is above the
   threshold);
3. *Budget rule*: the budget rule per sampler over the config's budgets: samples, relMSE,
   the estimated relMSE and FLIP at each budget;
4. the equal-error analysis of all of them (:mod:`.equal_error`, written by
   :mod:`.equal_error_report`), with computed verdicts.

Writes ``rows.json`` (one row per job), ``compare.json`` (the seed means), one PNG plot per
scene and ``README.md`` into the output folder, and :func:`compare` also the viewer page
``report.html`` (:mod:`.viewer`); the reference is cached under ``<out>/cache``.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from .. import images
from ..plan import DEFAULT_THRESHOLD
from . import equal_error, equal_error_report, styles, sweep, verdicts
from .common import markdown_table, save_figure
from .viewer import write_page

__all__ = ["CONFIG", "POINT_KEY", "QUICK_CONFIG", "READING", "compare", "means", "report"]

#: The shipped sweeps of ``python -m render compare`` and of ``--quick``.
CONFIG = Path(__file__).with_name("compare.toml")
QUICK_CONFIG = Path(__file__).with_name("compare-quick.toml")


#: The key of a point of a curve per kind: the spp, the threshold or the budget.
POINT_KEY = {"uniform": "spp", "adaptive": "threshold", "budget": "budget"}


def means(rows: list[dict]) -> dict:
    """Seed means per scene and method: ``{scene: {method: {"spp"|"threshold"|"budget":
    [...], "samples", "relmse", "flip", "seconds": [...], "missed" (threshold rule),
    "estimated_relmse" (budget rule)}}}``, points in ascending order of their key."""
    groups: dict = defaultdict(list)
    for r in rows:
        groups[(r["scene"], r["method"], r[POINT_KEY[r["kind"]]])].append(r)
    out: dict = defaultdict(dict)
    for (scene, method, value), group in sorted(groups.items()):
        point = out[scene].setdefault(method, defaultdict(list))
        kind = point["kind"] = group[0]["kind"]
        point[POINT_KEY[kind]].append(value)
        for key in ("samples", "seconds", "relmse", "flip"):
            point[key].append(float(np.mean([r[key] for r in group])))
        if kind == "adaptive":
            point["missed"].append(float(np.mean([r["missed"] for r in group])))
        if kind == "budget":
            point["estimated_relmse"].append(float(np.mean([r["estimated_relmse"]
                                                            for r in group])))
        point["seeds"] = len(group)
    return {scene: {m: dict(p) for m, p in methods.items()} for scene, methods in out.items()}


def _plot(path: Path, methods: dict, scene: str, res: int) -> None:
    import matplotlib.pyplot as plt

    pixels = res * res
    looks = styles.style_map(methods)
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.4), layout="constrained")
    for method, p in methods.items():
        look = looks[method]
        line = {"color": look.colour, "ls": styles.mpl_linestyle(look), "marker": look.marker,
                "lw": look.width, "ms": 3.5, "label": method}
        spp = np.asarray(p["samples"]) / pixels
        if p["kind"] == "uniform":
            axes[0].loglog(spp, p["relmse"], **line)
            axes[1].loglog(spp, p["flip"], **{**line, "label": None})
        axes[2].loglog(p["samples"], p["relmse"], **{**line, "label": None})
    axes[0].set(xlabel="samples per pixel", ylabel="relMSE", title="mi.render: relMSE")
    axes[1].set(xlabel="samples per pixel", ylabel="mean FLIP", title="mi.render: FLIP")
    axes[2].set(xlabel="camera samples traced", ylabel="relMSE",
                title="every method: relMSE against samples")
    for ax in axes:
        ax.grid(True, which="major", color="0.9")
    # Every method once, outside the axes: with 18 methods a legend inside would hide curves.
    handles = [plt.Line2D([], [], color=looks[m].colour, ls=styles.mpl_linestyle(looks[m]),
                          marker=looks[m].marker, lw=looks[m].width, ms=3.5) for m in methods]
    fig.legend(handles, list(methods), loc="outside right upper", fontsize=7)
    fig.suptitle(f"scene {scene}", fontsize=10)
    save_figure(fig, path)


def _verdict(per_scene: dict, pixels: dict) -> list[str]:
    """Where elimination wins, ties or loses, per scene, from the numbers."""
    lines = []
    for scene, methods in per_scene.items():
        uniform = {m: p for m, p in methods.items() if p["kind"] == "uniform"}
        if "uniform-elimination" in uniform:
            ours = uniform["uniform-elimination"]
            top = ours["spp"][-1]
            # Only samplers that really took `top` samples per pixel compete there.
            others = [(p["relmse"][p["spp"].index(top)], m) for m, p in uniform.items()
                      if "elimination" not in m and top in p["spp"]
                      and p["samples"][p["spp"].index(top)] == top * pixels[scene]]
            if others:
                best, best_name = min(others)
                v = verdicts.compare(ours["relmse"][-1], best,
                                     tolerance=verdicts.ERROR_TOLERANCE,
                                     subject="elimination", against=best_name,
                                     quantity="relMSE", fmt=".5f")
                lines.append(f"- `{scene}`, `mi.render` at {top} spp: {v.sentence}")
        adaptive = {m: p for m, p in methods.items() if p["kind"] == "adaptive"}
        if adaptive:
            first = next(iter(adaptive.values()))["threshold"]
            at = min(first, key=lambda t: abs(t - DEFAULT_THRESHOLD))
            parts = [f"{m} {100 * p['missed'][p['threshold'].index(at)]:.2f}% (relMSE "
                     f"{p['relmse'][p['threshold'].index(at)]:.5f}, "
                     f"{p['samples'][p['threshold'].index(at)] / 1e3:.0f}K samples)"
                     for m, p in adaptive.items() if at in p["threshold"]]
            lines.append(f"- `{scene}`, adaptive at threshold {at:g}: missed pixels (stopped "
                         "early, true error above the threshold) " + ", ".join(parts) + ".")
    return lines


def _speedup_words(entry: dict | None, axis: str = "samples") -> str:
    """``1.23x (wins)`` from a headline comparison; ``not reached (loses)`` without a cost."""
    if entry is None:
        return "not measured"
    cell = entry[axis]
    speed = "not reached" if cell["speedup"] is None else f"{cell['speedup']:.2f}x"
    return f"{speed} ({cell['word']})"


def _budget_verdict(headline: list[dict]) -> list[str]:
    """Per scene and target: the best budget method against the best uniform one, and budget
    elimination against the threshold rule, in samples (speedup above 1: fewer samples)."""
    lines = []
    for h in headline:
        if h["best_budget"] is None:
            continue
        name = equal_error.METRICS[h["metric"]]
        lines.append(
            f"- `{h['scene']}`, {name} of `{h['best_uniform']}` at {h['target_spp']} spp: "
            f"`{h['best_budget']}` {_speedup_words(h['best_budget_vs_best_uniform'])} "
            f"against it (seconds: {_speedup_words(h['best_budget_vs_best_uniform'], 'seconds')});"
            f" `{equal_error.BUDGET}` {_speedup_words(h['budget_vs_best_uniform'])} against it "
            f"and {_speedup_words(h['budget_vs_threshold'])} against `{equal_error.OURS}`.")
    return lines


#: How to read the tables (what the measurements do and do not show).
READING = """How to read this:

- *Plain rendering* (all pixels, same spp): the elimination sets are three independent 2D
  Poisson disk sets per sample; stratified, multi-jittered, orthogonal-array and (0,2)-sequence
  samplers stratify more strongly per pixel, so at equal sample counts they can have the lower
  error. The table says by how much on each scene.
- *Adaptive rendering*: the elimination sampler continues each pixel's progressive sequence
  (`seed_lanes`). Mitsuba's samplers are seeded afresh for every pass and told its samples per
  pixel, so each level of theirs is a stratified set of its own, but a pixel's levels together
  are not one stratified set and the difference estimate compares unrelated sets.
  `adaptive-elimination-unordered` is the control with the very same points as the ordered run.
- *Missed pixels* are the direct measure of the estimate failing: pixels that stopped before
  `max_spp` although their true relative error is above the threshold.
- *Budget rule*: a mean spp per image, spent round by round on the pixels whose next
  doubling lowers the estimated relMSE most per sample (`render/allocation.py`); `max_spp`
  caps a pixel. Its estimated relMSE is the renderer's own prediction, beside the true one.
  Where it wins on relMSE and loses on FLIP against the threshold rule, it has traded an even
  noise level for the least mean error."""


def _scene_section(scene: str, methods: dict, pixels: int) -> list[str]:
    lines = [f"## Scene `{scene}`", "", f"![{scene}]({scene}.png)", ""]
    uniform = {m: p for m, p in methods.items() if p["kind"] == "uniform"}
    if uniform:
        spps = sorted({s for p in uniform.values() for s in p["spp"]})
        rows = []
        for method, p in uniform.items():
            cells = {s: f"{e:.5f}" + ("" if n == s * pixels else f" ({n / pixels:g})")
                     for s, e, n in zip(p["spp"], p["relmse"], p["samples"])}
            rows.append([method] + [cells.get(s, "") for s in spps])
        lines += ["relMSE of `mi.render` per spp (in brackets: the spp a sampler took where it "
                  "differs):", "", markdown_table(["method"] + [str(s) for s in spps], rows)]
    adaptive = {m: p for m, p in methods.items() if p["kind"] == "adaptive"}
    if adaptive:
        thresholds = sorted({t for p in adaptive.values() for t in p["threshold"]})
        rows = []
        for method, p in adaptive.items():
            cells = {t: f"{s / 1e3:.0f}K / {e:.5f} / {100 * m:.1f}%" for t, s, e, m
                     in zip(p["threshold"], p["samples"], p["relmse"], p["missed"])}
            rows.append([method] + [cells.get(t, "") for t in thresholds])
        lines += ["Adaptive rendering: camera samples / relMSE / missed pixels per threshold:",
                  "", markdown_table(["method"] + [f"{t:g}" for t in thresholds], rows)]
    budget = {m: p for m, p in methods.items() if p["kind"] == "budget"}
    if budget:
        budgets = sorted({b for p in budget.values() for b in p["budget"]})
        rows = []
        for method, p in budget.items():
            cells = {b: f"{s / 1e3:.0f}K / {e:.5f} / {est:.5f} / {f:.4f}" for b, s, e, est, f
                     in zip(p["budget"], p["samples"], p["relmse"], p["estimated_relmse"],
                            p["flip"])}
            rows.append([method] + [cells.get(b, "") for b in budgets])
        lines += ["Budget rule: camera samples / relMSE / estimated relMSE / FLIP per budget "
                  "(mean spp):", "", markdown_table(["method"] + [f"{b:g}" for b in budgets],
                                                    rows)]
    return lines


def report(rows: list[dict], out: Path) -> None:
    """Write the comparison's files into ``out`` from the sweep's ``rows`` alone."""
    out = Path(out)
    if not rows:
        raise ValueError("no rows to report: the sweep has no finished job")
    sweep.write_rows(rows, out)
    per_scene = means(rows)
    res = {r["scene"]: r["res"] for r in rows}
    pixels = {scene: r * r for scene, r in res.items()}
    headline = equal_error.headline(rows)
    images.write_text(out / "compare.json",
                      json.dumps({"means": per_scene, "headline": headline}, indent=1) + "\n")
    for scene, methods in per_scene.items():
        _plot(out / f"{scene}.png", methods, scene, res[scene])
    seeds = sorted({r["seed"] for r in rows})
    ref_spp = sorted({r["reference_spp"] for r in rows})
    lines = ["# Sampler comparison", "",
             "Made by `python -m render compare`: "
             + ", ".join(f"{r}x{r}" for r in sorted(set(res.values())))
             + f" pixels, seeds {', '.join(map(str, seeds))}, reference `independent` at "
             f"{', '.join(map(str, ref_spp))} spp; {len(rows)} jobs (`rows.json`). Errors are "
             "means over seeds.", "", "## Verdict", ""]
    budget_lines = _budget_verdict(headline)
    if budget_lines:
        lines += ["The budget rule at equal error, as a speedup in samples (above 1: it needs "
                  "fewer; a tie within "
                  f"{verdicts.tie_band(equal_error.TOLERANCE['samples'])}):", "",
                  *budget_lines, ""]
    lines += _verdict(per_scene, pixels) + ["", READING, ""]
    lines += [equal_error_report.report(rows, out), ""]
    for scene, methods in per_scene.items():
        lines += _scene_section(scene, methods, pixels[scene])
    images.write_text(out / "README.md", "\n".join(lines) + "\n")


def compare(scene: str | None = None, *, out: str | Path = "results/compare",
            quick: bool = False, cluster: str | None = None, retries: int = 0,
            workers: int = 1, report_only: bool = False) -> list[dict]:
    """Run (or, with ``report_only``, read from the store) the comparison sweep on ``scene``
    (default: every scene of the config) and write its report; returns the rows."""
    config = sweep.load_config(QUICK_CONFIG if quick else CONFIG)
    if scene is not None:
        config = config.with_scenes([scene])
    rows = (sweep.stored_rows(config, out) if report_only else
            sweep.run(config, out, cluster=cluster, retries=retries, workers=workers))
    report(rows, Path(out))
    write_page(out)
    return rows
