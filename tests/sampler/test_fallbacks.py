"""The fast path's fallbacks to the sequential reference run and give the same samples.

Keys ``w << bits | index`` must fit int64 (:func:`sampler.keys.keys_fit`); only absurd
neighbour counts break that, far too big for a test, so the guard is forced here: through
``keys_fit`` for the graph path, and through the key bits of the compiled schedule (one
call per set, all its stages) for the default weight.
"""

import numpy as np
import pytest

import sampler
from sampler import elimination, reference, schedule


@pytest.fixture
def reference_calls(monkeypatch):
    """Counts calls of the sequential reference stage made by the fast path."""
    calls = []
    stage = reference.eliminate_stage

    def spy(*args):
        calls.append(args[0].shape)
        return stage(*args)

    monkeypatch.setattr(reference, "eliminate_stage", spy)
    return calls


@pytest.mark.parametrize("k_sets", [1, 5])
def test_keys_that_do_not_fit_int64_run_the_reference(monkeypatch, reference_calls, k_sets):
    """With keys_fit false the graph path hands every stage to the reference, same result."""
    rng = np.random.default_rng(0)
    points = rng.random((k_sets, 200, 2))
    weight = lambda d, i, j, d_max: (1 - d / d_max) ** 8  # noqa: E731  the graph path
    want = sampler.eliminate(points, 50, progressive=True, weight=weight)
    assert reference_calls == []
    monkeypatch.setattr(elimination, "keys_fit", lambda max_degree, bits: False)
    got = sampler.eliminate(points, 50, progressive=True, weight=weight)
    np.testing.assert_array_equal(got, want)
    assert len(reference_calls) == 6 and reference_calls[0] == (k_sets, 200, 2)  # 6 stages


def test_the_compiled_schedule_checks_that_keys_fit(monkeypatch):
    """The compiled schedule tests every stage's degrees against the int64 key limit: with
    ``keys_fit``'s bound pushed to 0 neighbours (``key_bits`` made huge), every
    set must be reported as not fitting. Catches a compiled path that drops the check."""
    rng = np.random.default_rng(1)
    points = rng.random((4, 320, 2))
    args = elimination.arguments.elimination_arguments(points, 64, progressive=True)
    stages = elimination._schedule(args)
    assert elimination._compiled_schedule(args, stages) is not None
    # The kernels' Python bodies, so that the key bits can be replaced (40 bits leave room for
    # no neighbour at all).
    monkeypatch.setattr(schedule, "key_bits", schedule.njit(lambda set_size: 40))
    for stage in ("_sequential_stage", "_rounds_stage", "_set_schedule"):
        monkeypatch.setattr(schedule, stage, getattr(schedule, stage).py_func)
    monkeypatch.setattr(elimination, "set_schedule", schedule.set_schedule.py_func)
    monkeypatch.setattr(elimination, "eliminate_sets", schedule.eliminate_sets.py_func)
    assert elimination._compiled_schedule(args, stages) is None
    one = elimination.arguments.elimination_arguments(points[0], 64, progressive=True)
    assert elimination._compiled_schedule(one, stages) is None


@pytest.mark.parametrize("sets", [1, 6])
def test_sets_whose_keys_do_not_fit_run_the_stage_path(monkeypatch, sets):
    """When the compiled schedule reports keys that do not fit, eliminate runs the per-stage
    path instead, with the same result (catches a fallback that returns the undefined output
    or drops sets)."""
    rng = np.random.default_rng(2)
    points = rng.random((sets, 320, 2))
    want = sampler.eliminate(points, 64, progressive=True)
    stages = []
    fast = elimination._fast_stage

    def spy(*args, **kwargs):
        stages.append(args[0].shape)
        return fast(*args, **kwargs)

    monkeypatch.setattr(elimination, "_fast_stage", spy)
    monkeypatch.setattr(elimination, "set_schedule", lambda *args: False)
    monkeypatch.setattr(elimination, "eliminate_sets",
                        lambda x, *args: (np.full((x.shape[0], 64), -1), False))
    np.testing.assert_array_equal(sampler.eliminate(points, 64, progressive=True), want)
    assert len(stages) == 6 and stages[0] == (sets, 320, 2)
