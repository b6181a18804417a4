"""Where a sweep's tasks run: in this process (:class:`InlineExecutor`), a local pool of
processes (:class:`PoolExecutor`) or a Dask cluster (:class:`DaskExecutor`, and
:func:`local_cluster` to start one on this machine), each an :class:`Executor`.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import json
import multiprocessing
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, Protocol

from .. import provenance
from .config import integer

__all__ = ["DaskExecutor", "Executor", "InlineExecutor", "PoolExecutor", "STOP_WAIT",
           "executor", "local_cluster", "stop_processes"]

#: Seconds a terminated process has to end before it is killed.
STOP_WAIT = 5.0


class Executor(Protocol):
    """What the driver asks of a runner.

    ``resolves_futures``: whether a task may take another task's future as an argument (Dask
    runs it after that one), or the driver must pass the result.
    """

    resolves_futures: bool

    def submit(self, fn: Callable, *args: object, resources: dict) -> Any:
        """Start ``fn(*args)`` on a worker that offers ``resources``; its future."""

    def wait_first(self, pending: Sequence) -> list:
        """The futures of ``pending`` that are done: at least one, after waiting if need be."""

    def close(self) -> None:
        """Let go of the workers (tasks still running are abandoned)."""

class _Deferred:
    """A future of the in-process runner: runs when the driver waits for it."""

    def __init__(self, fn: Callable, args: tuple) -> None:
        self._fn, self._args, self._done, self._value, self._error = fn, args, False, None, None

    def run(self) -> None:
        """Run the task, once; its error is kept for :meth:`result`."""
        if not self._done:
            try:
                self._value = self._fn(*self._args)
            except Exception as exc:  # recorded like a remote task's failure
                self._error = exc
            self._done = True

    def result(self) -> object:
        """The task's value (run first if need be), or its error raised."""
        self.run()
        if self._error is not None:
            raise self._error
        return self._value


class InlineExecutor(Executor):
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


class PoolExecutor(Executor):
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


class DaskExecutor(Executor):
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
    root = str(provenance.ROOT)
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
    """Terminate ``procs`` in order, then wait for each (killed after :data:`STOP_WAIT`)."""
    for proc in procs:
        if proc.poll() is None:
            proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=STOP_WAIT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def executor(cluster: str | None, workers: int) -> Executor:
    """The runner: Dask at ``cluster``, else a local pool of ``workers`` > 1, else inline."""
    if cluster is not None:
        return DaskExecutor(cluster)
    integer(workers, "workers", minimum=1)
    return PoolExecutor(workers) if workers > 1 else InlineExecutor()

