"""The equal-error comparison as a report: per scene a figure of error against cost and the
Markdown tables of costs at the targets, cost ratios and computed verdicts (the numbers are
:mod:`.equal_error`'s)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import styles, verdicts
from .common import save_figure
from .equal_error import (ADAPTIVE_RIVALS, AXES, BUDGET, METRICS, OURS, PAPER_BASELINE,
                          TARGET_SPPS, TOLERANCE, Curve, Reach, curves, speedups)

__all__ = ["figure", "log_ticks", "report"]


def _fmt_cost(r: Reach, axis: str) -> str:
    if r.cost is None:
        return "not reached" + ("" if r.closest is None else f" (best {r.closest:.3f}x)")
    text = (f"{r.cost / 1e6:.2f}M" if r.cost >= 1e6 else f"{r.cost / 1e3:.1f}K"
            ) if axis == "samples" else f"{r.cost:.3g} s"
    return ("<= " + text) if r.status == "at most" else text


def _fmt_ratio(v: verdicts.Verdict) -> str:
    if v.ratio is None:
        return v.word
    return f"{v.ratio:.2f} ({v.word})"


def _table(per_method: dict[str, Curve], metric: str) -> list[str]:
    """Markdown lines of one metric's equal-error table and ratio table for one scene."""
    entries = speedups(per_method, metric)
    name = METRICS[metric]
    if not entries:
        return [f"No uniform method was measured at {' or '.join(map(str, TARGET_SPPS))} spp: "
                f"no {name} target.", ""]
    lines = [f"{name} targets: " + "; ".join(
        f"{e['spp']} spp: {e['target']:.4g} (`{e['best_uniform']}`)" for e in entries) + ".", ""]
    heads = [f"{axis} @ {e['spp']} spp" for e in entries for axis in AXES]
    lines += ["Not reached: the curve's lowest error never gets to the target (best: its "
              "lowest error as a multiple of the target).", "",
              "| method | " + " | ".join(heads) + " |", "|---|" + "---:|" * len(heads)]
    for method in per_method:
        lines.append(f"| {method} | " + " | ".join(
            _fmt_cost(e["costs"][method][axis], axis) for e in entries for axis in AXES) + " |")
    subjects = list(dict.fromkeys(subject for e in entries for subject in e["ratios"]))
    if not subjects:
        return lines + ["", f"Neither `{OURS}` nor `{BUDGET}` was measured: no ratios.", ""]
    for subject in subjects:
        lines += _ratio_table(entries, subject, heads)
    return lines + [""]


def _role(subject: str, against: str, entries: list[dict]) -> str:
    """Why ``against`` is compared with ``subject`` (the row label's brackets)."""
    best = {e["best_uniform"] for e in entries}
    roles = (("the paper's claim", against == PAPER_BASELINE and subject == OURS),
             ("uniform elimination", against == PAPER_BASELINE and subject != OURS),
             ("best uniform", against in best),
             ("adaptive rival", against in ADAPTIVE_RIVALS),
             ("the threshold rule", against == OURS))
    return "; ".join(r for r, member in roles if member)


def _ratio_table(entries: list[dict], subject: str, heads: list[str]) -> list[str]:
    """The cost-ratio table of ``subject`` against each method it is compared with."""
    againsts = list(dict.fromkeys(a for e in entries for a in e["ratios"].get(subject, {})))
    lines = ["", f"Cost ratio `{subject}` / method (below 1: `{subject}` needs less; - where "
             "the method is not compared at that target):", "",
             "| against | " + " | ".join(heads) + " |", "|---|" + "---:|" * len(heads)]
    for against in againsts:
        cells = [_fmt_ratio(e["ratios"][subject][against][axis])
                 if against in e["ratios"].get(subject, {}) else "-"
                 for e in entries for axis in AXES]
        lines.append(f"| `{against}` ({_role(subject, against, entries)}) | "
                     + " | ".join(cells) + " |")
    return lines


def _why(v: verdicts.Verdict, ours: Reach) -> str:
    """The number behind a verdict: its ratio, or who does not reach the target."""
    if v.ratio is not None:
        return f"ratio {v.ratio:.2f}"
    if v.word == "undecided":
        return "neither reaches the target"
    return ("it does not reach the target" if ours.cost is None
            else "the other does not reach the target")


def _verdict_lines(per_method: dict[str, Curve]) -> list[str]:
    """One computed sentence per metric, target, subject and method compared; and where the
    budget rule wins on relMSE but loses on FLIP against the threshold rule, a line that
    says so."""
    lines = []
    by_metric = {metric: speedups(per_method, metric) for metric in METRICS}
    for metric, name in METRICS.items():
        for e in by_metric[metric]:
            for subject, by_against in e["ratios"].items():
                for against, by_axis in by_against.items():
                    parts = [f"{v.word} on {axis} ({_why(v, e['costs'][subject][axis])})"
                             for axis, v in by_axis.items()]
                    lines.append(f"- {name} of the best uniform sampler at {e['spp']} spp "
                                 f"({e['target']:.4g}): `{subject}` against `{against}`: "
                                 + ", ".join(parts) + ".")
    for rel, flip in zip(by_metric["relmse"], by_metric["flip"]):
        pair = [e["ratios"].get(BUDGET, {}).get(OURS, {}).get("samples") for e in (rel, flip)]
        if None not in pair:
            mixed = verdicts.error_against_evenness(*pair, subject=f"`{BUDGET}`",
                                                    against=f"`{OURS}`")
            if mixed is not None:
                lines.append(f"- At the {rel['spp']}-spp targets: {mixed}")
    return lines


