"""The sampled pixel grid of a film: what the renderer's per-pixel arrays are indexed by."""

from __future__ import annotations

from dataclasses import dataclass, field

import mitsuba as mi
import numpy as np

__all__ = ["Frame"]


@dataclass
class Frame:
    """The sampled pixel grid of a film: the crop window, plus the filter's border on every
    side when the film samples it (``sample_border``), as ``mi.render`` samples."""

    film: mi.Film
    width: int = field(init=False)
    height: int = field(init=False)
    border: int = field(init=False)

    def __post_init__(self) -> None:
        film = self.film
        self.border = film.rfilter().border_size() if film.sample_border() else 0
        crop = film.crop_size()
        self.width, self.height = crop[0] + 2 * self.border, crop[1] + 2 * self.border

    @property
    def pixels(self) -> int:
        return self.width * self.height

    def crop(self, flat: np.ndarray) -> np.ndarray:
        """(crop H, crop W) view of a per-pixel array over the sampled grid."""
        grid = flat.reshape(self.height, self.width)
        b = self.border
        return grid[b:self.height - b, b:self.width - b]
