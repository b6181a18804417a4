"""The viewer page's arrays: images as half floats, error and spp maps, colour tables.

Each array is stored once in the page as a ``<script type="application/octet-stream">``
element: its bytes (little-endian) deflated with zlib and base64-encoded, with its type and
shape as attributes; the page inflates it with the browser's ``DecompressionStream`` when a
panel first needs it. Half floats keep the images' dynamic range (the exposure is applied in
the page) at a third of float32's size before compression.
"""

from __future__ import annotations

import base64
import zlib

import numpy as np
from matplotlib import colormaps

__all__ = ["HALF_MAX", "ArrayPack", "colour_table"]

#: Largest finite half float: brighter values are clipped to it.
HALF_MAX = float(np.finfo(np.float16).max)
#: Page type name -> numpy type of the stored bytes.
TYPES = {"f16": np.dtype("<f2"), "u32": np.dtype("<u4")}


class ArrayPack:
    """The arrays of one page: :meth:`add` packs one and returns its element id."""

    def __init__(self) -> None:
        self._scripts: list[str] = []
        self.nbytes = 0

    def add(self, values: np.ndarray, kind: str) -> str:
        """Pack ``values`` as ``kind`` (``"f16"``: finite, clipped to +-:data:`HALF_MAX`;
        ``"u32"``: non-negative integers) and return the id of its element."""
        if kind not in TYPES:
            raise ValueError(f"array kind must be one of {tuple(TYPES)}, got {kind!r}")
        values = np.asarray(values)
        if kind == "f16":
            values = np.clip(np.nan_to_num(values.astype(np.float64), posinf=HALF_MAX,
                                           neginf=-HALF_MAX), -HALF_MAX, HALF_MAX)
        elif values.size and values.min() < 0:
            raise ValueError("a u32 array must hold non-negative integers")
        data = np.ascontiguousarray(values, dtype=TYPES[kind]).tobytes()
        text = base64.b64encode(zlib.compress(data, 9)).decode("ascii")
        ident = f"a{len(self._scripts)}"
        shape = ",".join(map(str, values.shape))
        self._scripts.append(f'<script type="application/octet-stream" id="{ident}" '
                             f'data-kind="{kind}" data-shape="{shape}">{text}</script>')
        self.nbytes += len(self._scripts[-1])
        return ident

    def html(self) -> str:
        """Every packed array's element, one per line."""
        return "\n".join(self._scripts)


def colour_table(name: str) -> list[list[int]]:
    """Matplotlib colour map ``name`` as 256 ``[r, g, b]`` bytes (index 0: the low end)."""
    table = colormaps[name].resampled(256)(np.arange(256))[:, :3]
    return np.round(table * 255.0).astype(int).tolist()
