"""The paper's Sec. 5.1 / Fig. 8 experiment: adaptive progressive rendering against uniform.

Runs, all on the same scene and resolution:

- ``reference``: Mitsuba's ``independent`` sampler, ``reference_spp`` (>= 4096) samples per
  pixel in chunks, cached on disk (keyed by the scene's content, resolution and spp);
- ``uniform``: plain ``mi.render`` with ``<sampler type="elimination">``, ``max_spp`` everywhere;
- ``adaptive_ordered``: :func:`render.adaptive.adaptive` with the same progressively ordered sets;
- ``adaptive_unordered``: the same sets served in a random order (``ordered=false``), same
  threshold: the paper's control, where the error estimate should fail;
- ``adaptive_independent``, ``adaptive_ldsampler``: the adaptive loop with Mitsuba's samplers;
- ``budget_ordered``: the budget rule (:mod:`render.allocation`) with the ordered sets, its
  budget the mean spp that ``adaptive_ordered`` took: the same samples, allocated for the
  least estimated relMSE;
- ``target_ordered``: the target rule with the ordered sets, its target ``uniform``'s true
  relMSE: the samples it takes to get there by its own estimate, beside its true error.

Each render runs once cold (kernels compiled on first use), then ``WARM_REPEATS`` more times,
interleaved with the other renders; ``seconds`` is the fastest warm run (the machine is
shared, so the minimum is the least noisy estimate of the cost), ``seconds_cold`` the first.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import drjit as dr
import mitsuba as mi
import numpy as np
from tqdm import tqdm

from .. import images
from . import metrics, provenance, scenes, verdicts
from ..adaptive import adaptive
from ..plan import DEFAULT_MIN_SPP, DEFAULT_THRESHOLD, Plan
from .common import (REFERENCE_CHUNK, SPP_CHANNEL, Run, markdown_table, prepare_output,
                     reference, sampler_plugin, save_figure, score)
from .experiment_runs import ADAPTIVE_RUNS, ALLOCATED_RUNS, UNIFORM_SAMPLER
from .viewer import write_page

__all__ = ["ERROR_MAP_FLOOR", "ERROR_MAP_RANGE", "REFERENCE_SPP", "RUN_FIELDS", "RUN_NAMES",
           "WARM_REPEATS", "comparison_figure", "error_map_top", "experiment", "readme",
           "scores", "table", "timed_runs", "write_run_images"]

#: Samples per pixel of the reference (at least 4096).
REFERENCE_SPP = 4096
#: Warm rounds (over all timed renders) after their cold runs.
WARM_REPEATS = 7

RUN_NAMES = ("reference", "uniform", *ADAPTIVE_RUNS, *ALLOCATED_RUNS)
#: Fields of every run in ``summary.json``: samples, warm and cold seconds, relMSE, FLIP and
#: missed pixels, ``flip_8bit`` (FLIP on the 8-bit PNG previews, for comparison with ``flip``,
#: taken before rounding), and for the budget and target rules their estimated relMSE and
#: predicted gain.
RUN_FIELDS = ("samples", "seconds", "seconds_cold", "relmse", "flip", "missed", "flip_8bit",
              "estimated_relmse", "predicted_gain")
#: Error heat maps span [0, ERROR_MAP_RANGE * threshold]: bright means far above the threshold.
ERROR_MAP_RANGE = 4.0
#: The threshold the error maps are scaled to where the run's is lower (a threshold of 0 would
#: leave them no range).
ERROR_MAP_FLOOR = 1e-3


def timed_runs(renders: dict[str, Callable[[Callable | None], tuple]]) -> dict[str, Run]:
    """Run every render once cold (with its progress bar), then time them warm.

    ``renders[name](progress)`` renders and returns ``(image, spp)`` or ``(image, spp,
    prediction)``; ``progress`` is a per-level callback or None. The warm runs are
    interleaved, ``WARM_REPEATS`` rounds over all renders, and each keeps its fastest: on a
    shared machine a slow spell then hits every configuration alike instead of one of them.
    """
    cold: dict[str, tuple] = {}
    for name, render_fn in renders.items():
        with tqdm(desc=name, unit="level") as bar:
            t0 = time.perf_counter()
            image, spp, *prediction = render_fn(lambda *_: bar.update())
            cold[name] = (image, spp, time.perf_counter() - t0, prediction)
    best = {name: math.inf for name in renders}
    for _ in tqdm(range(WARM_REPEATS), desc="warm timing", unit="round"):
        for name, render_fn in renders.items():
            t0 = time.perf_counter()
            render_fn(None)
            best[name] = min(best[name], time.perf_counter() - t0)
    return {name: Run(image, spp, best[name], seconds, *prediction)
            for name, (image, spp, seconds, prediction) in cold.items()}


def scores(run: Run, ref: np.ndarray, *, max_spp: int, threshold: float | None) -> dict:
    """The ``summary.json`` entry of one run (``missed`` None without a threshold)."""
    return {
        "samples": int(run.spp.sum()),
        "seconds": round(run.seconds, 4),
        "seconds_cold": round(run.seconds_cold, 4),
        **score(run.image, ref, run.spp, max_spp=max_spp, threshold=threshold),
        "flip_8bit": metrics.flip(run.image, ref, rounded=True),
        "estimated_relmse": run.predicted_error,
        "predicted_gain": run.predicted_gain,
    }


def error_map_top(threshold: float) -> float:
    """The relative error at the top of the error maps' scale for ``threshold``."""
    return ERROR_MAP_RANGE * max(threshold, ERROR_MAP_FLOOR)


