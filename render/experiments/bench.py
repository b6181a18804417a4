"""The speed benchmark of weighted sample elimination: ``python -m render bench``.

Cases (:data:`BENCH_CASES`: large 2D sets, 6D, one small progressive set, many sets in one
call; each in a fresh process, kernels compiled first, best of a few runs; peak RSS from
ru_maxrss, which also sees numba's allocations), and scipy's cKDTree build +
``query_pairs(2 r_max)`` on 300K 2D points as the machine-speed yardstick: every time is
also given as a multiple of it.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

import numpy as np

from sampler import eliminate, r_max
from sampler.files import atomic_path

__all__ = ["BENCH_CASES", "QUICK_CASES", "WARM_M", "bench_case", "bench_table", "bench_yardstick",
           "run"]


#: name: (description, dims, n, M, sets, tiling, progressive, repeats, target s, target
#: peak RSS MB). Targets hold on a quiet machine; the table also gives each time as a multiple
#: of the yardstick timed in the same run, which is what compares across machines and load.
BENCH_CASES = {
    "2d-100k": ("2D tiled, N = 100K from 300K (target 0.7x yardstick)", 2, 100_000, 300_000, 0,
                True, False, 5, 0.14, None),
    "2d-1m": ("2D tiled, N = 1M from 3M", 2, 1_000_000, 3_000_000, 0, True, False, 2, 1.8, 500),
    "6d-10k": ("6D untiled, N = 10K from 30K", 6, 10_000, 30_000, 0, False, False, 3, 0.30,
               None),
    "6d-100k": ("6D untiled, N = 100K from 300K", 6, 100_000, 300_000, 0, False, False, 1, 6.0,
                None),
    "prog-64": ("one progressive 2D set, 64 from 320", 2, 64, 320, 0, True, True, 200, 0.00035,
                None),
    "prog-1024": ("one progressive 2D set, 1024 from 5120", 2, 1024, 5120, 0, True, True, 30,
                  0.004, None),
    "batch": ("4096 progressive 2D sets, 64 from 320", 2, 64, 320, 4096, True, True, 3, 0.5,
              None),
}
#: Samples per set of the warm-up before a case's timed runs, a smaller copy of the case
#: (same sets, same ratio n / M): above the elimination's one-call limit (16384 samples), so
#: that a large case loads the kernels it runs, and only those.
WARM_M = 20_000
QUICK_CASES = {
    "2d-100k": ("2D tiled, N = 10K from 30K (quick)", 2, 10_000, 30_000, 0, True, False, 2,
                None, None),
    "6d-10k": ("6D untiled, N = 1K from 3K (quick)", 6, 1_000, 3_000, 0, False, False, 2, None,
               None),
    "prog-64": ("one progressive 2D set, 64 from 320 (quick)", 2, 64, 320, 0, True, True, 20,
                None, None),
    "batch": ("64 progressive 2D sets, 64 from 320 (quick)", 2, 64, 320, 64, True, True, 2,
              None, None),
}


def bench_case(dims, n, m, sets, tiling, progressive, repeats, seed=0) -> dict:
    """Time one case in this process: warm (compiled) best of ``repeats``; peak RSS."""
    import resource

    rng = np.random.default_rng(seed)
    shape = (sets, m, dims) if sets else (m, dims)
    warm_m = min(m, WARM_M)  # compile / load the kernels of the case's own path
    eliminate(rng.random(shape[:-2] + (warm_m, dims)), max(1, n * warm_m // m), tiling=tiling,
              progressive=progressive)
    points = rng.random(shape)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        eliminate(points, n, tiling=tiling, progressive=progressive)
        times.append(time.perf_counter() - start)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"best": min(times), "times": times, "peak_rss_mb": rss / 1024,
            "rss_before_mb": rss_before / 1024}


def bench_yardstick(repeats=3, seed=0) -> float:
    """scipy cKDTree build + query_pairs(2 r_max) on 300K 2D points (the machine's speed)."""
    from scipy.spatial import cKDTree

    points = np.random.default_rng(seed).random((300_000, 2))
    radius = 2 * r_max(2, 100_000)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        cKDTree(points).query_pairs(radius, output_type="ndarray")
        best = min(best, time.perf_counter() - start)
    return best


def _run_subprocess(code: str) -> dict:
    """Run ``code`` in a fresh interpreter (its own peak RSS) and parse its JSON output."""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark subprocess failed:\n{proc.stderr.strip()}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run(*, quick: bool = False, out: str | None = None, json_out: str | None = None) -> str:
    """Run every case (``quick``: small ones), each in a fresh process; print and return the
    table."""
    from tqdm import tqdm

    cases = QUICK_CASES if quick else BENCH_CASES
    results = {}
    with tqdm(total=len(cases) + 1, desc="bench", unit="case", disable=None) as bar:
        bar.set_postfix_str("yardstick")
        results["yardstick"] = _run_subprocess(
            "import json; from render.experiments.bench import bench_yardstick; "
            "print(json.dumps({'best': bench_yardstick()}))")
        bar.update()
        for name, (_, dims, n, m, sets, tiling, progressive, repeats, *_rest) in cases.items():
            bar.set_postfix_str(name)
            results[name] = _run_subprocess(
                "import json; from render.experiments.bench import bench_case; "
                f"print(json.dumps(bench_case({dims}, {n}, {m}, {sets}, {tiling}, "
                f"{progressive}, {repeats})))")
            bar.update()
    table = bench_table(cases, results)
    print(table)
    if out:
        with atomic_path(out) as tmp:
            tmp.write_text(table + "\n")
    if json_out:
        with atomic_path(json_out) as tmp:
            tmp.write_text(json.dumps(results, indent=1))
    return table


def bench_table(cases, results) -> str:
    import numba
    import platform

    lines = [
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"{numba.get_num_threads()} numba threads. Yardstick, scipy cKDTree build + "
        f"query_pairs(2 r_max) on 300K 2D points: {results['yardstick']['best']:.3f} s.",
        "",
        "| case | best of runs (s) | x yardstick | runs (s; the 5 fastest) | target (s) "
        "| peak RSS (MB) |",
        "|---|---|---|---|---|---|",
    ]
    yardstick = results["yardstick"]["best"]
    for name, (label, *_, target, target_rss) in cases.items():
        r = results[name]
        runs = r["times"] if len(r["times"]) <= 5 else sorted(r["times"])[:5]
        rss = f"{r['peak_rss_mb']:.0f} (before: {r['rss_before_mb']:.0f})"
        lines.append(f"| {label} | {r['best']:.4g} | {r['best'] / yardstick:.3g} | "
                     + ", ".join(f"{t:.4g}" for t in runs)
                     + f" | {'-' if target is None else f'{target:g}'} | "
                     + (rss if target_rss is None else f"{rss}, target {target_rss}") + " |")
    return "\n".join(lines)
