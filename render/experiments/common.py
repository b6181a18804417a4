"""What every experiment shares: the reference cache, the sampler registry, scoring, figures
and Markdown tables.

- :func:`reference`: Mitsuba's ``independent`` sampler at ``spp`` samples per pixel, rendered
  in chunks of :data:`REFERENCE_CHUNK` and cached on disk under a name made of the scene's
  content hash, the resolution and the spp (the seed and chunk size in its metadata), so each
  (scene, resolution, spp) is rendered once and then read by every run, job and worker that
  shares the cache folder;
- :data:`SAMPLERS`: registry name -> Mitsuba plugin dict, one dict for every experiment
  (:func:`sampler_plugin` looks a name up);
- :func:`score`: relMSE, FLIP and missed pixels of one image (:mod:`.metrics` holds the math);
- :func:`save_figure`: write a Matplotlib figure atomically and close it;
- :func:`markdown_table`: the one writer of Markdown tables.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mitsuba as mi
import numpy as np
from tqdm import tqdm

from .. import images
from . import metrics, scenes

__all__ = ["REFERENCE_CHUNK", "REFERENCE_SEED", "SAMPLERS", "SPP_CHANNEL", "Run", "markdown_table",
           "prepare_output", "reference", "reference_path", "sampler_plugin", "save_figure",
           "score", "unavailable_samplers"]

#: Reference samples per pixel rendered in one ``mi.render`` call (bounds the wavefront).
REFERENCE_CHUNK = 256
#: Seed of the reference's first chunk; chunk ``i`` uses ``REFERENCE_SEED + i``, far from the
#: small seeds of the runs scored against it.
REFERENCE_SEED = 10_000

#: Every sampler an experiment can name, as Mitsuba plugin dicts (``sample_count`` is set per
#: run). ``sobol`` and ``pmj02`` are the project's progressive (0,2) samplers; the rest of the
#: plain names are Mitsuba's own.
SAMPLERS: dict[str, dict] = {
    "elimination": {"type": "elimination"},
    "elimination-unordered": {"type": "elimination", "ordered": False},
    "elimination-joint": {"type": "elimination", "mode": "joint"},
    "sobol": {"type": "sobol"},
    "pmj02": {"type": "pmj02"},
    "independent": {"type": "independent"},
    "stratified": {"type": "stratified"},
    "multijitter": {"type": "multijitter"},
    "orthogonal": {"type": "orthogonal"},
    "ldsampler": {"type": "ldsampler"},
}


#: The channel of an EXR of a non-uniform render (adaptive and the like) that holds each
#: pixel's samples.
SPP_CHANNEL = "spp"


@dataclass(frozen=True)
class Run:
    """One rendered configuration: its image, samples per pixel and timings, and for the
    budget and target rules the estimated image relMSE and predicted gain."""

    image: np.ndarray
    spp: np.ndarray
    seconds: float
    seconds_cold: float
    predicted_error: float | None = None
    predicted_gain: float | None = None


def sampler_plugin(name: str) -> dict:
    """The plugin dict of registry name ``name`` (a copy); ValueError listing the valid names."""
    if not isinstance(name, str):
        raise TypeError(f"sampler name must be a str, got {type(name).__name__}")
    if name not in SAMPLERS:
        raise ValueError(f"unknown sampler {name!r}; valid samplers: {', '.join(SAMPLERS)}")
    return dict(SAMPLERS[name])


def unavailable_samplers(names: Sequence[str]) -> list[str]:
    """The registry names among ``names`` whose plugin the current Mitsuba variant lacks.

    A name can be in the registry before its plugin is registered (``sampler.register()``
    registers the project's own); loading the bare plugin is the check Mitsuba offers.
    """
    missing = []
    for name in names:
        try:
            mi.load_dict(sampler_plugin(name))
        except RuntimeError:
            missing.append(name)
    return missing


def prepare_output(out: Path) -> None:
    """Create ``out`` (and ``out/cache``) and check it is writable; ValueError if not."""
    try:
        (out / "cache").mkdir(parents=True, exist_ok=True)
        images.write_text(out / ".write-test", "")
        (out / ".write-test").unlink()
    except OSError as exc:
        raise ValueError(f"output folder {str(out)!r} cannot be written: {exc.strerror}") from None


def reference_path(xml: str, name: str, *, res: int, spp: int, cache: Path) -> Path:
    """The EXR file of the reference of this scene content, resolution and spp in ``cache``."""
    return cache / f"reference-{name}-{scenes.fingerprint(xml)}-{res}px-{spp}spp.exr"


def reference(xml: str, name: str, *, res: int, spp: int, cache: Path,
              progress: bool = True) -> Run:
    """The independent-sampler reference, from ``cache`` when it holds this exact one.

    ``spp`` is rounded up to whole chunks of :data:`REFERENCE_CHUNK`; the image is the mean of
    the chunks (each an independent ``mi.render`` with its own seed, from
    :data:`REFERENCE_SEED` on). The cache's metadata records the seed and the chunk size: a
    cached reference made with others is rendered again.
    """
    exr = reference_path(xml, name, res=res, spp=spp, cache=cache)
    meta = exr.with_suffix(".json")
    tags = {"seed": REFERENCE_SEED, "chunk": REFERENCE_CHUNK}
    if exr.is_file() and meta.is_file():
        try:
            stored = json.loads(meta.read_text())
            seconds = stored["seconds"]
            image = images.read_exr(exr)
            if (all(stored.get(k) == v for k, v in tags.items()) and image.ndim == 3
                    and image.shape[2] == 3 and np.isfinite(image).all()):
                if progress:
                    print(f"reference: cached {exr}")
                return Run(image, np.full(image.shape[:2], spp), seconds, seconds)
        except (OSError, ValueError, KeyError, RuntimeError):
            pass  # a damaged cache entry is rendered again, not trusted
    scene = scenes.load(scenes.with_sampler(xml, {"type": "independent"}), res=res,
                        spp=REFERENCE_CHUNK)
    chunks = math.ceil(spp / REFERENCE_CHUNK)
    total = 0.0
    t0 = time.perf_counter()
    for i in tqdm(range(chunks), desc=f"reference {name}", unit="chunk", disable=not progress):
        total = total + np.asarray(mi.render(scene, spp=REFERENCE_CHUNK, seed=REFERENCE_SEED + i),
                                   dtype=np.float64)
    seconds = time.perf_counter() - t0
    image = (total / chunks).astype(np.float32)
    # The image before its metadata: a reader that finds the JSON also finds a complete EXR.
    images.write_exr(exr, image)
    images.write_text(meta, json.dumps({"seconds": seconds, **tags}))
    return Run(image, np.full(image.shape[:2], chunks * REFERENCE_CHUNK), seconds, seconds)


def score(image: np.ndarray, ref: np.ndarray, spp: np.ndarray, *, max_spp: int,
          threshold: float | None) -> dict:
    """relMSE, FLIP and (with a threshold) missed pixels of ``image`` against ``ref``.

    ``missed`` is None without a threshold: no pixel of a uniform render stops early.
    """
    return {
        "relmse": metrics.relmse(image, ref),
        "flip": metrics.flip(image, ref),
        "missed": None if threshold is None else metrics.missed(image, ref, spp,
                                                                  max_spp=max_spp,
                                                                  threshold=threshold),
    }


def save_figure(fig, path: Path, **savefig: object) -> None:
    """Write Matplotlib figure ``fig`` as a PNG at ``path`` atomically, then close it.

    ``savefig`` are keyword arguments of ``Figure.savefig`` (default ``dpi=100``).
    """
    import matplotlib.pyplot as plt

    try:
        with images.atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", **{"dpi": 100, **savefig})
    finally:
        plt.close(fig)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]], *,
                   align: str | None = None) -> str:
    """A Markdown table: ``header`` cells, then one line per row; ends with a newline.

    ``align`` has one letter per column, ``l`` (left) or ``r`` (right); the default puts the
    first column left and the others right, as for a label followed by numbers.
    """
    align = align if align is not None else "l" + "r" * (len(header) - 1)
    if len(align) != len(header) or set(align) - {"l", "r"}:
        raise ValueError(f"align must be one of 'l'/'r' per column ({len(header)}), "
                         f"got {align!r}")
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"a row has {len(row)} cells, the header {len(header)}: {row!r}")
    lines = ["| " + " | ".join(str(h) for h in header) + " |",
             "|" + "|".join("---" if a == "l" else "---:" for a in align) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"
