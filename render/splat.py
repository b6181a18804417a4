"""Splatting camera samples through a reconstruction filter, one pixel's samples at a time.

``mi.ImageBlock.put`` adds every sample to the ``(2n + 1)^2`` pixels around the pixel it
lies in (``n = ceil(r - 1/2)`` for a filter of radius ``r``; ``n = 2``, 25 pixels, for
Mitsuba's default ``gaussian``): ``(2n + 1)^2 C`` atomic adds a sample for ``C`` channels,
which on the LLVM backend costs about half as much as tracing the sample. When the samples
come in groups of ``count`` that share a pixel ``p`` (the renderer's wavefront layout: lane
``l`` is sample ``l % count`` of pixel ``l // count``), the sums can be formed per group
first, in registers, and added once:

.. math:: B[p + d, c] \\mathrel{+}= w_p \\sum_{s \\in p} f(p + d + \\tfrac12 - x_s)\\,
          f(p + d + \\tfrac12 - y_s)\\, v_{s,c}, \\quad d \\in \\{-n..n\\}^2,

with ``f`` the filter's 1D profile (``rfilter.eval``; Mitsuba's 2D filters are separable
products), ``(x_s, y_s)`` the sample position in film coordinates, ``v_s`` its channel
values and ``w_p`` a weight per group (the renderer's ``1 / N_p``). One lane per group loops
over the group's samples, so the atomic adds drop by a factor ``count``. The weights and
pixels are those of ``ImageBlock.put`` in its coalesced mode (the mode ``mi.render`` uses),
border and crop offset included; the sums differ from ``put``'s only in the order of the
float additions. A pixel's channels are added as packets of up to four contiguous floats
(Dr.Jit's packet scatter-add, LLVM with ``ReduceMode.Expand``: one vector update where
``put`` makes one scalar update per channel), so the target holds
:func:`pixel_stride` floats per pixel, the channels then zeros.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from .frame import Frame

__all__ = ["EXPAND_LIMIT", "PACKET", "Group", "Pass", "Splat", "add_channels", "footprint_radius",
           "noise_factor", "pixel_stride", "reduce_mode", "splat_groups", "unpad"]

#: Most floats of a target times CPU threads for which sums are added without atomics
#: (``ReduceMode.Expand``: one copy of the target per thread, LLVM only; the copies bound
#: the memory it may take).
EXPAND_LIMIT = 2**26
#: Most floats of one packet scatter-add.
PACKET = 4


def pixel_stride(n_channels: int) -> int:
    """Floats per pixel of a splat target: ``n_channels`` rounded up to whole packets
    (1, 2, then multiples of :data:`PACKET`)."""
    return n_channels if n_channels <= 2 else -(-n_channels // PACKET) * PACKET


def unpad(target: mi.Float, n_channels: int) -> mi.Float:
    """``target`` (:func:`pixel_stride` floats per pixel) with only the ``n_channels`` channels
    of each pixel: a ``(height, width, n_channels)`` image flattened (lazy)."""
    stride = pixel_stride(n_channels)
    if stride == n_channels:
        return target
    pixel = dr.arange(mi.UInt32, dr.width(target) // stride * n_channels) // n_channels
    channel = dr.arange(mi.UInt32, dr.width(pixel)) - pixel * n_channels
    return dr.gather(mi.Float, target, pixel * stride + channel)


def footprint_radius(rfilter: mi.ReconstructionFilter) -> int:
    """``n``: a sample splats into the ``(2n + 1)^2`` pixels around its own (as
    ``ImageBlock.put``), ``n = ceil(radius - 1/2)``; 0 for ``box``."""
    return 0 if rfilter.is_box_filter() else max(0, math.ceil(rfilter.radius() - 0.5))


def noise_factor(rfilter: mi.ReconstructionFilter, steps: int = 256) -> float:
    """The share of a pixel's own noise variance its developed value keeps: ``(sum_k
    A_k^2)^2``, ``A_k`` the filter's mean weight over pixel ``k`` of the footprint (a
    separable 2D filter), normalized to sum 1. With each sample weighted by ``1 / N_p``, a
    developed pixel is ``sum_k A_k m_k``, a mix of independent per-pixel means; 1 for
    ``box``, 0.27 for Mitsuba's default ``gaussian``."""
    n = footprint_radius(rfilter)
    x = (np.arange((2 * n + 1) * steps) + 0.5) / steps - (n + 0.5)
    weights = np.asarray(rfilter.eval(mi.Float(x)), dtype=np.float64)
    mean = weights.reshape(2 * n + 1, steps).mean(axis=1)
    share = mean / mean.sum()
    return float(np.sum(share * share) ** 2)


