"""``python -m render image SCENE.xml``: render a user's scene file with the project's plugins.

The ``mitsuba`` executable cannot load Python plugins, so this command registers
``<sampler type="elimination">`` and ``<integrator type="adaptive">`` for the chosen variant,
loads the scene with ``-D`` parameters (as ``mitsuba -D name=value``), renders it (with
``--adaptive``, the scene's integrator wrapped in ``adaptive``), and writes every film
channel into an EXR file and an sRGB PNG preview next to it, both atomically.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import mitsuba as mi
import numpy as np
from tqdm import tqdm

from sampler.files import atomic_path

from . import images
from sampler import checks

from .plan import DEFAULT_THRESHOLD, MAX_SPP, Plan

__all__ = ["DEFAULT_VARIANT", "Rendered", "load", "parse_defines", "preview", "render_image"]

#: Variant used when none is given.
DEFAULT_VARIANT = "llvm_ad_rgb"


@dataclass(frozen=True)
class Rendered:
    """What :func:`render_image` made: output files, camera samples, seconds, mean spp, and
    for the budget and target rules the estimated image relMSE and predicted gain."""

    exr: Path
    png: Path
    samples: int
    seconds: float
    mean_spp: float
    predicted_error: float | None = None
    predicted_gain: float | None = None


def parse_defines(defines: list[str]) -> dict[str, str]:
    """``["name=value", ...]`` as a dict; ValueError for an entry without a name."""
    params = {}
    for item in defines:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"-D expects name=value, got {item!r}")
        params[name.strip()] = value
    return params


def load(path: str | Path, variant: str, defines: dict[str, str]) -> mi.Scene:
    """Set ``variant``, register the plugins and load the scene file (ValueError if bad)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"scene file {str(path)!r} does not exist")
    if variant not in mi.variants():
        raise ValueError(f"unknown variant {variant!r}; this Mitsuba has: "
                         f"{', '.join(mi.variants())}")
    mi.set_variant(variant)
    import sampler
    from . import integrator

    sampler.register()
    integrator.register()
    try:
        return mi.load_file(str(path), **defines)
    except Exception as exc:  # Mitsuba raises plain RuntimeError/ValueError from C++
        raise ValueError(f"the scene {str(path)!r} does not load: {exc}") from None


def preview(image: np.ndarray) -> np.ndarray:
    """sRGB 8-bit preview of a developed film: its first three channels (one: grey)."""
    rgb = image[..., :3] if image.shape[2] >= 3 else np.repeat(image[..., :1], 3, axis=2)
    return images.to_srgb8(rgb)


def render_image(path: str | Path, *, out: str | Path | None = None,
                 variant: str = DEFAULT_VARIANT, spp: int = 0, seed: int = 0,
                 adaptive: bool = False, threshold: float | None = None,
                 budget: float | None = None, target: float | None = None,
                 time_limit: float = 0.0, defines: list[str] = ()) -> Rendered:
    """Render the scene file ``path`` and write ``out`` (default: ``path`` as ``.exr``) and
    its ``.png`` preview. ``spp``: 0 = the scene's sampler count. ``adaptive``: wrap the
    scene's integrator in ``adaptive`` with one rule (``threshold``, default
    :data:`render.plan.DEFAULT_THRESHOLD`; ``budget``: mean spp; ``target``: image relMSE),
    the time limit and an ``spp`` channel; a scene whose integrator is already ``adaptive``
    renders adaptively as it is (the rule options are then an error)."""
    checks.real("time_limit", time_limit)
    rules = {k: v for k, v in (("threshold", threshold), ("budget", budget),
                               ("target", target)) if v is not None}
    options = [f"--{name.replace('_', '-')}" for name in (*rules, "time_limit")
               if name in rules or (name == "time_limit" and time_limit)]
    if options and not adaptive:
        raise ValueError(f"{' and '.join(options)} {'needs' if len(options) == 1 else 'need'} "
                         "--adaptive")
    if len(rules) > 1:
        raise ValueError(f"give one of --threshold, --budget or --target, not "
                         f"{' and '.join('--' + k for k in rules)}")
    if rules:  # the rule's values, checked before Mitsuba wraps an error in its own
        Plan(**{k: float(v) if isinstance(v, int) else v for k, v in rules.items()},
             max_spp=MAX_SPP)
    if spp < 0:
        raise ValueError(f"spp must be >= 0 (0: the scene's count), got {spp}")
    scene = load(path, variant, parse_defines(list(defines)))
    exr = Path(out) if out is not None else Path(path).with_suffix(".exr")
    if exr.suffix.lower() != ".exr":
        raise ValueError(f"the output must be an .exr file, got {str(exr)!r}")
    integrator = scene.integrator()
    if adaptive and not hasattr(integrator, "nested"):
        rule = {k: float(v) for k, v in (rules or {"threshold": DEFAULT_THRESHOLD}).items()}
        integrator = mi.load_dict({"type": "adaptive", **rule, "time_limit": float(time_limit),
                                   "channels": "spp", "nested": integrator})
    elif rules:
        raise ValueError("the scene's integrator is already adaptive: its own rule applies "
                         "(leave out --threshold, --budget and --target)")
    sensor = scene.sensors()[0]
    film = sensor.film()
    ours = hasattr(integrator, "max_spp_for")
    if ours:
        integrator.max_spp_for(sensor.sampler(), spp)  # bad levels: an error before the bar
    with tqdm(desc=Path(path).name, unit="level", leave=False) as bar:
        t0 = time.perf_counter()
        if ours:  # called directly: mi.render would wrap its errors in a generic one
            integrator.set_callback(lambda *_: bar.update())
            image = integrator.render(scene, sensor, seed, spp)
            integrator.set_callback(None)
        else:
            image = mi.render(scene, integrator=integrator, spp=spp, seed=seed)
            bar.update()
        image = np.asarray(image)
        seconds = time.perf_counter() - t0
    prediction = (None, None)
    if ours:
        samples, mean_spp = integrator.last_samples, float(integrator.last_spp.mean())
        prediction = integrator.last_prediction
    else:
        count = scene.sensors()[0].sampler().sample_count()
        border = film.rfilter().border_size() if film.sample_border() else 0
        size = film.crop_size() + 2 * border
        samples, mean_spp = int(size[0] * size[1] * count), float(count)
    with atomic_path(exr) as tmp:
        film.bitmap().write(str(tmp))
    png = exr.with_suffix(".png")
    images.write_png(png, preview(image))
    return Rendered(exr, png, samples, seconds, mean_spp, *prediction)
