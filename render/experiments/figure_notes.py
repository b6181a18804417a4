"""The README of the figures folder (:func:`notes`): what each figure shows, with every
statement about the paper checked against the numbers (:mod:`.verdicts`) under the criteria
and tolerances below."""

from __future__ import annotations

import os

import numpy as np

from sampler import r_max

from .verdicts import agrees, claim, compare

__all__ = ["CPP_FIG6", "PAPER_TABLE1", "notes"]

#: Table 1 of the paper (samples per second, one thread, Xeon X5690), for the notes.
PAPER_TABLE1 = {
    2: (100e3, 91e3, 75e3, 43e3), 3: (55e3, 46e3, 38e3, 21e3), 4: (23e3, 16e3, 23e3, 6.5e3),
    5: (11e3, 6.4e3, 4.4e3, 2.1e3), 6: (5.9e3, 2.7e3, 1.5e3, 640), 7: (3.8e3, 1.3e3, 560, 210),
    8: (3.3e3, 590, 230, 80),
}


def _thousands(rate: float) -> str:
    """A rate in thousands with two significant digits below 10K (``0.45K``), else whole."""
    return f"{rate / 1e3:.0f}K" if rate >= 1e4 else f"{rate / 1e3:.2g}K"


def _paper_exponent(dim: int) -> float:
    """The exponent of time against N fitted to the paper's Table 1 (N >= 10K, as ours)."""
    ns = np.array([1e4, 1e5, 1e6])
    return float(np.polyfit(np.log(ns), np.log(ns / np.array(PAPER_TABLE1[dim][1:])), 1)[0])


#: Fig. 6 at M/N = 4 from the single-threaded C++ implementation of the paper:
#: (beta, quantity) -> value.
CPP_FIG6 = {("beta=0.65", "rho"): 0.678, ("beta=0.65", "rho_hat"): 0.777,
            ("beta=0", "rho"): 0.630, ("beta=0", "rho_hat"): 0.747}
#: Tolerances of the checks against the paper (absolute, in the quantity's units): the
#: trial counts leave about 0.002 of noise on mean radius ratios, 0.2 points on Fig. 3's drop.
RHO_TOLERANCE = 0.01
#: Fig. 3: the drop's tolerance in percentage points, against the paper's "about 2%".
DROP_TOLERANCE = 1.0
#: Fig. 3: relative tolerance of elimination's rho_hat against dart throwing's.
DART_TOLERANCE = 0.005
#: Fig. 7: a mean radius ratio falling by more than this between neighbouring M/N falls.
MONOTONE_TOLERANCE = 0.005
#: Fig. 10: a set with a Poisson disk radius ratio rho at least this is a Poisson disk set
#: (random points are far below it: rho 0.06 for 128 samples, Fig. 6 at M/N = 1).
POISSON_RHO = 0.5
#: Growth of a radius ratio between M/N = 4 and 10 below which a curve counts as flat.
FLAT_GROWTH = 0.02
#: Relative tolerance when two spectra or radius ratios are compared.
SPECTRUM_TOLERANCE = 0.05
#: Fig. 12: a count-density correlation at least this high means the selection follows the map.
FOLLOWS_MAP = 0.9
#: Table 1: a fitted exponent of time against N up to this counts as near N log N (log N
#: adds about 0.1 to 0.2 to the exponent between 10K and 1M samples).
NLOGN_EXPONENT = 1.3
#: Fig. 13: "white" at high frequencies means a mean power within this of 1; "piled up" at
#: low frequencies means at least LOW_PILE.
WHITE_TOLERANCE = 0.2
LOW_PILE = 2.0


