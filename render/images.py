"""Image files of the experiment: EXR, sRGB PNG previews, heat maps; all written atomically.

Every writer goes through :func:`atomic_path`: the file is written under a temporary name in
the same folder and renamed into place, so an interrupted run (Ctrl-C) never leaves a
half-written file behind.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import matplotlib
import numpy as np
import OpenEXR

from sampler.files import atomic_path

matplotlib.use("Agg")  # files only, never a window
from matplotlib import colormaps  # noqa: E402  (after choosing the backend)
from matplotlib import image as mpl_image  # noqa: E402

__all__ = ["LUMINANCE", "heat_map", "luminance", "read_exr", "read_exr_channel", "to_srgb",
           "to_srgb8", "write_exr", "write_png", "write_text"]

#: Rec. 709 luminance weights of linear RGB (as ``mi.luminance``).
LUMINANCE = np.array([0.212671, 0.715160, 0.072169])


def luminance(image: np.ndarray) -> np.ndarray:
    """(H, W) luminance of an (H, W, 3) linear RGB image."""
    return image.astype(np.float64) @ LUMINANCE


def to_srgb(image: np.ndarray) -> np.ndarray:
    """sRGB preview of a linear RGB image: clipped to [0, 1], sRGB transfer curve, float32."""
    x = np.clip(np.nan_to_num(image.astype(np.float64)), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055).astype(np.float32)


def to_srgb8(image: np.ndarray) -> np.ndarray:
    """The preview rounded to 8 bits (what the PNG files hold)."""
    return np.round(to_srgb(image) * 255.0).astype(np.uint8)


def write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_exr(path: str | os.PathLike, image: np.ndarray, *,
              channels: Mapping[str, np.ndarray] | None = None) -> None:
    """Write an (H, W, 3) linear image as a ZIP-compressed float32 RGB EXR.

    ``channels``: further (H, W) channels by name, float32 or uint32 (such as an adaptive
    render's samples per pixel), in the same file.
    """
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    data = {"RGB": np.ascontiguousarray(image, dtype=np.float32)}
    for name, values in (channels or {}).items():
        if name in ("R", "G", "B", "RGB") or values.shape != image.shape[:2]:
            raise ValueError(f"channel {name!r}: an (H, W) array beside R, G, B is needed")
        data[name] = np.ascontiguousarray(values)
    with atomic_path(path) as tmp:
        with OpenEXR.File(header, data) as f:
            f.write(str(tmp))


def read_exr(path: str | os.PathLike) -> np.ndarray:
    """Read the RGB channels of an EXR file as an (H, W, 3) float32 array."""
    with OpenEXR.File(str(path)) as f:
        return np.array(f.channels()["RGB"].pixels, dtype=np.float32)


def read_exr_channel(path: str | os.PathLike, name: str) -> np.ndarray | None:
    """The (H, W) channel ``name`` of an EXR file, None where the file has no such channel."""
    with OpenEXR.File(str(path)) as f:
        channel = f.channels().get(name)
        return None if channel is None else np.array(channel.pixels)


def write_png(path: str | os.PathLike, rgb8: np.ndarray) -> None:
    with atomic_path(path) as tmp:
        mpl_image.imsave(tmp, rgb8, format="png")


def heat_map(values: np.ndarray, *, vmin: float, vmax: float, cmap: str,
             log2: bool = False) -> np.ndarray:
    """(H, W, 3) uint8 colour-mapped picture of ``values`` on the fixed range [vmin, vmax]."""
    v = np.asarray(values, dtype=np.float64)
    if log2:
        v, vmin, vmax = np.log2(np.maximum(v, 1e-30)), np.log2(vmin), np.log2(vmax)
    t = np.clip((v - vmin) / (vmax - vmin), 0.0, 1.0)
    return np.round(colormaps[cmap](t)[..., :3] * 255.0).astype(np.uint8)
