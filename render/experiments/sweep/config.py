"""Sweep configs: the validated :class:`Sweep` of a TOML or JSON file and its grid of
:class:`Job` s (the format is in the package's docstring, :mod:`render.experiments.sweep`)."""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ...plan import Plan
from .. import scenes
from ..common import SAMPLERS

if sys.version_info >= (3, 11):
    import tomllib
else:  # the standard library's TOML reader arrived in 3.11; before it, its backport
    try:
        import tomli as tomllib
    except ImportError:
        tomllib = None

__all__ = ["ADAPTIVE_KEYS", "BUDGET_KEYS", "CONFIG_KEYS", "GPU_RESOURCES", "KINDS", "REPORTS",
           "UNIFORM_KEYS", "Job", "Sweep", "integer", "jobs", "load_config", "parse_config"]

#: The kinds of job, in the order of the grid (:func:`jobs`).
KINDS = ("uniform", "adaptive", "budget")
#: Keys a config may have, at the top and in its ``[uniform]``, ``[adaptive]`` and
#: ``[budget]`` tables.
CONFIG_KEYS = {"scenes", "res", "seeds", "reference_spp", "variant", "warm_repeats", "report",
               "uniform", "adaptive", "budget"}
UNIFORM_KEYS = {"samplers", "spp"}
ADAPTIVE_KEYS = {"samplers", "max_spp", "min_spp", "thresholds"}
BUDGET_KEYS = {"samplers", "budgets", "max_spp", "min_spp"}
REPORTS = ("table", "compare")
#: Resources a job of a variant asks a Dask worker for (a GPU for the cuda variants).
GPU_RESOURCES = {"GPU": 1}


@dataclass(frozen=True)
class Sweep:
    """A validated sweep config (:func:`parse_config`). ``thresholds`` maps scene -> list."""

    scenes: tuple[str, ...]
    res: int
    seeds: tuple[int, ...]
    reference_spp: int
    variant: str = "llvm_ad_rgb"
    warm_repeats: int = 3
    report: str = "table"
    uniform_samplers: tuple[str, ...] = ()
    uniform_spp: tuple[int, ...] = ()
    adaptive_samplers: tuple[str, ...] = ()
    max_spp: int = 64
    min_spp: int = 8
    thresholds: dict[str, tuple[float, ...]] = dataclasses.field(default_factory=dict)
    budget_samplers: tuple[str, ...] = ()
    budgets: tuple[float, ...] = ()
    budget_max_spp: int = 1024
    budget_min_spp: int = 8

    def with_scenes(self, names: Sequence[str]) -> Sweep:
        """The same sweep on ``names`` only (each must be one of its scenes)."""
        unknown = [n for n in names if n not in self.scenes]
        if unknown:
            raise ValueError(f"scene {unknown[0]!r} is not in the sweep; its scenes: "
                             f"{', '.join(self.scenes)}")
        return dataclasses.replace(self, scenes=tuple(names))


@dataclass(frozen=True)
class Job:
    """One render of the grid; ``scene_hash`` is the content hash of the scene's XML."""

    scene: str
    scene_hash: str
    res: int
    kind: str
    sampler: str
    spp: int
    threshold: float | None
    min_spp: int | None
    seed: int
    reference_spp: int
    variant: str
    warm_repeats: int
    budget: float | None = None

    @property
    def method(self) -> str:
        """``kind-sampler``: the job's method in tables and plots."""
        return f"{self.kind}-{self.sampler}"

    @property
    def resources(self) -> dict:
        """What a Dask worker must offer to run this job."""
        return GPU_RESOURCES if self.variant.startswith("cuda") else {}


