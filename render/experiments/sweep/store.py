"""The results store of a sweep: one SQLite row per job key, and every failed attempt.

A job's key (:func:`job_key`) is the SHA-256 of its full configuration and of
:func:`code_fingerprint`, the sources that determine its numbers, so a change of any of them
makes the job new, and a rerun skips every key the store holds.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import sqlite3
import time
from collections.abc import Sequence
from pathlib import Path

from .. import provenance
from .config import Job

__all__ = ["CODE_EXCLUDED", "CODE_FILES", "RESULT_RTOL", "STORE_NAME", "Store",
           "code_fingerprint", "job_key", "same_results"]

#: File name of the results store in the output folder.
STORE_NAME = "sweep.sqlite"
#: Sources whose change changes a job's numbers: the renderer, the experiments' rendering and
#: scoring code, this package and the sampler library and plugins (not the CLIs, reports or
#: figures).
CODE_FILES = ("render/*.py", "render/experiments/common.py",
              "render/experiments/metrics.py", "render/experiments/scenes.py",
              "render/experiments/sweep/*.py", "sampler/*.py", "sampler/mitsuba/*.py")
#: Sources outside the set of :data:`CODE_FILES` (tooling that renders nothing).
CODE_EXCLUDED = ("sampler/cli.py", "sampler/__main__.py", "render/cli.py", "render/__main__.py",
                 "render/render_image.py", "render/interrupt.py")
#: Relative tolerance of :func:`same_results` on the metrics (see there).
RESULT_RTOL = 1e-6


def code_fingerprint(root: Path | None = None) -> str:
    """SHA-256 of the sources of :data:`CODE_FILES` under ``root`` (the project's folder)."""
    root = provenance.ROOT if root is None else Path(root)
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
        """Close the connection (the store's file stays)."""
        self._db.close()

    def finished(self) -> set[str]:
        """The keys of every stored row."""
        return {key for (key,) in self._db.execute("SELECT key FROM rows")}

    def add(self, key: str, job: Job, row: dict) -> bool:
        """Record ``row`` of ``job``; False (and nothing written) when ``key`` is already there."""
        with self._db:
            cursor = self._db.execute(
                "INSERT OR IGNORE INTO rows (key, job, row, finished) VALUES (?, ?, ?, ?)",
                (key, json.dumps(dataclasses.asdict(job)), json.dumps(row), time.time()))
        return cursor.rowcount == 1

    def fail(self, key: str, job: Job, attempt: int, error: str) -> None:
        """Record that attempt ``attempt`` (0 for the first) of ``job`` raised ``error``."""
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
        """Every failed attempt, oldest first: ``{"key", "attempt", "error"}``."""
        return [{"key": k, "attempt": a, "error": e} for k, a, e in self._db.execute(
            "SELECT key, attempt, error FROM failures ORDER BY rowid")]



def same_results(a: list[dict], b: list[dict], *, rtol: float = RESULT_RTOL) -> bool:
    """Whether two runs of the same jobs gave the same rows, ``seconds`` aside.

    Every field must be equal except relMSE, FLIP and missed, which may differ by ``rtol``
    (relative): Dr.Jit's LLVM backend adds samples into pixels with atomic float adds from
    several threads, so the order of the additions, and with it the last bits of an image,
    changes from render to render, within one process too.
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

