"""The paper's point-set figures, regenerated from this library (Yuksel 2015, Sec. 3-5).

``python -m render figures [--out results/figures] [--quick] [--only NAME ...]
[--budget SECONDS]`` runs every function below (or the named ones, the others' numbers read
from the folder's ``figures.json``) and writes PNGs, ``figures.json`` (every number plotted)
and a ``README.md`` that states what each figure shows and how it compares with the paper
(:mod:`.figure_notes`).
Each function takes a :class:`numpy.random.Generator`, a trial count and the output folder,
and returns the numbers it plotted; the trial count is printed on every plot.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from sampler import eliminate, power_spectrum, r_max, rho
from sampler.dart import dart_throwing
from sampler.files import atomic_path

from .figure_notes import notes

__all__ = ["TABLE1_BUDGET_S", "TABLE1_GROWTH", "TABLE1_REPEATS", "TABLE1_REPEAT_BELOW_S",
           "TRIALS", "density_image", "density_weight", "fig10_progressive", "fig12_importance",
           "fig13_magenta", "fig3_dart_throwing", "fig5_radial_spectra", "fig6_rho_2d",
           "fig7_rho_dimensions", "magenta_weight", "run", "table1_timing"]

#: Table 1's default time budget: a cell predicted (from the previous N) to take longer is
#: skipped.
TABLE1_BUDGET_S = 60.0
#: Table 1: a cell whose first call takes less than this many seconds is timed as the best of
#: TABLE1_REPEATS calls, so that a one-off (the first call's cache loads, a burst of load on a
#: shared machine) does not stand for the code's speed.
TABLE1_REPEAT_BELOW_S = 1.0
TABLE1_REPEATS = 3
#: Table 1: a cell's time predicted from the previous one's, of ten times fewer samples: ten
#: times the work, and 30% more for the log N of the neighbour search.
TABLE1_GROWTH = 10 * 1.3
#: Trials per figure: (default, --quick).
TRIALS = {
    "fig3": (50, 4), "fig5": (20, 2), "fig6": (200, 10), "fig7": (100, 5), "fig12": (1, 1),
    "fig13": (20, 2),
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> str:
    """Write a figure atomically (temp name, then rename) and close it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    _pyplot().close(fig)
    return path.name


def _spectrum_image(ax, power: np.ndarray, title: str) -> None:
    """A periodogram as the paper shows it: DC in the centre, intensities scaled (here by 1/2)."""
    shown = power.copy()
    c = len(shown) // 2
    shown[c, c] = 0.0  # the DC peak (= N) would swamp the scale
    ax.imshow(np.clip(shown.T / 2.0, 0, 1), cmap="gray", origin="lower", interpolation="nearest")
    ax.set_title(title, fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])


def _points(ax, pts: np.ndarray, title: str, size: float = 2.0, color="k") -> None:
    ax.scatter(pts[:, 0], pts[:, 1], s=size, c=color, linewidths=0)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=9)


def fig3_dart_throwing(rng: np.random.Generator, trials: int, out: Path) -> dict:
    """Fig. 3: dart throwing at the same r against elimination with beta = 0 and 0.65.

    Per trial: 1000 samples eliminated from 4000 random ones (both betas); dart throwing gets
    the beta = 0.65 result's r and up to 200 N random darts; trials where it keeps fewer than
    1000 samples are counted as failures and left out, as in the paper.
    """
    n, m, res = 1000, 4000, 128
    rows = {"dart throwing": [], "elimination beta=0": [], "elimination beta=0.65": []}
    power = {name: np.zeros((res, res)) for name in rows}
    failures = 0
    for _ in range(trials):
        x = rng.random((m, 2))
        for beta in (0.0, 0.65):
            pts = x[eliminate(x, n, beta=beta)]
            name = f"elimination beta={beta:g}"
            rows[name].append(rho(pts))
            power[name] += power_spectrum(pts, res).power
        r = rows["elimination beta=0.65"][-1][0] * r_max(2, n)
        darts = rng.random((200 * n, 2))
        kept = dart_throwing(darts, r, n=n)
        if len(kept) < n:
            failures += 1
            continue
        rows["dart throwing"].append(rho(darts[kept]))
        power["dart throwing"] += power_spectrum(darts[kept], res).power
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.6))
    result = {"trials": trials, "dart_failures": failures, "n": n, "m": m}
    for ax, (name, values) in zip(axes, rows.items()):
        values = np.array(values)
        mean_rho, mean_hat = values.mean(axis=0)
        result[name] = {"rho": mean_rho, "rho_hat": mean_hat, "trials": len(values)}
        _spectrum_image(ax, power[name] / len(values),
                        f"{name}\nrho={mean_rho:.3f}  rho_hat={mean_hat:.3f}")
    fig.suptitle(f"Fig. 3: {n} samples, elimination from {m}; mean of {trials} trials "
                 f"(dart throwing: {trials - failures} successful)", fontsize=10)
    result["png"] = _save(fig, out / "fig03_dart_vs_elimination.png")
    return result


