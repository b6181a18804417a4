"""Benchmark of the Mitsuba sampler plugin.

1. ``mi.render`` time with ``<sampler type="elimination">`` against ``independent`` at the same
   spp: 512x512, 64 spp, ``direct``, a thin-lens camera, kernels warm (one untimed render per
   sampler first), one process, repeats interleaved (E, I, E, I, ...) so that load changes on a
   shared machine hit both alike. Reported: the median of the per-pair ratios and the ratio of
   the best times; and the samplers alone (five draws per lane, no rendering).
2. Generation of the default 64-sample set family: cold (a new process, empty set cache; once
   more with an empty Numba cache too, which adds the compilation of the elimination kernels),
   warm (same process, generated again), from the disk cache (a new process) and from memory.

3. With ``--quality``: the table behind the default ``ratio`` (mean rho of the prefixes of
   4..64 of the generated 2D sets, 20 families = 160 sets per M/N, and of a random order of the
   same sets) and the per-pixel prefix rho served by the sampler, ordered and not.

    python benchmarks/bench_plugin.py [--res 512] [--spp 64] [--repeats 7] [--threads T]
                                      [--quality]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import sampler  # LLVM setup before mitsuba
from sampler.mitsuba import sets
import drjit as dr
import mitsuba as mi
from render_options import add_render_options, apply_render_options  # noqa: E402

PREFIXES = (4, 8, 16, 32, 64)


def _diffuse(rgb) -> dict:
    return {"type": "diffuse", "reflectance": {"type": "rgb", "value": rgb}}


def bench_scene(sampler_type: str, res: int, spp: int):
    """Thin lens (near sphere blurred), a rectangular area light, a checkerboard floor."""
    T = mi.ScalarTransform4f
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "direct"},
        "sensor": {
            "type": "thinlens", "fov": 35, "aperture_radius": 0.1, "focus_distance": 6.0,
            "to_world": T().look_at(origin=[0, 1.5, 6], target=[0, 0.6, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"}},
            "sampler": {"type": sampler_type, "sample_count": spp},
        },
        "light": {"type": "rectangle",
                  "to_world": T().translate([-1, 3.5, 1]).rotate([1, 0, 0], 90).scale(0.6),
                  "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 20}}},
        "floor": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale(10),
                  "bsdf": {"type": "diffuse", "reflectance": {
                      "type": "checkerboard", "to_uv": T().scale(20)}}},
        "wall": {"type": "rectangle", "to_world": T().translate([0, 0, -3]).scale(10),
                 "bsdf": _diffuse([0.5, 0.5, 0.6])},
        "near": {"type": "sphere", "center": [-0.9, 0.5, 2.2], "radius": 0.5,
                 "bsdf": _diffuse([0.8, 0.3, 0.2])},
        "focus": {"type": "sphere", "center": [0.4, 0.6, 0], "radius": 0.6,
                  "bsdf": {"type": "roughplastic", "alpha": 0.2}},
    })


def timed_render(scene, seed: int) -> float:
    t = time.perf_counter()
    image = mi.render(scene, seed=seed)
    dr.eval(image)
    dr.sync_thread()
    return time.perf_counter() - t


def render_ratio(res: int, spp: int, repeats: int) -> dict:
    scenes = {name: bench_scene(name, res, spp) for name in ("elimination", "independent")}
    for sc in scenes.values():  # compile kernels, load sets
        timed_render(sc, 0)
    times = {name: [] for name in scenes}
    for _ in range(repeats):
        for name, sc in scenes.items():
            times[name].append(timed_render(sc, 0))
    pairs = [e / i for e, i in zip(times["elimination"], times["independent"])]
    return {
        "resolution": res, "spp": spp, "repeats": repeats,
        "seconds": {name: [round(t, 4) for t in ts] for name, ts in times.items()},
        "ratio_median_of_pairs": round(statistics.median(pairs), 4),
        "ratio_of_best": round(min(times["elimination"]) / min(times["independent"]), 4),
    }


def draw_cost(lanes: int, repeats: int = 7) -> dict:
    """Best time of the sampler alone: seed ``lanes`` lanes and reduce five draws (pixel, lens,
    light, BSDF 1D and 2D, as ``direct`` uses them), per sampler."""
    best = {}
    for name in ("elimination", "independent"):
        s = mi.load_dict({"type": name, "sample_count": 64})
        times = []
        for seed in range(repeats):
            s.seed(seed, lanes)
            total = s.next_2d() + s.next_2d() + s.next_2d() + s.next_2d() * s.next_1d()
            t = time.perf_counter()
            dr.eval(dr.sum(total.x + total.y))
            dr.sync_thread()
            times.append(time.perf_counter() - t)
        best[name] = round(min(times[1:]), 4)  # the first one compiles
    return best


_CHILD = """
import json, sys, time
t = time.perf_counter()
from sampler.mitsuba import sets
t_import = time.perf_counter() - t
t = time.perf_counter()
sets.load(64)
t_load = time.perf_counter() - t
t = time.perf_counter()
sets.generate(64)
t_generate = time.perf_counter() - t
t = time.perf_counter()
sets.load(64)
t_memory = time.perf_counter() - t
print(json.dumps({"import": t_import, "load": t_load, "generate_warm": t_generate,
                  "memory": t_memory}))
