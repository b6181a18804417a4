"""What an adaptive render is asked to do: its rule, its levels and their checks.

An adaptive render follows one of three rules (:class:`Plan`, exactly one is given):

- ``threshold``: the paper's rule. Each pixel goes on to its next power-of-two level while
  its estimated relative error is at least the threshold (:mod:`render.estimators`).
- ``budget``: a mean number of samples per pixel over the image. Samples go where they
  lower the estimated image relMSE most (:mod:`render.allocation`).
- ``target``: an image relMSE to reach. Samples are allocated as for a budget, and the render
  stops once the estimated image relMSE is at most the target.

Every checker raises TypeError for a wrong type and ValueError for a wrong value, with a
message that names the parameter (:mod:`sampler.checks`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mitsuba as mi

from sampler import checks

from .allocation import DEFAULT_SHARE
from .estimators import ESTIMATORS, check_estimator

__all__ = ["DEFAULT_MIN_SPP", "DEFAULT_THRESHOLD", "ESTIMATORS", "EXTRA_CHANNELS", "MAX_SPP", "MODES",
           "Plan", "check_channels", "check_variant"]

#: The one documented threshold on the estimated relative error, used for every scene.
DEFAULT_THRESHOLD = 0.0035
#: Samples every pixel takes before the first estimate.
DEFAULT_MIN_SPP = 8
#: Largest ``max_spp``.
MAX_SPP = 2**16
#: Optional output channels: the samples each pixel took and its last error estimate.
EXTRA_CHANNELS = ("spp", "error")
#: The rules, as :attr:`Plan.mode` names them.
MODES = ("threshold", "budget", "target")


def check_channels(channels) -> tuple[str, ...]:
    """``channels`` as a tuple of names from :data:`EXTRA_CHANNELS`, else raise."""
    if isinstance(channels, str) or not all(isinstance(c, str) for c in channels):
        raise TypeError(f"channels must be a sequence of names, got {channels!r}")
    unknown = [c for c in channels if c not in EXTRA_CHANNELS]
    if unknown or len(set(channels)) != len(channels):
        raise ValueError(f"channels must be distinct names from {EXTRA_CHANNELS}, got "
                         f"{tuple(channels)!r}")
    return tuple(channels)


def check_variant() -> None:
    """Raise unless the current Mitsuba variant is a JIT (llvm or cuda) one."""
    variant = mi.variant()
    if variant is None or not variant.startswith(("llvm_", "cuda_")):
        raise ValueError(
            f"the adaptive renderer traces wavefronts with Dr.Jit: use an llvm_* or cuda_* "
            f"variant (e.g. llvm_ad_rgb, cuda_ad_rgb), not {variant!r}")


@dataclass(frozen=True)
class Plan:
    """The rule and levels of an adaptive render, checked when made.

    Parameters
    ----------
    threshold, budget, target : float or None
        Exactly one is given: the stop rule's threshold on the estimated relative error
        (>= 0, ``inf`` allowed), the mean samples per pixel (>= 1, at most ``max_spp``), or
        the image relMSE to reach (> 0).
    max_spp : int
        Most samples a pixel takes, a power of two up to :data:`MAX_SPP`.
    min_spp : int
        Samples before the first estimate, a power of two >= 2 (with a small budget the
        pilot may take fewer: :func:`render.allocation.pilot_level`).
    estimator : str
        The threshold rule's estimate, ``difference`` or ``variance``.
    dilation : int
        Threshold rule: a pixel also goes on when one within this many pixels does (>= 0).
    time_limit : float
        Seconds after which no new level starts (0: none).
    share : float
        Budget rule: the defensive share of the budget that the pilot spreads uniformly,
        in ``(0, 1/2]``.

    Examples
    --------
    >>> Plan(budget=16, max_spp=256).mode
    'budget'
    >>> Plan(threshold=0.01, budget=16)
    Traceback (most recent call last):
    ...
    ValueError: give one of threshold, budget or target, not threshold and budget
    """

    threshold: float | None = None
    budget: float | None = None
    target: float | None = None
    max_spp: int = 64
    min_spp: int = DEFAULT_MIN_SPP
    estimator: str = "difference"
    dilation: int = 1
    time_limit: float = 0.0
    share: float = DEFAULT_SHARE

    def __post_init__(self) -> None:
        given = [name for name in MODES if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError("give one of threshold, budget or target" if not given else
                             f"give one of threshold, budget or target, not "
                             f"{' and '.join(given)}")
        checks.power_of_two("max_spp", self.max_spp)
        if self.max_spp > MAX_SPP:
            raise ValueError(f"max_spp must be a power of two up to {MAX_SPP}, got "
                             f"{self.max_spp!r}")
        checks.power_of_two("min_spp", self.min_spp, minimum=2)
        if self.min_spp > self.max_spp:
            raise ValueError(f"min_spp ({self.min_spp}) must not exceed max_spp "
                             f"({self.max_spp})")
        check_estimator(self.estimator)
        checks.integer("dilation", self.dilation, minimum=0)
        checks.real("time_limit", self.time_limit)
        checks.real("share", self.share, strict=True)
        if self.share > 0.5:
            raise ValueError(f"share must be in (0, 1/2], got {self.share!r}")
        if self.threshold is not None:
            checks.real("threshold", self.threshold, finite=False)
        if self.budget is not None:
            budget = checks.real("budget", self.budget, low=1.0)
            if budget > self.max_spp:
                raise ValueError(f"budget ({budget:g}) must not exceed max_spp "
                                 f"({self.max_spp}): no pixel takes more than max_spp")
        if self.target is not None:
            checks.real("target", self.target, strict=True)

    @property
    def mode(self) -> str:
        """``threshold``, ``budget`` or ``target``: the rule given."""
        return next(name for name in MODES if getattr(self, name) is not None)

    def total(self, pixels: int) -> int | None:
        """Most samples the render may trace on ``pixels`` pixels (None: no budget)."""
        return None if self.budget is None else math.floor(self.budget * pixels)