def _fig5_check(f5: dict) -> str:
    """The paper's Fig. 5 observation, from the curves: low-frequency dip and peak per beta."""
    ratios = list(f5["ratios"])
    low, peak = {}, {}
    for beta in ("beta=0", "beta=0.65"):
        curves = list(f5[beta].values())  # in the order of ratios
        low[beta] = [float(np.mean(c[:7])) for c in curves]  # |k| = 1 .. 7
        peak[beta] = [float(np.max(c)) for c in curves]
    grows = all(low[b][-1] < low[b][0] and peak[b][-1] > peak[b][0] for b in low)
    stronger = compare(peak["beta=0.65"][-1], peak["beta=0"][-1], tolerance=SPECTRUM_TOLERANCE,
                       lower_is_better=False, subject="beta = 0.65", against="beta = 0",
                       quantity=f"the peak at M/N = {ratios[-1]:g}", fmt=".2f")
    evidence = "; ".join(
        f"{b.replace('=', ' = ')}: mean power at |k| < 8 from {low[b][0]:.2f} (M/N = "
        f"{ratios[0]:g}) to {low[b][-1]:.2f} (M/N = {ratios[-1]:g}), peak from "
        f"{peak[b][0]:.2f} to {peak[b][-1]:.2f}" for b in low)
    return (claim("the low-frequency dip and the peak near the ring grow with M/N", grows,
                  evidence) + " " + stronger.sentence)


def _fig6_check(f6: dict) -> str:
    """Fig. 6 at M/N = 4 against the C++ implementation, and the growth from 4 to 10."""
    i4, i10 = f6["ratios"].index(4), len(f6["ratios"]) - 1
    parts = [agrees(f6[beta][q][i4], value, tolerance=RHO_TOLERANCE,
                    what=f"{beta.replace('=', ' = ')} {q} at M/N = 4",
                    source="the C++ implementation", fmt=".3f")
             for (beta, q), value in CPP_FIG6.items()]
    growth = {b: f6[b]["rho"][i10] - f6[b]["rho"][i4] for b in ("beta=0", "beta=0.65")}
    parts.append(claim(
        "without weight limiting rho flattens beyond M/N = 4 while with it rho keeps growing",
        growth["beta=0"] < FLAT_GROWTH <= growth["beta=0.65"],
        f"rho grows by {growth['beta=0']:.3f} (beta = 0) and {growth['beta=0.65']:.3f} "
        f"(beta = 0.65) from M/N = 4 to {f6['ratios'][i10]:g}; a growth under {FLAT_GROWTH:g} "
        "counts as flat"))
    return " ".join(parts)


def _fig7_check(f7: dict) -> str:
    """Fig. 7: rho_hat non-decreasing in M/N per dimension; 2D-3D against higher dimensions."""
    ratios = list(f7["ratios"])
    curves = {d: f7[f"{d}D"]["rho_hat"] for d in range(2, 11)}
    falling = {d: c for d, c in curves.items()
               if any(b < a - MONOTONE_TOLERANCE for a, b in zip(c, c[1:]))}
    evidence = (f"rho_hat never falls by more than {MONOTONE_TOLERANCE:g} from one M/N to the "
                f"next in {len(curves) - len(falling)} of {len(curves)} dimensions")
    if falling:
        evidence += "; it peaks and falls in " + ", ".join(
            f"{d}D (peak {max(c):.3f} at M/N = {ratios[c.index(max(c))]:g}, {c[-1]:.3f} at "
            f"{ratios[-1]:g})" for d, c in falling.items())
    last = {d: c[-1] for d, c in curves.items()}
    lower = max(last[d] for d in range(4, 11)) < min(last[2], last[3])
    return (claim("rho_hat grows with M/N in every dimension", not falling, evidence) + " "
            + claim("beyond 3D the ratios read lower (eq. (3) overestimates r_max there)", lower,
                    f"rho_hat at M/N = {ratios[-1]:g}: "
                    + ", ".join(f"{d}D {v:.3f}" for d, v in last.items())))


def notes(results: dict) -> str:
    """The README of the figures folder from the numbers of every part (``figures.json``)."""
    lines = ["# The paper's point-set figures, regenerated", "",
             "Made by `python -m render figures` (trial counts are on every plot and below). "
             "All sets are tiled (toroidal) in the unit square or cube.", ""]
    for section in (_fig3_section, _fig5_section, _fig6_section, _fig7_section, _fig10_section,
                    _fig12_section, _fig13_section, _table1_section):
        lines += section(results)
    return "\n".join(lines)