def _weights(rfilter: mi.ReconstructionFilter, rel: mi.Float, taps: int) -> list:
    """Filter weights at ``rel``, ``rel + 1``, ... (``taps`` of them), accumulated as
    ``ImageBlock.put`` does, for equal rounding; ``box``: 1 (a sample's own pixel)."""
    if rfilter.is_box_filter():
        return [mi.Float(1.0)]
    out = []
    for _ in range(taps):
        out.append(rfilter.eval(rel))
        rel = rel + 1.0
    return out


def reduce_mode(target: mi.Float) -> dr.ReduceMode:
    """``Expand`` (LLVM: one copy of ``target`` per CPU thread, no atomics, and the mode
    that packet scatter-adds need) where the copies fit :data:`EXPAND_LIMIT`, else (and on
    CUDA) ``Auto``."""
    if dr.backend_v(target) != dr.JitBackend.LLVM:
        return dr.ReduceMode.Auto
    fits = dr.width(target) * dr.thread_count() <= EXPAND_LIMIT
    return dr.ReduceMode.Expand if fits else dr.ReduceMode.Auto


def add_channels(target: mi.Float, values: list, pixel: mi.UInt32, active: mi.Bool | bool = True,
                 *, mode: dr.ReduceMode) -> None:
    """``target[pixel, c] += values[c]`` for a target of :func:`pixel_stride` floats per
    pixel, as packet scatter-adds of up to :data:`PACKET` channels (zeros after the last)."""
    stride = pixel_stride(len(values))
    packet = min(stride, PACKET)
    values = list(values) + [mi.Float(0.0)] * (stride - len(values))
    for q in range(stride // packet):
        dr.scatter_add(target, _packet(values[q * packet:(q + 1) * packet]),
                       pixel * (stride // packet) + q, active, mode=mode)


def _packet(values: list):
    """One Dr.Jit value of 1, 2 or 4 floats a lane, for one (packet) scatter-add."""
    if len(values) == 1:
        return values[0]
    return (mi.Vector2f if len(values) == 2 else mi.Vector4f)(*values)


def splat_groups(target: mi.Float, size: tuple[int, int], n_channels: int,
                 rfilter: mi.ReconstructionFilter, origin: tuple[int, int],
                 pos: mi.Point2f, values: list, corner: mi.Point2i, count: int,
                 weight: mi.Float | float, *, first: int = 0) -> None:
    """Add the filtered splat of groups of ``count`` consecutive samples to ``target``.

    ``target``: a ``(height, width, pixel_stride(n_channels))`` image flattened (``size =
    (width, height)``, border included) whose pixel ``(0, 0)`` is the film pixel ``origin``
    (the block's offset minus its border). ``pos`` and ``values`` (``n_channels`` arrays):
    the samples, evaluated, group ``g`` at lanes ``first + g count`` on; ``corner``: per
    group, the integer film pixel its samples lie in; ``weight``: per group (or one for
    all), multiplies the group's sums. Pixels
    outside ``target`` are skipped, as ``ImageBlock.put`` skips them. Lazy: one kernel
    when ``target`` is evaluated.
    """
    if len(values) != n_channels:
        raise ValueError(f"expected {n_channels} channel values, got {len(values)}")
    dr.eval(pos, values)  # the loop gathers from them
    n = footprint_radius(rfilter)
    taps = 2 * n + 1
    groups = dr.width(corner)
    first = dr.opaque(mi.UInt32, first) + dr.arange(mi.UInt32, groups) * dr.opaque(mi.UInt32,
                                                                                 count)
    # Corner-relative coordinates: rel = (corner - n) + 1/2 - pos, then + 1 per tap.
    base = mi.Point2f(corner - n) + 0.5

    def body(s: mi.UInt32, sums: list) -> tuple:
        lane = first + s
        p = dr.gather(mi.Point2f, pos, lane)
        v = [dr.gather(mi.Float, value, lane) for value in values]
        rel = base - p
        wx, wy = _weights(rfilter, rel.x, taps), _weights(rfilter, rel.y, taps)
        out = []
        for j in range(taps):
            for i in range(taps):
                w = wy[j] * wx[i]
                out.extend(dr.fma(v[c], w, sums[len(out)]) for c in range(n_channels))
        return s + 1, out

    zero = [dr.zeros(mi.Float, groups) for _ in range(taps * taps * n_channels)]
    _, sums = dr.while_loop(
        (dr.zeros(mi.UInt32, groups), zero),
        lambda s, sums: s < dr.opaque(mi.UInt32, count),
        body, label="splat_groups")

    width, height = size
    local = corner - n - mi.Vector2i(origin)
    mode = reduce_mode(target)
    for j in range(taps):
        for i in range(taps):
            x, y = mi.UInt32(local.x + i), mi.UInt32(local.y + j)  # negative: wraps, skipped
            inside = (x < width) & (y < height)
            first_channel = (j * taps + i) * n_channels
            add_channels(target, [sums[first_channel + c] * weight for c in range(n_channels)],
                         y * width + x, inside, mode=mode)


# A pixel's lanes are adjacent in the wavefront, so reducing within a SIMD packet before
# the atomic add avoids most conflicts.
LOCAL = dr.ReduceMode.Local


@dataclass(frozen=True)
class Group:
    """Pixels that take ``count`` samples each in a pass, at lanes ``first`` on (pixel ``i``
    of ``active`` at lanes ``first + i count`` to ``first + (i + 1) count``)."""

    active: mi.UInt32
    count: int
    first: int = 0


@dataclass
class Pass:
    """What a traced pass keeps for the filtered splat: its groups of pixels, and each
    sample's position and channel values."""

    groups: list[Group]
    pos: mi.Point2f
    values: list


class Splat:
    """Accumulates samples into the film's image block (see the module docstring).

    ``box``: channel sums per pixel, added as samples come; the weight channel (1 per
    sample) is not summed but set from the spp at the end, and for an RGB film the
    luminance sums the estimator needs are those of the colour sums (``luminance`` is
    linear), so a sample costs three atomic adds. Else the passes are kept and splatted
    with the film's filter (:func:`render.splat.splat_groups`, one lane per pixel) once
    ``N_p`` is known; the pass that ends at ``max_spp`` as soon as it is traced
    (:meth:`end_pass`).
    """

    def __init__(self, film: mi.Film, frame: Frame, n_channels: int, max_spp: int, *,
                 weight_index: int) -> None:
        self.film, self.frame, self.n_channels = film, frame, n_channels
        self.weight_index = weight_index
        self.box = film.rfilter().is_box_filter()
        #: Whether the estimator's luminance sums come from the colour sums (R, G, B first).
        self.lum_from_sums = self.box and not mi.has_flag(film.flags(), mi.FilmFlags.Special)
        self.max_spp = max_spp
        #: Floats per pixel of the channel sums (box) and of the filtered target.
        self.stride = pixel_stride(n_channels)
        self.sums = dr.zeros(mi.Float, frame.pixels * self.stride) if self.box else None
        self.passes: list[Pass] = []
        #: Passes that end at max_spp, to be splatted by end_pass.
        self.final: list[Pass] = []
        block = self._new_block()
        border = block.border_size()
        #: The filtered block's pixel grid (border included) and its film pixel (0, 0).
        self.size = (block.size()[0] + 2 * border, block.size()[1] + 2 * border)
        self.origin = (block.offset()[0] - border, block.offset()[1] - border)
        self.border = block.has_border()
        #: Filtered samples of the passes that end at max_spp, already weighted.
        self.filtered = (None if self.box else
                         dr.zeros(mi.Float, self.size[0] * self.size[1] * self.stride))

    def start_level(self, active: mi.UInt32) -> None:
        """Empty the ``active`` pixels' :meth:`new_sums` (``lum_from_sums`` only)."""
        dr.scatter(self.sums, 0.0, active * self.stride + self.weight_index)

    def add(self, pixel: mi.UInt32, pos: mi.Point2f, values: list, groups: list[Group], *,
            last: bool, new: mi.Float | None = None) -> None:
        """Add one pass's samples (``pixel``: each lane's pixel on the sampled grid;
        ``groups``: the pass's pixels and their lanes).

        ``last``: the pass ends at ``max_spp``, so every one of its pixels stops there: its
        samples are splatted by the next :meth:`end_pass` and need no storage after it.
        ``new`` (``lum_from_sums`` only): each sample's share of :meth:`new_sums`."""
        if self.box:
            # The weight channel is set from the spp at the end; until then it holds the
            # new sums. Local (not Expand): its sums do not depend on the thread count, so
            # renders in processes with other thread counts agree to ~1e-9.
            values = [(mi.Float(0.0) if new is None else new) if c == self.weight_index
                      else value for c, value in enumerate(values)]
            add_channels(self.sums, values, pixel, mode=LOCAL)
            return
        dr.schedule(pos, values)  # traced by the pass's kernel, read by the splat
        (self.final if last else self.passes).append(Pass(groups, pos, values))

    def end_pass(self) -> None:
        """Splat the passes that ended at ``max_spp`` (call once a pass's every other
        output is recorded: the splat launches the pass's kernel)."""
        if not self.final:
            return
        weight = dr.opaque(mi.Float, 1.0 / self.max_spp)
        for p in self.final:
            self._splat(self.filtered, p, lambda _: weight)
        self.final = []

    def _splat(self, target: mi.Float, p: Pass, weight: Callable[[mi.UInt32], object]) -> None:
        """Add pass ``p`` to ``target``, each pixel's sums times ``weight(pixels)``."""
        for group in p.groups:
            y = group.active // self.frame.width
            x = group.active - y * self.frame.width
            corner = mi.Point2i(mi.Int32(x), mi.Int32(y)) + (
                mi.ScalarVector2i(self.film.crop_offset()) - self.frame.border)
            splat_groups(target, self.size, self.n_channels, self.film.rfilter(), self.origin,
                         p.pos, p.values, corner, group.count, weight(group.active),
                         first=group.first)

    def _new_block(self) -> mi.ImageBlock:
        """An empty block of the film, placed and configured as ``mi.render`` does."""
        block = self.film.create_block()
        block.set_offset(self.film.crop_offset())
        return block

    def new_sums(self, pixels: mi.UInt32) -> mi.Float:
        """Sum of ``new`` over each of ``pixels``' samples since its :meth:`start_level`."""
        return dr.gather(mi.Float, self.sums, pixels * self.stride + self.weight_index)

    def luminance_sums(self, pixels: mi.UInt32) -> mi.Float:
        """Sum of the luminance of each of ``pixels``' samples (``lum_from_sums`` only)."""
        base = pixels * self.stride
        return mi.luminance(mi.Color3f([dr.gather(mi.Float, self.sums, base + c)
                                        for c in range(3)]))

    def block(self, spp: mi.UInt32) -> mi.ImageBlock:
        """The film's image block holding every sample so far, pixel ``p`` weighted by
        ``1 / spp[p]`` (lazy: evaluated when developed)."""
        film, frame = self.film, self.frame
        if self.box:
            sums = mi.Float(self.sums)  # a copy: more levels may still add to self.sums
            pixel = dr.arange(mi.UInt32, frame.pixels)
            dr.scatter(sums, mi.Float(spp), pixel * self.stride + self.weight_index)
            shape = (frame.height, frame.width, self.n_channels)
        else:
            sums = mi.Float(self.filtered)  # a copy, likewise
            inv_spp = dr.rcp(mi.Float(spp))
            for p in self.passes:
                self._splat(sums, p, lambda pixels: dr.gather(mi.Float, inv_spp, pixels))
            shape = (self.size[1], self.size[0], self.n_channels)
        return mi.ImageBlock(mi.TensorXf(unpad(sums, self.n_channels), shape),
                             offset=film.crop_offset(), rfilter=film.rfilter(),
                             border=self.border)
