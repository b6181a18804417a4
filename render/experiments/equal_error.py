"""Equal-error comparison of samplers: the cost each method needs to reach a target error.

Pure functions over the result rows of a sweep (one dict per rendered job, with the keys of
:data:`ROW_KEYS`; see ``docs/comparison.md``), so the analysis is tested without rendering:

- :func:`curves`: per scene and method, the mean over seeds of samples, seconds, relMSE and
  FLIP at each point (uniform: each spp; adaptive: each threshold; budget: each
  budget), sorted by cost;
- :func:`cost_at`: the samples (or seconds) a curve needs to reach a target error, by
  log-log interpolation between the two points around the first crossing,
  ``log c = log c0 + (log t - log e0) (log c1 - log c0) / (log e1 - log e0)``, exact for a
  power law ``e = a c^-k``; None when the curve never gets there (never extrapolated);
- :func:`speedups`: per scene and metric, the costs at the targets (the error of the best
  uniform sampler at 64 and at 256 spp) and the cost ratios of adaptive elimination (the
  threshold rule) to uniform elimination (the paper's claim), the best uniform sampler,
  adaptive Sobol and adaptive PMJ02; of budget elimination to uniform elimination, the best
  uniform sampler and adaptive elimination; and of the best budget method to the best
  uniform sampler;
- :func:`headline`: the per-scene equal-error speedups for the project README.

:mod:`.equal_error_report` writes them as figures and Markdown tables.

Trying it on real rows (a small grid, plain ``mi.render`` and
:func:`render.adaptive.adaptive`) is the end-to-end test in
``tests/render/experiments/test_equal_error.py``.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from . import verdicts

__all__ = ["ADAPTIVE_RIVALS", "AXES", "BUDGET", "KINDS", "METRICS", "OURS", "PAPER_BASELINE",
           "ROW_KEYS", "TARGET_SPPS", "TOLERANCE", "Curve", "Point", "Reach", "best_of",
           "best_uniform", "cost_at", "curves", "headline", "reach", "speedups"]

#: Keys every row has (more may be present).
ROW_KEYS = ("scene", "res", "kind", "sampler", "method", "spp", "threshold", "seed", "samples",
            "seconds", "relmse", "flip", "missed", "reference_spp")
#: Row kinds: the sweeps' three, and the 2x experiment's target run.
KINDS = ("uniform", "adaptive", "budget", "target")
#: Error metrics (row key -> name in tables) and cost axes.
METRICS = {"relmse": "relMSE", "flip": "FLIP"}
AXES = ("samples", "seconds")
#: Targets: the error of the best uniform sampler at these spp.
TARGET_SPPS = (64, 256)
OURS = "adaptive-elimination"
#: The budget rule with the elimination sets.
BUDGET = "budget-elimination"
PAPER_BASELINE = "uniform-elimination"
ADAPTIVE_RIVALS = ("adaptive-sobol", "adaptive-pmj02")
#: Tolerance of the verdicts per axis (relative, see :mod:`render.experiments.verdicts`).
TOLERANCE = {"samples": verdicts.ERROR_TOLERANCE, "seconds": verdicts.TIME_TOLERANCE}


@dataclass(frozen=True)
class Point:
    """One point of a curve, averaged over ``seeds`` seeds."""

    spp: int
    threshold: float | None
    budget: float | None
    seeds: int
    samples: float
    seconds: float
    relmse: float
    flip: float


@dataclass(frozen=True)
class Curve:
    """The points of one method on one scene, sorted by samples (then seconds)."""

    scene: str
    method: str
    kind: str
    points: tuple[Point, ...]


@dataclass(frozen=True)
class Reach:
    """Where a curve reaches a target: ``status`` "reached" (interpolated, or at a point),
    "at most" (the cheapest point is already below the target: ``cost`` is an upper bound)
    or "not reached" (``cost`` None; ``closest``: the curve's lowest error / the target)."""

    cost: float | None
    status: str
    closest: float | None = None


def _check_row(row: dict) -> None:
    if not isinstance(row, dict):
        raise TypeError(f"a row must be a dict, got {type(row).__name__}")
    missing = [k for k in ROW_KEYS if k not in row]
    if missing:
        raise ValueError(f"row {row!r} lacks {', '.join(missing)}")
    if row["kind"] not in KINDS:
        raise ValueError(f"row kind must be one of {KINDS}, got {row['kind']!r}")
    if row["method"] != f"{row['kind']}-{row['sampler']}":
        raise ValueError(f"row method {row['method']!r} is not kind-sampler "
                         f"({row['kind']}-{row['sampler']})")
    for key in ("samples", "seconds", *METRICS):
        value = row[key]
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            raise TypeError(f"row {key} must be a number, got {type(value).__name__}")
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"row {key} must be finite and > 0, got {value!r}")