def _fig3_section(results: dict) -> list[str]:
    f3 = results["fig3"]
    dart, elim = f3["dart throwing"], f3["elimination beta=0.65"]
    drop = 100 * (1 - dart["rho_hat"] / elim["rho_hat"])
    return [
        "## Fig. 3: dart throwing vs elimination (`fig03_dart_vs_elimination.png`)",
        f"{f3['trials']} trials of 1000 samples from 4000. Mean rho / rho_hat: "
        f"dart throwing {dart['rho']:.3f} / {dart['rho_hat']:.3f} "
        f"({dart['trials']} successful runs, {f3['dart_failures']} failed to place 1000), "
        f"elimination beta=0 {f3['elimination beta=0']['rho']:.3f} / "
        f"{f3['elimination beta=0']['rho_hat']:.3f}, beta=0.65 {elim['rho']:.3f} / "
        f"{elim['rho_hat']:.3f}. "
        + agrees(drop, 2.0, tolerance=DROP_TOLERANCE, fmt=".1f",
                 what="The drop in rho_hat of dart throwing at the same r (in %)") + " "
        + compare(elim["rho_hat"], dart["rho_hat"], tolerance=DART_TOLERANCE,
                  lower_is_better=False, subject="Elimination (beta = 0.65)",
                  against="dart throwing", quantity="rho_hat").sentence,
        ""]


def _fig5_section(results: dict) -> list[str]:
    return ["## Fig. 5: radially averaged spectra against M/N (`fig05_radial_spectra.png`)",
            f"{results['fig5']['trials']} trials per curve. M/N = 1 is white noise (flat at 1). "
            + _fig5_check(results["fig5"]), ""]


def _fig6_section(results: dict) -> list[str]:
    f6 = results["fig6"]
    return ["## Fig. 6: rho and rho_hat against M/N, 2D (`fig06_rho_2d.png`)",
            f"{f6['trials']} trials of 128 samples, against the single-threaded C++ "
            "implementation of the paper. " + _fig6_check(f6), ""]


def _fig7_section(results: dict) -> list[str]:
    return ["## Fig. 7: 2D to 10D (`fig07_rho_dimensions.png`)",
            f"{results['fig7']['trials']} trials of 128 samples per point. "
            + _fig7_check(results["fig7"]), ""]


def _fig10_section(results: dict) -> list[str]:
    prefixes = results["fig10"]["prefixes"]
    return ["## Fig. 10: a progressive sequence (`fig10_progressive.png`)",
            "Prefixes of one set of 1000 from 3000 (rho per prefix: "
            + ", ".join(f"{k}: {v['rho']:.2f}" for k, v in prefixes.items())
            + "). " + claim("every prefix at a stage size is itself a Poisson disk set",
                            min(v["rho"] for v in prefixes.values()) >= POISSON_RHO,
                            f"criterion: rho >= {POISSON_RHO:g} for every prefix"), ""]


def _fig12_section(results: dict) -> list[str]:
    correlations = {k: results["fig12"][k]["count_density_correlation"]
                    for k in ("uniform", "rejection", "jittered")}
    lowest, highest = min(correlations.values()), max(correlations.values())
    return [
        "## Fig. 12: importance sampling (`fig12_importance.png`)",
        "4000 of 20000 samples, beta = 0, r_max = 3 r_max,2, dhat_ij = d_ij (3 - 2 I_i), on a "
        "procedural grey image I (dark = dense). Correlation between the sample count and the "
        "target density 1 - I over 16 x 16 cells: "
        + ", ".join(f"{k} {v:.2f}" for k, v in correlations.items()) + ". "
        + claim("the selection follows the map", lowest >= FOLLOWS_MAP,
                f"the lowest correlation is {lowest:.2f} (criterion: >= {FOLLOWS_MAP:g}); "
                f"between inputs it differs by {highest - lowest:.2f}"),
        ""]