def _compact(x: float) -> str:
    """A tick label: 500, 2K, 1.5M (suffixes from 1000 on), 0.002 below 1."""
    for scale, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "K")):
        if x >= scale:
            return f"{x / scale:g}{suffix}"
    return f"{x:g}"


#: Tick mantissas, sparse to dense: the first set giving at least 3 ticks in range is used.
_MANTISSAS = ((1.0,), (1.0, 2.0, 5.0), (1.0, 1.5, 2.0, 3.0, 5.0, 7.0))


def log_ticks(lo: float, hi: float) -> list[float]:
    """Tick positions ``m 10^k`` in ``[lo, hi]``: decades where they give 3 ticks, else
    1, 2, 5 x 10^k, else a denser set (at most 6 labels per decade, so labels never crowd);
    the ends of the range where even that gives fewer than 2."""
    if not 0 < lo <= hi:
        raise ValueError(f"log ticks need 0 < lo <= hi, got {lo!r}, {hi!r}")
    k0, k1 = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    ticks: list[float] = []
    for mantissas in _MANTISSAS:
        ticks = [float(f"{m * 10.0**k:.6g}") for k in range(k0, k1 + 1) for m in mantissas]
        ticks = [t for t in ticks if lo <= t <= hi]
        if len(ticks) >= 3:
            break
    return ticks if len(ticks) >= 2 else [lo, hi]


def _set_log_ticks(axis, lo: float, hi: float) -> None:
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    axis.set_major_locator(FixedLocator(log_ticks(lo, hi)))
    axis.set_major_formatter(FuncFormatter(lambda x, _: _compact(x)))
    axis.set_minor_formatter(NullFormatter())


def figure(per_method: dict[str, Curve], path: Path, *, title: str) -> None:
    """Error against samples and against seconds (relMSE top, FLIP bottom), log-log.

    Each method has its own colour, line style and marker (:mod:`.styles`: colour by
    sampler, dashes and marker by kind); dotted lines mark the targets; the legend sits
    outside the axes.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    looks = styles.style_map(per_method)
    fig, axes = plt.subplots(2, 2, figsize=(11.5, 7.5), layout="constrained", squeeze=False)
    for row, (metric, name) in enumerate(METRICS.items()):
        for col, axis_name in enumerate(AXES):
            ax = axes[row, col]
            for method, c in per_method.items():
                xs = [getattr(p, axis_name) for p in c.points]
                ys = [getattr(p, metric) for p in c.points]
                order = np.argsort(xs)
                look = looks[method]
                ax.loglog(np.array(xs)[order], np.array(ys)[order], color=look.colour,
                          ls=styles.mpl_linestyle(look), marker=look.marker, lw=look.width,
                          ms=3.5, label=method if row == col == 0 else None)
            for e in speedups(per_method, metric):
                ax.axhline(e["target"], color="0.5", ls=":", lw=1)
                ax.annotate(f"{e['spp']} spp target", (0.01, e["target"]), fontsize=7,
                            color="0.35", xycoords=("axes fraction", "data"),
                            va="bottom")
            values = [getattr(p, axis_name) for c in per_method.values() for p in c.points]
            errors = [getattr(p, metric) for c in per_method.values() for p in c.points]
            _set_log_ticks(ax.xaxis, min(values), max(values))
            _set_log_ticks(ax.yaxis, min(errors), max(errors))
            ax.grid(True, which="major", color="0.9")
            ax.set(xlabel="camera samples traced" if axis_name == "samples"
                   else "seconds (warm)", ylabel=name)
    fig.legend(loc="outside right upper", fontsize=8)
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)


def report(rows: list[dict], out_dir: str | Path) -> str:
    """Write ``equal_error_<scene>.png`` per scene into ``out_dir``; return the Markdown.

    The section has, per scene: the figure, the relMSE and FLIP tables of costs at the
    targets with adaptive elimination's cost ratios, and the computed verdicts.
    """
    out_dir = Path(out_dir)
    by_scene = curves(rows)
    lines = ["## Equal-error comparison", "",
             "Cost (camera samples, warm seconds) each method needs to reach the error of the "
             f"best uniform sampler at {' and '.join(map(str, TARGET_SPPS))} spp, interpolated "
             "log-log between measured points (means over seeds), never extrapolated. A cost "
             f"ratio is a tie within {verdicts.tie_band(TOLERANCE['samples'])} for samples "
             f"and {verdicts.tie_band(TOLERANCE['seconds'])} for seconds; a method that does "
             "not reach a target loses against one that does.", ""]
    for scene, per_method in by_scene.items():
        scene_rows = [r for r in rows if r["scene"] == scene]
        res = scene_rows[0]["res"]
        ref = sorted({r["reference_spp"] for r in scene_rows})
        seeds = sorted({p.seeds for c in per_method.values() for p in c.points})
        png = f"equal_error_{scene}.png"
        figure(per_method, out_dir / png,
               title=f"scene {scene}, {res}x{res}, seeds per point: "
                     f"{', '.join(map(str, seeds))}")
        lines += [f"### Scene `{scene}`", "",
                  f"{res}x{res} pixels, reference {', '.join(map(str, ref))} spp, "
                  f"seeds per point: {', '.join(map(str, seeds))}.", "", f"![{scene}]({png})", ""]
        for metric in METRICS:
            lines += _table(per_method, metric)
        verdict_lines = _verdict_lines(per_method)
        lines += (["Verdicts:", "", *verdict_lines, ""] if verdict_lines else [])
    return "\n".join(lines)
