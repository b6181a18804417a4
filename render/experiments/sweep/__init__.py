"""Comparison sweeps: a grid of render jobs described as data, run embedded or on a Dask
cluster, every result kept in a SQLite store that loses nothing.

A sweep config (TOML or JSON, :func:`load_config`) names scenes, a resolution, seeds, the
reference's spp and the runs of each kind::

    scenes = ["dof", "room"]
    res = 64
    seeds = [0, 1]
    reference_spp = 4096
    [uniform]                      # plain mi.render at each spp
    samplers = ["elimination", "independent"]
    spp = [4, 16, 64]
    [adaptive]                     # the threshold rule at each threshold
    samplers = ["elimination"]
    max_spp = 64
    min_spp = 8
    thresholds = [0.002, 0.01]     # or per scene: {dof = [...], default = [...]}
    [budget]                       # the budget rule at each budget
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

Modules, lowest first: :mod:`.config` (the config and its grid), :mod:`.store` (keys, code
fingerprint, the SQLite store), :mod:`.tasks` (what a worker runs), :mod:`.executors` (inline,
process pool, Dask), :mod:`.driver` (:func:`run`, :func:`stored_rows`) and :mod:`.reports`
(``rows.json`` and the generic table). The names below are the package's interface.
"""

from .config import KINDS, Job, Sweep, jobs, load_config, parse_config
from .driver import run, stored_rows
from .executors import executor, local_cluster, stop_processes
from .reports import report_table, write_rows
from .store import (CODE_FILES, RESULT_RTOL, STORE_NAME, Store, code_fingerprint, job_key,
                    same_results)
from .tasks import render_reference, run_job, setup

__all__ = ["CODE_FILES", "KINDS", "RESULT_RTOL", "STORE_NAME", "Job", "Store", "Sweep",
           "code_fingerprint", "executor", "job_key", "jobs", "load_config", "local_cluster",
           "parse_config", "render_reference", "report_table", "run", "run_job",
           "same_results", "setup", "stop_processes", "stored_rows", "write_rows"]
