"""The runs of the 2x experiment (:mod:`.experiment`) by name, and its summary as rows.

:func:`summary_rows` reads a ``summary.json`` as rows of the sweeps' row contract
(:mod:`.sweep`), so that the equal-error analysis and the result viewer read an experiment
as they read a sweep.
"""

from __future__ import annotations

from .common import SPP_CHANNEL

__all__ = ["ADAPTIVE_RUNS", "ALLOCATED_RUNS", "UNIFORM_SAMPLER", "summary_rows"]

#: Sampler (registry name of :data:`.common.SAMPLERS`) of the uniform run and of every
#: adaptive run.
UNIFORM_SAMPLER = "elimination"
ADAPTIVE_RUNS = {
    "adaptive_ordered": "elimination",
    "adaptive_unordered": "elimination-unordered",
    "adaptive_independent": "independent",
    "adaptive_ldsampler": "ldsampler",
}
#: Runs of the budget and target rules, with the ordered sets: run name -> row kind.
ALLOCATED_RUNS = {"budget_ordered": "budget", "target_ordered": "target"}


def summary_rows(summary: dict) -> list[dict]:
    """The runs of a ``summary.json`` (the reference aside) as rows: ``uniform`` is
    ``uniform-elimination``, ``adaptive_ordered`` ``adaptive-elimination`` and so on;
    ``image`` is the run's EXR, ``reference`` the reference's, both in the output folder.
    Keys an older summary lacks are None.
    """
    res, runs = summary["resolution"], summary["runs"]
    kinds = {"uniform": ("uniform", UNIFORM_SAMPLER),
             **{name: ("adaptive", sampler) for name, sampler in ADAPTIVE_RUNS.items()},
             **{name: (kind, UNIFORM_SAMPLER) for name, kind in ALLOCATED_RUNS.items()}}
    rows = []
    for name, (kind, sampler_name) in kinds.items():
        if name not in runs:  # an older summary, before the budget and target runs
            continue
        run, uniform = runs[name], kind == "uniform"
        rows.append({
            "scene": summary["scene"], "res": res, "kind": kind, "sampler": sampler_name,
            "method": f"{kind}-{sampler_name}", "spp": summary["max_spp"],
            "threshold": summary["threshold"] if kind == "adaptive" else None,
            "budget": summary.get("budget") if kind == "budget" else None,
            "estimated_relmse": run.get("estimated_relmse"),
            "seed": summary.get("seed"), "samples": run["samples"], "seconds": run["seconds"],
            "relmse": run["relmse"], "flip": run["flip"],
            "missed": run["missed"],
            "reference_spp": runs["reference"]["samples"] // (res * res),
            "min_spp": None if uniform else summary.get("min_spp"),
            "estimator": None if uniform else summary.get("estimator"),
            "image": f"{name}.exr", "spp_channel": None if uniform else SPP_CHANNEL,
            "reference": "reference.exr", "code": summary.get("code"),
            "machine": summary.get("machine")})
    return rows