def integer(value: object, what: str, *, minimum: int) -> int:
    """``value`` if it is an integer (not a bool) >= ``minimum``; TypeError or ValueError
    naming ``what`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"{what} must be an integer, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{what} must be >= {minimum}, got {value}")
    return value


def _names(value: object, what: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise TypeError(f"{what} must be a list of names")
    return tuple(value)


def _known(names: Sequence[str], valid: Sequence[str], what: str) -> None:
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise ValueError(f"unknown {what} {', '.join(map(repr, unknown))}; valid {what}s: "
                         f"{', '.join(valid)}")


def _thresholds(value: object, scene_names: Sequence[str]) -> dict[str, tuple[float, ...]]:
    """``[t, ...]`` for every scene, or ``{scene: [t, ...], "default": [...]}``."""
    def floats(v: object, where: str) -> tuple[float, ...]:
        if not isinstance(v, list) or not v:
            raise TypeError(f"adaptive.thresholds{where} must be a non-empty list of numbers")
        for t in v:
            if isinstance(t, bool) or not isinstance(t, (int, float)):
                raise TypeError(f"adaptive.thresholds{where} must hold numbers, got {t!r}")
            if not t >= 0:
                raise ValueError(f"adaptive.thresholds{where} must be >= 0, got {t!r}")
        return tuple(float(t) for t in v)

    if isinstance(value, list):
        return {scene: floats(value, "") for scene in scene_names}
    if not isinstance(value, dict):
        raise TypeError("adaptive.thresholds must be a list or a table of lists per scene")
    _known([k for k in value if k != "default"], list(scene_names), "threshold scene")
    out = {}
    for scene in scene_names:
        if scene not in value and "default" not in value:
            raise ValueError(f"adaptive.thresholds has no list for scene {scene!r} and no "
                             "'default'")
        out[scene] = floats(value.get(scene, value.get("default")), f".{scene}")
    return out


def parse_config(data: dict) -> Sweep:
    """Validate a sweep config (a dict as read from TOML or JSON).

    TypeError for a wrong type, ValueError for a wrong value or an unknown scene or sampler
    name (the message lists the valid ones).
    """
    if not isinstance(data, dict):
        raise TypeError("a sweep config must be a table (dict)")
    _known(sorted(set(data) - CONFIG_KEYS), sorted(CONFIG_KEYS), "config key")
    for key in ("scenes", "res", "seeds", "reference_spp"):
        if key not in data:
            raise ValueError(f"the sweep config has no {key!r}")
    scene_names = _names(data["scenes"], "scenes")
    if not scene_names:
        raise ValueError("scenes must name at least one scene")
    _known([s for s in scene_names if not s.endswith(".xml")], scenes.available(), "scene")
    seeds = _seeds(data["seeds"])
    fields = {"scenes": scene_names, "res": integer(data["res"], "res", minimum=1), "seeds": seeds,
              "reference_spp": integer(data["reference_spp"], "reference_spp", minimum=1)}
    if "variant" in data:
        if not isinstance(data["variant"], str):
            raise TypeError("variant must be a str")
        fields["variant"] = data["variant"]
    if "warm_repeats" in data:
        fields["warm_repeats"] = integer(data["warm_repeats"], "warm_repeats", minimum=1)
    if "report" in data:
        _known([data["report"]], REPORTS, "report")
        fields["report"] = data["report"]
    tables = {kind: data.get(kind, {}) for kind in KINDS}
    if not all(isinstance(t, dict) for t in tables.values()):
        raise TypeError("uniform, adaptive and budget must be tables")
    if not any(tables.values()):
        raise ValueError("the sweep has no [uniform], [adaptive] or [budget] runs")
    if tables["uniform"]:
        fields.update(_uniform_fields(tables["uniform"]))
    if tables["adaptive"]:
        fields.update(_adaptive_fields(tables["adaptive"], scene_names))
    if tables["budget"]:
        fields.update(_budget_fields(tables["budget"]))
    return Sweep(**fields)


def _seeds(value: object) -> tuple[int, ...]:
    """A count ``n`` (the seeds ``0 .. n - 1``) or a non-empty list of seeds."""
    if isinstance(value, int) and not isinstance(value, bool):
        value = list(range(integer(value, "seeds", minimum=1)))
    if not isinstance(value, list) or not value:
        raise TypeError("seeds must be a count or a non-empty list of integers")
    return tuple(integer(s, "a seed", minimum=0) for s in value)


def _samplers(table: dict, kind: str, keys: set[str]) -> tuple[str, ...]:
    """The sampler names of the ``[kind]`` table, after checking its keys against ``keys``."""
    _known(sorted(set(table) - keys), sorted(keys), f"{kind} key")
    samplers = _names(table.get("samplers"), f"{kind}.samplers")
    _known(samplers, list(SAMPLERS), "sampler")
    return samplers


def _spp_range(table: dict, kind: str, max_spp: int, min_spp: int) -> tuple[int, int]:
    """``(max_spp, min_spp)`` of the ``[kind]`` table, the given defaults where it has none."""
    return (integer(table.get("max_spp", max_spp), f"{kind}.max_spp", minimum=1),
            integer(table.get("min_spp", min_spp), f"{kind}.min_spp", minimum=1))


def _uniform_fields(table: dict) -> dict:
    """The :class:`Sweep` fields of a ``[uniform]`` table."""
    samplers = _samplers(table, "uniform", UNIFORM_KEYS)
    spps = table.get("spp")
    if not isinstance(spps, list) or not spps:
        raise TypeError("uniform.spp must be a non-empty list of integers")
    return {"uniform_samplers": samplers,
            "uniform_spp": tuple(integer(s, "uniform.spp", minimum=1) for s in spps)}


def _adaptive_fields(table: dict, scene_names: Sequence[str]) -> dict:
    """The :class:`Sweep` fields of an ``[adaptive]`` table (its spp range checked as a plan)."""
    samplers = _samplers(table, "adaptive", ADAPTIVE_KEYS)
    max_spp, min_spp = _spp_range(table, "adaptive", Sweep.max_spp, Sweep.min_spp)
    Plan(threshold=0.0, max_spp=max_spp, min_spp=min_spp)
    return {"adaptive_samplers": samplers, "max_spp": max_spp, "min_spp": min_spp,
            "thresholds": _thresholds(table.get("thresholds"), scene_names)}


def _budget_fields(table: dict) -> dict:
    """The :class:`Sweep` fields of a ``[budget]`` table (every budget checked as a plan)."""
    samplers = _samplers(table, "budget", BUDGET_KEYS)
    max_spp, min_spp = _spp_range(table, "budget", Sweep.budget_max_spp, Sweep.budget_min_spp)
    budgets = table.get("budgets")
    if not isinstance(budgets, list) or not budgets:
        raise TypeError("budget.budgets must be a non-empty list of numbers")
    for b in budgets:
        if isinstance(b, bool) or not isinstance(b, (int, float)):
            raise TypeError(f"budget.budgets must hold numbers, got {b!r}")
        Plan(budget=float(b), max_spp=max_spp, min_spp=min_spp)
    return {"budget_samplers": samplers, "budgets": tuple(float(b) for b in budgets),
            "budget_max_spp": max_spp, "budget_min_spp": min_spp}


def load_config(path: str | Path) -> Sweep:
    """Read and validate a ``.toml`` or ``.json`` sweep config."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"sweep config {str(path)!r} cannot be read: {exc.strerror}") from None
    if path.suffix == ".json":
        loads, errors = json.loads, json.JSONDecodeError
    elif tomllib is None:
        raise ValueError(f"sweep config {str(path)!r}: TOML needs Python >= 3.11 or the "
                         "tomli package (pip install tomli); JSON configs need neither")
    else:
        loads, errors = tomllib.loads, tomllib.TOMLDecodeError
    try:
        data = loads(text)
    except errors as exc:
        raise ValueError(f"sweep config {str(path)!r} is not valid: {exc}") from None
    return parse_config(data)


