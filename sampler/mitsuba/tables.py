"""Device tables shared by the samplers: a family's numpy table uploaded once per variant.

:class:`DeviceTable` holds ``rows x n x width`` values as one flat backend array and gathers
entry ``index`` of row ``row``; :func:`device_table` caches one per variant and family key, so
every sampler, clone and fork serving a family shares one upload. Dr.Jit does not traverse plain
objects, so the tables stay out of loop state (they have another size than the wavefront).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable

import drjit as dr
import mitsuba as mi
import numpy as np

__all__ = ["DeviceTable", "device_table"]


class DeviceTable:
    """A table of ``rows x n x width`` values, gathered by row and index.

    Parameters
    ----------
    values : numpy.ndarray
        Shape ``(rows, n)`` (width 1) or ``(rows, n, width)``.
    flat_type : type
        The backend type of the flat array (``mi.Float``, ``mi.UInt32``).
    """

    def __init__(self, values: np.ndarray, flat_type: type):
        self.host = values if values.ndim == 3 else values[..., None]
        self.rows, self.n, self.width = self.host.shape
        self.jit = dr.is_jit_v(mi.Float)
        if self.jit:
            self.flat = flat_type(self.host.ravel())
            dr.eval(self.flat)

    def entry(self, value_type: type, row, index):
        """All ``width`` components of entry ``index`` of row ``row`` as one ``value_type``
        (``mi.Point2f``, ``mi.Vector2u``)."""
        if self.jit:
            return dr.gather(value_type, self.flat, row * self.n + index)
        return value_type(*self.host[row, index].tolist())

    def first(self, value_type: type, row, index):
        """The first component alone (one gather instead of ``width``)."""
        if self.jit:
            return dr.gather(value_type, self.flat, (row * self.n + index) * self.width)
        return value_type(self.host[row, index, 0].item())


_cache: dict[tuple, object] = {}


def device_table(key: Hashable, build: Callable[[], object]) -> object:
    """``build()`` once per current variant and ``key``; the same object afterwards."""
    full = (mi.variant(), key)
    if full not in _cache:
        _cache[full] = build()
    return _cache[full]
