"""Experiments built on the renderer and the library: the paper's 2x experiment
(:mod:`.experiment`), the sampler comparison (:mod:`.compare`, a sweep plus its report) and its
equal-error analysis (:mod:`.equal_error`), sweeps of render jobs embedded or on a Dask cluster
with a resumable results store (:mod:`.sweep`), the paper's point-set figures (:mod:`.figures`)
and the speed benchmark (:mod:`.bench`); what they share (reference cache, sampler registry,
scoring, figures, Markdown tables) is in :mod:`.common`, scenes by name in :mod:`.scenes`, the
error metrics in :mod:`.metrics`, verdicts computed from the numbers in :mod:`.verdicts`; every
plot's look of a method in :mod:`.styles`, what made a result in :mod:`.provenance`, and the
result viewer page of any output folder in :mod:`.viewer`."""