def curves(rows: list[dict]) -> dict[str, dict[str, Curve]]:
    """``{scene: {method: Curve}}``: rows averaged over ``seed`` per (spp, threshold, budget)
    point (a row without ``budget`` has none).

    Raises ValueError for a row without a required key or with an impossible value, for two
    rows of the same point and seed, and for a scene rendered at two resolutions.
    """
    groups: dict[tuple, list[dict]] = defaultdict(list)
    resolutions: dict[str, set] = defaultdict(set)
    for row in rows:
        _check_row(row)
        groups[(row["scene"], row["method"], row["kind"], row["spp"], row["threshold"],
                row.get("budget"))].append(row)
        resolutions[row["scene"]].add(row["res"])
    for scene, res in resolutions.items():
        if len(res) > 1:
            raise ValueError(f"scene {scene!r} has rows at resolutions {sorted(res)}: compare "
                             "one resolution at a time")
    points: dict[tuple, list[Point]] = defaultdict(list)
    for (scene, method, kind, spp, threshold, budget), group in groups.items():
        seeds = [r["seed"] for r in group]
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"{scene} {method} spp={spp} threshold={threshold} budget={budget}: "
                             f"seed listed twice in {sorted(seeds)}")
        means = {k: float(np.mean([r[k] for r in group]))
                 for k in ("samples", "seconds", *METRICS)}
        points[(scene, method, kind)].append(Point(spp, threshold, budget, len(group), **means))
    out: dict[str, dict[str, Curve]] = defaultdict(dict)
    for (scene, method, kind), pts in sorted(points.items()):
        pts.sort(key=lambda p: (p.samples, p.seconds))
        out[scene][method] = Curve(scene, method, kind, tuple(pts))
    return dict(out)


def _check_axis_metric(axis: str, metric: str) -> None:
    if axis not in AXES:
        raise ValueError(f"axis must be one of {AXES}, got {axis!r}")
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {tuple(METRICS)}, got {metric!r}")


def reach(curve: Curve, target: float, *, axis: str = "samples",
          metric: str = "relmse") -> Reach:
    """Where ``curve`` first reaches error ``target`` along ``axis`` (see :class:`Reach`).

    Points are taken in order of increasing cost; between the last point above the target
    (c0, e0) and the first at or below it (c1, e1) the cost is interpolated log-log.
    """
    _check_axis_metric(axis, metric)
    if not (isinstance(target, (int, float, np.number)) and math.isfinite(target) and target > 0):
        raise ValueError(f"target must be a finite error > 0, got {target!r}")
    pts = sorted(((getattr(p, axis), getattr(p, metric)) for p in curve.points),
                 key=lambda ce: (ce[0], -ce[1]))
    if not pts:
        return Reach(None, "not reached")  # no points: no closest error either
    if pts[0][1] <= target:
        return Reach(pts[0][0], "reached" if pts[0][1] == target else "at most")
    for (c0, e0), (c1, e1) in zip(pts, pts[1:]):
        if e1 <= target:
            t = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return Reach(math.exp(math.log(c0) + t * (math.log(c1) - math.log(c0))), "reached")
    return Reach(None, "not reached", min(e for _, e in pts) / target)


def cost_at(curve: Curve, target: float, axis: str = "samples",
            metric: str = "relmse") -> float | None:
    """Samples or seconds ``curve`` needs to reach error ``target``; None if never reached.

    Where the cheapest point is already below the target this is that point's cost
    (an upper bound: nothing is extrapolated below the curve's cheapest point).
    """
    return reach(curve, target, axis=axis, metric=metric).cost


def best_uniform(per_method: dict[str, Curve], spp: int,
                 metric: str = "relmse") -> tuple[str, float] | None:
    """``(method, error)`` of the uniform method with the lowest mean ``metric`` at ``spp``.

    Only methods that traced ``spp`` samples per pixel compete: a sampler that rounds the count
    up (Mitsuba's ``orthogonal`` takes 121 for 64) spent more samples, so its error there is no
    target "at ``spp``". Ties go to the first method name in sorted order; None when no uniform
    curve has ``spp``.
    """
    found = [(getattr(p, metric), p.samples, method) for method, c in sorted(per_method.items())
             if c.kind == "uniform" for p in c.points if p.spp == spp]
    if not found:
        return None
    fewest = min(samples for _, samples, _ in found)
    error, _, method = min((f for f in found if f[1] <= fewest * (1 + 1e-9)),
                           key=lambda f: f[0])  # min keeps the first of equal errors
    return method, error


def _verdict(costs: dict[str, dict[str, Reach]], subject: str, against: str,
             axis: str) -> verdicts.Verdict:
    """``subject``'s cost against ``against``'s on ``axis`` (lower wins)."""
    return verdicts.compare_costs(costs[subject][axis].cost, costs[against][axis].cost,
                                  tolerance=TOLERANCE[axis], subject=subject, against=against,
                                  quantity=axis)


def best_of(costs: dict[str, dict[str, Reach]], kind: str, *, axis: str = "samples",
            exclude: tuple[str, ...] = ()) -> str | None:
    """The method of ``kind`` that reaches the target at the least cost (else the one that
    came closest); None when there is none."""
    methods = [m for m in costs if m.startswith(kind + "-") and m not in exclude]
    return min(methods, key=lambda m: _rank(costs[m][axis]) + (m,), default=None)