def _selected(x: np.ndarray, n: int, beta: float) -> np.ndarray:
    """The ``n`` samples elimination keeps of each set in ``x`` (K, M, D); all if M = n."""
    if x.shape[1] == n:
        return x
    return np.take_along_axis(x, eliminate(x, n, beta=beta)[:, :, None], axis=1)


def fig5_radial_spectra(rng: np.random.Generator, trials: int, out: Path) -> dict:
    """Fig. 5: radially averaged power of 1000 samples for M/N = 1 ... 5, beta = 0 and 0.65."""
    n, res = 1000, 128
    ratios = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    result = {"trials": trials, "n": n, "ratios": ratios}
    for ax, beta in zip(axes, (0.0, 0.65)):
        curves = {}
        for ratio in ratios:
            m = int(round(ratio * n))
            x = rng.random((trials, m, 2))
            pts = _selected(x, n, beta)
            spectrum = power_spectrum(pts, res)
            curves[ratio] = spectrum.radial_power[1:].tolist()
            ax.plot(spectrum.radius[1:], spectrum.radial_power[1:], label=f"M/N = {ratio:g}")
        result[f"beta={beta:g}"] = curves
        ax.axhline(1.0, color="0.7", lw=0.8)
        ax.set_title(f"beta = {beta:g}", fontsize=10)
        ax.set_xlabel("frequency |k|")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("radially averaged power")
    fig.suptitle(f"Fig. 5: {n} samples, mean of {trials} trials per curve", fontsize=10)
    result["png"] = _save(fig, out / "fig05_radial_spectra.png")
    return result


def _rho_curve(rng, trials, n, dim, ratios, beta) -> np.ndarray:
    """Mean (rho, rho_hat) of ``trials`` tiled sets of ``n`` from ``ratio * n``, per ratio."""
    means = []
    for ratio in ratios:
        m = int(round(ratio * n))
        x = rng.random((trials, m, dim))
        pts = _selected(x, n, beta)
        means.append(np.mean(rho(pts), axis=1))
    return np.array(means)


def fig6_rho_2d(rng: np.random.Generator, trials: int, out: Path) -> dict:
    """Fig. 6: rho and rho_hat of 128 samples in 2D against M/N, beta = 0 and 0.65."""
    ratios = (1.0, 1.5, 2, 3, 4, 5, 6, 8, 10)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    result = {"trials": trials, "n": 128, "ratios": ratios}
    for beta, style in ((0.0, "--"), (0.65, "-")):
        curve = _rho_curve(rng, trials, 128, 2, ratios, beta)
        result[f"beta={beta:g}"] = {"rho": curve[:, 0].tolist(), "rho_hat": curve[:, 1].tolist()}
        ax.plot(ratios, curve[:, 1], "o" + style, label=f"rho_hat, beta={beta:g}")
        ax.plot(ratios, curve[:, 0], "s" + style, label=f"rho, beta={beta:g}")
    ax.set_xlabel("M / N")
    ax.set_ylabel("radius ratio")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 6: 128 samples in 2D, mean of {trials} trials", fontsize=10)
    result["png"] = _save(fig, out / "fig06_rho_2d.png")
    return result


def fig7_rho_dimensions(rng: np.random.Generator, trials: int, out: Path) -> dict:
    """Fig. 7: rho and rho_hat of 128 samples in 2D to 10D against M/N (beta = 0.65)."""
    ratios = (1.0, 2, 3, 4, 5, 8)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    result = {"trials": trials, "n": 128, "ratios": ratios}
    for dim in range(2, 11):
        curve = _rho_curve(rng, trials, 128, dim, ratios, 0.65)
        result[f"{dim}D"] = {"rho": curve[:, 0].tolist(), "rho_hat": curve[:, 1].tolist()}
        axes[0].plot(ratios, curve[:, 1], "o-", label=f"{dim}D")
        axes[1].plot(ratios, curve[:, 0], "o-", label=f"{dim}D")
    for ax, name in zip(axes, ("mean radius ratio rho_hat", "Poisson disk radius ratio rho")):
        ax.set_xlabel("M / N")
        ax.set_title(name, fontsize=10)
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle(f"Fig. 7: 128 tiled samples, beta = 0.65, mean of {trials} trials; r_max beyond"
                 " 3D is eq. (3)'s overestimate", fontsize=10)
    result["png"] = _save(fig, out / "fig07_rho_dimensions.png")
    return result


