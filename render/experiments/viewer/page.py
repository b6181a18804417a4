"""The viewer page: one HTML file that holds its data, arrays, script and style.

:func:`build_page` fills ``static/page.html`` with ``static/viewer.css``, the scripts of
:data:`SCRIPTS` (plain JavaScript written for this page, no library), the page data
(:mod:`.collect`) as a JSON element and the packed arrays (:mod:`.arrays`). Nothing is
fetched: the page works from the file system, with no server and no network.
"""

from __future__ import annotations

import json
from pathlib import Path

from ... import images
from .. import equal_error, provenance
from .arrays import ArrayPack, colour_table
from .collect import load_rows, scene_model

__all__ = ["PAGE_NAME", "build_page", "page_data", "write_page"]

#: The page's file name in a result folder.
PAGE_NAME = "report.html"
STATIC = Path(__file__).with_name("static")
#: The page's scripts, in the order they run (later ones use the earlier ones' functions).
SCRIPTS = ("decode.js", "panels.js", "chart.js", "tables.js", "main.js")
#: Colour maps of the false-colour views: errors, and samples per pixel.
COLOUR_MAPS = {"error": "magma", "spp": "viridis"}
AXIS_NAMES = {"samples": "camera samples traced", "seconds": "seconds (warm)"}


def page_data(folder: Path, pack: ArrayPack) -> dict:
    """The page's data for the result folder ``folder``; its arrays go into ``pack``."""
    rows, source = load_rows(folder)
    names = list(dict.fromkeys(r["scene"] for r in rows))
    return {
        "title": folder.resolve().name, "folder": str(folder), "source": source,
        "rows": len(rows), "built_with": provenance.code_version(),
        "constants": {"metrics": dict(equal_error.METRICS),
                      "axes": {axis: AXIS_NAMES[axis] for axis in equal_error.AXES},
                      "ours": equal_error.OURS,
                      "colour_maps": {k: colour_table(v) for k, v in COLOUR_MAPS.items()}},
        "scenes": [scene_model(name, [r for r in rows if r["scene"] == name], folder, pack)
                   for name in names],
    }


def _script_text(text: str) -> str:
    """``text`` safe inside a <script> element (no ``</`` to end it early)."""
    return text.replace("</", "<\\/")


def build_page(folder: str | Path) -> str:
    """The HTML of the viewer page of result folder ``folder`` (ValueError: no results)."""
    folder = Path(folder)
    pack = ArrayPack()
    data = json.dumps(page_data(folder, pack), allow_nan=False, separators=(",", ":"))
    script = "\n".join((STATIC / name).read_text(encoding="utf-8") for name in SCRIPTS)
    parts = {"/*STYLE*/": (STATIC / "viewer.css").read_text(encoding="utf-8"),
             "<!--DATA-->": '<script type="application/json" id="viewer-data">'
                            f"{_script_text(data)}</script>",
             "<!--ARRAYS-->": pack.html(), "/*SCRIPT*/": _script_text(script)}
    page = (STATIC / "page.html").read_text(encoding="utf-8")
    for marker, text in parts.items():
        page = page.replace(marker, text, 1)
    return page


def write_page(folder: str | Path) -> Path:
    """Write the viewer page of ``folder`` as ``folder/report.html`` (atomically); its path."""
    path = Path(folder) / PAGE_NAME
    images.write_text(path, build_page(folder))
    return path
