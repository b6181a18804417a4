"""The figures' README: every statement about the paper follows the numbers, and each
criterion and tolerance of :mod:`render.experiments.figure_notes` sits where its docstring
says (a value just inside it and one just outside it, worked out by hand, give the two
verdicts)."""

import json
from pathlib import Path

import pytest

from render.experiments import figure_notes


def _fig5(low_end, peak_end_065):
    flat = [1.0] * 63
    end0, end65 = [0.1] * 7 + [1.4] + [1.0] * 55, [low_end] * 7 + [peak_end_065] + [1.0] * 55
    return {"ratios": (1.0, 5.0), "beta=0": {1.0: flat, 5.0: end0},
            "beta=0.65": {1.0: flat, 5.0: end65}}


def test_figure_notes_checks_flip_with_the_numbers():
    # Catches the figures README's fixed "as in the paper" / "as the paper describes".
    holds = figure_notes._fig5_check(_fig5(low_end=0.08, peak_end_065=1.8))
    fails = figure_notes._fig5_check(_fig5(low_end=1.2, peak_end_065=0.9))
    assert "grow with M/N holds here" in holds and "beta = 0.65 wins" in holds
    assert "grow with M/N does not hold here" in fails and "beta = 0.65 loses" in fails

    def fig6(rho_065_at_10):
        curve = {"rho": [0.63, 0.64], "rho_hat": [0.747, 0.75]}
        return {"ratios": [4, 10], "beta=0": curve,
                "beta=0.65": {"rho": [0.678, rho_065_at_10], "rho_hat": [0.777, 0.8]}}

    assert "keeps growing holds here" in figure_notes._fig6_check(fig6(0.75))
    assert "keeps growing does not hold here" in figure_notes._fig6_check(fig6(0.68))
    assert figure_notes._fig6_check(fig6(0.75)).count("it agrees") == 4

    def fig7(high_d_curve):
        out = {"ratios": [1, 2, 8], "2D": {"rho_hat": [0.47, 0.7, 0.81]},
               "3D": {"rho_hat": [0.5, 0.69, 0.78]}}
        out.update({f"{d}D": {"rho_hat": high_d_curve} for d in range(4, 11)})
        return out

    assert "every dimension holds here" in figure_notes._fig7_check(fig7([0.45, 0.5, 0.55]))
    falling = figure_notes._fig7_check(fig7([0.45, 0.6, 0.5]))
    assert "every dimension does not hold here" in falling and "4D (peak 0.600" in falling


def test_figure_notes_scaling_claim_follows_the_exponents():
    # Catches the fixed "keeps the paper's near N log N scaling" whatever the fit says.
    results = json.loads((Path(__file__).parents[3] / "results/figures/figures.json")
                         .read_text())
    results["table1"]["exponents"] = {"2": 1.1, "3": 1.2}
    assert "grows near N log N holds here" in figure_notes.notes(results)
    results["table1"]["exponents"] = {"2": 1.1, "3": 2.0}
    notes = figure_notes.notes(results)
    assert "grows near N log N does not hold here" in notes and "not in 3D" in notes



def _fig3(dart_rho_hat: float, elim_rho_hat: float = 0.8) -> dict:
    def point(rho_hat):
        return {"rho": 0.7, "rho_hat": rho_hat, "trials": 4}

    return {"fig3": {"trials": 4, "dart_failures": 0, "dart throwing": point(dart_rho_hat),
                     "elimination beta=0": point(0.75),
                     "elimination beta=0.65": point(elim_rho_hat)}}


def _fig6(rho_0=(0.63, 0.64), rho_065=(0.678, 0.75)) -> dict:
    """Fig. 6 at M/N = 4 and 10; at 4 every value is the C++ implementation's but the rho
    given."""
    return {"ratios": [4, 10], "beta=0": {"rho": list(rho_0), "rho_hat": [0.747, 0.75]},
            "beta=0.65": {"rho": list(rho_065), "rho_hat": [0.777, 0.8]}}


def _fig7(high_d_curve) -> dict:
    out = {"ratios": [1, 2, 8], "2D": {"rho_hat": [0.47, 0.7, 0.81]},
           "3D": {"rho_hat": [0.5, 0.69, 0.78]}}
    out.update({f"{d}D": {"rho_hat": high_d_curve} for d in range(4, 11)})
    return out


def _sections(name: str, **numbers) -> str:
    builders = {
        "fig10": lambda rho: figure_notes._fig10_section(
            {"fig10": {"prefixes": {"15": {"rho": rho}, "1000": {"rho": 0.7}}}}),
        "fig12": lambda lowest: figure_notes._fig12_section({"fig12": {
            "uniform": {"count_density_correlation": lowest},
            "rejection": {"count_density_correlation": 0.95},
            "jittered": {"count_density_correlation": 0.97}}}),
        "fig13": lambda low, high: figure_notes._fig13_section({"fig13": {
            "trials": 2, "low_frequency_power": low, "high_frequency_power": high}}),
    }
    return " ".join(builders[name](**numbers))


