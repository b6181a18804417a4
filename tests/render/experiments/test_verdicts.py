"""Verdicts follow the numbers: flipping the numbers flips the sentence."""

import math

import numpy as np
import pytest

from render.experiments import verdicts
from render.experiments.verdicts import agrees, compare, compare_costs


def test_flipped_numbers_flip_the_verdict():
    # Catches a verdict that ignores the numbers (fixed text) or swaps value and baseline.
    win = compare(0.5, 1.0, tolerance=0.05, subject="A", against="B", quantity="relMSE")
    lose = compare(1.0, 0.5, tolerance=0.05, subject="A", against="B", quantity="relMSE")
    assert (win.word, lose.word) == ("wins", "loses")
    assert win.ratio == 0.5 and lose.ratio == 2.0
    assert win.sentence.startswith("A wins against B on relMSE: 0.5 vs 1 (ratio 0.5")
    assert lose.sentence.startswith("A loses against B on relMSE: 1 vs 0.5 (ratio 2")
    assert "1/1.05 to 1.05" in win.sentence  # the tolerance is stated


def test_higher_is_better_reverses_the_words():
    # Catches lower_is_better being ignored (a higher correlation would "lose").
    assert compare(2.0, 1.0, tolerance=0.05, lower_is_better=False).word == "wins"
    assert compare(1.0, 2.0, tolerance=0.05, lower_is_better=False).word == "loses"
    assert "higher is better" in compare(2.0, 1.0, tolerance=0.05,
                                         lower_is_better=False).sentence


@pytest.mark.parametrize("ratio, expected", [
    (1.05, "ties"), (1 / 1.05, "ties"), (1.0, "ties"),
    (1.0501, "loses"), (1 / 1.0501, "wins"),
])
def test_tie_band_is_symmetric_in_log_space(ratio, expected):
    # Catches an asymmetric band (|q - 1| <= t calls 0.951 a tie but 1/0.951 = 1.0515 a loss)
    # and an off-by-one at the edges (< instead of <=).
    assert compare(ratio, 1.0, tolerance=0.05).word == expected


def test_zero_tolerance_and_zero_baseline():
    # Catches a division by zero and a tolerance that is not applied at all.
    assert compare(1.0, 1.0, tolerance=0).word == "ties"
    assert compare(1.001, 1.0, tolerance=0).word == "loses"
    assert compare(0.0, 0.0, tolerance=0.05).word == "ties"
    assert compare(1.0, 0.0, tolerance=0.05).word == "loses"


def test_numpy_numbers_are_accepted():
    assert compare(np.float32(1.0), np.float64(2.0), tolerance=0.05).word == "wins"


@pytest.mark.parametrize("kwargs, error", [
    ({"value": math.nan, "baseline": 1.0, "tolerance": 0.05}, ValueError),
    ({"value": -1.0, "baseline": 1.0, "tolerance": 0.05}, ValueError),
    ({"value": 1.0, "baseline": math.inf, "tolerance": 0.05}, ValueError),
    ({"value": 1.0, "baseline": 1.0, "tolerance": -0.1}, ValueError),
    ({"value": "1", "baseline": 1.0, "tolerance": 0.05}, TypeError),
    ({"value": 1.0, "baseline": True, "tolerance": 0.05}, TypeError),
    ({"value": 1.0, "baseline": 1.0, "tolerance": None}, TypeError),
])
def test_bad_input(kwargs, error):
    with pytest.raises(error):
        compare(**kwargs)


def test_costs_not_reached():
    # Catches "not reached" (None) being treated as zero cost (a free win) or crashing.
    names = {"subject": "A", "against": "B", "quantity": "samples", "tolerance": 0.05}
    assert compare_costs(None, 10.0, **names).word == "loses"
    assert compare_costs(10.0, None, **names).word == "wins"
    assert compare_costs(None, None, **names).word == "undecided"
    reached = compare_costs(5.0, 10.0, **names)
    assert reached.word == "wins" and reached.ratio == 0.5
    assert "does not reach" in compare_costs(None, 10.0, **names).sentence


