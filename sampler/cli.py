"""Command line: ``python -m sampler {generate, stats, demo}``.

    python -m sampler generate --dims D --n N --ratio R [--progressive] [--seed S] --out F.npy|F.csv
    python -m sampler stats F.npy [--spectrum F.png]
    python -m sampler demo [--out DIR]

The benchmark and the paper's figures are experiments: ``python -m render {bench, figures}``.

Errors print a message on stderr and exit with status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from . import eliminate, power_spectrum, r_max, rho
from .files import atomic_path


class CliError(Exception):
    """A user error: printed without a traceback, exit status 2."""


def steps(total: int, desc: str):
    """A tqdm progress bar of ``total`` steps where tqdm is installed (it is optional: the
    library needs only numpy, scipy and numba), else a silent stand-in with ``update()``."""
    try:
        from tqdm import tqdm
    except ImportError:
        return contextlib.nullcontext(SimpleNamespace(update=lambda n=1: None))
    return tqdm(total=total, desc=desc, unit="step", disable=None)


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend; a CliError naming the package if missing."""
    try:
        import matplotlib
    except ImportError:
        raise CliError("pictures need matplotlib (pip install matplotlib)") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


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


#: Bytes per candidate that an elimination needs at least besides its points: a floor below
#: the neighbour graph's share in 2D, which grows with the dimension (docs/algorithm.md,
#: "Command line").
MIN_BYTES_PER_CANDIDATE = 128


def physical_memory() -> int | None:
    """Bytes of physical memory, or ``None`` where the system does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def check_memory(m: int, dims: int, memory: int | None) -> None:
    """Refuse, before allocating anything, an elimination of ``m`` candidates in ``dims``
    dimensions whose smallest possible working set exceeds ``memory`` bytes."""
    need = m * (8 * dims + MIN_BYTES_PER_CANDIDATE)
    if memory is not None and need > memory:
        raise CliError(f"{m} candidates in {dims}D need at least {need / 2**30:,.0f} GiB of "
                       f"memory, more than the {memory / 2**30:,.0f} GiB here: use a smaller "
                       f"--n or --ratio")


def cmd_generate(args) -> None:
    if args.dims < 1 or args.n < 1:
        raise CliError("--dims and --n must be positive")
    if not args.ratio > 1:
        raise CliError(f"--ratio must be > 1 (M = ratio * n input samples), got {args.ratio}")
    m = max(args.n + 1, round(args.n * args.ratio))
    check_memory(m, args.dims, physical_memory())
    with steps(3, "generate") as bar:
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
    plt = pyplot()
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
    plt = pyplot()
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
    out = Path(args.out)
    m = round(args.n * args.ratio)
    check_memory(m, 2, physical_memory())
    with steps(4, "demo") as bar:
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

    d = sub.add_parser("demo", help="a progressive 2D set: prefix statistics and pictures")
    d.add_argument("--out", default="results/demo", help="output folder")
    d.add_argument("--n", type=int, default=1024, help="number of samples")
    d.add_argument("--ratio", type=float, default=5.0, help="input size ratio M/N")
    d.add_argument("--seed", type=int, default=0)
    d.set_defaults(run=cmd_demo)

    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.run(args)
    except (CliError, ValueError, TypeError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except MemoryError:
        print("error: out of memory: use a smaller --n or --ratio", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return 0