def fig10_progressive(rng: np.random.Generator, trials: int, out: Path) -> dict:
    """Fig. 10: prefixes of one progressive set of 1000 from 3000, with their rho."""
    x = rng.random((3000, 2))
    order = eliminate(x, 1000, progressive=True)
    sizes = (15, 31, 62, 125, 250, 500, 1000)
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(sizes), figsize=(2.2 * len(sizes), 2.6))
    result = {"n": 1000, "m": 3000, "prefixes": {}}
    for ax, size in zip(axes, sizes):
        r, r_hat = rho(x[order[:size]])
        result["prefixes"][size] = {"rho": r, "rho_hat": r_hat}
        _points(ax, x[order[:size]], f"{size} samples\nrho={r:.2f}", size=60.0 / math.sqrt(size))
    fig.suptitle("Fig. 10: one progressive sequence (prefixes of a single set)", fontsize=10)
    result["png"] = _save(fig, out / "fig10_progressive.png")
    return result


def density_image(res: int = 256) -> np.ndarray:
    """A procedural grey image in [0, 1] (indexed [ix, iy]): a lit sphere, a ring, a ramp.

    As in stippling, dark is dense: the target sample density is ``1 - I``.
    """
    u = (np.arange(res) + 0.5) / res
    x, y = np.meshgrid(u, u, indexing="ij")
    r2 = ((x - 0.38) ** 2 + (y - 0.58) ** 2) / 0.28**2
    sphere = np.where(r2 < 1, np.sqrt(np.clip(1 - r2, 0, 1)) * (0.55 + 0.45 * (x < 0.45)), 0)
    ring = np.exp(-((np.hypot(x - 0.75, y - 0.25) - 0.15) / 0.03) ** 2)
    return np.clip(np.maximum(sphere, ring) + 0.15 * y, 0.0, 1.0)


def density_weight(image: np.ndarray, points: np.ndarray, alpha: float = 8.0) -> Callable:
    """Sec. 5.2's pair weight: ``dhat_ij = d_ij (3 - 2 I(x_i))``, eq. (1) on ``dhat``.

    Non-symmetric: the intensity at the receiving sample ``i`` scales the distance. Bright
    samples (I = 1) see their neighbours at their true distance, dark ones (I = 0) at three
    times it, so dark samples carry smaller weights and survive: the output density grows
    with ``1 - I``. ``points`` are the (M, 2) samples the flat
    indices refer to.
    """
    res = image.shape[0]
    cell = np.clip((points * res).astype(np.int64), 0, res - 1)
    scale = 3.0 - 2.0 * image[cell[:, 0], cell[:, 1]]

    def weight(d, i, j, d_max):
        dhat = np.minimum(d * scale[i], d_max)
        return (1.0 - dhat / d_max) ** alpha

    return weight


