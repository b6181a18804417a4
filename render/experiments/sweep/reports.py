"""The reports of a sweep's rows: ``rows.json`` (:func:`write_rows`) and the generic table
(:func:`report_table`); the comparison's report is :func:`render.experiments.compare.report`."""

from __future__ import annotations

import json
from pathlib import Path

from ... import images
from ..common import markdown_table

__all__ = ["report_table", "write_rows"]


def write_rows(rows: list[dict], out: Path) -> None:
    """``rows.json``: every row of the sweep, as the analysis reads them."""
    images.write_text(Path(out) / "rows.json", json.dumps(rows, indent=1) + "\n")


def report_table(rows: list[dict], out: Path) -> None:
    """The generic report: ``rows.json`` and a README.md with one table line per row."""
    write_rows(rows, out)
    header = ("scene", "method", "spp", "threshold", "budget", "seed", "samples", "seconds",
              "relMSE", "estimated relMSE", "FLIP", "missed")

    def cell(value, fmt: str) -> str:
        return "" if value is None else format(value, fmt)

    lines = [(r["scene"], r["method"], r["spp"], cell(r["threshold"], "g"),
              cell(r.get("budget"), "g"), r["seed"], f"{r['samples']:,}",
              f"{r['seconds']:.3f}", f"{r['relmse']:.5f}", cell(r.get("estimated_relmse"), ".5f"),
              f"{r['flip']:.4f}", "" if r["missed"] is None else f"{100 * r['missed']:.2f}%")
             for r in rows]
    images.write_text(Path(out) / "README.md",
                      f"# Sweep\n\n{len(rows)} jobs; `seconds` is the fastest warm render, "
                      "relMSE and FLIP against the `independent` reference; `spp` is the most "
                      "a pixel of an adaptive or budget job takes.\n\n"
                      + markdown_table(header, lines, align="llrrrrrrrrrr"))

