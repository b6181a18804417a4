"""Command line: ``python -m sampler {generate, stats, bench, demo, figures}``.

    python -m sampler generate --dims D --n N --ratio R [--progressive] [--seed S] --out F.npy|F.csv
    python -m sampler stats F.npy [--spectrum F.png]
    python -m sampler bench [--quick] [--out F.md]
    python -m sampler demo [--out DIR]
    python -m sampler figures [--out DIR] [--quick]

Errors print a message on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import eliminate, power_spectrum, r_max, rho
from .files import atomic_path


class CliError(Exception):
    """A user error: printed without a traceback, exit status 2."""


# ---------------------------------------------------------------------------------- files


def _atomic_write(path: Path, write) -> None:
    """``write(tmp)`` to a temporary name, renamed to ``path`` once complete."""
    with atomic_path(path) as tmp:
        write(tmp)


def save_points(path: Path, points: np.ndarray) -> None:
    if path.suffix == ".npy":
        _atomic_write(path, lambda p: np.save(p, points))
    elif path.suffix == ".csv":
        _atomic_write(path, lambda p: np.savetxt(p, points, delimiter=",", fmt="%.17g"))
    else:
        raise CliError(f"--out must end in .npy or .csv, got {path}")


def load_points(path: Path) -> np.ndarray:
    if not path.is_file():
        raise CliError(f"no such file: {path}")
    try:
        if path.suffix == ".npy":
            points = np.load(path, allow_pickle=False)
        elif path.suffix == ".csv":
            points = np.loadtxt(path, delimiter=",", ndmin=2)
        else:
            raise CliError(f"points file must end in .npy or .csv, got {path}")
    except (ValueError, OSError) as err:
        raise CliError(f"cannot read points from {path}: {err}") from err
    if points.ndim != 2:
        raise CliError(f"{path} must hold an (N, D) array, got shape {points.shape}")
    return points


# ------------------------------------------------------------------------------- generate


def cmd_generate(args) -> None:
    from tqdm import tqdm

    if args.dims < 1 or args.n < 1:
        raise CliError("--dims and --n must be positive")
    if not args.ratio > 1:
        raise CliError(f"--ratio must be > 1 (M = ratio * n input samples), got {args.ratio}")
    m = max(args.n + 1, round(args.n * args.ratio))
    with tqdm(total=3, desc="generate", unit="step", disable=None) as bar:
        points = np.random.default_rng(args.seed).random((m, args.dims))
        bar.update()
        out = points[eliminate(points, args.n, progressive=args.progressive,
                               tiling=not args.no_tiling)]
        bar.update()
        save_points(Path(args.out), out)
        bar.update()
    r, rh = rho(out, tiling=not args.no_tiling)
    print(f"{args.n} samples in {args.dims}D from {m}"
          f"{' (progressive order)' if args.progressive else ''}: rho {r:.3f}, rho_hat {rh:.3f}"
          f" -> {args.out}")


# ---------------------------------------------------------------------------------- stats


def plot_spectrum(path: Path, spectrum, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.4))
    f = spectrum.frequencies
    # Intensities scaled by 2, as in the paper's figures, and clipped for display.
    left.imshow(np.clip(spectrum.power.T / 2, 0, 1.5), cmap="gray", origin="lower",
                extent=(f[0] - 0.5, f[-1] + 0.5, f[0] - 0.5, f[-1] + 0.5))
    left.set_title("power spectrum")
    left.set_xlabel("k_x")
    left.set_ylabel("k_y")
    right.plot(spectrum.radius[1:], spectrum.radial_power[1:], color="k")
    right.axhline(1.0, color="0.6", lw=0.8)
    right.set_xlabel("frequency |k|")
    right.set_ylabel("radial power")
    twin = right.twinx()
    twin.plot(spectrum.radius[1:], spectrum.anisotropy[1:], color="tab:red", lw=0.8)
    twin.set_ylabel("anisotropy (dB)", color="tab:red")
    right.set_title("radial average and anisotropy")
    fig.suptitle(title)
    fig.tight_layout()
    _atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    plt.close(fig)


def cmd_stats(args) -> None:
    points = load_points(Path(args.points))
    n, dim = points.shape
    r, rh = rho(points, tiling=not args.no_tiling)
    print(f"{n} samples in {dim}D ({'tiled' if not args.no_tiling else 'not tiled'}, unit box,"
          f" r_max {r_max(dim, n):.5g}): rho {r:.4f}, rho_hat {rh:.4f}")
    if args.spectrum:
        if dim != 2:
            raise CliError(f"--spectrum needs 2D points, got {dim}D")
        s = power_spectrum(points, args.res)
        plot_spectrum(Path(args.spectrum), s, f"{n} samples: rho {r:.3f}, rho_hat {rh:.3f}")
        print(f"spectrum -> {args.spectrum}")


# ----------------------------------------------------------------------------------- demo


def prefix_table(points: np.ndarray, order: np.ndarray) -> list[tuple[int, float, float]]:
    """(size, rho, rho_hat) of every power-of-two prefix of ``points[order]`` from 4."""
    rows, size = [], 4
    while size <= len(order):
        rows.append((size, *rho(points[order[:size]])))
        size *= 2
    return rows


def plot_progressive(path: Path, points: np.ndarray, table) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = [row[0] for row in table]
    fig, axes = plt.subplots(1, len(sizes[-4:]), figsize=(4 * len(sizes[-4:]), 4.3))
    cmap = plt.get_cmap("viridis")
    for ax, size in zip(axes, sizes[-4:]):
        # Sample k is coloured by the first power-of-two prefix that contains it.
        level = np.maximum(0, np.ceil(np.log2(np.arange(1, size + 1))).astype(int) - 2)
        ax.scatter(points[:size, 0], points[:size, 1], s=max(2, 3000 / size),
                   c=level, cmap=cmap, vmin=0, vmax=max(1, level.max()))
        r = next(row[1] for row in table if row[0] == size)
        ax.set_title(f"first {size}: rho {r:.2f}")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("progressive weighted sample elimination: every power-of-two prefix "
                 "(colour: the prefix a sample joins)")
    fig.tight_layout()
    _atomic_write(path, lambda p: fig.savefig(p, dpi=100, format="png"))
    plt.close(fig)


def cmd_demo(args) -> None:
    from tqdm import tqdm

    out = Path(args.out)
    m = round(args.n * args.ratio)
    with tqdm(total=4, desc="demo", unit="step", disable=None) as bar:
        rng = np.random.default_rng(args.seed)
        source = rng.random((m, 2))
        order = eliminate(source, args.n, progressive=True)
        points = source[order]
        bar.update()
        table = prefix_table(source, order)
        shuffled = prefix_table(source, rng.permutation(order))
        bar.update()
        plot_progressive(out / "demo_points.png", points, table)
        bar.update()
        s = power_spectrum(points, 128)
        plot_spectrum(out / "demo_spectrum.png", s,
                      f"{args.n} samples from {m} (M/N = {args.ratio:g})")
        save_points(out / "demo_points.npy", points)
        bar.update()
    print(f"Progressive 2D set: {args.n} samples from {m} random ones (tiled, beta 0.65)")
    print(f"{'prefix':>7} {'rho':>6} {'rho_hat':>8} | random order: {'rho':>6} {'rho_hat':>8}")
    for (size, r, rh), (_, rr, rrh) in zip(table, shuffled):
        print(f"{size:>7} {r:6.3f} {rh:8.3f} | {'':14}{rr:6.3f} {rrh:8.3f}")
    print(f"wrote {out / 'demo_points.png'}, {out / 'demo_spectrum.png'}, "
          f"{out / 'demo_points.npy'}")


# ---------------------------------------------------------------------------------- bench

#: name: (description, dims, n, M, sets, tiling, progressive, repeats, target s, goal s)
BENCH_CASES = {
    "2d-100k": ("2D tiled, N = 100K from 300K", 2, 100_000, 300_000, 0, True, False, 5, 0.4, 0.17),
    "2d-1m": ("2D tiled, N = 1M from 3M", 2, 1_000_000, 3_000_000, 0, True, False, 2, 6.0, 2.5),
    "6d-10k": ("6D untiled, N = 10K from 30K", 6, 10_000, 30_000, 0, False, False, 3, 1.0, None),
    "batch": ("4096 progressive 2D sets, 64 from 320", 2, 64, 320, 4096, True, True, 3, 1.0,
              None),
}
QUICK_CASES = {
    "2d-100k": ("2D tiled, N = 10K from 30K (quick)", 2, 10_000, 30_000, 0, True, False, 2,
                None, None),
    "6d-10k": ("6D untiled, N = 1K from 3K (quick)", 6, 1_000, 3_000, 0, False, False, 2, None,
               None),
    "batch": ("64 progressive 2D sets, 64 from 320 (quick)", 2, 64, 320, 64, True, True, 2,
              None, None),
}


def bench_case(dims, n, m, sets, tiling, progressive, repeats, seed=0) -> dict:
    """Time one case in this process: warm (compiled) best of ``repeats``; peak RSS."""
    import resource

    rng = np.random.default_rng(seed)
    shape = (sets, m, dims) if sets else (m, dims)
    eliminate(rng.random(shape[:-2] + (min(m, 2000), dims)), max(1, min(n, 500)),
              tiling=tiling, progressive=progressive)  # compile / load the kernels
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
        raise CliError(f"benchmark subprocess failed:\n{proc.stderr.strip()}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def cmd_bench(args) -> None:
    from tqdm import tqdm

    cases = QUICK_CASES if args.quick else BENCH_CASES
    results = {}
    with tqdm(total=len(cases) + 1, desc="bench", unit="case", disable=None) as bar:
        bar.set_postfix_str("yardstick")
        results["yardstick"] = _run_subprocess(
            "import json; from sampler.cli import bench_yardstick; "
            "print(json.dumps({'best': bench_yardstick()}))")
        bar.update()
        for name, (_, dims, n, m, sets, tiling, progressive, repeats, *_rest) in cases.items():
            bar.set_postfix_str(name)
            results[name] = _run_subprocess(
                "import json; from sampler.cli import bench_case; print(json.dumps(bench_case("
                f"{dims}, {n}, {m}, {sets}, {tiling}, {progressive}, {repeats})))")
            bar.update()
    table = bench_table(cases, results)
    print(table)
    if args.out:
        _atomic_write(Path(args.out), lambda p: p.write_text(table + "\n"))
    if args.json:
        _atomic_write(Path(args.json), lambda p: p.write_text(json.dumps(results, indent=1)))


def bench_table(cases, results) -> str:
    import numba
    import platform

    lines = [
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"{numba.get_num_threads()} numba threads. Yardstick, scipy cKDTree build + "
        f"query_pairs(2 r_max) on 300K 2D points: {results['yardstick']['best']:.3f} s "
        "(0.27 s measured on this machine kind when it was quiet).",
        "",
        "| case | best of runs (s) | all runs (s) | target / goal (s) | peak RSS (MB) |",
        "|---|---|---|---|---|",
    ]
    for name, (label, *_, target, goal) in cases.items():
        r = results[name]
        limits = " / ".join("-" if v is None else f"{v:g}" for v in (target, goal))
        lines.append(f"| {label} | {r['best']:.3f} | "
                     + ", ".join(f"{t:.3f}" for t in r["times"])
                     + f" | {limits} | {r['peak_rss_mb']:.0f} (before: {r['rss_before_mb']:.0f})"
                     " |")
    return "\n".join(lines)


# -------------------------------------------------------------------------------- figures


def cmd_figures(args) -> None:
    from . import figures

    figures.run(args.out, quick=args.quick)


# ----------------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m sampler",
        description="Weighted sample elimination (Yuksel 2015): Poisson disk sets.")
    sub = parser.add_subparsers(dest="command", required=True)

    g = sub.add_parser("generate", help="generate a Poisson disk set from uniform random input")
    g.add_argument("--dims", type=int, required=True, help="dimension D")
    g.add_argument("--n", type=int, required=True, help="number of output samples N")
    g.add_argument("--ratio", type=float, required=True, help="input size ratio M/N (> 1)")
    g.add_argument("--progressive", action="store_true", help="progressive output order")
    g.add_argument("--no-tiling", action="store_true", help="plain (not toroidal) distances")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--out", required=True, help="output file, .npy or .csv")
    g.set_defaults(run=cmd_generate)

    s = sub.add_parser("stats", help="rho, rho_hat and the power spectrum of a point file")
    s.add_argument("points", help=".npy or .csv file of an (N, D) array in the unit cube")
    s.add_argument("--spectrum", help="write the power spectrum picture (PNG, 2D only)")
    s.add_argument("--res", type=int, default=256, help="spectrum resolution (frequencies)")
    s.add_argument("--no-tiling", action="store_true", help="plain (not toroidal) distances")
    s.set_defaults(run=cmd_stats)

    b = sub.add_parser("bench", help="the speed benchmark (issue 2, section 5)")
    b.add_argument("--quick", action="store_true", help="small cases only (seconds)")
    b.add_argument("--out", help="also write the Markdown table here")
    b.add_argument("--json", help="also write the raw timings here")
    b.set_defaults(run=cmd_bench)

    d = sub.add_parser("demo", help="a progressive 2D set: prefix statistics and pictures")
    d.add_argument("--out", default="results/demo", help="output folder")
    d.add_argument("--n", type=int, default=1024, help="number of samples")
    d.add_argument("--ratio", type=float, default=5.0, help="input size ratio M/N")
    d.add_argument("--seed", type=int, default=0)
    d.set_defaults(run=cmd_demo)

    f = sub.add_parser("figures", help="regenerate the paper's point-set figures")
    f.add_argument("--out", default="results/figures", help="output folder")
    f.add_argument("--quick", action="store_true", help="few trials (about 2 minutes)")
    f.set_defaults(run=cmd_figures)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.run(args)
    except (CliError, ValueError, TypeError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0
