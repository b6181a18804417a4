"""Adaptive per-pixel rendering in power-of-two levels (Yuksel 2015, Sec. 5.1, Fig. 8).

:func:`adaptive` renders a Mitsuba scene with one of three rules (:class:`render.plan.Plan`):

- ``threshold``: after each level of ``N`` samples an estimator (:mod:`render.estimators`)
  predicts each pixel's relative error; the pixels whose estimate is at least the threshold,
  and their neighbours within ``dilation`` pixels, take samples ``[N, 2N)`` next, up to
  ``max_spp`` (the paper's rule);
- ``budget``: a mean number of samples per pixel; round by round, the pixels whose next
  doubling lowers the estimated image relMSE most per added sample take it, until the budget
  is spent (:mod:`render.allocation`);
- ``target``: the same allocation, until the estimated image relMSE reaches the target.

With a progressive sampler (``<sampler type="elimination">``, ``sobol``, ``pmj02``) each
level is a prefix of the pixel's sequence and so itself a well-distributed set.

Samples go through the film as with ``mi.render`` (:mod:`render.trace`, :mod:`render.splat`):
its reconstruction filter, crop window and border; under non-uniform sample counts each
sample of pixel ``p`` is weighted by ``1 / N_p``, so a developed pixel is the filter applied
to per-pixel estimates. The error estimates always use each pixel's own samples.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from .allocation import DEFAULT_SHARE
from .levels import Callback, Levels, develop, render_levels
from .plan import DEFAULT_MIN_SPP, Plan, check_channels

__all__ = ["AdaptiveResult", "adaptive", "nested_integrator"]


@dataclass(frozen=True)
class AdaptiveResult:
    """What :func:`adaptive` returns.

    ``image``: (H, W, C) float32, the developed film (C = 3 for an RGB film: linear RGB;
    then the nested integrator's AOVs, then the ``channels`` asked for); ``spp``: (H, W)
    samples taken per pixel; ``samples``: camera samples traced (= ``spp.sum()`` without
    ``sample_border``); ``seconds``: wall time of the render including the transfer to
    numpy; ``passes``: passes traced; ``wavefronts``: lanes traced in each pass;
    ``error``: (H, W) each pixel's last error estimate (threshold rule: for a pixel that
    reached ``max_spp``, its estimate at the level before, 0 if ``min_spp == max_spp``;
    budget and target rules: the predicted relative error at its final spp);
    ``predicted_error``, ``predicted_gain`` (budget and target rules, else None): the
    estimated image relMSE (the mean of the pixels' predicted terms) and the predicted gain
    over uniform rendering with the same samples, ``sum(e_i n_i) / (mean(n) sum(e_i))``.
    """

    image: np.ndarray
    spp: np.ndarray
    samples: int
    seconds: float
    passes: int
    wavefronts: tuple[int, ...]
    error: np.ndarray | None = None
    predicted_error: float | None = None
    predicted_gain: float | None = None


def nested_integrator(scene: mi.Scene) -> mi.Integrator:
    """The scene's integrator, or the one an ``adaptive`` integrator wraps."""
    integrator = scene.integrator()
    return getattr(integrator, "nested", integrator)


def _sensor(scene: mi.Scene, index: int) -> mi.Sensor:
    """Sensor ``index`` of ``scene``; ValueError for anything but an index of one."""
    sensors = scene.sensors()
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(sensors):
        raise ValueError(f"sensor must be an index below {len(sensors)}, got {index!r}")
    return sensors[index]


def adaptive(scene: mi.Scene, *, threshold: float | None = None, budget: float | None = None,
             target: float | None = None, max_spp: int = 64, min_spp: int = DEFAULT_MIN_SPP,
             estimator: str = "difference", seed: int = 0, callback: Callback | None = None,
             dilation: int = 1, sampler: mi.Sampler | None = None,
             integrator: mi.Integrator | None = None, sensor: int = 0,
             estimates: dict | None = None, time_limit: float = 0.0,
             channels: tuple[str, ...] = (), share: float = DEFAULT_SHARE) -> AdaptiveResult:
    """Render ``scene`` adaptively: a pilot of ``min_spp`` samples, then power-of-two levels.

    Parameters
    ----------
    scene : mi.Scene
        A scene loaded in an llvm_* or cuda_* variant.
    threshold, budget, target : float, optional
        Exactly one: the threshold rule (a pixel with ``N < max_spp`` samples takes ``[N,
        2N)`` while its estimated relative error is at least ``threshold``; 0: ``max_spp``
        everywhere, equal to ``mi.render`` with the same sampler, seed and filter for a
        sampler with ``seed_lanes``; ``inf``: ``min_spp`` everywhere), the budget rule (mean
        samples per pixel, ``1 <= budget <= max_spp``, any real number: the total never
        exceeds ``floor(budget x pixels)``), or the target rule (the image relMSE to reach,
        estimated).
    max_spp, min_spp : int
        Powers of two: most samples a pixel takes (up to 2^16), and the pilot's samples
        before the first estimate (a budget below ``2 x min_spp`` takes a smaller pilot).
    estimator : str
        Threshold rule: ``difference`` (the paper's) or ``variance``.
    dilation : int
        Threshold rule: a pixel also goes on when a pixel within this many pixels (a
        (2r+1)^2 window) does; 0 = off.
    share : float, optional
        Budget rule: the defensive share of the budget that the pilot spreads uniformly
        (default 1/8; see :mod:`render.allocation`).
    seed : int
        Render seed.
    callback : Callback, optional
        Called after each level or round (:data:`render.levels.Callback`).
    sampler, integrator : optional
        The sensor's sampler and the scene's (nested) integrator by default. A sampler with
        ``seed_lanes(seed, pixel, sample)`` draws sample ``s`` of pixel ``p``'s sequence;
        any other is seeded afresh each pass.
    sensor : int
        Index of the sensor.
    estimates : dict, optional
        Threshold rule, for analysis: ``estimates[N] = (pixels, error)`` after each level
        ``N < max_spp`` (numpy; one more host read a level).
    time_limit : float
        No level starts after this many seconds (0: none).
    channels : tuple of str
        Extra film channels after the AOVs: ``"spp"`` (samples per pixel), ``"error"``.

    Returns
    -------
    AdaptiveResult

    Examples
    --------
    >>> adaptive(scene, budget=16, max_spp=256).predicted_gain  # doctest: +SKIP
    2.7
    """
    plan = Plan(threshold=threshold, budget=budget, target=target, max_spp=max_spp,
                min_spp=min_spp, estimator=estimator, dilation=dilation,
                time_limit=time_limit, share=share)
    channels = check_channels(channels)
    sensor_obj = _sensor(scene, sensor)
    sampler = sensor_obj.sampler() if sampler is None else sampler
    integrator = nested_integrator(scene) if integrator is None else integrator

    t0 = time.perf_counter()
    aovs = list(integrator.aov_names())
    levels = render_levels(scene, sensor_obj, sampler, integrator, plan, seed=seed,
                           callback=callback, estimates=estimates, aovs=aovs)
    image = develop(sensor_obj.film(), aovs + list(channels), levels.block(channels))
    return _result(levels, image, t0)


def _result(levels: Levels, image: mi.TensorXf, t0: float) -> AdaptiveResult:
    """The :class:`AdaptiveResult` of a render that started at ``t0`` (evaluates it)."""
    dr.eval(image, levels.spp, levels.error)
    image_np = np.asarray(image, dtype=np.float32)
    spp_np = levels.frame.crop(np.asarray(levels.spp, dtype=np.int64))
    error_np = levels.frame.crop(np.asarray(levels.error, dtype=np.float32))
    return AdaptiveResult(image=image_np, spp=spp_np, samples=int(sum(levels.wavefronts)),
                          seconds=time.perf_counter() - t0, passes=len(levels.wavefronts),
                          wavefronts=tuple(levels.wavefronts), error=error_np,
                          predicted_error=levels.predicted_error,
                          predicted_gain=levels.predicted_gain)