def write_run_images(out: Path, name: str, run: Run, ref: np.ndarray, *, max_spp: int,
                     threshold: float) -> None:
    """EXR (an adaptive run's with its samples per pixel as channel ``spp``), sRGB preview,
    spp heat map (log2, 1 to max_spp) and relative-error heat map."""
    images.write_exr(out / f"{name}.exr", run.image, channels={
        SPP_CHANNEL: run.spp.astype(np.uint32)} if name in (*ADAPTIVE_RUNS, *ALLOCATED_RUNS)
        else {})
    images.write_png(out / f"{name}.png", images.to_srgb8(run.image))
    if name == "reference":
        return
    images.write_png(out / f"{name}_spp.png",
                     images.heat_map(run.spp, vmin=1, vmax=max_spp, cmap="viridis", log2=True))
    images.write_png(out / f"{name}_error.png",
                     images.heat_map(metrics.relative_error(run.image, ref), vmin=0.0,
                                     vmax=error_map_top(threshold), cmap="magma"))



def comparison_figure(path: Path, runs: dict[str, Run], ref: np.ndarray, *, max_spp: int,
                      threshold: float) -> None:
    """spp maps (top) and true relative-error maps (bottom) of the adaptive runs side by side."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    names = [n for n in (*ADAPTIVE_RUNS, *ALLOCATED_RUNS) if n in runs]
    fig, axes = plt.subplots(2, len(names), figsize=(3.2 * len(names) + 1.2, 6.6),
                             squeeze=False, layout="constrained")
    vmax = error_map_top(threshold)
    for j, name in enumerate(names):
        run = runs[name]
        spp_img = axes[0, j].imshow(run.spp, cmap="viridis", norm=LogNorm(1, max_spp))
        err_img = axes[1, j].imshow(metrics.relative_error(run.image, ref), cmap="magma",
                                    norm=Normalize(0.0, vmax))
        axes[0, j].set_title(f"{name}\nmean {run.spp.mean():.1f} spp", fontsize=9)
        for ax in axes[:, j]:
            ax.set_axis_off()
    fig.colorbar(spp_img, ax=axes[0, :], label="samples per pixel", shrink=0.9)
    fig.colorbar(err_img, ax=axes[1, :], label="true relative error", shrink=0.9)
    save_figure(fig, path)


def _ratio(value: float, base: float) -> float:
    return value / base if base > 0 else math.nan


def table(summary: dict) -> str:
    """Markdown table of a summary, with each run's ratios to ``uniform``."""
    runs, base = summary["runs"], summary["runs"]["uniform"]
    header = ("run", "samples", "% of uniform", "seconds (warm)", "% of uniform",
              "seconds (cold)", "relMSE", "x uniform", "estimated relMSE", "FLIP",
              "x uniform", "missed", "FLIP 8-bit", "x uniform")
    rows = []
    for name, r in runs.items():
        x = {k: _ratio(r[k], base[k]) for k in ("samples", "seconds", "relmse", "flip",
                                                 "flip_8bit")}
        estimated = r.get("estimated_relmse")
        rows.append((name, f"{r['samples']:,}", f"{100 * x['samples']:.1f}",
                     f"{r['seconds']:.3f}", f"{100 * x['seconds']:.1f}",
                     f"{r['seconds_cold']:.3f}", f"{r['relmse']:.5f}", f"{x['relmse']:.3f}",
                     "" if estimated is None else f"{estimated:.5f}",
                     f"{r['flip']:.4f}", f"{x['flip']:.3f}",
                     "" if r["missed"] is None else f"{100 * r['missed']:.2f}%",
                     f"{r['flip_8bit']:.4f}", f"{x['flip_8bit']:.3f}"))
    return markdown_table(header, rows)


