"""Comparison sweeps: a grid of render jobs described as data, run embedded or on a Dask
cluster, every result kept in a SQLite store that loses nothing.

A sweep config (TOML or JSON, :func:`load_config`) names scenes, a resolution, seeds, the
reference's spp and two kinds of runs::

    scenes = ["dof", "room"]
    res = 64
    seeds = [0, 1]
    reference_spp = 4096
    [uniform]                      # plain mi.render at each spp
    samplers = ["elimination", "independent"]
    spp = [4, 16, 64]
    [adaptive]                     # render.adaptive's threshold rule at each threshold
    samplers = ["elimination"]
    max_spp = 64
    min_spp = 8
    thresholds = [0.002, 0.01]     # or per scene: {dof = [...], default = [...]}
    [budget]                       # render.adaptive's budget rule at each budget
    samplers = ["elimination"]
    budgets = [4, 16, 64]          # mean samples per pixel
    max_spp = 1024
    min_spp = 8

The jobs are the grid (:func:`jobs`): scene x seed x (uniform sampler x spp | adaptive sampler
x threshold | budget sampler x budget). Each job's result is one row of the row contract
(``scene``, ``res``, ``kind``, ``sampler``, ``method``, ``spp``, ``threshold``, ``budget``,
``seed``, ``samples``, ``seconds``, ``relmse``, ``flip``, ``missed``, ``reference_spp``; plus
``min_spp``, ``variant``, ``image`` (the EXR under the output folder), ``spp_channel`` (its
channel of samples per pixel; None for uniform jobs, whose pixels all took ``samples /
pixels``), ``code`` and ``machine`` (:mod:`.provenance`), ``key``, and for budget jobs
``estimated_relmse`` and ``predicted_gain``). ``spp`` is the samples per pixel of a uniform
job and the ``max_spp`` of the others.

A job's key (:func:`job_key`) is the SHA-256 of its full configuration (the scene's content
included) and of :func:`code_fingerprint`, the sources that determine its numbers. The store
(:class:`Store`, ``sweep.sqlite`` in the output folder, WAL mode) holds one row per key,
inserted in one transaction after the job's image is complete on disk; a rerun of the same
sweep skips every key it holds, so a Ctrl-C of the driver or a lost worker costs only the jobs
that were running. A failed job is recorded with its error and resubmitted up to ``retries``
times.

References (:func:`.common.reference`) are one task per (scene, resolution, spp), rendered
into ``<out>/cache`` before any job that scores against them: on a cluster each job depends on
its reference task, so no worker renders a reference again. Workers write images under
``<out>/images`` (on a cluster ``out`` must be on a file system every worker shares) and
return the row to the driver, which alone writes the store.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import hashlib
import json
import math
import multiprocessing
import os
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import mitsuba as mi
import numpy as np
from tqdm import tqdm

from .. import images
from ..plan import Plan
from ..interrupt import interrupted
from . import provenance, scenes
from .common import (SAMPLERS, SPP_CHANNEL, markdown_table, prepare_output, reference,
                     reference_path, sampler_plugin, score, unavailable_samplers)

if sys.version_info >= (3, 11):
    import tomllib
else:  # the standard library's TOML reader arrived in 3.11; before it, its backport
    try:
        import tomli as tomllib
    except ImportError:
        tomllib = None

#: File name of the results store in the output folder.
STORE_NAME = "sweep.sqlite"
KINDS = ("uniform", "adaptive", "budget")
#: Sources whose change changes a job's numbers: the renderer, the experiments' rendering and
#: scoring code and the sampler library and plugins (not the CLIs, reports or figures).
CODE_FILES = ("render/*.py", "render/experiments/common.py",
              "render/experiments/metrics.py", "render/experiments/scenes.py",
              "render/experiments/sweep.py", "sampler/*.py", "sampler/mitsuba/*.py")
#: Sources outside the set of :data:`CODE_FILES` (tooling that renders nothing).
CODE_EXCLUDED = ("sampler/cli.py", "sampler/__main__.py", "render/cli.py", "render/__main__.py",
                 "render/render_image.py", "render/interrupt.py")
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
        return f"{self.kind}-{self.sampler}"

    @property
    def resources(self) -> dict:
        """What a Dask worker must offer to run this job."""
        return GPU_RESOURCES if self.variant.startswith("cuda") else {}


def _int(value: object, what: str, *, minimum: int) -> int:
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
    seeds = data["seeds"]
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = list(range(_int(seeds, "seeds", minimum=1)))
    if not isinstance(seeds, list) or not seeds:
        raise TypeError("seeds must be a count or a non-empty list of integers")
    seeds = tuple(_int(s, "a seed", minimum=0) for s in seeds)
    fields = {"scenes": scene_names, "res": _int(data["res"], "res", minimum=1), "seeds": seeds,
              "reference_spp": _int(data["reference_spp"], "reference_spp", minimum=1)}
    if "variant" in data:
        if not isinstance(data["variant"], str):
            raise TypeError("variant must be a str")
        fields["variant"] = data["variant"]
    if "warm_repeats" in data:
        fields["warm_repeats"] = _int(data["warm_repeats"], "warm_repeats", minimum=1)
    if "report" in data:
        _known([data["report"]], REPORTS, "report")
        fields["report"] = data["report"]
    uniform, adaptive_ = data.get("uniform", {}), data.get("adaptive", {})
    budget_ = data.get("budget", {})
    if not all(isinstance(t, dict) for t in (uniform, adaptive_, budget_)):
        raise TypeError("uniform, adaptive and budget must be tables")
    if not uniform and not adaptive_ and not budget_:
        raise ValueError("the sweep has no [uniform], [adaptive] or [budget] runs")
    if uniform:
        _known(sorted(set(uniform) - UNIFORM_KEYS), sorted(UNIFORM_KEYS), "uniform key")
        fields["uniform_samplers"] = _names(uniform.get("samplers"), "uniform.samplers")
        _known(fields["uniform_samplers"], list(SAMPLERS), "sampler")
        spps = uniform.get("spp")
        if not isinstance(spps, list) or not spps:
            raise TypeError("uniform.spp must be a non-empty list of integers")
        fields["uniform_spp"] = tuple(_int(s, "uniform.spp", minimum=1) for s in spps)
    if adaptive_:
        _known(sorted(set(adaptive_) - ADAPTIVE_KEYS), sorted(ADAPTIVE_KEYS), "adaptive key")
        fields["adaptive_samplers"] = _names(adaptive_.get("samplers"), "adaptive.samplers")
        _known(fields["adaptive_samplers"], list(SAMPLERS), "sampler")
        max_spp = _int(adaptive_.get("max_spp", Sweep.max_spp), "adaptive.max_spp", minimum=1)
        min_spp = _int(adaptive_.get("min_spp", Sweep.min_spp), "adaptive.min_spp", minimum=1)
        Plan(threshold=0.0, max_spp=max_spp, min_spp=min_spp)
        fields.update(max_spp=max_spp, min_spp=min_spp,
                      thresholds=_thresholds(adaptive_.get("thresholds"), scene_names))
    if budget_:
        fields.update(_budget_fields(budget_))
    return Sweep(**fields)


def _budget_fields(table: dict) -> dict:
    """The :class:`Sweep` fields of a ``[budget]`` table (every budget checked as a plan)."""
    _known(sorted(set(table) - BUDGET_KEYS), sorted(BUDGET_KEYS), "budget key")
    samplers = _names(table.get("samplers"), "budget.samplers")
    _known(samplers, list(SAMPLERS), "sampler")
    max_spp = _int(table.get("max_spp", Sweep.budget_max_spp), "budget.max_spp", minimum=1)
    min_spp = _int(table.get("min_spp", Sweep.budget_min_spp), "budget.min_spp", minimum=1)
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


def code_fingerprint(root: Path | None = None) -> str:
    """SHA-256 of the sources of :data:`CODE_FILES` under ``root`` (the project's folder)."""
    root = Path(__file__).resolve().parents[2] if root is None else Path(root)
    files = sorted({p for pattern in CODE_FILES for p in root.glob(pattern)}
                   - {root / p for p in CODE_EXCLUDED})
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


def job_key(job: Job, code: str) -> str:
    """The store key of ``job`` under code fingerprint ``code``."""
    config = json.dumps(dataclasses.asdict(job), sort_keys=True)
    return hashlib.sha256(f"{config}\0{code}".encode()).hexdigest()[:24]


class Store:
    """The SQLite results store: one row per job key, and every failed attempt.

    ``rows`` has the key as PRIMARY KEY and rows are added with ``INSERT OR IGNORE`` in one
    transaction, so a job that completes twice (a worker lost after finishing) is recorded
    once. WAL mode lets a reader (a report) open the store while a sweep writes it.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._db = sqlite3.connect(self.path, timeout=60)
        self._db.execute("PRAGMA journal_mode=WAL")
        with self._db:
            self._db.execute("CREATE TABLE IF NOT EXISTS rows (key TEXT PRIMARY KEY, "
                             "job TEXT NOT NULL, row TEXT NOT NULL, finished REAL NOT NULL)")
            self._db.execute("CREATE TABLE IF NOT EXISTS failures (key TEXT NOT NULL, "
                             "job TEXT NOT NULL, attempt INTEGER NOT NULL, "
                             "error TEXT NOT NULL, at REAL NOT NULL)")

    def close(self) -> None:
        self._db.close()

    def finished(self) -> set[str]:
        return {key for (key,) in self._db.execute("SELECT key FROM rows")}

    def add(self, key: str, job: Job, row: dict) -> bool:
        """Record ``row`` of ``job``; False (and nothing written) when ``key`` is already there."""
        with self._db:
            cursor = self._db.execute(
                "INSERT OR IGNORE INTO rows (key, job, row, finished) VALUES (?, ?, ?, ?)",
                (key, json.dumps(dataclasses.asdict(job)), json.dumps(row), time.time()))
        return cursor.rowcount == 1

    def fail(self, key: str, job: Job, attempt: int, error: str) -> None:
        with self._db:
            self._db.execute("INSERT INTO failures (key, job, attempt, error, at) "
                             "VALUES (?, ?, ?, ?, ?)",
                             (key, json.dumps(dataclasses.asdict(job)), attempt, error,
                              time.time()))

    def rows(self, keys: Sequence[str] | None = None) -> list[dict]:
        """The stored rows (of ``keys`` only, in their order, where given)."""
        stored = {key: json.loads(row) for key, row
                  in self._db.execute("SELECT key, row FROM rows ORDER BY rowid")}
        return list(stored.values()) if keys is None else [stored[k] for k in keys
                                                           if k in stored]

    def failures(self) -> list[dict]:
        return [{"key": k, "attempt": a, "error": e} for k, a, e in self._db.execute(
            "SELECT key, attempt, error FROM failures ORDER BY rowid")]


_configured: set[str] = set()


def setup(variant: str) -> None:
    """Select ``variant`` and register the project's samplers for it (once per process)."""
    if mi.variant() != variant:
        mi.set_variant(variant)
    if variant not in _configured:
        import sampler

        sampler.register()
        _configured.add(variant)


@contextlib.contextmanager
def _quiet_mitsuba() -> Iterator[None]:
    """Mitsuba's errors only: square-only samplers warn at every rounded sample count."""
    logger = mi.logger()
    level = logger.log_level()
    logger.set_log_level(mi.LogLevel.Error)
    try:
        yield
    finally:
        logger.set_log_level(level)


def render_reference(scene: str, res: int, spp: int, variant: str, cache: str) -> str:
    """Task: render (or find) the reference of ``scene`` into ``cache``; its EXR path."""
    setup(variant)
    name, xml = scenes.scene_file(scene)
    reference(xml, name, res=res, spp=spp, cache=Path(cache), progress=False)
    return str(reference_path(xml, name, res=res, spp=spp, cache=Path(cache)))


def _renderer(job: Job, xml: str) -> Callable[[], tuple]:
    """A function that renders ``job`` once and returns ``(image, spp per pixel, estimated
    relMSE, predicted gain)`` (the last two None but for budget jobs)."""
    from ..adaptive import adaptive

    plugin = sampler_plugin(job.sampler)
    scene = scenes.load(scenes.with_sampler(xml, plugin), res=job.res, spp=job.spp)
    if job.kind == "uniform":
        def render() -> tuple:
            image = np.asarray(mi.render(scene, spp=job.spp, seed=job.seed), dtype=np.float32)
            taken = scene.sensors()[0].sampler().sample_count()  # square-only samplers round up
            return image, np.full(image.shape[:2], taken), None, None
        return render
    plugin_sampler = mi.load_dict({**plugin, "sample_count": job.spp})
    rule = {"threshold": job.threshold} if job.kind == "adaptive" else {"budget": job.budget}

    def render() -> tuple[np.ndarray, np.ndarray]:
        result = adaptive(scene, **rule, max_spp=job.spp, min_spp=job.min_spp, seed=job.seed,
                          sampler=plugin_sampler)
        return result.image, result.spp, result.predicted_error, result.predicted_gain
    return render


def run_job(job: Job, key: str, reference_exr: str, out: str, code: str) -> dict:
    """Task: render ``job``, write its image under ``out``, return its row.

    ``code`` is the driver's :func:`code_fingerprint`: a worker whose sources or scene file
    differ from the driver's refuses the job (RuntimeError) rather than file its numbers under
    the driver's key. The first render compiles the kernels; ``seconds`` is the fastest of
    ``warm_repeats`` renders after it. The image is written (atomically) before the row is
    returned, so a row in the store always has its complete file.
    """
    if code_fingerprint() != code:
        raise RuntimeError("this worker's render/sampler sources differ from the driver's")
    xml = scenes.scene_file(job.scene)[1]
    if scenes.fingerprint(xml) != job.scene_hash:
        raise RuntimeError(f"this worker's scene {job.scene!r} differs from the driver's")
    setup(job.variant)
    ref = images.read_exr(reference_exr)
    with _quiet_mitsuba():
        render = _renderer(job, xml)
        image, spp, estimated, gain = render()
        seconds = math.inf
        for _ in range(job.warm_repeats):
            t0 = time.perf_counter()
            render()
            seconds = min(seconds, time.perf_counter() - t0)
    image_path = Path("images") / job.scene / f"{job.method}-{key}.exr"
    # A non-uniform render's samples per pixel go into the same file as a channel: written
    # in one atomic step with the image, they cannot be lost or mismatched apart from it.
    spp_channel = None if job.kind == "uniform" else SPP_CHANNEL
    images.write_exr(Path(out) / image_path, image, channels={} if spp_channel is None else
                     {spp_channel: spp.astype(np.uint32)})
    return {"scene": job.scene, "res": job.res, "kind": job.kind, "sampler": job.sampler,
            "method": job.method, "spp": job.spp, "threshold": job.threshold,
            "budget": job.budget, "seed": job.seed, "samples": int(spp.sum()),
            "seconds": seconds,
            **score(image, ref, spp, max_spp=job.spp, threshold=job.threshold),
            "reference_spp": job.reference_spp, "min_spp": job.min_spp,
            "variant": job.variant, "image": image_path.as_posix(), "spp_channel": spp_channel,
            "code": provenance.code_version(), "machine": provenance.machine(), "key": key,
            "estimated_relmse": estimated, "predicted_gain": gain}


class _Deferred:
    """A future of the in-process runner: runs when the driver waits for it."""

    def __init__(self, fn: Callable, args: tuple) -> None:
        self._fn, self._args, self._done, self._value, self._error = fn, args, False, None, None

    def run(self) -> None:
        if not self._done:
            try:
                self._value = self._fn(*self._args)
            except Exception as exc:  # recorded like a remote task's failure
                self._error = exc
            self._done = True

    def result(self) -> object:
        self.run()
        if self._error is not None:
            raise self._error
        return self._value


class InlineExecutor:
    """Runs every task in this process, one at a time, when the driver waits for it."""

    resolves_futures = False

    def submit(self, fn: Callable, *args: object, resources: dict) -> _Deferred:
        return _Deferred(fn, args)

    def wait_first(self, pending: Sequence[_Deferred]) -> list[_Deferred]:
        first = next(iter(pending))
        first.run()
        return [first]

    def close(self) -> None:
        pass


class PoolExecutor:
    """A local pool of ``workers`` processes (spawned: Dr.Jit's threads do not survive fork)."""

    resolves_futures = False

    def __init__(self, workers: int) -> None:
        self._pool = concurrent.futures.ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("spawn"))

    def submit(self, fn: Callable, *args: object, resources: dict) -> concurrent.futures.Future:
        return self._pool.submit(fn, *args)

    def wait_first(self, pending: Sequence) -> list:
        done, _ = concurrent.futures.wait(pending, return_when=concurrent.futures.FIRST_COMPLETED)
        return list(done)

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class DaskExecutor:
    """A Dask distributed cluster at ``address`` (``tcp://HOST:PORT`` of its scheduler).

    A task may take futures as arguments (a job its reference): Dask runs it after them, on a
    worker that fetches their results. A worker that dies is replaced by the scheduler, which
    reruns its tasks elsewhere.
    """

    resolves_futures = True

    def __init__(self, address: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("--cluster needs Dask distributed: pip install -e '.[cluster]'"
                             ) from None
        try:
            self._client = Client(address, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"no Dask scheduler answers at {address!r}: {exc}") from None

    def submit(self, fn: Callable, *args: object, resources: dict):
        return self._client.submit(fn, *args, resources=resources or None, pure=False)

    def wait_first(self, pending: Sequence) -> list:
        from distributed import wait

        return list(wait(list(pending), return_when="FIRST_COMPLETED").done)

    def close(self) -> None:
        self._client.close()


@contextlib.contextmanager
def local_cluster(workers: int, folder: Path, *, resources: str | None = None,
                  timeout: float = 60) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """A Dask scheduler and ``workers`` single-threaded worker processes on 127.0.0.1 only.

    Yields ``(scheduler address, worker processes)``; stops every process it started on exit,
    also after an error. The processes import this checkout (``PYTHONPATH``) and inherit the
    environment (the sample-set cache among it); the scheduler writes its address to a file in
    ``folder``. ``resources`` (e.g. ``"GPU=1"``) is what each worker offers.
    """
    from distributed import Client

    file = Path(folder) / "scheduler.json"
    file.unlink(missing_ok=True)
    root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [
        root, os.environ.get("PYTHONPATH")]))}
    dask = [sys.executable, "-m", "dask"]
    quiet = {"env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(file)], **quiet)]
    try:
        deadline = time.monotonic() + timeout
        while not file.is_file():
            if time.monotonic() > deadline or procs[0].poll() is not None:
                raise RuntimeError("the Dask scheduler did not start")
            time.sleep(0.05)
        address = json.loads(file.read_text())["address"]
        worker_procs = [subprocess.Popen([*dask, "worker", address, "--host", "127.0.0.1",
                                          "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                          "--name", f"worker-{i}",
                                          *(["--resources", resources] if resources else [])],
                                         **quiet)
                        for i in range(workers)]
        procs += worker_procs
        with Client(address, timeout=timeout) as client:
            client.wait_for_workers(workers, timeout=timeout)
        yield address, worker_procs
    finally:
        stop_processes(procs[::-1])  # workers first: a scheduler that goes first is waited for


def stop_processes(procs: list[subprocess.Popen]) -> None:
    """Terminate ``procs`` in order, then wait for each (killed after 5 s)."""
    for proc in procs:
        if proc.poll() is None:
            proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def executor(cluster: str | None, workers: int):
    """The runner: Dask at ``cluster``, else a local pool of ``workers`` > 1, else inline."""
    if cluster is not None:
        return DaskExecutor(cluster)
    _int(workers, "workers", minimum=1)
    return PoolExecutor(workers) if workers > 1 else InlineExecutor()


def _check_samplers(sweep: Sweep) -> None:
    """ValueError for a sampler whose plugin this installation lacks (where the driver can
    load the sweep's variant; a driver without a GPU leaves cuda sweeps to the workers)."""
    try:
        setup(sweep.variant)
    except (ImportError, RuntimeError, AttributeError):
        return
    names = sorted(set(sweep.uniform_samplers) | set(sweep.adaptive_samplers)
                   | set(sweep.budget_samplers))
    missing = unavailable_samplers(names)
    if missing:
        available = [n for n in SAMPLERS if n not in unavailable_samplers([n])]
        raise ValueError(f"sampler {', '.join(map(repr, missing))} is not available in this "
                         f"installation; valid samplers: {', '.join(available)}")


def run(sweep: Sweep, out: str | Path, *, cluster: str | None = None, retries: int = 0,
        workers: int = 1, progress: bool = True) -> list[dict]:
    """Run every job of ``sweep`` that the store in ``out`` lacks; return the sweep's rows.

    Raises ValueError for bad input, RuntimeError when jobs still fail after ``retries``
    retries (their errors are in the store; the other jobs' rows are kept).
    """
    _int(retries, "retries", minimum=0)
    out = Path(out)
    prepare_output(out)
    _check_samplers(sweep)
    code = code_fingerprint()
    grid = {job_key(job, code): job for job in jobs(sweep)}
    store = Store(out / STORE_NAME)
    try:
        done = store.finished()
        todo = {key: job for key, job in grid.items() if key not in done}
        if progress:
            print(f"sweep: {len(grid)} jobs, {len(grid) - len(todo)} already in "
                  f"{out / STORE_NAME}, {len(todo)} to run")
        failed = _drive(todo, out, store, code, cluster=cluster, retries=retries, workers=workers,
                        progress=progress) if todo else []
        rows = store.rows(list(grid))
    finally:
        store.close()
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(grid)} jobs failed after {retries} "
                           f"retries (errors in {out / STORE_NAME}); first: {failed[0]}")
    return rows


