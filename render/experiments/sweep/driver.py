"""The driver of a sweep: the jobs the store lacks go to an executor, references first, and
each row is stored as its job completes (:func:`run`); :func:`stored_rows` reads them back.

References are one task per (scene, resolution, spp, variant): on a cluster each job takes its
reference's future, so no worker renders a reference again; the pool and inline runners render
the references before any job. Workers write the images; the driver alone writes the store.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

from tqdm import tqdm

from ...interrupt import interrupted
from ..common import SAMPLERS, prepare_output, unavailable_samplers
from .config import Job, Sweep, integer, jobs
from .executors import Executor, executor
from .store import STORE_NAME, Store, code_fingerprint, job_key
from .tasks import render_reference, run_job, setup

__all__ = ["run", "stored_rows"]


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
    integer(retries, "retries", minimum=0)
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
        with _noting_sigint() as sigint:
            refs = _references(ex, todo, out, progress, sigint)
            return _run_jobs(ex, todo, refs, out, store, code, retries=retries,
                             progress=progress, sigint=sigint)
    finally:
        ex.close()


def _references(ex: Executor, todo: dict[str, Job], out: Path, progress: bool,
                sigint: Callable[[], bool]) -> dict[tuple, object]:
    """One reference task per (scene, res, spp, variant) of ``todo``: its future on a runner
    that resolves futures, else its result (the pool and inline runners render them first)."""
    refs = {}
    for job in todo.values():
        spec = (job.scene, job.res, job.reference_spp, job.variant)
        if spec not in refs:
            refs[spec] = ex.submit(render_reference, *spec, str(out / "cache"),
                                   resources=job.resources)
    if ex.resolves_futures:
        return refs
    try:
        return {spec: fut.result() for spec, fut in
                tqdm(refs.items(), desc="references", unit="ref", disable=not progress)}
    except Exception as exc:
        _stop_if_interrupted(exc, sigint)
        raise


def _run_jobs(ex: Executor, todo: dict[str, Job], refs: dict[tuple, object], out: Path,
              store: Store, code: str, *, retries: int, progress: bool,
              sigint: Callable[[], bool]) -> list[str]:
    """Submit every job of ``todo``, store each row as it comes and resubmit a failed job up
    to ``retries`` times; the failures left."""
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
                    _stop_if_interrupted(exc, sigint)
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


def _stop_if_interrupted(exc: Exception, sigint: Callable[[], bool]) -> None:
    """KeyboardInterrupt where ``exc`` comes of a Ctrl-C (stop, file nothing as failed)."""
    if interrupted(exc) or sigint():
        raise KeyboardInterrupt from exc


@contextlib.contextmanager
def _noting_sigint() -> Iterator[Callable[[], bool]]:
    """Yield a function that tells whether a Ctrl-C (SIGINT) came since entering.

    Mitsuba's scene parser hands a KeyboardInterrupt raised in a Python plugin back as a
    RuntimeError whose message alone names it, so the error's chain cannot tell
    (:func:`render.interrupt.interrupted`). The handler then raises KeyboardInterrupt as
    Python's own does. Off the main thread, or where SIGINT has another handler (or is
    ignored), nothing changes and the function answers False.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield lambda: False
        return
    seen = []

    def note(signum: int, frame: object) -> None:
        seen.append(signum)
        signal.default_int_handler(signum, frame)

    signal.signal(signal.SIGINT, note)
    try:
        yield lambda: bool(seen)
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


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