def _subjects(costs: dict, best_method: str, best_budget: str | None) -> dict:
    """Who is compared with whom: ``{subject: (against, ...)}`` of the methods present."""
    wanted = {OURS: (PAPER_BASELINE, best_method, *ADAPTIVE_RIVALS),
              BUDGET: (PAPER_BASELINE, best_method, OURS)}
    if best_budget is not None:
        wanted.setdefault(best_budget, (best_method,))
    return {subject: tuple(a for a in dict.fromkeys(against) if a in costs and a != subject)
            for subject, against in wanted.items() if subject in costs}


def speedups(per_method: dict[str, Curve], metric: str = "relmse") -> list[dict]:
    """Per target of :data:`TARGET_SPPS`: each method's cost and the cost ratios.

    Each entry: ``spp``, ``target`` (the error), ``best_uniform`` (the method that sets it),
    ``best_budget`` (the budget method with the fewest samples there, or None), ``costs``
    ``{method: {axis: Reach}}`` and ``ratios`` ``{subject: {against: {axis: Verdict}}}``:
    adaptive elimination against uniform elimination, the best uniform method and the
    adaptive rivals; budget elimination against uniform elimination, the best uniform method
    and adaptive elimination; the best budget method against the best uniform one (those
    present). A verdict's ratio is cost(subject) / cost(against): below 1 the subject needs
    less.
    """
    out = []
    for spp in TARGET_SPPS:
        best = best_uniform(per_method, spp, metric)
        if best is None:
            continue
        best_method, target = best
        costs = {m: {axis: reach(c, target, axis=axis, metric=metric) for axis in AXES}
                 for m, c in per_method.items()}
        best_budget = best_of(costs, "budget")
        ratios = {subject: {against: {axis: _verdict(costs, subject, against, axis)
                                      for axis in AXES} for against in againsts}
                  for subject, againsts in _subjects(costs, best_method, best_budget).items()}
        out.append({"spp": spp, "target": target, "best_uniform": best_method,
                    "best_budget": best_budget, "costs": costs, "ratios": ratios})
    return out


def _is_rival(method: str) -> bool:
    """Adaptive competitors: adaptive methods with another sampler than elimination."""
    return method.startswith("adaptive-") and not method.startswith("adaptive-elimination")


def _speedup(ours: float | None, theirs: float | None) -> float | None:
    return theirs / ours if ours is not None and theirs is not None else None


def _against(costs: dict, subject: str, against: str | None) -> dict | None:
    """``{axis: {"speedup", "word"}}`` of ``subject`` against ``against`` (None: absent)."""
    if against is None or against not in costs or subject not in costs:
        return None
    return {axis: {"speedup": _speedup(costs[subject][axis].cost, costs[against][axis].cost),
                   "word": _verdict(costs, subject, against, axis).word} for axis in AXES}


def headline(rows: list[dict]) -> list[dict]:
    """Per scene, metric (relMSE, FLIP) and target: the equal-error speedups.

    A speedup is cost(other) / cost(subject) (above 1: the subject needs less), in samples
    and in seconds, with the verdict's ``word`` on each axis ("wins", "ties", "loses",
    "undecided"); None where a cost is not reached. Subjects: adaptive elimination (the
    threshold rule) against uniform elimination, the best uniform method and the best
    adaptive competitor (the adaptive method of another sampler that needs the fewest
    samples); budget elimination against the best uniform method and adaptive elimination;
    the best budget method against the best uniform one. JSON-serializable.
    """
    out = []
    for scene, per_method in curves(rows).items():
        for metric in METRICS:
            for entry in speedups(per_method, metric):
                costs = entry["costs"]
                rivals = [m for m in costs if _is_rival(m)]
                best_adaptive = min(rivals, key=lambda m: _rank(costs[m]["samples"]) + (m,),
                                    default=None)
                best_method, best_budget = entry["best_uniform"], entry["best_budget"]
                out.append({
                    "scene": scene, "metric": metric, "target_spp": entry["spp"],
                    "target": entry["target"], "best_uniform": best_method,
                    "best_adaptive": best_adaptive, "best_budget": best_budget,
                    "vs_uniform_elimination": _against(costs, OURS, PAPER_BASELINE),
                    "vs_best_uniform": _against(costs, OURS, best_method),
                    "vs_best_adaptive": _against(costs, OURS, best_adaptive),
                    "budget_vs_best_uniform": _against(costs, BUDGET, best_method),
                    "budget_vs_threshold": _against(costs, BUDGET, OURS),
                    "best_budget_vs_best_uniform": _against(costs, best_budget, best_method)})
    return out


def _rank(r: Reach) -> tuple[bool, float]:
    """Order of rivals: the cheapest that reaches the target, else the one that came closest."""
    if r.cost is not None:
        return False, r.cost
    return True, math.inf if r.closest is None else r.closest