"""


def _child(env: dict) -> dict:
    run = subprocess.run([sys.executable, "-c", _CHILD], env={**os.environ, **env}, check=True,
                         capture_output=True, text=True)
    return json.loads(run.stdout)


def generation_times() -> dict:
    """Set generation in new processes: with an empty set cache (once also with an empty
    Numba cache, as on a fresh install), then with the disk cache the first one wrote."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as numba:
        fresh = _child({"XDG_CACHE_HOME": cache, "NUMBA_CACHE_DIR": numba})
    with tempfile.TemporaryDirectory() as cache:
        cold, cached = (_child({"XDG_CACHE_HOME": cache}) for _ in range(2))
    return {
        "cold_fresh_install_s": round(fresh["load"], 4),
        "cold_first_process_s": round(cold["load"], 4),
        "warm_generate_s": round(cold["generate_warm"], 4),
        "disk_cache_new_process_s": round(cached["load"], 4),
        "memory_cache_s": round(cold["memory"], 6),
    }


def mean_prefix_rho(point_sets) -> np.ndarray:
    """Mean rho (toroidal) of the prefixes :data:`PREFIXES` over ``point_sets``."""
    return np.array([[sampler.rho(np.asarray(p[:k], np.float64), tiling=True)[0]
                      for k in PREFIXES] for p in point_sets]).mean(axis=0)


def ratio_table(families: int = 20, ratios=(2, 3, 4, 5, 8)) -> list[dict]:
    rng = np.random.default_rng(0)
    rows = []
    for ratio in ratios:
        t = time.perf_counter()
        pairs = [p for seed in range(families)
                 for p in sets.generate(64, seed=seed, ratio=ratio).pairs]
        seconds = (time.perf_counter() - t) / families
        rows.append({"ratio": ratio, "rho": mean_prefix_rho(pairs).round(3).tolist(),
                     "worst_prefix": round(float(np.mean([sets.worst_prefix_rho(p)
                                                          for p in pairs])), 3),
                     "random_order": mean_prefix_rho(
                         [p[rng.permutation(64)] for p in pairs]).round(3).tolist(),
                     "generation_s": round(seconds, 3)})
    return rows


def per_pixel_rho(pixels: int = 256) -> dict:
    """Per-pixel prefix rho of the pixel, lens and light dimensions as the sampler serves them."""
    out = {}
    for ordered in (True, False):
        s = mi.load_dict({"type": "elimination", "sample_count": 64, "ordered": ordered})
        s.seed(0, pixels * 64)
        dims = [np.array(s.next_2d()).T.reshape(pixels, 64, 2) for _ in range(3)]
        out["ordered" if ordered else "unordered"] = \
            mean_prefix_rho([p for d in dims for p in d]).round(3).tolist()
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_render_options(parser)
    parser.add_argument("--quality", action="store_true",
                        help="also print the M/N table and the per-pixel prefix rho")
    args = parser.parse_args(argv)
    apply_render_options(args)
    result = {"variant": args.variant, "threads": args.threads or os.cpu_count(),
              "render": render_ratio(args.res, args.spp, args.repeats),
              "draws_only_s": draw_cost(args.res * args.res * args.spp),
              "sets": generation_times()}
    if args.quality:
        result["ratio_table"] = ratio_table()
        result["per_pixel_rho"] = per_pixel_rho()
        print("| M/N | rho " + " | ".join(map(str, PREFIXES)) + " | worst prefix | random order "
              + " / ".join(map(str, PREFIXES[:-1])) + " | generation |")
        for row in result["ratio_table"]:
            print(f"| {row['ratio']:g} | " + " | ".join(f"{v:.3f}" for v in row["rho"])
                  + f" | {row['worst_prefix']:.3f} | "
                  + " / ".join(f"{v:.2f}" for v in row["random_order"][:-1])
                  + f" | {row['generation_s']:.3f} s |")
        for name, values in result["per_pixel_rho"].items():
            print(f"per pixel, {name}: " + " / ".join(f"{v:.2f}" for v in values))
    r, s = result["render"], result["sets"]
    print(f"render {args.res}x{args.res}, {args.spp} spp, direct, thin lens ({args.variant}):")
    for name, ts in r["seconds"].items():
        print(f"  {name:12s} median {statistics.median(ts):.3f} s, best {min(ts):.3f} s")
    print(f"  elimination / independent: median of pairs {r['ratio_median_of_pairs']:.3f}, "
          f"best {r['ratio_of_best']:.3f} (target <= 1.10)")
    d = result["draws_only_s"]
    print(f"  the samplers alone (5 draws per lane): elimination {d['elimination']:.3f} s, "
          f"independent {d['independent']:.3f} s")
    print(f"set family of 64 (union2d, ratio {sets.DEFAULT_RATIO:g}): cold "
          f"{s['cold_first_process_s']:.3f} s ({s['cold_fresh_install_s']:.3f} s with an empty "
          f"Numba cache), warm {s['warm_generate_s']:.3f} s, disk cache "
          f"{s['disk_cache_new_process_s']:.4f} s, memory {s['memory_cache_s'] * 1e6:.0f} us")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
