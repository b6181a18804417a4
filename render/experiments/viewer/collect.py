"""What the viewer page shows, gathered from a result folder.

A folder of ``compare`` or ``sweep`` holds ``rows.json`` (one row per job in the sweeps' row
contract, each naming its EXR under ``images/``); a folder of ``experiment`` holds
``summary.json``, read as rows by :func:`..experiment_runs.summary_rows`. From the rows, per scene:

- the *views*: at equal samples, for each ``spp`` of the rows, every method's run whose mean
  samples per pixel are nearest (in log scale); at equal error, for each target of
  :func:`..equal_error.speedups` (per metric, the best uniform sampler's error at
  :data:`..equal_error.TARGET_SPPS`), every method's run whose error is nearest the target.
  Views show the runs of one seed (the smallest), so that the page holds one image per run;
- the *runs* those views pick: the image, its maps against the reference (the relative error
  of :func:`..metrics.relative_error` and the FLIP of :func:`..metrics.flip_map`, the very
  functions that score the runs), and the samples per pixel (a channel of the EXR; constant
  where the row says every pixel took the same);
- the curves (seed means, :func:`..equal_error.curves`) and the speedup tables;
- the parameters, code versions and machines that the rows record.

Nothing here names a kind or a method: they come from the rows.
"""

from __future__ import annotations

import dataclasses
import glob
import json
import math
from pathlib import Path

import numpy as np

from ... import images
from .. import equal_error, metrics, scenes, styles
from ..common import reference_path
from ..experiment_runs import summary_rows
from .arrays import ArrayPack

__all__ = ["load_rows", "reference_file", "scene_model"]

#: Row keys that are measurements, not parameters of a run.
RESULT_KEYS = ("samples", "seconds", "relmse", "flip", "missed")
#: Row keys that say what a run is or where its files are, not how it was made.
RECORD_KEYS = ("scene", "res", "kind", "sampler", "method", "seed", "image", "spp_channel",
               "key", "code", "machine", "reference")


def load_rows(folder: Path) -> tuple[list[dict], str]:
    """The rows of a result folder and what made them; ValueError for a folder without."""
    rows_json, summary_json = folder / "rows.json", folder / "summary.json"
    if rows_json.is_file():
        rows, source = json.loads(rows_json.read_text(encoding="utf-8")), "a sweep (rows.json)"
    elif summary_json.is_file():
        rows = summary_rows(json.loads(summary_json.read_text(encoding="utf-8")))
        source = "an experiment (summary.json)"
    else:
        raise ValueError(f"{str(folder)!r} holds neither rows.json (python -m render compare "
                         "or sweep) nor summary.json (python -m render experiment)")
    if not rows:
        raise ValueError(f"{str(folder)!r} has no rows to show")
    return rows, source


