"""One look per method, the same in every plot and in the result viewer.

A method is ``f"{kind}-{sampler}"``. Its colour comes from the sampler and its line style
and marker from the kind, so a (colour, line style, marker) triple names exactly one method:

- a sampler takes the colour of :data:`COLOURS` at its place in :data:`.common.SAMPLERS`
  (the registry; names outside it follow, in sorted order), so it has the same colour in
  every plot;
- a kind takes the dash pattern and marker of :data:`KIND_LOOKS` at its place in
  :data:`.sweep.KINDS` (other kinds follow, sorted) (the first kind, the uniform
  renders, dashed with squares; the second, adaptive, solid with circles);
- the elimination samplers (the project's own) are drawn with thicker lines.

:func:`style_map` gives the style of each method of a plot; :func:`mpl_linestyle` turns a
dash pattern into Matplotlib's form (the viewer draws the same pattern as an SVG dash array).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from .common import SAMPLERS
from .sweep import KINDS

__all__ = ["COLOURS", "KIND_LOOKS", "Style", "mpl_linestyle", "split_method", "style_map"]

#: Matplotlib's ``tab10`` then ``Dark2`` without its grey: 17 colours told apart at a glance.
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf", "#1b9e77", "#d95f02", "#7570b3", "#e7298a",
           "#66a61e", "#e6ab02", "#a6761d")
#: Per kind: dash pattern (on, off, ... in line widths; empty: solid) and marker.
KIND_LOOKS = (((4.0, 2.0), "s"), ((), "o"), ((6.0, 2.0, 1.0, 2.0), "^"), ((1.0, 1.5), "D"),
              ((8.0, 2.0, 1.0, 2.0, 1.0, 2.0), "v"), ((2.0, 2.0), "P"))
#: Line width of the elimination samplers and of the others.
WIDTHS = (2.2, 1.3)


@dataclass(frozen=True)
class Style:
    """How one method is drawn: ``dash`` in line widths (empty: solid), a Matplotlib
    ``marker`` letter, ``width`` in points."""

    colour: str
    dash: tuple[float, ...]
    marker: str
    width: float


def split_method(method: str) -> tuple[str, str]:
    """``(kind, sampler)`` of a method name ``kind-sampler`` (the kind has no dash)."""
    kind, sep, sampler = method.partition("-")
    if not sep or not kind or not sampler:
        raise ValueError(f"a method is 'kind-sampler', got {method!r}")
    return kind, sampler


def _positions(names: set[str], known: Iterable[str]) -> dict[str, int]:
    """Each of ``names`` -> its place in ``known``, or after all of ``known`` (sorted), so a
    known name has the same place whatever else is plotted."""
    known = list(known)
    others = sorted(names - set(known))
    return {n: known.index(n) if n in known else len(known) + others.index(n) for n in names}


def style_map(methods: Iterable[str]) -> dict[str, Style]:
    """The :class:`Style` of every method of ``methods`` (in their given order).

    Distinct while the samplers' places stay below ``len(COLOURS)`` and the kinds' below
    ``len(KIND_LOOKS)``; beyond that, colours (or kind looks) repeat.
    """
    methods = list(dict.fromkeys(methods))
    parts = {m: split_method(m) for m in methods}
    samplers = _positions({s for _, s in parts.values()}, SAMPLERS)
    kinds = _positions({k for k, _ in parts.values()}, KINDS)
    out = {}
    for method, (kind, sampler) in parts.items():
        dash, marker = KIND_LOOKS[kinds[kind] % len(KIND_LOOKS)]
        out[method] = Style(colour=COLOURS[samplers[sampler] % len(COLOURS)], dash=dash,
                            marker=marker,
                            width=WIDTHS[0] if sampler.startswith("elimination") else WIDTHS[1])
    return out


def mpl_linestyle(style: Style) -> str | tuple:
    """Matplotlib's ``linestyle`` for ``style``: ``"-"`` or ``(0, dashes)``."""
    return (0, style.dash) if style.dash else "-"
