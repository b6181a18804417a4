"""One pass of camera samples: samples ``[start, start + count)`` of each pixel of a list.

Lane ``l`` of a pass takes sample ``start + l % count`` of pixel ``active[l // count]``
(``count`` a power of two: shifts and masks, passed opaquely), so a masked-off lane never
exists: a pass traces only the pixels that go on. Pass sizes, seeds and sample offsets enter
the kernels as opaque values, so the same few kernels serve every pass and every render.

Each camera sample is made as Mitsuba's ``SamplingIntegrator::render_sample`` makes it (pixel
corner with crop offset and border, position within the pixel, lens, shutter time,
wavelengths) and into the film's channels (R, G, B, [A], W, then the nested integrator's
AOVs; spectral, mono and polarized spectra converted as Mitsuba does); the values go to the
:class:`render.splat.Splat` and, as linear RGB and luminance, to the estimator's per-pixel
sums (:mod:`render.moments`).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi

from .frame import Frame
from .moments import Sums
from .splat import Group, Splat

__all__ = ["MAX_LANES", "Lanes", "Tracer", "doubling_lanes", "film_values",
           "pass_seed", "uniform_lanes"]

#: Most lanes traced in one kernel; a longer pass is traced in several (bounds memory).
MAX_LANES = 2**24


def pass_seed(seed: int, pass_index: int) -> int:
    """Seed for pass ``pass_index`` of a sampler without per-lane seeding (32-bit mix).

    Pass 0 takes ``seed`` itself, so a one-level render seeds the sampler as ``mi.render``.
    """
    if pass_index == 0:
        return seed & 0xFFFFFFFF
    return (seed * 0x9E3779B1 + pass_index * 0x85EBCA77 + 1) & 0xFFFFFFFF


def film_values(film: mi.Film, spec, valid: mi.Bool, wavelengths, aovs: list) -> tuple:
    """``(channel values, linear RGB)`` of camera samples, as Mitsuba's SamplingIntegrator
    makes them: R, G, B, [A], W (= 1), then the AOVs; a ``Special`` film prepares its own."""
    alpha = dr.select(valid, 1.0, 0.0)
    if mi.is_spectral:
        rgb = mi.spectrum_to_srgb(spec, wavelengths)
    elif mi.is_monochromatic:
        rgb = mi.Color3f(spec[0])
    else:
        rgb = mi.Color3f(spec)
    if mi.has_flag(film.flags(), mi.FilmFlags.Special):
        base = film.prepare_sample(spec, wavelengths, film.base_channels_count() + 1,
                                   weight=1.0, alpha=alpha)
    elif mi.has_flag(film.flags(), mi.FilmFlags.Alpha):
        base = [rgb[0], rgb[1], rgb[2], alpha, mi.Float(1.0)]
    else:
        base = [rgb[0], rgb[1], rgb[2], mi.Float(1.0)]
    return list(base) + list(aovs), rgb


def _log2(n: int) -> mi.UInt32:
    return dr.opaque(mi.UInt32, n.bit_length() - 1)


@dataclass(frozen=True)
class Lanes:
    """What each lane of a pass traces: its pixel, its sample number, the level its pixel
    reaches with the pass, and the pixels as groups of equal count for the splat."""

    pixel: mi.UInt32
    sample: mi.UInt32
    level: mi.UInt32
    groups: list[Group]
    count: int


def uniform_lanes(active: mi.UInt32, start: int, count: int, level: int) -> Lanes:
    """Samples ``[start, start + count)`` of every pixel of ``active`` (``count`` a power of
    two), part of the level that ends at ``level`` samples: lane ``l`` is sample
    ``start + l % count`` of pixel ``active[l // count]``."""
    lanes = dr.width(active) * count
    lane = dr.arange(mi.UInt32, lanes)
    pixel = dr.gather(mi.UInt32, active, lane >> _log2(count))
    sample = dr.opaque(mi.UInt32, start) + (lane & dr.opaque(mi.UInt32, count - 1))
    return Lanes(pixel, sample, dr.opaque(mi.UInt32, level), [Group(active, count)], lanes)


#: Levels ``2^0 ... 2^16`` that :func:`doubling_lanes` keeps apart (``MAX_SPP`` is 2^16).
SLOTS = 17


def doubling_lanes(by_level: dict[int, mi.UInt32]) -> Lanes:
    """Each pixel of ``by_level[n]`` takes samples ``[n, 2n)``: the next level of pixels
    that have ``n`` (a power of two), the groups one after the other in one wavefront.

    Group ``k`` (level ``2^k``) starts at lane ``base[k]``; a lane finds its group by
    comparing itself with the 16 bases after the first (opaque, so one kernel serves every
    mix of levels) and its pixel and sample by shifts within the group.
    """
    groups, bases, firsts = [], [0] * SLOTS, [0] * SLOTS
    lanes = pixels = 0
    for k in range(SLOTS):
        bases[k], firsts[k] = lanes, pixels
        active = by_level.get(1 << k)
        if active is not None and dr.width(active):
            groups.append(Group(active, 1 << k, lanes))
            lanes += dr.width(active) << k
            pixels += dr.width(active)
    joined = dr.zeros(mi.UInt32, pixels)
    for group, k in zip(groups, [g.count.bit_length() - 1 for g in groups]):
        dr.scatter(joined, group.active,
                   dr.opaque(mi.UInt32, firsts[k]) + dr.arange(mi.UInt32, dr.width(group.active)))
    lane = dr.arange(mi.UInt32, lanes)
    slot = mi.UInt32(0)
    for k in range(1, SLOTS):
        slot += dr.select(lane >= dr.opaque(mi.UInt32, bases[k]), mi.UInt32(1),
                          mi.UInt32(0))
    local = lane - dr.gather(mi.UInt32, mi.UInt32(bases), slot)
    pixel = dr.gather(mi.UInt32, joined, dr.gather(mi.UInt32, mi.UInt32(firsts), slot)
                      + (local >> slot))
    count = mi.UInt32(1) << slot
    return Lanes(pixel, count + (local & (count - 1)), count << 1, groups, lanes)


@dataclass
class Tracer:
    """What every pass of one render shares: the scene, its sensor, sampler and nested
    integrator, the sampled grid, the film's accumulator, the seed and ``max_spp``."""

    scene: mi.Scene
    sensor: mi.Sensor
    sampler: mi.Sampler
    integrator: mi.Integrator
    frame: Frame
    splat: Splat
    seed: int
    max_spp: int

    @property
    def per_lane(self) -> bool:
        """Whether the sampler draws any sample of any pixel in a lane (``seed_lanes``), so
        one pass can mix levels (:meth:`doublings`)."""
        return hasattr(self.sampler, "seed_lanes")

    def level(self, active: mi.UInt32, start: int, count: int, stream: int,
              sums: Sums) -> int:
        """Trace samples ``[start, start + count)`` of every pixel in ``active`` (a level
        that ends at ``start + count`` samples a pixel), in chunks of at most
        :data:`MAX_LANES` lanes; ``stream`` numbers the pass for samplers seeded per pass.
        Returns the lanes traced."""
        level = start + count
        sums.start_level(active)
        lanes = 0
        # A long pass is traced in chunks of samples (each a power of two) of MAX_LANES.
        chunk = min(count, max(1, 1 << ((MAX_LANES // max(dr.width(active), 1)).bit_length()
                                         - 1)))
        for k, sub in enumerate(range(start, level, chunk)):
            # Each chunk seeds a sampler without per-lane seeding afresh (chunk 0 as a pass).
            lanes += self._pass(uniform_lanes(active, sub, chunk, level), stream + (k << 8),
                                sums, last=level == self.max_spp)
            self.splat.end_pass()
            if chunk < count:
                dr.eval(sums.arrays(), self.splat.sums)
        return lanes

    def doublings(self, by_level: dict[int, mi.UInt32], sums: Sums) -> int:
        """Trace the next level of every pixel of ``by_level[n]`` (samples ``[n, 2n)``) in
        one pass (a sampler with ``seed_lanes`` only). Returns the lanes traced."""
        for active in by_level.values():
            sums.start_level(active)
        return self._pass(doubling_lanes(by_level), 0, sums, last=False)

    def _pass(self, lanes: Lanes, stream: int, sums: Sums, *, last: bool) -> int:
        """Trace ``lanes`` (lazy: the caller's next read launches the kernel)."""
        frame, sampler, sensor = self.frame, self.sampler, self.sensor
        film = sensor.film()
        pixel, sample = lanes.pixel, lanes.sample
        if self.per_lane:
            sampler.seed_lanes(self.seed, pixel, sample)
        else:
            # Mitsuba's samplers stratify over consecutive lanes only when told how many of
            # them form one pixel's sequence (mi.render does the same), else every lane is
            # sample 0; they require that number to divide their sample count.
            count = lanes.groups[0].count
            sampler.set_samples_per_wavefront(count if sampler.sample_count() % count == 0
                                              else 1)
            sampler.seed(dr.opaque(mi.UInt32, pass_seed(self.seed, stream)), lanes.count)

        y = pixel // frame.width
        x = pixel - y * frame.width
        offset = mi.ScalarVector2f(film.crop_offset()) - frame.border
        corner = mi.Vector2f(mi.Float(x), mi.Float(y)) + offset
        sample_pos = corner + sampler.next_2d()
        scale = 1.0 / mi.ScalarVector2f(film.crop_size())
        adjusted = dr.fma(sample_pos, scale, -mi.ScalarVector2f(film.crop_offset()) * scale)
        aperture = sampler.next_2d() if sensor.needs_aperture_sample() else mi.Point2f(0.5)
        time_ = mi.Float(sensor.shutter_open())
        if sensor.shutter_open_time() > 0:
            time_ += sampler.next_1d() * sensor.shutter_open_time()
        wavelength_sample = sampler.next_1d() if mi.is_spectral else mi.Float(0.0)
        ray, weight = sensor.sample_ray_differential(time_, wavelength_sample, adjusted,
                                                     aperture)
        if ray.has_differentials:
            ray.scale_differential(dr.rsqrt(self.max_spp))  # as mi.render for max_spp
        spec, valid, aovs = self.integrator.sample(self.scene, sampler, ray,
                                                   sensor.get_medium(), True)
        values, rgb = film_values(film, mi.unpolarized_spectrum(weight * spec), valid,
                                  ray.wavelengths, aovs)
        upper = sample >= (lanes.level >> 1)
        splat = self.splat
        # With a box filter mi.render puts the pixel corner (the offset within is irrelevant).
        splat.add(pixel, corner if splat.box else sample_pos, values, lanes.groups, last=last,
                  new=sums.splat_new(rgb, upper))
        sums.add(pixel, rgb, upper)
        return lanes.count
