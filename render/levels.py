"""The adaptive loop on Dr.Jit arrays: power-of-two levels until the plan's rule is met.

Every pixel first takes the pilot's samples (``min_spp``; see :class:`render.plan.Plan`).
Then, level by level, some pixels take samples ``[N, 2N)`` of their sequence:

- threshold rule (:func:`_threshold_levels`): the pixels whose estimated relative error is
  at least the threshold, and their neighbours within ``dilation`` pixels (:func:`dilate`),
  all at the same level ``N``;
- budget and target rules (:func:`_allocated_levels`): in each round the pixels whose next
  doubling lowers the estimated image relMSE most per added sample
  (:mod:`render.allocation`), each at its own level, one pass per level present.

A pass traces only the pixels that go on (:class:`render.trace.Tracer`); the per-pixel
decisions stay on the device except for one small read a level (the compaction's size, the
allocation's histogram). With a progressive sampler every level is a prefix of the pixel's
sequence and so itself a well-distributed set.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from . import allocation
from .estimators import relative_error
from .moments import BudgetSums, ThresholdSums
from .plan import Plan, check_variant
from .splat import Splat, noise_factor
from .frame import Frame
from .trace import MAX_LANES, Tracer

__all__ = ["Callback", "Levels", "develop", "dilate", "render_levels", "with_channels"]

#: ``callback(level, spp, active, samples, preview)`` after each level (threshold rule) or
#: round (budget, target): its index, the most samples a pixel has, the pixels that go on
#: (budget, target: the pixels traced in the round), the camera samples traced so far and
#: ``preview()``, which develops the image so far (an (H, W, C) ``mi.TensorXf``) when
#: called. Returning ``False`` stops the render after it. A callback that takes four
#: arguments is called without ``preview``.
Callback = Callable[..., "bool | None"]


@dataclass
class Levels:
    """What :func:`render_levels` leaves: the film's block, per-pixel spp and last error
    estimate (flat over the sampled grid), the lanes of each pass, and for the budget and
    target rules the estimated image relMSE and the predicted gain over uniform rendering
    with the same samples."""

    splat: Splat
    frame: Frame
    spp: mi.UInt32
    error: mi.Float
    wavefronts: list[int]
    predicted_error: float | None = None
    predicted_gain: float | None = None

    def block(self, channels: tuple[str, ...] = ()) -> mi.ImageBlock:
        """The image block of every sample so far, with the ``channels`` appended."""
        block = self.splat.block(self.spp)
        values = {"spp": mi.Float(self.spp), "error": self.error}
        return with_channels(block, self.splat.weight_index, channels, values, self.frame)


def develop(film: mi.Film, aovs: list[str], block: mi.ImageBlock) -> mi.TensorXf:
    """``film`` prepared for ``aovs`` (channel names after the film's own), holding only
    ``block``, developed (lazy)."""
    film.prepare(list(aovs))
    film.clear()
    film.put_block(block)
    return film.develop()


def with_channels(block: mi.ImageBlock, weight_index: int, channels: tuple[str, ...],
                  values: dict, frame: Frame) -> mi.ImageBlock:
    """``block`` with one more channel per name in ``channels`` holding ``values[name]``
    (per pixel of the sampled grid) times the pixel's weight (channel ``weight_index``), so
    that developing, which divides every channel by the weight, gives the values themselves."""
    if not channels:
        return block
    tensor = block.tensor()
    height, width, n_in = tensor.shape
    n_out = n_in + len(channels)
    pixel = dr.arange(mi.UInt32, height * width)
    out = dr.zeros(mi.Float, height * width * n_out)
    for c in range(n_in):
        dr.scatter(out, dr.gather(mi.Float, tensor.array, pixel * n_in + c), pixel * n_out + c)
    # The block covers the crop window; the sampled grid adds the border around it.
    y = pixel // width
    grid = (y + frame.border) * frame.width + (pixel - y * width) + frame.border
    weight = dr.gather(mi.Float, tensor.array, pixel * n_in + weight_index)
    for k, name in enumerate(channels):
        dr.scatter(out, dr.gather(mi.Float, values[name], grid) * weight,
                   pixel * n_out + n_in + k)
    return mi.ImageBlock(mi.TensorXf(out, (height, width, n_out)), offset=block.offset(),
                         rfilter=block.rfilter(), border=block.has_border())


def dilate(keep: mi.Bool, active: mi.UInt32, width: int, height: int, *,
           radius: int) -> mi.Bool:
    """``keep`` widened to every active pixel within ``radius`` (Chebyshev) of a kept one.

    Hard pixels (edges, penumbrae, blurred texture) come in connected regions, while a
    per-pixel estimate from few samples sometimes misses one by chance (all its samples on
    one side of an edge); taking on the neighbours of kept pixels catches most of those.
    Only pixels that reached this level (``active``) can be kept, so every pixel's samples
    stay a prefix of its sequence. Lazy: no evaluation here.
    """
    if radius == 0:
        return keep
    flag = dr.zeros(mi.Bool, width * height)
    dr.scatter(flag, keep, active)
    y = active // width
    x = active - y * width
    out = mi.Bool(keep)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            if dx == 0 and dy == 0:
                continue
            nx, ny = mi.Int32(x) + dx, mi.Int32(y) + dy
            inside = (nx >= 0) & (nx < width) & (ny >= 0) & (ny < height)
            out |= dr.gather(mi.Bool, flag, mi.UInt32(ny * width + nx), inside)
    return out


def _wants_preview(callback: Callback) -> bool:
    """Whether ``callback`` takes the fifth argument (four-argument callbacks predate it)."""
    try:
        inspect.signature(callback).bind(0, 0, 0, 0, None)
    except TypeError:
        return False
    except ValueError:  # no signature (a builtin): pass everything
        return True
    return True


class _Progress:
    """The callback and the time limit: :meth:`go_on` after each level or round."""

    def __init__(self, callback: Callback | None, time_limit: float, film: mi.Film,
                 aovs: list[str]) -> None:
        self.callback, self.time_limit, self.film, self.aovs = callback, time_limit, film, aovs
        self.preview = callback is not None and _wants_preview(callback)
        self.t0 = time.perf_counter()
        self.index = 0

    def go_on(self, spp: Callable[[], int], active: int, wavefronts: list[int],
              snapshot: Callable[[], Levels]) -> bool:
        """Call the callback (``spp()``: the most samples a pixel has; ``snapshot()``: a copy
        of the state, made only for a preview); False once the callback returns False or
        the time limit has passed."""
        go_on = True
        if self.callback is not None:
            args = (self.index, spp(), active, sum(wavefronts))
            if self.preview:  # a snapshot (copies) of the state, developed on demand
                levels = snapshot()
                args += (lambda: develop(self.film, self.aovs, levels.block()),)
            go_on = self.callback(*args) is not False
        self.index += 1
        out_of_time = self.time_limit > 0 and time.perf_counter() - self.t0 >= self.time_limit
        return go_on and not out_of_time


def render_levels(scene: mi.Scene, sensor: mi.Sensor, sampler: mi.Sampler,
                  integrator: mi.Integrator, plan: Plan, *, seed: int = 0,
                  callback: Callback | None = None, estimates: dict | None = None,
                  aovs: list[str] | None = None) -> Levels:
    """Render ``plan`` through ``sensor``'s film (see :func:`render.adaptive.adaptive`).

    ``aovs``: the nested integrator's AOV names (its ``aov_names()`` if None). Prepares the
    film for them and returns the :class:`Levels`, whose ``block`` goes to :func:`develop`.
    ``estimates`` (threshold rule only): receives ``estimates[N] = (pixels, error)`` after
    each level ``N < max_spp`` (one more host read a level).
    """
    check_variant()
    if hasattr(sampler, "seed_lanes") and sampler.sample_count() < plan.max_spp:
        raise ValueError(
            f"the sampler's sample_count ({sampler.sample_count()}) is below max_spp "
            f"({plan.max_spp}): its per-pixel sequences are too short")
    film = sensor.film()
    aovs = list(integrator.aov_names()) if aovs is None else list(aovs)
    n_channels = film.prepare(aovs)
    frame = Frame(film)
    splat = Splat(film, frame, n_channels, plan.max_spp,
                  weight_index=n_channels - len(aovs) - 1)
    tracer = Tracer(scene, sensor, sampler, integrator, frame, splat, seed, plan.max_spp)
    progress = _Progress(callback, plan.time_limit, film, aovs)
    if plan.mode == "threshold":
        return _threshold_levels(tracer, plan, progress, estimates)
    return _allocated_levels(tracer, plan, progress)


def _threshold_levels(tracer: Tracer, plan: Plan, progress: _Progress,
                      estimates: dict | None) -> Levels:
    """The threshold rule: all pixels that go on share one level."""
    frame, splat = tracer.frame, tracer.splat
    sums = ThresholdSums(frame.pixels, splat, squares=plan.estimator == "variance")
    spp = dr.zeros(mi.UInt32, frame.pixels)
    error = dr.zeros(mi.Float, frame.pixels)
    active = dr.arange(mi.UInt32, frame.pixels)
    wavefronts: list[int] = []
    start, count = 0, plan.min_spp
    while True:
        wavefronts.append(tracer.level(active, start, count, len(wavefronts), sums))
        level = start + count
        dr.scatter(spp, dr.opaque(mi.UInt32, level), active)
        if level >= plan.max_spp:
            active = mi.UInt32()
        else:
            lum, new, sum_sq = sums.read(active)
            err = relative_error(plan.estimator, level, lum, new, sum_sq)
            dr.scatter(error, err, active)
            if estimates is not None:  # analysis only: one more host sync per level
                estimates[level] = (active.numpy().astype(np.int64), err.numpy())
            # Continue unless the estimate is below the threshold (threshold 0: always).
            keep = dilate(err >= plan.threshold, active, frame.width, frame.height,
                          radius=plan.dilation)
            active = dr.gather(mi.UInt32, active, dr.compress(keep))
        go_on = progress.go_on(lambda: level, dr.width(active), wavefronts, lambda: Levels(
            splat, frame, mi.UInt32(spp), mi.Float(error), list(wavefronts)))
        if dr.width(active) == 0 or not go_on:
            return Levels(splat, frame, spp, error, wavefronts)
        start, count = level, level


def _by_level(pixels: mi.UInt32, spp: mi.UInt32) -> dict[int, mi.UInt32]:
    """``pixels`` grouped by their spp (one host read for the counts)."""
    levels = dr.gather(mi.UInt32, spp, pixels)
    log = dr.log2i(levels)
    counts = dr.zeros(mi.UInt32, allocation.LEVELS)
    dr.scatter_add(counts, mi.UInt32(1), log)
    out = {}
    for k, count in enumerate(counts.numpy()):
        if count:
            out[1 << k] = dr.gather(mi.UInt32, pixels,
                                    dr.compress(log == dr.opaque(mi.UInt32, k)))
    return out


@dataclass
class _Allocation:
    """The budget and target rules' state: the sums, the spp and the samples spent."""

    tracer: Tracer
    sums: BudgetSums
    spp: mi.UInt32
    wavefronts: list[int]

    def double(self, pixels: mi.UInt32) -> int:
        """Trace each of ``pixels``' next level (one pass for all, or one per level for a
        sampler seeded per pass and for passes over MAX_LANES); returns the lanes."""
        by_level = _by_level(pixels, self.spp)
        lanes = sum(dr.width(group) * level for level, group in by_level.items())
        if self.tracer.per_lane and lanes <= MAX_LANES:  # one pass for every level
            self.wavefronts.append(self.tracer.doublings(by_level, self.sums))
        else:
            for level, group in by_level.items():
                self.wavefronts.append(self.tracer.level(group, level, level,
                                                         len(self.wavefronts), self.sums))
        dr.scatter(self.spp, dr.gather(mi.UInt32, self.spp, pixels) * 2, pixels)
        return lanes

    def summarize(self, est: allocation.Estimate) -> allocation.Summary:
        """:func:`render.allocation.summarize`, its calibration scaled by the film filter's
        :func:`render.splat.noise_factor` (a filtered pixel mixes its neighbours' means)."""
        summary = allocation.summarize(est)
        factor = noise_factor(self.tracer.sensor.film().rfilter())
        return dataclasses.replace(summary, q=summary.q * factor)

    def estimate(self) -> allocation.Estimate:
        frame = self.tracer.frame
        return allocation.estimate(self.sums.moments(self.spp), width=frame.width,
                                   height=frame.height, max_spp=self.tracer.max_spp)


def _pilot(state: _Allocation, pilot: int) -> None:
    """Every pixel's first ``pilot`` samples; the sums of their lower half are kept, so that
    each pixel has a last level to compare its mean with."""
    frame = state.tracer.frame
    state.sums.lower_half = True
    state.wavefronts.append(state.tracer.level(dr.arange(mi.UInt32, frame.pixels), 0, pilot,
                                               0, state.sums))
    state.sums.lower_half = False
    state.spp = dr.full(mi.UInt32, pilot, frame.pixels)


def _allocated_levels(tracer: Tracer, plan: Plan, progress: _Progress) -> Levels:
    """The budget and target rules: rounds of doublings chosen by gain per sample."""
    frame = tracer.frame
    pixels = frame.pixels
    state = _Allocation(tracer, BudgetSums(pixels, tracer.splat),
                        dr.zeros(mi.UInt32, pixels), [])
    pilot = (allocation.pilot_level(plan.budget, plan.min_spp, plan.share)
             if plan.budget is not None else plan.min_spp)
    _pilot(state, pilot)
    total = plan.total(pixels)
    spent = pilot * pixels
    while True:
        est = state.estimate()
        summary = state.summarize(est)
        estimated_at = mi.UInt32(state.spp)  # a copy: the doublings below change state.spp
        if plan.target is not None:
            reduction = summary.q * summary.error - plan.target * pixels
            if reduction <= 0:
                break
            chosen = dr.compress(allocation.chosen(est, allocation.target_cut(
                summary, reduction, plan.max_spp)))
            final = False
        else:
            cut = allocation.budget_cut(summary, total - spent, plan.max_spp)
            # The last few samples go by the fill: a round costs as much at any size.
            final = cut is None or total - spent < allocation.FILL_SHARE * total
            chosen = (allocation.fill(est, total - spent) if final
                      else dr.compress(allocation.chosen(est, cut)))
        if dr.width(chosen) == 0:
            break
        spent += state.double(chosen)
        if not progress.go_on(lambda: int(dr.max(state.spp)[0]), dr.width(chosen),
                              state.wavefronts, lambda: _snapshot(state, est, summary,
                                                                  estimated_at)) or final:
            break
    return _finish(state, est, summary, estimated_at)


def _snapshot(state: _Allocation, est: allocation.Estimate, summary: allocation.Summary,
              estimated_at: mi.UInt32) -> Levels:
    """A copy of the state for a callback's preview."""
    error = dr.sqrt(summary.q * est.error * mi.Float(estimated_at) / mi.Float(state.spp))
    return Levels(state.tracer.splat, state.tracer.frame, mi.UInt32(state.spp), error,
                  list(state.wavefronts))


def _finish(state: _Allocation, est: allocation.Estimate, summary: allocation.Summary,
            estimated_at: mi.UInt32) -> Levels:
    """The :class:`Levels` of an allocated render, with its error map and predictions: the
    last round's estimates, each moved by the model ``e ~ 1 / n`` to the pixel's final spp
    (``estimated_at``: the spp they were made at; the pixels doubled since halve)."""
    pixels = state.tracer.frame.pixels
    final = est.error * mi.Float(estimated_at) / mi.Float(state.spp)
    total = dr.sum(final)
    dr.eval(total)
    error_sum = float(total[0])
    mean_spp = sum(state.wavefronts) / pixels
    gain = summary.weighted / (mean_spp * error_sum) if error_sum > 0 else math.nan
    return Levels(state.tracer.splat, state.tracer.frame, state.spp,
                  dr.sqrt(summary.q * final), state.wavefronts,
                  predicted_error=summary.q * error_sum / pixels, predicted_gain=gain)