def reference_file(folder: Path, row: dict) -> Path | None:
    """The EXR of the reference that ``row`` was scored against, None where it is gone.

    The row's ``reference`` where it names one; else the reference cache's file of the
    scene as it is now, else the newest cached reference of that scene name, resolution and
    spp (the scene file may have changed since).
    """
    if row.get("reference"):
        path = folder / row["reference"]
        return path if path.is_file() else None
    cache = folder / "cache"
    try:
        name, xml = scenes.scene_file(row["scene"])
        exact = reference_path(xml, name, res=row["res"], spp=row["reference_spp"], cache=cache)
        if exact.is_file():
            return exact
    except ValueError:
        name = Path(row["scene"]).stem
    pattern = f"reference-{glob.escape(name)}-*-{row['res']}px-{row['reference_spp']}spp.exr"
    found = sorted(cache.glob(pattern), key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


def _relative(path: Path, folder: Path) -> str:
    """``path`` relative to ``folder`` where it lies inside, else as it is."""
    try:
        return path.relative_to(folder).as_posix()
    except ValueError:
        return str(path)


def _parameters(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in RESULT_KEYS + RECORD_KEYS}


def _seed_order(seed: object) -> tuple:
    return (seed is not None, seed if isinstance(seed, (int, float)) else 0)


def _run(row: dict, folder: Path, ref: np.ndarray | None, pack: ArrayPack) -> dict:
    """One run's record: its numbers and the ids of its packed image and maps."""
    run = {"method": row["method"], "kind": row["kind"], "seed": row["seed"],
           "parameters": _parameters(row), "mean_spp": row["samples"] / row["res"] ** 2,
           **{k: row.get(k) for k in RESULT_KEYS},
           "file": row.get("image"), "image": None, "maps": {}, "constants": {}, "note": None}
    path = folder / row["image"] if row.get("image") else None
    if path is None or not path.is_file():
        run["note"] = "image file not kept"
        return run
    image = images.read_exr(path)
    run["image"] = pack.add(image, "f16")
    if ref is not None and ref.shape == image.shape:
        run["maps"]["relerr"] = pack.add(metrics.relative_error(image, ref), "f16")
        run["maps"]["flip"] = pack.add(metrics.flip_map(image, ref), "f16")
    if "spp_channel" in row and row["spp_channel"] is None:
        run["constants"]["spp"] = run["mean_spp"]  # the row says every pixel took the same
    elif row.get("spp_channel"):
        spp = images.read_exr_channel(path, row["spp_channel"])
        if spp is not None:
            run["maps"]["spp"] = pack.add(spp, "u32")
    return run


def _nearest(rows: list[dict], value, goal: float) -> dict:
    """The row whose ``value(row)`` is nearest ``goal`` in log scale (then the lower relMSE)."""
    return min(rows, key=lambda r: (abs(math.log(value(r) / goal)), r["relmse"]))


def _views(rows: list[dict], per_method: dict) -> list[dict]:
    """Equal-samples and equal-error views: label, group and each method's row (``picks``)."""
    by_method: dict[str, list[dict]] = {}
    for row in rows:
        by_method.setdefault(row["method"], []).append(row)
    views = []
    uniform_spp = {r["spp"] for r in rows if r["kind"] == "uniform"}
    for spp in sorted(uniform_spp or {r["spp"] for r in rows}):
        picks = {m: _nearest(rs, lambda r: r["samples"] / r["res"] ** 2, spp)
                 for m, rs in by_method.items()}
        views.append({"group": "equal samples", "label": f"{spp} spp", "picks": picks})
    for metric, name in equal_error.METRICS.items():
        for entry in equal_error.speedups(per_method, metric):
            picks = {m: _nearest(rs, lambda r: r[metric], entry["target"])
                     for m, rs in by_method.items()}
            views.append({"group": "equal error", "metric": metric, "target": entry["target"],
                          "label": f"{name} {entry['target']:.4g} ({entry['best_uniform']} "
                                   f"at {entry['spp']} spp)", "picks": picks})
    return views


def _jsonable(value: object) -> object:
    """Dataclasses as dicts, tuples as lists, non-finite floats as None (JSON has none)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _jsonable(dataclasses.asdict(value))
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _distinct(rows: list[dict], key: str) -> list:
    """The values ``key`` takes in ``rows``, each once, numbers in ascending order."""
    values = [json.loads(v) for v in dict.fromkeys(json.dumps(r.get(key), sort_keys=True)
                                                   for r in rows)]
    return sorted(values, key=lambda v: (not isinstance(v, (int, float)), v
                                         if isinstance(v, (int, float)) else 0, str(v)))


def _method_parameters(rows: list[dict]) -> dict[str, dict[str, list]]:
    """Per method, every parameter key and the values its rows take."""
    out: dict[str, dict[str, list]] = {}
    for row in rows:
        out.setdefault(row["method"], {})
    for method, params in out.items():
        mine = [r for r in rows if r["method"] == method]
        for key in dict.fromkeys(k for r in mine for k in _parameters(r)):
            values = [v for v in _distinct(mine, key) if v is not None]
            if values:
                params[key] = values
    return out


def scene_model(scene: str, rows: list[dict], folder: Path, pack: ArrayPack) -> dict:
    """Everything the page shows of ``scene`` (its ``rows`` only), arrays packed in ``pack``."""
    per_method = equal_error.curves(rows)[scene]
    seeds = sorted({r["seed"] for r in rows}, key=_seed_order)
    shown = [r for r in rows if r["seed"] == seeds[0]]
    ref_path = reference_file(folder, rows[0])
    ref = images.read_exr(ref_path) if ref_path is not None else None
    methods = list(dict.fromkeys(r["method"] for r in rows))
    looks = styles.style_map(methods)
    runs: dict[str, dict] = {}
    views = []
    for view in _views(shown, per_method):
        picks = {}
        for method, row in view["picks"].items():
            key = json.dumps(row, sort_keys=True)
            if key not in runs:
                runs[key] = _run(row, folder, ref, pack)
            picks[method] = list(runs).index(key)
        views.append({**view, "picks": picks})
    return {
        "name": scene, "res": rows[0]["res"], "seeds": seeds, "seed": seeds[0],
        "reference": {"image": None if ref is None else pack.add(ref, "f16"),
                      "file": None if ref_path is None else _relative(ref_path, folder),
                      "spp": rows[0]["reference_spp"],
                      "note": None if ref is not None else "reference file not kept"},
        "methods": [{"name": m, "kind": per_method[m].kind,
                     "style": _jsonable(looks[m])} for m in methods],
        "runs": list(runs.values()), "views": views,
        "default_view": next((i for i, v in enumerate(views) if v["group"] == "equal error"),
                             len(views) - 1),
        "spp_max": max(r["spp"] for r in rows),  # the reference's spp lie above the scale
        "curves": {m: _jsonable(c.points) for m, c in per_method.items()},
        "speedups": {metric: _jsonable(equal_error.speedups(per_method, metric))
                     for metric in equal_error.METRICS},
        "parameters": _method_parameters(rows),
        "code": _distinct(rows, "code"), "machine": _distinct(rows, "machine"),
    }
