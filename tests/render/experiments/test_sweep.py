"""Sweeps: configs, job keys, the results store, and the real runners (inline, a local Dask
cluster with a worker killed mid-sweep, a driver interrupted by SIGINT)."""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
import contextlib
import dataclasses
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from render import cli, images
from render.experiments import sweep
from render.experiments.common import SAMPLERS

ROOT = Path(__file__).resolve().parents[3]
#: 10 jobs on 16x16 images: 2 seeds x (2 uniform samplers x 2 spp + 1 adaptive threshold).
CONFIG = {
    "scenes": ["dof"], "res": 16, "seeds": [0, 1], "reference_spp": 64, "warm_repeats": 2,
    "uniform": {"samplers": ["elimination", "independent"], "spp": [4, 16]},
    "adaptive": {"samplers": ["elimination"], "max_spp": 16, "min_spp": 4,
                 "thresholds": [0.01]},
}
def _env() -> dict:
    """The environment of processes a test starts: this checkout first on the path, and the
    test run's private set cache (XDG_CACHE_HOME, set by conftest)."""
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}


def _stored(out: Path) -> list[tuple]:
    """(key, finished) of every row of the store, read with a connection of our own."""
    with sqlite3.connect(out / sweep.STORE_NAME) as db:
        return db.execute("SELECT key, finished FROM rows ORDER BY rowid").fetchall()


def _wait_for_rows(out: Path, n: int, proc: subprocess.Popen | None = None,
                   timeout: float = 90) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with contextlib.suppress(sqlite3.OperationalError):  # the store is being created
            if (out / sweep.STORE_NAME).is_file() and len(_stored(out)) >= n:
                return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process ended early: {proc.returncode}")
        time.sleep(0.1)
    raise AssertionError(f"fewer than {n} rows after {timeout} s")


@pytest.fixture(scope="module")
def embedded(tmp_path_factory):
    """The sweep of CONFIG run inline in this process: its output folder and rows."""
    import mitsuba as mi

    out = tmp_path_factory.mktemp("embedded")
    rows = sweep.run(sweep.parse_config(CONFIG), out, progress=False)
    mi.set_variant("llvm_ad_rgb")
    return out, rows


# --- configs ---------------------------------------------------------------------------

def test_cuda_jobs_ask_for_a_gpu():
    grid = sweep.jobs(sweep.parse_config({**CONFIG, "variant": "cuda_ad_rgb"}))
    assert all(j.resources == {"GPU": 1} for j in grid)
    assert all(j.resources == {} for j in sweep.jobs(sweep.parse_config(CONFIG)))


def test_grid_of_a_config():
    grid = sweep.jobs(sweep.parse_config(CONFIG))
    assert len(grid) == 10
    assert sum(j.kind == "uniform" for j in grid) == 8
    adaptive = [j for j in grid if j.kind == "adaptive"]
    assert {(j.spp, j.threshold, j.min_spp) for j in adaptive} == {(16, 0.01, 4)}
    assert all(j.threshold is None and j.min_spp is None for j in grid if j.kind == "uniform")
    assert {j.method for j in grid} == {"uniform-elimination", "uniform-independent",
                                        "adaptive-elimination"}


def test_thresholds_per_scene():
    data = {**CONFIG, "scenes": ["dof", "room"],
            "adaptive": {**CONFIG["adaptive"], "thresholds": {"room": [0.1, 0.2],
                                                              "default": [0.01]}}}
    grid = sweep.jobs(sweep.parse_config(data))
    assert {j.threshold for j in grid if j.scene == "room" and j.kind == "adaptive"} == {0.1,
                                                                                       0.2}
    assert {j.threshold for j in grid if j.scene == "dof" and j.kind == "adaptive"} == {0.01}
    del data["adaptive"]["thresholds"]["default"]
    with pytest.raises(ValueError, match="no list for scene 'dof'"):
        sweep.parse_config(data)


@pytest.mark.parametrize("change, error, message", [
    ({"scenes": ["dof", "nowhere"]}, ValueError, "unknown scene 'nowhere'; valid scenes: cornell-box, dof, room, veach-mis"),
    ({"uniform": {"samplers": ["halton"], "spp": [4]}}, ValueError,
     "unknown sampler 'halton'; valid samplers: elimination"),
    ({"res": 0}, ValueError, "res must be >= 1"),
    ({"res": 16.0}, TypeError, "res must be an integer"),
    ({"seeds": []}, TypeError, "seeds"),
    ({"colour": 1}, ValueError, "unknown config key 'colour'"),
    ({"adaptive": {**CONFIG["adaptive"], "max_spp": 24}}, ValueError, "power of two"),
    ({"adaptive": {**CONFIG["adaptive"], "thresholds": [-1.0]}}, ValueError, ">= 0"),
    ({"uniform": {}, "adaptive": {}}, ValueError, "has no"),
])
def test_bad_configs_are_refused(change, error, message):
    with pytest.raises(error, match=message):
        sweep.parse_config({**CONFIG, **change})