def fig12_importance(rng: np.random.Generator, trials: int, out: Path) -> dict:
    """Fig. 12: 4000 samples selected from 20000 by a density map (beta = 0, r_max = 3 r_max,2).

    Inputs: uniform random, rejection-sampled from the density, and jittered (one sample in
    each cell of a 100 x 200 grid).
    """
    image = density_image()
    n, m = 4000, 20000
    uniform = rng.random((m, 2))
    accepted = np.empty((0, 2))
    while len(accepted) < m:  # rejection sampling of the density
        cand = rng.random((m, 2))
        cell = np.clip((cand * len(image)).astype(np.int64), 0, len(image) - 1)
        keep = rng.random(m) < 1.0 - image[cell[:, 0], cell[:, 1]]
        accepted = np.concatenate([accepted, cand[keep]])
    gx, gy = np.meshgrid(np.arange(100), np.arange(200), indexing="ij")
    jittered = np.stack([(gx.ravel() + rng.random(m)) / 100, (gy.ravel() + rng.random(m)) / 200],
                        axis=1)
    inputs = {"uniform": uniform, "rejection": accepted[:m], "jittered": jittered}
    d_max = 2.0 * 3.0 * r_max(2, n)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.5))
    axes[0].imshow(image.T, cmap="gray", origin="lower", extent=(0, 1, 0, 1))
    axes[0].set_title("image I (density 1 - I)", fontsize=9)
    axes[0].set_xticks([])
    axes[0].set_yticks([])
    result = {"n": n, "m": m, "d_max": d_max}
    for ax, (name, x) in zip(axes[1:], inputs.items()):
        x = np.clip(x, 0.0, 1.0)
        sel = x[eliminate(x, n, beta=0.0, d_max=d_max, weight=density_weight(image, x))]
        # How well the selection follows the map: correlation of local sample count and density.
        hist, _, _ = np.histogram2d(sel[:, 0], sel[:, 1], bins=16, range=((0, 1), (0, 1)))
        target = 1.0 - image.reshape(16, 16, 16, 16).mean(axis=(1, 3))
        corr = float(np.corrcoef(hist.ravel(), target.ravel())[0, 1])
        result[name] = {"count_density_correlation": corr}
        _points(ax, sel, f"{name} input: {n} of {m}\ncorr(count, density) = {corr:.2f}", 1.0)
    fig.suptitle("Fig. 12: importance sampling with the non-symmetric distance of Sec. 5.2",
                 fontsize=10)
    result["png"] = _save(fig, out / "fig12_importance.png")
    return result


def magenta_weight(d, i, j, d_max):
    """Fig. 13's weight ``w_ij = d_max / d_ij - 3``: negative for ``d_max / 3 < d < d_max``."""
    return d_max / np.maximum(d, 1e-12) - 3.0


def fig13_magenta(rng: np.random.Generator, trials: int, out: Path) -> dict:
    """Fig. 13: magenta noise, 1000 samples from 3000 with :func:`magenta_weight`."""
    n, m, res = 1000, 3000, 128
    power = np.zeros((res, res))
    radial = np.zeros(res // 2)
    example = None
    for _ in range(trials):
        x = rng.random((m, 2))
        pts = x[eliminate(x, n, beta=0.0, weight=magenta_weight)]
        spectrum = power_spectrum(pts, res)
        power += spectrum.power
        radial += spectrum.radial_power
        example = (x, pts) if example is None else example
    power /= trials
    radial /= trials
    plt = _pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4))
    _points(axes[0], example[0], f"input: {m} random", 1.0)
    _points(axes[1], example[1], f"magenta noise: {n}", 1.5)
    _spectrum_image(axes[2], power, f"average spectrum ({trials} trials)")
    axes[3].plot(np.arange(1, res // 2), radial[1:])
    axes[3].axhline(1.0, color="0.7", lw=0.8)
    axes[3].set_xlabel("frequency |k|")
    axes[3].set_title("radially averaged power", fontsize=9)
    fig.suptitle("Fig. 13: magenta noise, w_ij = d_max / d_ij - 3", fontsize=10)
    low = float(radial[1:8].mean())
    return {"trials": trials, "n": n, "m": m, "low_frequency_power": low,
            "high_frequency_power": float(radial[40:].mean()),
            "png": _save(fig, out / "fig13_magenta.png")}


def table1_timing(rng: np.random.Generator, quick: bool, out: Path,
                  budget_s: float = TABLE1_BUDGET_S) -> dict:
    """Table 1 / Fig. 14: samples per second against N and dimension, M = 3N, tiled.

    Two warm-up calls per dimension (numba compilation), then one timed call per cell, the
    best of :data:`TABLE1_REPEATS` calls on new inputs where the first takes less than
    :data:`TABLE1_REPEAT_BELOW_S`; a cell is skipped (and reported so) when the previous N's
    time predicts more than ``budget_s``.
    """
    sizes = (1_000, 10_000, 100_000) if quick else (1_000, 10_000, 100_000, 1_000_000)
    dims = (2, 3) if quick else (2, 3, 4, 5, 6, 7, 8)
    seconds = _table1_seconds(rng, sizes, dims, budget_s)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.2))
    exponents = {}
    for dim in dims:
        ns = np.array([n for n in sizes if seconds[dim][n] is not None])
        ts = np.array([seconds[dim][n] for n in ns])
        fit = ns >= 10_000  # below, fixed per-call costs hide the scaling
        exponents[dim] = (float(np.polyfit(np.log(ns[fit]), np.log(ts[fit]), 1)[0])
                          if fit.sum() >= 2 else None)
        label = f"{dim}D" + (f" (slope {exponents[dim]:.2f})" if exponents[dim] else "")
        ax.loglog(ns, ts * 1e3, "o-", label=label)
    ax.set_xlabel("N (output samples), M = 3N")
    ax.set_ylabel("time (ms)")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 14: elimination time, {os.cpu_count()} cores, "
                 f"best of up to {TABLE1_REPEATS} calls per point", fontsize=10)
    table = {dim: {n: (None if t is None else n / t) for n, t in row.items()}
             for dim, row in seconds.items()}
    return {"seconds": seconds, "samples_per_second": table, "exponents": exponents,
            "budget_s": budget_s, "png": _save(fig, out / "fig14_timing.png")}