def test_agrees_flips_with_the_numbers():
    # Catches a fixed "as in the paper" and a tolerance compared in the wrong direction.
    near = agrees(0.679, 0.678, tolerance=0.01, what="rho")
    far = agrees(0.70, 0.678, tolerance=0.01, what="rho")
    below = agrees(0.66, 0.678, tolerance=0.01, what="rho")
    assert near.endswith("it agrees (tolerance 0.01).") and "above" in near
    assert "does not agree" in far and "does not agree" in below and "below" in below


def test_words_are_the_documented_ones():
    assert verdicts.WORDS == ("wins", "ties", "loses")


def _summary(ordered_relmse, unordered_missed, budget_relmse=0.5e-3, budget_flip=0.01):
    run = {"samples": 100, "seconds": 1.0, "seconds_cold": 1.0, "relmse": 1e-3, "flip": 0.01,
           "missed": 0.01, "flip_8bit": 0.01, "estimated_relmse": None, "predicted_gain": None}
    runs = {name: dict(run) for name in ("reference", "uniform", "adaptive_ordered",
                                         "adaptive_unordered", "adaptive_independent",
                                         "adaptive_ldsampler", "budget_ordered",
                                         "target_ordered")}
    runs["adaptive_ordered"].update(relmse=ordered_relmse, samples=40, seconds=0.5)
    runs["adaptive_unordered"].update(missed=unordered_missed)
    runs["budget_ordered"].update(relmse=budget_relmse, flip=budget_flip, samples=40,
                                  missed=None, estimated_relmse=0.6e-3, predicted_gain=1.8)
    runs["target_ordered"].update(relmse=1.2e-3, samples=30, missed=None,
                                  estimated_relmse=0.9e-3, predicted_gain=1.5)
    return {"scene": "dof", "resolution": 32, "max_spp": 64, "threshold": 0.0035,
            "budget": 40 / 1024, "runs": runs}


def test_experiment_readme_verdicts_follow_the_numbers():
    # Catches fixed verdict text in the experiment's README.
    from render.experiments.experiment import readme

    def text(*args):
        return readme(_summary(*args), estimator="difference", min_spp=8, reference_spp=256,
                      command="python -m render experiment")

    good, bad = text(1.01e-3, 0.03), text(2e-3, 0.005)
    assert "`adaptive_ordered` ties against `uniform` on relMSE: 0.00101 vs 0.00100" in good
    assert "It traced 40.0% of the samples in 50.0% of the warm time." in good
    assert "`adaptive_ordered` wins against `adaptive_unordered` on missed pixels" in good
    assert "`adaptive_ordered` loses against `uniform` on relMSE" in bad
    assert "`adaptive_ordered` loses against `adaptive_unordered` on missed pixels" in bad
    # The budget run: computed verdicts, the relMSE/FLIP trade named only where it occurs,
    # and the target run's estimated against its true error.
    assert "`budget_ordered` wins against `adaptive_ordered` on relMSE" in good
    assert "the least mean error against an even noise level" not in good
    traded = readme(_summary(1.01e-3, 0.03, budget_flip=0.02), estimator="difference",
                    min_spp=8, reference_spp=256, command="python -m render experiment")
    assert ("`budget_ordered` has the lower relMSE and the higher FLIP against "
            "`adaptive_ordered`") in traded
    assert "its true relMSE is 0.00120 (1.33x the estimate)" in good
    assert "with 30.0% of `uniform`'s samples" in good and "max_spp everywhere" not in good
    capped = _summary(1.01e-3, 0.03)
    capped["runs"]["target_ordered"]["samples"] = 100
    assert "took max_spp everywhere" in readme(capped, estimator="difference", min_spp=8,
                                               reference_spp=256, command="x")


def test_claim_states_whether_it_holds():
    assert verdicts.claim("x grows", True, "from 1 to 2") == (
        "The paper's observation that x grows holds here: from 1 to 2.")
    assert "does not hold here" in verdicts.claim("x grows", False, "from 2 to 1")
    with pytest.raises(TypeError):
        verdicts.claim("x grows", 1, "from 1 to 2")
