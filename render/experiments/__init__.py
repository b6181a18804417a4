"""Experiments built on the renderer and the library.

- :mod:`.experiment`: the paper's 2x experiment (its runs by name in :mod:`.experiment_runs`);
- :mod:`.compare`: the sampler comparison, a sweep plus its report; its equal-error analysis
  in :mod:`.equal_error`, written as figures and tables by :mod:`.equal_error_report`;
- :mod:`.sweep`: sweeps of render jobs, embedded or on a Dask cluster, with a resumable
  results store;
- :mod:`.figures`: the paper's point-set figures, and their README's checks against the
  paper in :mod:`.figure_notes`;
- :mod:`.bench`: the speed benchmark of the elimination;
- what they share: the reference cache, sampler registry, scoring, figures and Markdown
  tables in :mod:`.common`, scenes by name in :mod:`.scenes`, the error metrics in
  :mod:`.metrics`, verdicts computed from the numbers in :mod:`.verdicts`, every plot's look of
  a method in :mod:`.styles`, what made a result in :mod:`.provenance`, and the result viewer
  page of any output folder in :mod:`.viewer`.
"""

#: The package itself defines nothing: its modules are the interface.
__all__: list[str] = []
