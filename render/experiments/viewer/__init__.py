"""The result viewer: one self-contained HTML page per result folder.

``python -m render view DIR`` writes ``DIR/report.html`` and opens it; ``experiment``,
``compare`` and ``sweep`` write it next to their results. The page shows, per scene, the
reference and every method's image at equal samples and at equal error (tone-mapped in the
page, with an exposure control), false-colour views of the relative error, FLIP and samples
per pixel, the equal-error curves as an interactive chart and the speedup tables, and what
made the results (parameters, code version, machine). See ``docs/viewer.md``.

- :mod:`.collect`: what the page shows, from the folder's rows;
- :mod:`.arrays`: images and maps packed into the page;
- :mod:`.page`: the HTML, from the files of ``static/``.
"""

from .page import PAGE_NAME, build_page, write_page

__all__ = ["PAGE_NAME", "build_page", "write_page"]
