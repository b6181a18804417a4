"""The tasks of a sweep, run in the driver's process or on a worker: render a reference
(:func:`render_reference`) and render and score one job (:func:`run_job`)."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import mitsuba as mi
import numpy as np

from ... import images
from .. import provenance, scenes
from ..common import SPP_CHANNEL, reference, reference_path, sampler_plugin, score
from .config import Job
from .store import code_fingerprint

__all__ = ["render_reference", "run_job", "setup"]

#: The variants this process has registered the samplers for.
_configured: set[str] = set()


def setup(variant: str) -> None:
    """Select ``variant`` and register the project's samplers for it (once per process)."""
    if mi.variant() != variant:
        mi.set_variant(variant)
    if variant not in _configured:
        import sampler

        sampler.register()
        _configured.add(variant)


@contextlib.contextmanager
def _quiet_mitsuba() -> Iterator[None]:
    """Mitsuba's errors only: square-only samplers warn at every rounded sample count."""
    logger = mi.logger()
    level = logger.log_level()
    logger.set_log_level(mi.LogLevel.Error)
    try:
        yield
    finally:
        logger.set_log_level(level)


def render_reference(scene: str, res: int, spp: int, variant: str, cache: str) -> str:
    """Task: render (or find) the reference of ``scene`` into ``cache``; its EXR path."""
    setup(variant)
    name, xml = scenes.scene_file(scene)
    reference(xml, name, res=res, spp=spp, cache=Path(cache), progress=False)
    return str(reference_path(xml, name, res=res, spp=spp, cache=Path(cache)))


def _renderer(job: Job, xml: str) -> Callable[[], tuple]:
    """A function that renders ``job`` once and returns ``(image, spp per pixel, estimated
    relMSE, predicted gain)`` (the last two None but for budget jobs)."""
    from ...adaptive import adaptive

    plugin = sampler_plugin(job.sampler)
    scene = scenes.load(scenes.with_sampler(xml, plugin), res=job.res, spp=job.spp)
    if job.kind == "uniform":
        def render() -> tuple:
            image = np.asarray(mi.render(scene, spp=job.spp, seed=job.seed), dtype=np.float32)
            taken = scene.sensors()[0].sampler().sample_count()  # square-only samplers round up
            return image, np.full(image.shape[:2], taken), None, None
        return render
    plugin_sampler = mi.load_dict({**plugin, "sample_count": job.spp})
    rule = {"threshold": job.threshold} if job.kind == "adaptive" else {"budget": job.budget}

    def render() -> tuple:
        result = adaptive(scene, **rule, max_spp=job.spp, min_spp=job.min_spp, seed=job.seed,
                          sampler=plugin_sampler)
        return result.image, result.spp, result.predicted_error, result.predicted_gain
    return render


def run_job(job: Job, key: str, reference_exr: str, out: str, code: str) -> dict:
    """Task: render ``job``, write its image under ``out``, return its row.

    ``code`` is the driver's :func:`code_fingerprint`: a worker whose sources or scene file
    differ from the driver's refuses the job (RuntimeError) rather than file its numbers under
    the driver's key. The first render compiles the kernels; ``seconds`` is the fastest of
    ``warm_repeats`` renders after it. The image is written (atomically) before the row is
    returned, so a row in the store always has its complete file.
    """
    if code_fingerprint() != code:
        raise RuntimeError("this worker's render/sampler sources differ from the driver's")
    xml = scenes.scene_file(job.scene)[1]
    if scenes.fingerprint(xml) != job.scene_hash:
        raise RuntimeError(f"this worker's scene {job.scene!r} differs from the driver's")
    setup(job.variant)
    ref = images.read_exr(reference_exr)
    with _quiet_mitsuba():
        render = _renderer(job, xml)
        image, spp, estimated, gain = render()
        seconds = math.inf
        for _ in range(job.warm_repeats):
            t0 = time.perf_counter()
            render()
            seconds = min(seconds, time.perf_counter() - t0)
    image_path = Path("images") / job.scene / f"{job.method}-{key}.exr"
    # A non-uniform render's samples per pixel go into the same file as a channel: written
    # in one atomic step with the image, they cannot be lost or mismatched apart from it.
    spp_channel = None if job.kind == "uniform" else SPP_CHANNEL
    images.write_exr(Path(out) / image_path, image, channels={} if spp_channel is None else
                     {spp_channel: spp.astype(np.uint32)})
    return {"scene": job.scene, "res": job.res, "kind": job.kind, "sampler": job.sampler,
            "method": job.method, "spp": job.spp, "threshold": job.threshold,
            "budget": job.budget, "seed": job.seed, "samples": int(spp.sum()),
            "seconds": seconds,
            **score(image, ref, spp, max_spp=job.spp, threshold=job.threshold),
            "reference_spp": job.reference_spp, "min_spp": job.min_spp,
            "variant": job.variant, "image": image_path.as_posix(), "spp_channel": spp_channel,
            "code": provenance.code_version(), "machine": provenance.machine(), "key": key,
            "estimated_relmse": estimated, "predicted_gain": gain}