AGREE, DISAGREE = "it agrees", "it does not agree"
HOLDS, FAILS = "holds here", "does not hold here"


@pytest.mark.parametrize("what, text, expected", [
    # RHO_TOLERANCE 0.01: rho at M/N = 4 against the C++ implementation's 0.678
    ("rho 0.0095 above", lambda: figure_notes._fig6_check(_fig6(rho_065=(0.6875, 0.75))),
     ("rho at M/N = 4 is 0.688, 0.009 above the C++ implementation's 0.678: " + AGREE,)),
    ("rho 0.0105 above", lambda: figure_notes._fig6_check(_fig6(rho_065=(0.6885, 0.75))),
     ("rho at M/N = 4 is 0.689, 0.010 above the C++ implementation's 0.678: "
      + DISAGREE,)),
    # FLAT_GROWTH 0.02: beta = 0 flat (grows by 0.019) while beta = 0.65 grows by 0.021
    ("0.019 is flat", lambda: figure_notes._fig6_check(
        _fig6(rho_0=(0.63, 0.649), rho_065=(0.678, 0.699))), ("keeps growing " + HOLDS,)),
    ("0.021 is not", lambda: figure_notes._fig6_check(
        _fig6(rho_0=(0.63, 0.651), rho_065=(0.678, 0.699))), ("keeps growing " + FAILS,)),
    # DROP_TOLERANCE 1 point against the paper's 2%: 100 (1 - 0.7768 / 0.8) = 2.9
    ("drop 2.9%", lambda: " ".join(figure_notes._fig3_section(_fig3(0.7768))),
     ("(in %) is 2.9, 0.9 above the paper's 2.0: " + AGREE,)),
    ("drop 3.1%", lambda: " ".join(figure_notes._fig3_section(_fig3(0.7752))),
     ("(in %) is 3.1, 1.1 above the paper's 2.0: " + DISAGREE,)),
    # DART_TOLERANCE 0.005: elimination's rho_hat 0.8 against 0.8 / 1.004 and 0.8 / 1.006
    ("ratio 1.004", lambda: " ".join(figure_notes._fig3_section(_fig3(0.8 / 1.004))),
     ("Elimination (beta = 0.65) ties against dart throwing",)),
    ("ratio 1.006", lambda: " ".join(figure_notes._fig3_section(_fig3(0.8 / 1.006))),
     ("Elimination (beta = 0.65) wins against dart throwing",)),
    # MONOTONE_TOLERANCE 0.005: rho_hat falls by 0.004 or by 0.006 at the last M/N
    ("falls 0.004", lambda: figure_notes._fig7_check(_fig7([0.45, 0.5, 0.496])),
     ("grows with M/N in every dimension " + HOLDS,)),
    ("falls 0.006", lambda: figure_notes._fig7_check(_fig7([0.45, 0.5, 0.494])),
     ("grows with M/N in every dimension " + FAILS,)),
    # SPECTRUM_TOLERANCE 0.05: the beta = 0.65 peak at 1.04 and 1.06 times beta = 0's 1.4
    ("peak x1.04", lambda: figure_notes._fig5_check(_fig5(0.08, 1.4 * 1.04)),
     ("beta = 0.65 ties against beta = 0",)),
    ("peak x1.06", lambda: figure_notes._fig5_check(_fig5(0.08, 1.4 * 1.06)),
     ("beta = 0.65 wins against beta = 0",)),
    # POISSON_RHO 0.5: the lowest prefix rho
    ("rho 0.5", lambda: _sections("fig10", rho=0.5), ("Poisson disk set " + HOLDS,)),
    ("rho 0.49", lambda: _sections("fig10", rho=0.49), ("Poisson disk set " + FAILS,)),
    # FOLLOWS_MAP 0.9: the lowest count-density correlation
    ("corr 0.9", lambda: _sections("fig12", lowest=0.9), ("follows the map " + HOLDS,)),
    ("corr 0.89", lambda: _sections("fig12", lowest=0.89), ("follows the map " + FAILS,)),
    # LOW_PILE 2 and WHITE_TOLERANCE 0.2: low-frequency power, high-frequency power
    ("2 and 1.19", lambda: _sections("fig13", low=2.0, high=1.19), ("noise) " + HOLDS,)),
    ("1.99 and 1.19", lambda: _sections("fig13", low=1.99, high=1.19), ("noise) " + FAILS,)),
    ("2 and 1.21", lambda: _sections("fig13", low=2.0, high=1.21), ("noise) " + FAILS,)),
    # NLOGN_EXPONENT 1.3: the steepest fitted exponent
    ("exponent 1.3", lambda: figure_notes._scaling({"exponents": {"2": 1.1, "3": 1.3}}),
     ("grows near N log N " + HOLDS,)),
    ("exponent 1.31", lambda: figure_notes._scaling({"exponents": {"2": 1.1, "3": 1.31}}),
     ("grows near N log N " + FAILS, "not in 3D")),
], ids=lambda v: v if isinstance(v, str) else "")
def test_each_criterion_sits_where_it_says(what, text, expected):
    got = text()
    assert all(part in got for part in expected), got