def _table1_seconds(rng: np.random.Generator, sizes: Sequence[int], dims: Sequence[int],
                    budget_s: float) -> dict[int, dict[int, float | None]]:
    """Seconds of each cell ``[dim][n]``; None for a cell whose predicted time, the previous
    N's times :data:`TABLE1_GROWTH`, exceeds ``budget_s`` (and every cell after it)."""
    seconds: dict[int, dict[int, float | None]] = {}
    for dim in dims:
        # Warm-up: small sets run one compiled call, a set of more than 16384 samples the
        # per-stage path; neither timed cell should load or compile kernels.
        eliminate(rng.random((300, dim)), 100)
        eliminate(rng.random((18_000, dim)), 6_000)
        seconds[dim] = {}
        previous = None
        for n in sizes:
            if previous is not None and previous * TABLE1_GROWTH > budget_s:
                seconds[dim][n] = None
                continue
            previous = seconds[dim][n] = _timed_cell(rng, n, dim)
    return seconds


def _timed_cell(rng: np.random.Generator, n: int, dim: int) -> float:
    """Seconds of ``eliminate`` of ``3 n`` uniform samples to ``n`` in ``dim`` dimensions:
    one call, or the best of :data:`TABLE1_REPEATS` on new inputs when the first is short."""
    best = math.inf
    for _ in range(TABLE1_REPEATS):
        x = rng.random((3 * n, dim))
        t0 = time.perf_counter()
        eliminate(x, n)
        best = min(best, time.perf_counter() - t0)
        if best >= TABLE1_REPEAT_BELOW_S:
            break
    return best


def run(out: Path | str = "results/figures", *, quick: bool = False, seed: int = 0,
        only: Sequence[str] | None = None, budget_s: float = TABLE1_BUDGET_S) -> dict:
    """Regenerate every figure into ``out``; returns all plotted numbers (also figures.json).

    ``only``: the names of the parts to run (``fig3`` ... ``fig13``, ``table1``); the numbers
    of the others come from ``out/figures.json``. Every part draws from one generator in
    order, so a part run alone gets other random inputs than in a full run. ``budget_s``: Table
    1's time budget per cell (:func:`table1_timing`).
    """
    from tqdm import tqdm

    if not budget_s > 0:
        raise ValueError(f"budget_s must be positive, got {budget_s}")
    out = Path(out)
    jobs = {
        "fig3": fig3_dart_throwing, "fig5": fig5_radial_spectra, "fig6": fig6_rho_2d,
        "fig7": fig7_rho_dimensions, "fig10": fig10_progressive, "fig12": fig12_importance,
        "fig13": fig13_magenta,
        "table1": lambda rng, _, out: table1_timing(rng, quick, out, budget_s),
    }
    names = list(jobs) if only is None else list(dict.fromkeys(only))
    unknown = [name for name in names if name not in jobs]
    if unknown:
        raise ValueError(f"unknown figure names {unknown}; the figures are {list(jobs)}")
    results = {}
    if len(names) < len(jobs):
        saved = out / "figures.json"
        if not saved.is_file():
            raise ValueError(f"running only {names} needs the other figures' numbers in "
                             f"{saved}, which does not exist")
        results = json.loads(saved.read_text())
        missing = [name for name in jobs if name not in names and name not in results]
        if missing:
            raise ValueError(f"{saved} lacks the numbers of {missing}: run them too")
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    with tqdm(total=len(names), desc="figures", unit="fig") as bar:
        for name in names:
            bar.set_postfix_str(name)
            results[name] = jobs[name](rng, TRIALS.get(name, (1, 1))[quick], out)
            bar.update()
    results = {name: results[name] for name in jobs}
    for path, text in ((out / "figures.json", json.dumps(results, indent=1, default=float)),
                       (out / "README.md", notes(results))):
        with atomic_path(path) as tmp:
            tmp.write_text(text)
    return results