def _drive(todo: dict[str, Job], out: Path, store: Store, code: str, *, cluster: str | None,
           retries: int, workers: int, progress: bool) -> list[str]:
    """Submit references and jobs, record each job as it completes; the failures left."""
    ex = executor(cluster, workers)
    try:
        refs = {}
        for job in todo.values():
            spec = (job.scene, job.res, job.reference_spp, job.variant)
            if spec not in refs:
                refs[spec] = ex.submit(render_reference, *spec, str(out / "cache"),
                                       resources=job.resources)
        if not ex.resolves_futures:  # the pool and inline runners render references first
            refs = {spec: fut.result() for spec, fut in
                    tqdm(refs.items(), desc="references", unit="ref", disable=not progress)}
        pending: dict = {}

        def submit(key: str, attempt: int) -> None:
            job = todo[key]
            ref = refs[(job.scene, job.res, job.reference_spp, job.variant)]
            pending[ex.submit(run_job, job, key, ref, str(out), code,
                              resources=job.resources)] = (key, attempt)

        for key in todo:
            submit(key, 0)
        failed = []
        with tqdm(total=len(todo), desc="sweep", unit="job", disable=not progress) as bar:
            while pending:
                for fut in ex.wait_first(pending):
                    key, attempt = pending.pop(fut)
                    try:
                        row = fut.result()
                    except Exception as exc:  # the job's own error, or a lost worker's
                        if interrupted(exc):  # Ctrl-C inside mi.render: stop, file nothing
                            raise KeyboardInterrupt from exc
                        store.fail(key, todo[key], attempt, f"{type(exc).__name__}: {exc}")
                        if attempt < retries:
                            submit(key, attempt + 1)
                        else:
                            failed.append(f"{todo[key].method} on {todo[key].scene}: {exc}")
                            bar.update()
                        continue
                    store.add(key, todo[key], row)
                    bar.update()
        return failed
    finally:
        ex.close()


