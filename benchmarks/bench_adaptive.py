"""Benchmark of the adaptive renderer against uniform ``mi.render``, box and gaussian rfilter.

On the default scene (``dof``, thin lens, ``direct``) with ``<sampler type="elimination">``,
64 spp, the default threshold, for each resolution and each filter:

- ``uniform``: ``mi.render(scene, spp=64)`` with that filter (to numpy);
- ``adaptive``: :func:`render.adaptive.adaptive` at the default threshold;
- ``adaptive_all``: :func:`render.adaptive.adaptive` at threshold 0: the uniform samples through the
  adaptive loop (every level traced), which prices the loop and the splat at equal samples;
- ``budget``: the budget rule (:mod:`render.allocation`) with the threshold run's mean spp:
  its time ratio against its samples ratio (both to ``uniform``) is the price of its rounds.

Every render runs once cold, then ``--repeats`` warm rounds interleaved over all of them (a
slow spell on a shared machine hits every configuration alike); a time is the fastest warm
run, in wall seconds and in CPU seconds of the process (steadier under load, see
:func:`time_all`). Reported as ratios within the run: adaptive / uniform (time and samples),
the gaussian (filtered splat) path / the box path at equal samples, and, with ``--quality``,
relMSE and FLIP of uniform and adaptive with the gaussian filter against a 4096-spp
reference with the same filter (cached in the set cache folder, as the experiment caches its
own, :func:`render.experiments.experiment.reference`). ``--profile`` adds, from Dr.Jit's
kernel history of one warm render at the default threshold and one at threshold 0, the
kernel time of the trace, the filtered splat and the rest, kernels launched, host syncs
(``dr.compress``) and codegen per level, recompiles, and the time outside the trace kernels;
and the wall time of a level that traces almost nothing (:func:`empty_level_ms`).
``--pixel-cost`` adds, for the box filter, the trace cost a lane of the pixels each level
samples against as many pixels drawn at random (:func:`pixel_cost`).

    python benchmarks/bench_adaptive.py [--res 256 512] [--repeats 7] [--quality] [--profile]
                                        [--pixel-cost] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import render  # LLVM setup before mitsuba
import drjit as dr
import mitsuba as mi

SPP = 64
FILTERS = ("box", "gaussian")
#: Fewest operations of a trace or splat kernel (the estimate kernel has about 110).
SPLAT_OPS = 500


def load_scenes(res: int) -> dict[str, tuple[str, mi.Scene]]:
    """``{filter: (xml, scene)}``: the dof scene with that rfilter and the elimination sampler."""
    from render.experiments import scenes

    xml = scenes.scene_file("dof")[1]
    out = {}
    for name in FILTERS:
        text = xml.replace('<rfilter type="box"/>', f'<rfilter type="{name}"/>')
        out[name] = (text, scenes.load(scenes.with_sampler(text, {"type": "elimination"}),
                                       res=res, spp=SPP))
    return out


def renders(scene: mi.Scene) -> dict:
    """The timed renders of one scene: each returns ``(image, samples)``."""
    from render.adaptive import adaptive
    from render.plan import DEFAULT_THRESHOLD

    def uniform():
        image = np.asarray(mi.render(scene, spp=SPP, seed=0))
        return image, image.shape[0] * image.shape[1] * SPP

    def adaptive_at(**rule: float):
        def run():
            result = adaptive(scene, **rule, max_spp=SPP, seed=0)
            return result.image, result.samples
        return run

    threshold_spp = adaptive(scene, threshold=DEFAULT_THRESHOLD, max_spp=SPP, seed=0).spp
    return {"uniform": uniform, "adaptive": adaptive_at(threshold=DEFAULT_THRESHOLD),
            "adaptive_all": adaptive_at(threshold=0.0),
            "budget": adaptive_at(budget=float(threshold_spp.mean()))}


def time_all(jobs: dict, repeats: int) -> tuple[dict, dict, dict]:
    """Cold run of every job, then ``repeats`` interleaved warm rounds: best wall seconds,
    best CPU seconds of the process (all its threads), outputs.

    CPU time counts only the time the process ran, so it varies less than wall time on a
    shared machine; it weighs single-threaded parts (Python, kernel recording) by one thread
    and the kernels by all of them, so it under-counts the fixed cost of a level.
    """
    outputs = {name: job() for name, job in jobs.items()}
    best = {name: math.inf for name in jobs}
    cpu = dict(best)
    for _ in range(repeats):
        for name, job in jobs.items():
            t0, c0 = time.perf_counter(), time.process_time()
            job()
            best[name] = min(best[name], time.perf_counter() - t0)
            cpu[name] = min(cpu[name], time.process_time() - c0)
    return best, cpu, outputs


def profile_levels(scene: mi.Scene, threshold: float) -> dict:
    """Kernel history of one warm adaptive render at ``threshold``, per level and by part.

    Kernels are told apart by what they compute: a level's trace kernel has as many lanes
    as the level traced samples and at least ``SPLAT_OPS`` operations (~1800); a filtered
    splat kernel is any other with one lane per sample (``ImageBlock.put``) or at least
    ``SPLAT_OPS`` operations (:func:`render.splat.splat_groups`, one lane per pixel of a
    pass, a loop over its samples); the rest (estimate, dilation, compaction, development,
    memsets) is ``other``. A host sync is one ``dr.compress``: a Compress entry not right
    after a BlockPrefixReduce (a large compress lists count, prefix sum, write).
    """
    from render.adaptive import adaptive

    adaptive(scene, threshold=threshold, max_spp=SPP, seed=0)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()  # clears
    t0 = time.perf_counter()
    result = adaptive(scene, threshold=threshold, max_spp=SPP, seed=0)
    seconds = time.perf_counter() - t0
    history = dr.kernel_history()
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    jit = [k for k in history if k["type"] == dr.KernelType.JIT]
    sizes = set(result.wavefronts)
    trace = [k for k in jit if k["size"] in sizes and k["operation_count"] >= SPLAT_OPS]
    splat = [k for k in jit if k not in trace
             and (k["size"] in sizes or k["operation_count"] >= SPLAT_OPS)]
    syncs = sum(k["type"] == dr.KernelType.Compress
                and (i == 0 or history[i - 1]["type"] != dr.KernelType.BlockPrefixReduce)
                for i, k in enumerate(history))
    ms = lambda ks: sum(k.get("execution_time", 0.0) for k in ks)  # noqa: E731
    levels = result.passes
    return {
        "levels": levels,
        "seconds": round(seconds, 4),
        "kernels_per_level": round(len(history) / levels, 2),
        "jit_kernels_per_level": round(len(jit) / levels, 2),
        "host_syncs_per_level": round(syncs / levels, 2),
        "recompiles": sum(not k.get("cache_hit", True) for k in jit),
        "codegen_ms_per_level": round(sum(k.get("codegen_time", 0.0) for k in jit) / levels, 2),
        "trace_kernels_ms": round(ms(trace), 1),
        "splat_kernels_ms": round(ms(splat), 1),
        "other_kernels_ms": round(ms(history) - ms(trace) - ms(splat), 1),
        "outside_trace_ms_per_level": round((seconds * 1e3 - ms(trace)) / levels, 2),
    }


def empty_level_ms(xml: str, repeats: int) -> dict:
    """Wall time of one level that traces almost nothing: the renderer's fixed cost a level.

    An 8 x 8 image at threshold 0 takes every level (8, 16, 32, 64 spp) on 64 pixels, so
    its time is the fixed cost (recording and launching the level's kernels, the estimate,
    dilation and compaction, the host sync), plus one development at the end.
    """
    from render.adaptive import adaptive
    from render.experiments import scenes

    scene = scenes.load(scenes.with_sampler(xml, {"type": "elimination"}), res=8, spp=SPP)
    adaptive(scene, threshold=0.0, max_spp=SPP, seed=0)
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = adaptive(scene, threshold=0.0, max_spp=SPP, seed=0)
        best = min(best, time.perf_counter() - t0)
    return {"levels": result.passes, "ms_per_level": round(1e3 * best / result.passes, 2)}


def pixel_cost(scene: mi.Scene, repeats: int) -> dict:
    """Trace cost a lane of the pixels each level samples, against pixels drawn at random.

    From one adaptive render at the default threshold, each level's pixels (those whose
    final spp reaches the level's end) are traced again alone, with the renderer's own trace
    kernel (:meth:`render.trace.Tracer.level`, samples ``[start, start + count)``), and so
    are as many pixels drawn at random (sorted, so spread over the image as sparsely) and
    every pixel: the trace kernel's execution time (Dr.Jit's kernel history, without the
    recording and launch), best of ``repeats``, in ns a lane. ``trace_ratio``: the levels'
    lanes weighted by their own pixels' cost over every level traced on all pixels, the
    time ratio of adaptive to uniform if a level cost nothing but its trace kernel;
    ``random_ratio``: the same with the random pixels' cost.
    """
    from render.adaptive import adaptive
    from render.moments import ThresholdSums
    from render.plan import DEFAULT_MIN_SPP, DEFAULT_THRESHOLD
    from render.splat import Splat
    from render.frame import Frame
    from render.trace import Tracer

    spp = adaptive(scene, threshold=DEFAULT_THRESHOLD, max_spp=SPP, seed=0).spp.ravel()
    sensor = scene.sensors()[0]
    film, sampler, integrator = sensor.film(), sensor.sampler(), scene.integrator()
    n_channels = film.prepare([])
    frame = Frame(film)
    rng = np.random.default_rng(0)

    def ns_per_lane(pixels: np.ndarray, start: int, count: int) -> float:
        best = math.inf
        for _ in range(repeats):
            splat = Splat(film, frame, n_channels, SPP, weight_index=n_channels - 1)
            active = mi.UInt32(pixels.astype(np.uint32))
            splat.start_level(active)
            dr.eval(active, splat.sums)
            dr.set_flag(dr.JitFlag.KernelHistory, True)
            dr.kernel_history()  # clears
            tracer = Tracer(scene, sensor, sampler, integrator, frame, splat, 0, SPP)
            lanes = tracer.level(active, start, count, 0, ThresholdSums(frame.pixels, splat,
                                                                         squares=False))
            dr.eval(splat.sums)
            trace = [k for k in dr.kernel_history()
                     if k["type"] == dr.KernelType.JIT and k["size"] == lanes]
            dr.set_flag(dr.JitFlag.KernelHistory, False)
            best = min(best, sum(k["execution_time"] for k in trace))
        return 1e6 * best / lanes

    levels, own, random, every = [], 0.0, 0.0, 0.0
    start, count = 0, DEFAULT_MIN_SPP
    while start < SPP:
        pixels = np.flatnonzero(spp >= start + count)
        if len(pixels) == 0:  # no pixel went on to this level
            break
        drawn = np.sort(rng.choice(spp.size, len(pixels), replace=False))
        row = {"level": start + count, "pixels": len(pixels),
               "ns_own": round(ns_per_lane(pixels, start, count), 1),
               "ns_random": round(ns_per_lane(drawn, start, count), 1),
               "ns_all": round(ns_per_lane(np.arange(spp.size), start, count), 1)}
        levels.append(row)
        own += len(pixels) * count * row["ns_own"]
        random += len(pixels) * count * row["ns_random"]
        every += spp.size * count * row["ns_all"]
        start, count = start + count, start + count
    return {"levels": levels, "trace_ratio": round(own / every, 4),
            "random_ratio": round(random / every, 4)}


def quality(xml: str, res: int, outputs: dict) -> dict:
    """relMSE and FLIP of uniform and adaptive against the cached 4096-spp reference."""
    from render.experiments import metrics
    from render.experiments.experiment import REFERENCE_SPP, reference
    from sampler.mitsuba.sets import cache_dir

    ref = reference(xml, "dof", res=res, spp=REFERENCE_SPP,
                    cache=cache_dir() / "references").image
    return {name: {"relmse": metrics.relmse(outputs[name][0], ref),
                   "flip": metrics.flip(outputs[name][0], ref)}
            for name in ("uniform", "adaptive")}


def bench(res: int, repeats: int, *, with_quality: bool, with_profile: bool,
          with_pixel_cost: bool = False) -> dict:
    from render.plan import DEFAULT_THRESHOLD

    scenes = load_scenes(res)
    jobs = {(f, name): job for f, (_, scene) in scenes.items()
            for name, job in renders(scene).items()}
    best, cpu, outputs = time_all(jobs, repeats)
    out = {}
    for f in FILTERS:
        row = {name: {"seconds": round(best[(f, name)], 4), "cpu_seconds": round(cpu[(f, name)], 4),
                      "samples": outputs[(f, name)][1]}
               for name in ("uniform", "adaptive", "adaptive_all", "budget")}
        for run, prefix in (("adaptive", ""), ("budget", "budget_")):
            row[prefix + "time_ratio"] = round(best[(f, run)] / best[(f, "uniform")], 4)
            row[prefix + "cpu_ratio"] = round(cpu[(f, run)] / cpu[(f, "uniform")], 4)
            row[prefix + "sample_ratio"] = round(outputs[(f, run)][1]
                                                 / outputs[(f, "uniform")][1], 4)
        row["budget_time_over_samples"] = round(row["budget_time_ratio"]
                                                / row["budget_sample_ratio"], 4)
        if with_quality and f == "gaussian":  # the filter the quality target is set for
            q = quality(scenes[f][0], res, {n: outputs[(f, n)] for n in ("uniform", "adaptive")})
            row["quality"] = q
            row["relmse_ratio"] = round(q["adaptive"]["relmse"] / q["uniform"]["relmse"], 4)
            row["flip_ratio"] = round(q["adaptive"]["flip"] / q["uniform"]["flip"], 4)
        if with_pixel_cost and f == "box":
            row["pixel_cost"] = pixel_cost(scenes[f][1], repeats)
        if with_profile:
            row["profile"] = profile_levels(scenes[f][1], DEFAULT_THRESHOLD)
            row["profile_threshold_0"] = profile_levels(scenes[f][1], 0.0)
        out[f] = row
    if with_profile:
        out["empty_level"] = empty_level_ms(scenes["box"][0], repeats)
    out["imageblock_over_box_equal_samples"] = round(
        best[("gaussian", "adaptive_all")] / best[("box", "adaptive_all")], 4)
    out["mi_render_gaussian_over_box"] = round(
        best[("gaussian", "uniform")] / best[("box", "uniform")], 4)
    out["cpu_imageblock_over_box_equal_samples"] = round(
        cpu[("gaussian", "adaptive_all")] / cpu[("box", "adaptive_all")], 4)
    out["cpu_mi_render_gaussian_over_box"] = round(
        cpu[("gaussian", "uniform")] / cpu[("box", "uniform")], 4)
    return out


def table(results: dict) -> str:
    rows = ["| res | filter | uniform s | adaptive s | time % | CPU time % | samples % "
            "| relMSE x | FLIP x | budget s | time % | samples % | time / samples |",
            "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for res, r in results.items():
        for f in FILTERS:
            x = r[f]
            rows.append(f"| {res} | {f} | {x['uniform']['seconds']:.3f} "
                        f"| {x['adaptive']['seconds']:.3f} | {100 * x['time_ratio']:.1f} "
                        f"| {100 * x['cpu_ratio']:.1f} "
                        f"| {100 * x['sample_ratio']:.1f} | {x.get('relmse_ratio', math.nan):.3f} "
                        f"| {x.get('flip_ratio', math.nan):.3f} | {x['budget']['seconds']:.3f} "
                        f"| {100 * x['budget_time_ratio']:.1f} "
                        f"| {100 * x['budget_sample_ratio']:.1f} "
                        f"| {x['budget_time_over_samples']:.3f} |")
    costs = [(res, r["box"]["pixel_cost"]) for res, r in results.items()
             if "pixel_cost" in r["box"]]
    if costs:
        rows += ["", "| res | level | pixels | ns a lane: own pixels | random pixels | all pixels |",
                 "|---:|---:|---:|---:|---:|---:|"]
        for res, c in costs:
            rows += [f"| {res} | {x['level']} | {x['pixels']} | {x['ns_own']} | {x['ns_random']} "
                     f"| {x['ns_all']} |" for x in c["levels"]]
            rows.append(f"| {res} | trace-only time ratio | | {100 * c['trace_ratio']:.1f} % "
                        f"| {100 * c['random_ratio']:.1f} % | |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--res", type=int, nargs="+", default=[256, 512])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--quality", action="store_true")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--pixel-cost", action="store_true")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    mi.set_variant("llvm_ad_rgb")
    import sampler

    sampler.register()
    results = {res: bench(res, args.repeats, with_quality=args.quality,
                          with_profile=args.profile, with_pixel_cost=args.pixel_cost)
               for res in args.res}
    print(json.dumps(results, indent=2))
    print(table(results))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