def jobs(sweep: Sweep) -> list[Job]:
    """Every job of the grid, in a fixed order (scene, seed, kind, sampler, spp, threshold
    or budget)."""
    out = []
    for scene in sweep.scenes:
        scene_hash = scenes.fingerprint(scenes.scene_file(scene)[1])
        common = {"scene": scene, "scene_hash": scene_hash, "res": sweep.res,
                  "reference_spp": sweep.reference_spp, "variant": sweep.variant,
                  "warm_repeats": sweep.warm_repeats}
        for seed in sweep.seeds:
            out += [Job(kind="uniform", sampler=s, spp=spp, threshold=None, min_spp=None,
                        seed=seed, **common)
                    for s in sweep.uniform_samplers for spp in sweep.uniform_spp]
            out += [Job(kind="adaptive", sampler=s, spp=sweep.max_spp, threshold=t,
                        min_spp=sweep.min_spp, seed=seed, **common)
                    for s in sweep.adaptive_samplers for t in sweep.thresholds.get(scene, ())]
            out += [Job(kind="budget", sampler=s, spp=sweep.budget_max_spp, threshold=None,
                        min_spp=sweep.budget_min_spp, seed=seed, budget=b, **common)
                    for s in sweep.budget_samplers for b in sweep.budgets]
    return out