#: Relative tolerance of :func:`same_results` on the metrics (see there).
RESULT_RTOL = 1e-6


def same_results(a: list[dict], b: list[dict], *, rtol: float = RESULT_RTOL) -> bool:
    """Whether two runs of the same jobs gave the same rows, ``seconds`` aside.

    Every field must be equal except relMSE, FLIP and missed, which may differ by ``rtol``
    (relative): Dr.Jit's LLVM backend adds samples into pixels with atomic float adds from
    several threads, so the order of the additions, and with it the last bits of an image,
    changes from render to render, within one process too (measured: ~1e-9 relative).
    """
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if x.keys() != y.keys():
            return False
        for key in x.keys() - {"seconds"}:
            if key in ("relmse", "flip", "missed") and x[key] is not None and y[key] is not None:
                if not math.isclose(x[key], y[key], rel_tol=rtol, abs_tol=0.0):
                    return False
            elif x[key] != y[key]:
                return False
    return True


def write_rows(rows: list[dict], out: Path) -> None:
    """``rows.json``: every row of the sweep, as the analysis reads them."""
    images.write_text(Path(out) / "rows.json", json.dumps(rows, indent=1) + "\n")


def report_table(rows: list[dict], out: Path) -> None:
    """The generic report: ``rows.json`` and a README.md with one table line per row."""
    write_rows(rows, out)
    header = ("scene", "method", "spp", "threshold", "budget", "seed", "samples", "seconds",
              "relMSE", "estimated relMSE", "FLIP", "missed")

    def cell(value, fmt: str) -> str:
        return "" if value is None else format(value, fmt)

    lines = [(r["scene"], r["method"], r["spp"], cell(r["threshold"], "g"),
              cell(r.get("budget"), "g"), r["seed"], f"{r['samples']:,}",
              f"{r['seconds']:.3f}", f"{r['relmse']:.5f}", cell(r.get("estimated_relmse"), ".5f"),
              f"{r['flip']:.4f}", "" if r["missed"] is None else f"{100 * r['missed']:.2f}%")
             for r in rows]
    images.write_text(Path(out) / "README.md",
                      f"# Sweep\n\n{len(rows)} jobs; `seconds` is the fastest warm render, "
                      "relMSE and FLIP against the `independent` reference; `spp` is the most "
                      "a pixel of an adaptive or budget job takes.\n\n"
                      + markdown_table(header, lines, align="llrrrrrrrrrr"))


def stored_rows(sweep: Sweep, out: str | Path) -> list[dict]:
    """The rows of ``sweep`` that the store in ``out`` holds (for ``--report-only``)."""
    path = Path(out) / STORE_NAME
    if not path.is_file():
        raise ValueError(f"no results store {str(path)!r}: run the sweep first")
    code = code_fingerprint()
    store = Store(path)
    try:
        return store.rows([job_key(job, code) for job in jobs(sweep)])
    finally:
        store.close()
