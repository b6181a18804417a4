"""Verdict sentences computed from the numbers, each stating the numbers and its tolerance.

Every generated README says who wins, ties or loses (or whether a number agrees with the
paper) through these functions, never in fixed text, so the sentence flips when the numbers do.

- :func:`compare`: ``value`` against ``baseline``, ratio ``q = value / baseline``. With a
  relative ``tolerance`` ``t`` it is a tie when ``1 / (1 + t) <= q <= 1 + t`` (symmetric in
  log space: 1.05 and 1 / 1.05 are the same distance from a tie); outside, the lower value
  wins (or the higher one with ``lower_is_better=False``).
- :func:`compare_costs`: the same for costs that may be *not reached* (``None``): a method
  that reaches a target wins against one that does not; when neither does, it is undecided.
- :func:`agrees`: a value of ours against a published one, ``|value - expected| <= tolerance``
  (absolute, in the value's units), and :func:`claim`: a published observation with the
  criterion that checks it, so that "as in the paper" is a checked statement, not a fixed one.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

__all__ = ["ERROR_TOLERANCE", "TIME_TOLERANCE", "WORDS", "Verdict", "agrees", "claim", "compare",
           "compare_costs", "error_against_evenness", "tie_band", "tie_rule", "word"]

#: Relative tolerance of error verdicts (relMSE, FLIP): two seeds leave differences of a few
#: percent between equal samplers, so smaller ratios are called ties.
ERROR_TOLERANCE = 0.05
#: Relative tolerance of time verdicts: warm timings on a shared machine scatter more.
TIME_TOLERANCE = 0.10

WORDS = ("wins", "ties", "loses")


@dataclass(frozen=True)
class Verdict:
    """``word``: "wins", "ties", "loses" (or "undecided" from :func:`compare_costs`);
    ``ratio``: value / baseline (None when undefined); ``sentence``: the numbers in words."""

    word: str
    ratio: float | None
    sentence: str


def _check_tolerance(tolerance: float) -> None:
    if isinstance(tolerance, bool) or not isinstance(tolerance, numbers.Real):
        raise TypeError(f"tolerance must be a number, got {type(tolerance).__name__}")
    if not (tolerance >= 0 and math.isfinite(tolerance)):
        raise ValueError(f"tolerance must be finite and >= 0, got {tolerance!r}")


def _check_value(name: str, value: float, *, nonnegative: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    if not math.isfinite(value) or (nonnegative and value < 0):
        raise ValueError(f"{name} must be finite{' and >= 0' if nonnegative else ''}, "
                         f"got {value!r}")
    return float(value)


def tie_band(tolerance: float) -> str:
    """The ratios that tie, e.g. "1/1.05 to 1.05"."""
    return f"1/{1 + tolerance:g} to {1 + tolerance:g}"


def tie_rule(tolerance: float) -> str:
    """The tie rule in words, e.g. "a tie is a ratio within 1/1.05 to 1.05"."""
    return f"a tie is a ratio within {tie_band(tolerance)}"


def word(ratio: float, *, tolerance: float, lower_is_better: bool = True) -> str:
    """"wins", "ties" or "loses" for ``ratio = value / baseline`` (see the module doc)."""
    if 1 / (1 + tolerance) <= ratio <= 1 + tolerance:
        return "ties"
    return "wins" if (ratio < 1) == lower_is_better else "loses"


def compare(value: float, baseline: float, *, tolerance: float, lower_is_better: bool = True,
            subject: str = "the value", against: str = "the baseline", quantity: str = "",
            fmt: str = ".3g") -> Verdict:
    """Verdict of ``value`` (of ``subject``) against ``baseline`` (of ``against``).

    ``ratio = value / baseline``; a tie when ``1 / (1 + tolerance) <= ratio <= 1 + tolerance``.
    Both values must be finite and >= 0; ``baseline = 0`` ties only with ``value = 0``.
    The sentence reads, e.g., "adaptive-elimination wins against uniform-elimination on
    samples: 1.2e+05 vs 2.6e+05 (ratio 0.47; a tie is a ratio within 1/1.05 to 1.05)."
    """
    _check_tolerance(tolerance)
    value, baseline = _check_value("value", value), _check_value("baseline", baseline)
    if baseline == 0:
        ratio = 1.0 if value == 0 else math.inf
    else:
        ratio = value / baseline
    verdict = word(ratio, tolerance=tolerance, lower_is_better=lower_is_better)
    on = f" on {quantity}" if quantity else ""
    better = "lower" if lower_is_better else "higher"
    sentence = (f"{subject} {verdict} against {against}{on}: {value:{fmt}} vs {baseline:{fmt}} "
                f"(ratio {ratio:.3g}, {better} is better; {tie_rule(tolerance)}).")
    return Verdict(verdict, ratio, sentence)


def compare_costs(cost: float | None, baseline: float | None, *, tolerance: float,
                  subject: str, against: str, quantity: str, fmt: str = ".3g") -> Verdict:
    """:func:`compare` for costs (lower is better) where ``None`` means "not reached".

    Reaching a target beats not reaching it; when neither reaches it the word is "undecided"
    and the ratio None.
    """
    _check_tolerance(tolerance)
    if cost is not None and baseline is not None:
        return compare(cost, baseline, tolerance=tolerance, subject=subject, against=against,
                       quantity=quantity, fmt=fmt)
    if cost is None and baseline is None:
        return Verdict("undecided", None, f"neither {subject} nor {against} reaches the target "
                                          f"({quantity}): undecided.")
    if cost is None:
        return Verdict("loses", None, f"{subject} loses against {against} on {quantity}: it "
                                      f"does not reach the target, {against} does with "
                                      f"{_check_value('baseline', baseline):{fmt}}.")
    return Verdict("wins", None, f"{subject} wins against {against} on {quantity}: "
                                 f"{_check_value('cost', cost):{fmt}}, while {against} does not "
                                 "reach the target.")


def agrees(value: float, expected: float, *, tolerance: float, what: str,
           source: str = "the paper", fmt: str = ".3g") -> str:
    """Whether ``value`` agrees with a published ``expected`` one, in a sentence.

    Agreement means ``|value - expected| <= tolerance`` (absolute, in the value's units), e.g.
    "rho at M/N = 4 is 0.679, 0.001 above the paper's 0.678: it agrees (tolerance 0.01)."
    """
    _check_tolerance(tolerance)
    value = _check_value("value", value, nonnegative=False)
    expected = _check_value("expected", expected, nonnegative=False)
    diff = value - expected
    side = "above" if diff > 0 else "below"
    verdict = "it agrees" if abs(diff) <= tolerance else "it does not agree"
    return (f"{what} is {value:{fmt}}, {abs(diff):{fmt}} {side} {source}'s {expected:{fmt}}: "
            f"{verdict} (tolerance {tolerance:g}).")


def claim(statement: str, holds: bool, evidence: str, *, source: str = "the paper") -> str:
    """A published observation checked against the numbers, e.g. "The paper's observation
    that the dip grows with M/N holds here: 1.07 at M/N = 1, 0.10 at M/N = 5." (``evidence``
    states the numbers and the criterion)."""
    if not isinstance(holds, (bool, np.bool_)):
        raise TypeError(f"holds must be a bool, got {type(holds).__name__}")
    verdict = "holds" if holds else "does not hold"
    return (f"{source[0].upper()}{source[1:]}'s observation that {statement} {verdict} here: "
            f"{evidence}.")


def error_against_evenness(relmse: Verdict, flip: Verdict, *, subject: str,
                           against: str) -> str | None:
    """The reading of a method that wins on relMSE and loses on FLIP against another (None
    otherwise): the budget rule spends samples for the least mean error, while a rule that
    ends every pixel at the same estimated error leaves a more even noise, which FLIP, a
    perceptual difference, may prefer."""
    if relmse.word != "wins" or flip.word != "loses":
        return None

    def ratio(v: Verdict) -> str:
        return "target not reached" if v.ratio is None else f"ratio {v.ratio:.3g}"

    return (f"{subject} has the lower relMSE and the higher FLIP against {against}: the least "
            f"mean error against an even noise level (relMSE {ratio(relmse)}, FLIP "
            f"{ratio(flip)}).")