def test_cli_exits_2_listing_valid_names(tmp_path, capsys):
    config = tmp_path / "bad.json"
    config.write_text(json.dumps({**CONFIG, "uniform": {"samplers": ["halton"], "spp": [4]}}))
    assert cli.main(["sweep", str(config), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "unknown sampler 'halton'" in err and "independent" in err and "ldsampler" in err
    config.write_text(json.dumps({**CONFIG, "scenes": ["nowhere"]}))
    assert cli.main(["sweep", str(config), "--out", str(tmp_path / "o")]) == 2
    assert "valid scenes: cornell-box, dof, room, veach-mis" in capsys.readouterr().err


def test_unreadable_configs(tmp_path):
    (tmp_path / "bad.toml").write_text("scenes = [\n")
    with pytest.raises(ValueError, match="is not valid"):
        sweep.load_config(tmp_path / "bad.toml")
    with pytest.raises(ValueError, match="cannot be read"):
        sweep.load_config(tmp_path / "missing.json")


def test_toml_and_json_configs_agree(tmp_path):
    toml = tmp_path / "s.toml"
    toml.write_text('scenes = ["dof"]\nres = 16\nseeds = [0, 1]\nreference_spp = 64\n'
                    'warm_repeats = 2\n[uniform]\nsamplers = ["elimination", "independent"]\n'
                    'spp = [4, 16]\n[adaptive]\nsamplers = ["elimination"]\nmax_spp = 16\n'
                    'min_spp = 4\nthresholds = [0.01]\n')
    (tmp_path / "s.json").write_text(json.dumps(CONFIG))
    assert sweep.load_config(toml) == sweep.load_config(tmp_path / "s.json")
    assert sweep.load_config(toml) == sweep.parse_config(CONFIG)


def test_shipped_compare_configs_parse():
    from render.experiments import compare

    quick = sweep.load_config(compare.QUICK_CONFIG)
    assert quick.report == "compare" and len(quick.seeds) >= 2
    # The default grid names scenes and samplers that later work adds; its shape is checked
    # on the raw TOML.
    data = sweep.config.tomllib.loads(compare.CONFIG.read_text())
    assert data["uniform"]["spp"] == [4, 8, 16, 32, 64, 128, 256]
    assert len(data["uniform"]["samplers"]) == 8 and data["adaptive"]["max_spp"] == 256
    assert set(data["uniform"]["samplers"]) | set(data["adaptive"]["samplers"]) <= set(
        SAMPLERS)
    assert max(data["adaptive"]["thresholds"]["cornell-box"]) >= 0.05


# --- keys and store --------------------------------------------------------------------

def test_key_covers_configuration_and_code(tmp_path):
    job = sweep.jobs(sweep.parse_config(CONFIG))[0]
    code = sweep.code_fingerprint()
    keys = {sweep.job_key(job, code)}
    for change in ({"seed": 7}, {"spp": 8}, {"scene_hash": "0" * 12}, {"warm_repeats": 5},
                   {"variant": "cuda_ad_rgb"}):
        keys.add(sweep.job_key(dataclasses.replace(job, **change), code))
    keys.add(sweep.job_key(job, "another code"))
    assert len(keys) == 7
    # The fingerprint follows the renderer and the samplers, not the reports or the CLI.
    for part in ("render", "sampler"):
        shutil.copytree(ROOT / part, tmp_path / part,
                        ignore=shutil.ignore_patterns("__pycache__"))
    before = sweep.code_fingerprint(tmp_path)
    assert before == code
    for harmless in ("render/experiments/compare.py", "render/cli.py", "sampler/cli.py"):
        (tmp_path / harmless).write_text((tmp_path / harmless).read_text() + "\n# note\n")
    assert sweep.code_fingerprint(tmp_path) == before
    package = sorted(p.relative_to(ROOT).as_posix()
                     for p in (ROOT / "render/experiments/sweep").glob("*.py"))
    assert len(package) == 7  # the sweep package's own modules count, each of them
    for relevant in ("render/adaptive.py", "sampler/mitsuba/elimination.py",
                     "render/experiments/metrics.py", *package):
        path = tmp_path / relevant
        original = path.read_text()
        path.write_text(original + "\n# change\n")
        assert sweep.code_fingerprint(tmp_path) != before, relevant
        path.write_text(original)


def test_job_keys_and_fingerprints_are_pinned(tmp_path):
    """A key is the first 24 hex digits of SHA-256 over the job's fields (JSON, sorted keys),
    a NUL and the code fingerprint; the fingerprint is SHA-256 over ``path NUL content`` of
    each source of CODE_FILES in sorted order. Digests pinned: a change of either rule would
    re-run every stored job."""
    common = {"scene": "dof", "scene_hash": "0123456789ab", "res": 16, "seed": 1,
              "reference_spp": 256, "variant": "llvm_ad_rgb", "warm_repeats": 2}
    budget = sweep.Job(kind="budget", sampler="elimination", spp=64, threshold=None, min_spp=8,
                       budget=16.0, **common)
    uniform = sweep.Job(kind="uniform", sampler="independent", spp=4, threshold=None,
                        min_spp=None, **{**common, "seed": 0})
    assert sweep.job_key(budget, "code") == "ccc29936e9d7362e6096f0a9"
    assert sweep.job_key(uniform, "code") == "87b03ad6420e7c3cb725524d"
    for path, text in {"render/adaptive.py": "a = 1\n", "render/cli.py": "cli\n",
                       "sampler/mitsuba/sets.py": "s\n", "render/experiments/metrics.py": "m\n",
                       "render/experiments/compare.py": "c\n"}.items():
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text(text)
    # render/adaptive.py, render/experiments/metrics.py and sampler/mitsuba/sets.py count;
    # the CLI and the report do not.
    assert sweep.code_fingerprint(tmp_path) == (
        "28341e1631859e05813a6c0374cd51ca3beb0ce47635eca312d17444e024cae5")


def test_same_results():
    row = {"key": "k", "samples": 10, "seconds": 1.0, "relmse": 0.25, "flip": 0.1,
           "missed": None}
    assert sweep.same_results([row], [{**row, "seconds": 2.0, "relmse": 0.25 * (1 + 1e-9)}])
    # The tolerance is 1e-6 relative: 9e-7 is the same result, 1.1e-6 is not.
    assert sweep.same_results([row], [{**row, "flip": 0.1 * (1 + 9e-7)}])
    assert not sweep.same_results([row], [{**row, "flip": 0.1 * (1 + 1.1e-6)}])
    assert not sweep.same_results([row], [{**row, "relmse": 0.25 * (1 + 1e-4)}])
    assert not sweep.same_results([row], [{**row, "samples": 11}])
    assert not sweep.same_results([row], [{**row, "missed": 0.0}])
    assert not sweep.same_results([row], [row, row])


def test_store_records_a_key_once(tmp_path):
    job = sweep.jobs(sweep.parse_config(CONFIG))[0]
    store = sweep.Store(tmp_path / "s.sqlite")
    try:
        assert store.add("k1", job, {"relmse": 1.0})
        assert not store.add("k1", job, {"relmse": 2.0})  # a second completion is ignored
        store.fail("k2", job, 0, "RuntimeError: boom")
        assert store.rows() == [{"relmse": 1.0}] and store.finished() == {"k1"}
        assert store.failures() == [{"key": "k2", "attempt": 0, "error": "RuntimeError: boom"}]
        assert store.rows(["k2", "k1"]) == [{"relmse": 1.0}]
    finally:
        store.close()
    with sqlite3.connect(tmp_path / "s.sqlite") as db:
        assert db.execute("PRAGMA journal_mode").fetchone() == ("wal",)


def test_failed_job_is_recorded_and_retried(tmp_path, monkeypatch):
    calls = []
    real = sweep.run_job

    def flaky(job, key, *args):
        calls.append(key)
        if len(calls) <= 2:  # the first two attempts fail
            raise RuntimeError("lost the device")
        return real(job, key, *args)

    monkeypatch.setattr(sweep.driver, "run_job", flaky)
    config = sweep.parse_config({**CONFIG, "seeds": [0], "adaptive": {},
                                 "uniform": {"samplers": ["independent"], "spp": [4]}})
    with pytest.raises(RuntimeError, match="1 of 1 jobs failed after 0 retries"):
        sweep.run(config, tmp_path, progress=False)
    assert len(calls) == 1  # no retry without --retries
    rows = sweep.run(config, tmp_path, retries=1, progress=False)
    assert len(rows) == 1 and len(calls) == 3  # the rerun: failed again, retried, passed
    store = sweep.Store(tmp_path / sweep.STORE_NAME)
    try:
        assert [f["error"] for f in store.failures()] == ["RuntimeError: lost the device"] * 2
    finally:
        store.close()


def _chained_interrupt() -> None:
    """Ctrl-C as Dr.Jit hands it back from inside mi.render: chained to a RuntimeError."""
    raise RuntimeError("error while performing a custom operation") from KeyboardInterrupt()


def _parser_interrupt() -> None:
    """Ctrl-C as Mitsuba's scene parser hands it back from a Python plugin's constructor: a
    new RuntimeError that names it in its message only."""
    try:
        signal.raise_signal(signal.SIGINT)
    except KeyboardInterrupt:
        pass
    raise RuntimeError("failed to instantiate sampler plugin: KeyboardInterrupt")


@pytest.mark.parametrize("interrupt", [_chained_interrupt, _parser_interrupt])
def test_interrupt_inside_a_job_stops_the_inline_sweep(tmp_path, monkeypatch, interrupt):
    """Ctrl-C while the second job renders or loads its scene: the sweep stops with
    KeyboardInterrupt, the first row is kept, and the job is not filed as failed (a rerun
    runs it)."""
    real, calls = sweep.run_job, []

    def interrupted_second(job, key, *args):
        calls.append(key)
        if len(calls) == 2:
            interrupt()
        return real(job, key, *args)

    monkeypatch.setattr(sweep.driver, "run_job", interrupted_second)
    config = sweep.parse_config({**CONFIG, "seeds": [0], "adaptive": {},
                                 "uniform": {"samplers": ["independent"], "spp": [4, 16]}})
    with pytest.raises(KeyboardInterrupt):
        sweep.run(config, tmp_path, progress=False)
    assert len(calls) == 2 and len(_stored(tmp_path)) == 1
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    store = sweep.Store(tmp_path / sweep.STORE_NAME)
    try:
        assert store.failures() == []
    finally:
        store.close()
    assert len(sweep.run(config, tmp_path, progress=False)) == 2 and len(calls) == 3


# --- the runners -----------------------------------------------------------------------

def test_worker_with_other_code_or_scene_refuses(embedded, tmp_path):
    out, rows = embedded
    job = sweep.jobs(sweep.parse_config(CONFIG))[0]
    (ref,) = (out / "cache").glob("reference-*.exr")
    with pytest.raises(RuntimeError, match="sources differ"):
        sweep.run_job(job, "k", str(ref), str(tmp_path), "0" * 64)
    other = dataclasses.replace(job, scene_hash="0" * 12)
    with pytest.raises(RuntimeError, match="scene 'dof' differs"):
        sweep.run_job(other, "k", str(ref), str(tmp_path), sweep.code_fingerprint())
    assert not (tmp_path / "images").exists()


def test_embedded_rows_follow_the_contract(embedded):
    out, rows = embedded
    assert len(rows) == 10 and len({r["key"] for r in rows}) == 10
    for r in rows:
        assert r["method"] == f"{r['kind']}-{r['sampler']}"
        assert r["samples"] == (r["spp"] * 256 if r["kind"] == "uniform" else r["samples"])
        assert (r["missed"] is None) == (r["kind"] == "uniform") == (r["threshold"] is None)
        assert r["relmse"] > 0 and 0 < r["flip"] < 1 and r["seconds"] > 0
        assert (out / r["image"]).is_file()
        # A non-uniform job's spp map is a channel of its EXR; its sum is the samples traced.
        spp = images.read_exr_channel(out / r["image"], "spp")
        assert r["spp_channel"] == (None if r["kind"] == "uniform" else "spp")
        assert (spp is None) == (r["kind"] == "uniform")
        if spp is not None:
            assert spp.shape == (16, 16) and int(spp.sum()) == r["samples"]
            assert set(spp.ravel()) <= {4, 8, 16}
        assert r["code"].startswith(("git ", "sample-elimination ")) and r["machine"]
    adaptive = [r for r in rows if r["kind"] == "adaptive"]
    assert all(4 * 256 <= r["samples"] < 16 * 256 for r in adaptive)
    assert len(list((out / "cache").glob("reference-*.exr"))) == 1  # one per scene and res


def test_rerun_skips_finished_jobs_and_report_only(embedded, capsys, tmp_path):
    out, rows = embedded
    before = _stored(out)
    config = tmp_path / "s.json"
    config.write_text(json.dumps(CONFIG))
    assert cli.main(["sweep", str(config), "--out", str(out)]) == 0
    assert "10 already in" in capsys.readouterr().out
    assert _stored(out) == before  # nothing re-run, nothing recorded twice
    (out / "README.md").unlink()
    assert cli.main(["sweep", str(config), "--out", str(out), "--report-only"]) == 0
    assert json.loads((out / "rows.json").read_text()) == rows
    assert (out / "README.md").read_text().count("| dof |") == 10


def test_dask_cluster_survives_a_killed_worker(embedded, tmp_path):
    """Same jobs on a local cluster (a scheduler, two worker processes, 127.0.0.1); one worker
    SIGKILLed after the first rows: every job has one row, with the embedded run's numbers
    (fixed seeds, same code); every process started is gone afterwards."""
    import threading

    pytest.importorskip("distributed", reason="the [cluster] extra (Dask) is not installed")
    out = tmp_path / "cluster"
    result = {}
    with sweep.local_cluster(2, tmp_path) as (address, workers):
        def drive():
            try:
                result["rows"] = sweep.run(sweep.parse_config(CONFIG), out, cluster=address,
                                           progress=False)
            except BaseException as exc:  # reported by the main thread
                result["error"] = exc

        driver = threading.Thread(target=drive)
        driver.start()
        try:
            _wait_for_rows(out, 2)
            workers[0].send_signal(signal.SIGKILL)
            workers[0].wait(timeout=15)
            assert len(_stored(out)) < 10, "the sweep ended before the worker was killed"
        finally:
            driver.join(timeout=120)
    assert all(w.poll() is not None for w in workers)
    assert "error" not in result, result.get("error")
    keys = [k for k, _ in _stored(out)]
    assert len(keys) == len(set(keys)) == 10
    assert sweep.same_results(result["rows"], embedded[1])
    assert all((out / r["image"]).is_file() for r in result["rows"])


def test_interrupted_driver_resumes_without_duplicates(embedded, tmp_path):
    """SIGINT to the driver: exit 130 with the finished rows stored; a rerun skips them,
    runs the rest once, and gives the uninterrupted run's rows. Eight seeds (40 jobs, a few
    seconds) so that the sweep cannot end before the signal, however fast the machine."""
    config = tmp_path / "s.json"
    config.write_text(json.dumps({**CONFIG, "seeds": list(range(8))}))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "render", "sweep", str(config), "--out", str(out)]
    # A parent that ignores SIGINT (as some earlier test's cluster leaves pytest) would pass
    # that on, and Python then raises no KeyboardInterrupt: the child restores the default.
    proc = subprocess.Popen(command, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        _wait_for_rows(out, 1, proc)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        sweep.stop_processes([proc])
    assert proc.returncode == 130, err
    first = _stored(out)
    assert 1 <= len(first) < 40, "the sweep ended before the interrupt"
    done = subprocess.run(command, env=_env(), capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    assert f"{len(first)} already in" in done.stdout
    final = _stored(out)
    assert final[:len(first)] == first  # the finished jobs were neither re-run nor re-recorded
    assert len(final) == len({k for k, _ in final}) == 40
    rows = {r["key"]: r for r in json.loads((out / "rows.json").read_text())}
    assert sweep.same_results([rows[r["key"]] for r in embedded[1]], embedded[1])


def test_local_pool_gives_the_same_rows(embedded, tmp_path):
    """--workers 2: two spawned processes run the jobs; the rows are the inline run's."""
    config = sweep.parse_config({**CONFIG, "seeds": [1]})
    rows = sweep.run(config, tmp_path, workers=2, progress=False)
    inline = {r["key"]: r for r in embedded[1]}
    assert len(rows) == 5 and sweep.same_results(rows, [inline[r["key"]] for r in rows])


def _has_cuda() -> bool:
    import drjit as dr
    import mitsuba as mi

    return "cuda_ad_rgb" in mi.variants() and dr.has_backend(dr.JitBackend.CUDA)


@pytest.mark.skipif(not _has_cuda(), reason="no CUDA device (the cuda_ad_rgb variant needs one)")
def test_cuda_jobs_run_on_a_gpu_worker(tmp_path):
    """A cuda sweep on a cluster whose one worker offers GPU=1: the jobs (which ask for it)
    and their reference run there."""
    pytest.importorskip("distributed", reason="the [cluster] extra (Dask) is not installed")
    import mitsuba as mi

    config = sweep.parse_config({**CONFIG, "seeds": [0], "variant": "cuda_ad_rgb"})
    try:
        with sweep.local_cluster(1, tmp_path, resources="GPU=1") as (address, _):
            rows = sweep.run(config, tmp_path / "out", cluster=address, progress=False)
    finally:
        mi.set_variant("llvm_ad_rgb")
    assert len(rows) == 5 and all(r["variant"] == "cuda_ad_rgb" for r in rows)
    assert all(r["relmse"] > 0 and 0 < r["flip"] < 1 for r in rows)
