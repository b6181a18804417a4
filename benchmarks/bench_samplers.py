"""Render cost of the project's sampler plugins against Mitsuba's ``independent``.

``mi.render`` of the ``dof`` scene (thin lens, area light, ``direct`` integrator) at
``--res`` x ``--res`` and ``--spp`` samples per pixel with each sampler, in one process:
one untimed render per sampler first (kernels compiled, tables loaded), then ``--repeats``
rounds in which every sampler renders once, in a rotating order, so that load changes on a
shared machine hit all of them alike. Reported per sampler: best and median seconds, and the
ratios to ``independent`` of the best times and the median of the per-round ratios (the
target: <= 1.10 for ``sobol`` and ``pmj02``); and the samplers alone, without rendering.

    python benchmarks/bench_samplers.py [--res 512] [--spp 64] [--repeats 7] [--threads T]
                                        [--samplers independent,sobol,pmj02,elimination]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import sampler  # LLVM setup before mitsuba
from render.experiments import scenes
import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402
from render_options import add_render_options, apply_render_options  # noqa: E402

SAMPLERS = ("independent", "sobol", "pmj02", "elimination")
TARGET = 1.10


def timed_render(scene: mi.Scene, seed: int) -> float:
    start = time.perf_counter()
    dr.eval(mi.render(scene, seed=seed))
    dr.sync_thread()
    return time.perf_counter() - start


def measure(names: list[str], res: int, spp: int, repeats: int) -> dict:
    """Seconds per render of each sampler, interleaved in rotating order."""
    xml = scenes.scene_file("dof")[1]
    loaded = {name: scenes.load(scenes.with_sampler(xml, {"type": name}), res=res, spp=spp)
              for name in names}
    for sc in loaded.values():
        timed_render(sc, 0)
    times: dict[str, list[float]] = {name: [] for name in names}
    for r in range(repeats):
        order = names[r % len(names):] + names[:r % len(names)]
        for name in order:
            times[name].append(timed_render(loaded[name], r + 1))
    base = times["independent"]
    return {name: {"best_s": round(min(ts), 4), "median_s": round(statistics.median(ts), 4),
                   "ratio_of_best": round(min(ts) / min(base), 4),
                   "ratio_median_of_rounds": round(statistics.median(
                       t / b for t, b in zip(ts, base)), 4),
                   "seconds": [round(t, 4) for t in ts]}
            for name, ts in times.items()}


def draw_cost(names: list[str], lanes: int, repeats: int) -> dict:
    """Best seconds of the sampler alone: seed ``lanes`` lanes as ``mi.render`` does and reduce
    the five draws ``direct`` makes per sample (pixel, lens, light, BSDF 1D and 2D),
    interleaved like the renders."""
    samplers = {name: mi.load_dict({"type": name, "sample_count": 64}) for name in names}
    times: dict[str, list[float]] = {name: [] for name in names}
    for r in range(repeats + 1):  # the first round compiles
        for name, s in samplers.items():
            s.seed(r, lanes)
            total = s.next_2d() + s.next_2d() + s.next_2d() + s.next_2d() * s.next_1d()
            start = time.perf_counter()
            dr.eval(dr.sum(total.x + total.y))
            dr.sync_thread()
            if r:
                times[name].append(time.perf_counter() - start)
    return {name: {"best_s": round(min(ts), 4),
                   "ratio_of_best": round(min(ts) / min(times["independent"]), 3)}
            for name, ts in times.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_render_options(parser)
    parser.add_argument("--samplers", default=",".join(SAMPLERS),
                        help="comma-separated plugin names (independent is always included)")
    args = parser.parse_args(argv)
    names = ["independent"] + [n for n in args.samplers.split(",") if n and n != "independent"]
    apply_render_options(args)
    result = measure(names, args.res, args.spp, args.repeats)
    draws = draw_cost(names, args.res * args.res * args.spp, args.repeats)
    print(f"mi.render dof {args.res}x{args.res}, {args.spp} spp, direct ({args.variant}, "
          f"{args.threads or os.cpu_count()} threads), best of {args.repeats} interleaved:")
    print("| sampler | best s | median s | best / independent | median of round ratios |")
    print("|---|---|---|---|---|")
    for name, r in result.items():
        print(f"| {name} | {r['best_s']:.3f} | {r['median_s']:.3f} | {r['ratio_of_best']:.3f} "
              f"| {r['ratio_median_of_rounds']:.3f} |")
    print("the samplers alone (seed + 5 draws per lane, best): " + ", ".join(
        f"{name} {d['best_s']:.3f} s ({d['ratio_of_best']:.2f}x)" for name, d in draws.items()))
    print(json.dumps({"variant": args.variant, "res": args.res, "spp": args.spp,
                      "repeats": args.repeats, "target": TARGET, "samplers": result,
                      "draws_only": draws}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