def _allocated_lines(runs: dict, tol: float) -> list[str]:
    """Verdicts of the budget run against the threshold run and uniform, and the target run's
    estimated and true error."""
    lines = []
    budget, ours = runs["budget_ordered"], runs["adaptive_ordered"]
    for against in ("adaptive_ordered", "uniform"):
        found = {}
        for key, name, fmt in (("relmse", "relMSE", ".5f"), ("flip", "FLIP", ".4f")):
            found[key] = verdicts.compare(budget[key], runs[against][key], tolerance=tol,
                                          subject="`budget_ordered`", against=f"`{against}`",
                                          quantity=name, fmt=fmt)
            lines.append("- " + found[key].sentence)
        mixed = verdicts.error_against_evenness(found["relmse"], found["flip"],
                                                subject="`budget_ordered`",
                                                against=f"`{against}`")
        lines += [] if mixed is None else ["- " + mixed]
    lines.append(f"- `budget_ordered` spent {budget['samples']:,} samples "
                 f"({100 * _ratio(budget['samples'], ours['samples']):.1f}% of "
                 f"`adaptive_ordered`'s) and predicted a gain of "
                 f"{budget['predicted_gain']:.2f}x over uniform rendering with them.")
    target = runs["target_ordered"]
    capped = target["samples"] >= runs["uniform"]["samples"]
    stop = ("took max_spp everywhere before its estimate got there: it ended" if capped
            else "stopped")
    lines.append(
        f"- `target_ordered` aimed at `uniform`'s relMSE ({runs['uniform']['relmse']:.5f}): it "
        f"{stop} at an estimated relMSE of {target['estimated_relmse']:.5f} with "
        f"{100 * _ratio(target['samples'], runs['uniform']['samples']):.1f}% of `uniform`'s "
        f"samples; its true relMSE is {target['relmse']:.5f} "
        f"({_ratio(target['relmse'], target['estimated_relmse']):.2f}x the estimate).")
    return lines


def readme(summary: dict, *, estimator: str, min_spp: int, reference_spp: int,
           command: str) -> str:
    """The output folder's README.md: settings, table, verdicts computed from it, pictures."""
    s = summary
    runs, ours = s["runs"], s["runs"]["adaptive_ordered"]
    tol = verdicts.ERROR_TOLERANCE
    verdict_lines = [
        "- " + verdicts.compare(ours["relmse"], runs["uniform"]["relmse"], tolerance=tol,
                                subject="`adaptive_ordered`", against="`uniform`",
                                quantity="relMSE", fmt=".5f").sentence
        + f" It traced {100 * _ratio(ours['samples'], runs['uniform']['samples']):.1f}% of "
          f"the samples in {100 * _ratio(ours['seconds'], runs['uniform']['seconds']):.1f}% "
          "of the warm time."]
    for other in (n for n in ADAPTIVE_RUNS if n != "adaptive_ordered"):
        for key, name, fmt in (("relmse", "relMSE", ".5f"), ("missed", "missed pixels", ".4f")):
            verdict_lines.append("- " + verdicts.compare(
                ours[key], runs[other][key], tolerance=tol, subject="`adaptive_ordered`",
                against=f"`{other}`", quantity=name, fmt=fmt).sentence)
    verdict_lines += _allocated_lines(runs, tol)
    pics = " ".join(f"![{n}]({n}.png)" for n in ("reference", "uniform", "adaptive_ordered",
                                                  "adaptive_unordered", "budget_ordered"))
    return (
        f"# Adaptive progressive rendering: scene `{s['scene']}`, {s['resolution']}x"
        f"{s['resolution']}\n\n"
        f"Threshold {s['threshold']} on the `{estimator}` estimate of the relative error, "
        f"{min_spp} to {s['max_spp']} samples per pixel in power-of-two levels (a pixel also "
        f"goes on when one of its 3x3 neighbours does); reference: "
        f"`independent`, {reference_spp} spp. `seconds` is the fastest of {WARM_REPEATS} warm "
        f"runs, `missed` the share of all pixels that stopped early with a true relative error "
        f"above the threshold. FLIP (LDR) compares the sRGB previews before 8-bit rounding; "
        f"`FLIP 8-bit` compares the PNG files, where rounding adds contour lines in smooth "
        f"gradients. Made by `{command}`.\n\n"
        f"`budget_ordered` has the budget rule's samples set to `adaptive_ordered`'s mean "
        f"({s['budget']:.2f} spp); `target_ordered` renders until its estimated relMSE reaches "
        f"`uniform`'s true relMSE.\n\n"
        f"{table(s)}\n"
        "Verdicts (computed from the table):\n\n" + "\n".join(verdict_lines) + "\n\n"
        f"Samples per pixel (top) and true relative error (bottom, 0 to "
        f"{ERROR_MAP_RANGE:g}x the threshold):\n\n![spp and error maps](comparison.png)\n\n"
        f"Reference, uniform, adaptive ordered and unordered, budget ordered:\n\n{pics}\n")


