"""Per-pixel sums of the samples that the error estimates read, filled as a pass is traced.

- :class:`ThresholdSums`: the luminance sum of a pixel's samples, of the upper half of its
  last level (the ``difference`` estimate) and, for the ``variance`` estimate, of the
  squared luminances (:mod:`render.estimators`);
- :class:`BudgetSums`: per-channel sums of linear RGB and of its squares, and both before
  the pixel's last level (:mod:`render.allocation`).

With a ``box`` filter on an RGB film the splat's channel sums are the RGB sums (R, G, B
first), so neither keeps its own: a sample then costs no extra atomic add for them.
All arrays are flat over the sampled grid (:class:`render.trace.Frame`).
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .allocation import Moments
from .splat import Splat, add_channels

__all__ = ["BudgetSums", "Sums", "ThresholdSums"]

# A pixel's lanes are adjacent in the wavefront, so reducing within a SIMD packet before
# the atomic add avoids most conflicts.
LOCAL = dr.ReduceMode.Local
#: Floats per pixel of the RGB arrays (one packet: R, G, B, 0).
RGB_STRIDE = 4


class Sums:
    """What a pass fills: :meth:`add` per sample, :meth:`start_level` before a level."""

    def start_level(self, active: mi.UInt32) -> None:
        """Prepare the ``active`` pixels for their next level."""

    def splat_new(self, rgb: mi.Color3f, upper: mi.Bool) -> mi.Float | None:
        """The value the box splat keeps in its weight channel during a level, or None."""
        return None

    def add(self, pixel: mi.UInt32, rgb: mi.Color3f, upper: mi.Bool) -> None:
        """Add one lane's sample (``upper``: it lies in the upper half of its level)."""

    def arrays(self) -> list:
        """The arrays :meth:`add` writes (evaluated between chunks of a long pass)."""
        return []


class ThresholdSums(Sums):
    """Luminance sums for :func:`render.estimators.relative_error`."""

    def __init__(self, pixels: int, splat: Splat, *, squares: bool) -> None:
        self.pixels, self.splat = pixels, splat
        self.own = not splat.lum_from_sums
        self.lum = dr.zeros(mi.Float, pixels) if self.own else None
        self.new = None
        self.sq = dr.zeros(mi.Float, pixels) if squares else None

    def start_level(self, active: mi.UInt32) -> None:
        if self.own:
            self.new = dr.zeros(mi.Float, self.pixels)
        else:
            self.splat.start_level(active)

    def splat_new(self, rgb: mi.Color3f, upper: mi.Bool) -> mi.Float | None:
        return None if self.own else dr.select(upper, mi.luminance(rgb), 0.0)

    def add(self, pixel: mi.UInt32, rgb: mi.Color3f, upper: mi.Bool) -> None:
        lum = mi.luminance(rgb)
        if self.own:
            dr.scatter_add(self.lum, lum, pixel, mode=LOCAL)
            dr.scatter_add(self.new, lum, pixel, upper, mode=LOCAL)
        if self.sq is not None:
            dr.scatter_add(self.sq, lum * lum, pixel, mode=LOCAL)

    def arrays(self) -> list:
        return [a for a in (self.lum, self.new, self.sq) if a is not None]

    def read(self, pixels: mi.UInt32) -> tuple:
        """``(luminance sum, upper-half sum, squared sum or None)`` of ``pixels``."""
        if self.own:
            lum = dr.gather(mi.Float, self.lum, pixels)
            new = dr.gather(mi.Float, self.new, pixels)
        else:
            lum, new = self.splat.luminance_sums(pixels), self.splat.new_sums(pixels)
        sq = None if self.sq is None else dr.gather(mi.Float, self.sq, pixels)
        return lum, new, sq


def _gather_rgb(array: mi.Float, pixels: mi.UInt32, stride: int) -> mi.Color3f:
    """The first three floats of each pixel's ``stride`` (one packet load where it is 4)."""
    if stride == RGB_STRIDE:
        v = dr.gather(mi.Vector4f, array, pixels)
        return mi.Color3f(v.x, v.y, v.z)
    base = pixels * stride
    return mi.Color3f([dr.gather(mi.Float, array, base + c) for c in range(3)])


class BudgetSums(Sums):
    """RGB sums and squared sums for :func:`render.allocation.estimate`, and both before each
    pixel's last level: a snapshot when a level starts, plus, while ``lower_half`` is set
    (the pilot, a level traced in one pass from sample 0), the samples of its lower half."""

    def __init__(self, pixels: int, splat: Splat) -> None:
        self.pixels, self.splat = pixels, splat
        self.own = not splat.lum_from_sums
        self.rgb = dr.zeros(mi.Float, pixels * RGB_STRIDE) if self.own else None
        self.sq = dr.zeros(mi.Float, pixels * RGB_STRIDE)
        self.prev = dr.zeros(mi.Float, pixels * RGB_STRIDE)
        self.prev_sq = dr.zeros(mi.Float, pixels * RGB_STRIDE)
        self.lower_half = False

    def start_level(self, active: mi.UInt32) -> None:
        for target, now in ((self.prev, self.sums(active)), (self.prev_sq, self.squares(active))):
            for c in range(3):
                dr.scatter(target, now[c], active * RGB_STRIDE + c)

    def add(self, pixel: mi.UInt32, rgb: mi.Color3f, upper: mi.Bool) -> None:
        channels = [rgb[0], rgb[1], rgb[2]]
        squares = [c * c for c in channels]
        if self.own:
            add_channels(self.rgb, channels, pixel, mode=LOCAL)
        add_channels(self.sq, squares, pixel, mode=LOCAL)
        if self.lower_half:
            add_channels(self.prev, channels, pixel, ~upper, mode=LOCAL)
            add_channels(self.prev_sq, squares, pixel, ~upper, mode=LOCAL)

    def arrays(self) -> list:
        return [a for a in (self.rgb, self.sq, self.prev, self.prev_sq) if a is not None]

    def moments(self, spp: mi.UInt32) -> Moments:
        """Every pixel's :class:`render.allocation.Moments` (``spp``: its samples)."""
        everyone = dr.arange(mi.UInt32, self.pixels)
        return Moments(self.sums(everyone), self.squares(everyone),
                       _gather_rgb(self.prev, everyone, RGB_STRIDE),
                       _gather_rgb(self.prev_sq, everyone, RGB_STRIDE), spp)

    def sums(self, pixels: mi.UInt32) -> mi.Color3f:
        """RGB sums of ``pixels``' samples."""
        if self.own:
            return _gather_rgb(self.rgb, pixels, RGB_STRIDE)
        return _gather_rgb(self.splat.sums, pixels, self.splat.stride)

    def squares(self, pixels: mi.UInt32) -> mi.Color3f:
        """Sums of the squared RGB values of ``pixels``' samples."""
        return _gather_rgb(self.sq, pixels, RGB_STRIDE)