def _fig13_section(results: dict) -> list[str]:
    f13 = results["fig13"]
    low, high = f13["low_frequency_power"], f13["high_frequency_power"]
    return [
        "## Fig. 13: magenta noise (`fig13_magenta.png`)",
        f"{f13['trials']} trials, 1000 of 3000, w_ij = d_max / d_ij - 3 (negative weights run "
        f"on the exact sequential path). Mean radial power at |k| < 8: {low:.2f}, at "
        f"|k| >= 40: {high:.2f}. "
        + claim("the negative weights of mid-range pairs keep clusters together, so power "
                "piles up at low frequencies and is white at high ones (the opposite of blue "
                "noise)", low >= LOW_PILE and abs(high - 1.0) <= WHITE_TOLERANCE,
                f"criteria: low-frequency power >= {LOW_PILE:g}, high-frequency power within "
                f"{WHITE_TOLERANCE:g} of 1"),
        ""]


def _table1_section(results: dict) -> list[str]:
    """Table 1 against the paper's, and the scaling of time with N."""
    t1 = results["table1"]
    rates = t1["samples_per_second"]
    lines = [
        "## Table 1 / Fig. 14: samples per second, M = 3N (`fig14_timing.png`)",
        f"This machine, {os.cpu_count()} cores, the data-parallel exact path; the paper: one "
        "thread of a Xeon X5690. Cells marked - were skipped (predicted over the time budget"
        + (f" of {t1['budget_s']:g} s per cell" if "budget_s" in t1 else "") + ").",
        "",
        "| N | " + " | ".join(f"{d}D ours / paper" for d in rates) + " |",
        "|---|" + "---|" * len(rates),
    ]
    slower = []
    for col, n in enumerate(next(iter(rates.values()))):
        cells = []
        for dim, row in rates.items():
            ours, paper = row[n], PAPER_TABLE1[int(dim)][col]
            cells.append(("-" if ours is None else _thousands(ours)) + f" / {paper / 1e3:g}K")
            if ours is not None and ours < paper:
                slower.append(f"{dim}D N = {int(n):,}")
        lines.append(f"| {int(n):,} | " + " | ".join(cells) + " |")
    return lines + ["", _scaling(t1) + " Against the paper's single thread, this machine's "
                    "data-parallel path is " + (("slower at " + ", ".join(slower) + ".")
                                                if slower else "faster everywhere."), ""]


def _scaling(t1: dict) -> str:
    """The fitted exponents of time against N, checked against near N log N; where steeper,
    why (d_max against the period) and the paper's own exponents there."""
    exponents = {int(d): e for d, e in t1["exponents"].items() if e}
    near = [d for d, e in exponents.items() if e <= NLOGN_EXPONENT]
    steep = [d for d, e in exponents.items() if e > NLOGN_EXPONENT]
    text = ("Fitted exponents of time against N (N >= 10K): "
            + ", ".join(f"{d}D {e:.2f}" for d, e in exponents.items()) + ". "
            + claim("the elimination time grows near N log N", not steep,
                    f"an exponent up to {NLOGN_EXPONENT:g} counts as near N log N between "
                    "10K and 1M samples; it is in "
                    + (", ".join(f"{d}D" for d in near) or "no dimension")
                    + (", not in " + ", ".join(f"{d}D" for d in steep) if steep else "")))
    if not steep:
        return text
    return (text + " Where it is steeper, d_max is a large share of the unit period at these N "
            "(" + ", ".join(f"{2 * r_max(d, 10_000):.2f} in {d}D" for d in steep)
            + " at N = 10K), so a sample's search box spans most of every axis and the k-d "
            "tree prunes few leaves: the neighbour search does close to N^2 work until d_max "
            "is small against the period. The paper's own rates fall as steeply there "
            "(exponents " + ", ".join(f"{d}D {_paper_exponent(d):.2f}" for d in steep) + ").")