def experiment(scene: str = scenes.DEFAULT_SCENE, *, res: int = 512, max_spp: int = 64,
               threshold: float = DEFAULT_THRESHOLD, min_spp: int = DEFAULT_MIN_SPP,
               estimator: str = "difference", seed: int = 0,
               reference_spp: int = REFERENCE_SPP, out: str | Path | None = None) -> dict:
    """Run the experiment and write its files into ``out`` (default ``results/<scene>``).

    Returns the summary (also written as ``summary.json``). Raises ValueError for bad input.
    """
    from sampler.mitsuba import register as register_elimination

    if isinstance(res, bool) or not isinstance(res, int) or res <= 0:
        raise ValueError(f"res must be a positive integer, got {res!r}")
    Plan(threshold=threshold, max_spp=max_spp, min_spp=min_spp, estimator=estimator)
    if reference_spp < REFERENCE_CHUNK or reference_spp % REFERENCE_CHUNK:
        raise ValueError(f"reference_spp must be a multiple of {REFERENCE_CHUNK}, got "
                         f"{reference_spp}")
    name, xml = scenes.scene_file(scene)
    out = Path(out) if out is not None else Path("results") / name
    prepare_output(out)
    register_elimination()

    runs = {"reference": reference(xml, name, res=res, spp=reference_spp, cache=out / "cache")}
    scene_obj = scenes.load(scenes.with_sampler(xml, sampler_plugin(UNIFORM_SAMPLER)),
                            res=res, spp=max_spp)

    def uniform(progress: Callable | None) -> tuple:
        image = np.asarray(mi.render(scene_obj, spp=max_spp, seed=seed), dtype=np.float32)
        if progress is not None:
            progress()
        return image, np.full(image.shape[:2], max_spp)

    def adaptive_with(sampler_name: str, **rule: float) -> Callable:
        plugin_sampler = mi.load_dict({**sampler_plugin(sampler_name), "sample_count": max_spp})
        threshold_rule = {"estimator": estimator} if "threshold" in rule else {}

        def run(progress: Callable | None) -> tuple:
            result = adaptive(scene_obj, **rule, **threshold_rule, max_spp=max_spp,
                              min_spp=min_spp, seed=seed, sampler=plugin_sampler,
                              callback=progress)
            return result.image, result.spp, result.predicted_error, result.predicted_gain
        return run

    renders = {"uniform": uniform, **{run: adaptive_with(name, threshold=threshold)
                                      for run, name in ADAPTIVE_RUNS.items()}}
    runs.update(timed_runs(renders))
    ref = runs["reference"].image
    # The same samples as the threshold rule's, and uniform's true error, as the rules' aims.
    budget = runs["adaptive_ordered"].spp.mean()
    runs.update(timed_runs({
        "budget_ordered": adaptive_with("elimination", budget=float(budget)),
        "target_ordered": adaptive_with("elimination",
                                        target=metrics.relmse(runs["uniform"].image, ref))}))
    dr.flush_malloc_cache()

    summary = {"scene": name, "resolution": res, "max_spp": max_spp, "threshold": threshold,
               "budget": float(budget), "min_spp": min_spp, "estimator": estimator,
               "seed": seed, "reference_spp": reference_spp, "code": provenance.code_version(),
               "machine": provenance.machine(),
               "runs": {n: scores(r, ref, max_spp=max_spp,
                                  threshold=None if n in ALLOCATED_RUNS else threshold)
                        for n, r in tqdm(runs.items(), desc="scoring", unit="run")}}
    for run_name, run in tqdm(runs.items(), desc="writing", unit="run"):
        write_run_images(out, run_name, run, ref, max_spp=max_spp, threshold=threshold)
    comparison_figure(out / "comparison.png", runs, ref, max_spp=max_spp, threshold=threshold)
    images.write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    command = (f"python -m render experiment --scene {scene} --res {res} --spp {max_spp} "
               f"--threshold {threshold} --min-spp {min_spp} --estimator {estimator} "
               f"--seed {seed} --out {out}")
    images.write_text(out / "README.md", readme(summary, estimator=estimator, min_spp=min_spp,
                                                reference_spp=reference_spp, command=command))
    write_page(out)
    return summary
