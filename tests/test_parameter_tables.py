"""Each plugin's parameter table (its docstring's ``list-table``, as Mitsuba documents its
plugins) lists exactly the properties the plugin reads, with their types and defaults.

Catches a property added, renamed or given a new default without its documentation, and a
documented property that the plugin no longer reads.
"""

from __future__ import annotations

import importlib
import re

import pytest

pytestmark = pytest.mark.usefixtures("llvm_variant")

_ROW = re.compile(r"\* - ``(\w+)``\n\s+- (\w+)\n\s+- (.+)")
_TYPE = {"integer": "integer", "real": "float", "boolean": "boolean", "choice": "string"}


def table(doc: str) -> dict[str, tuple[str, str]]:
    """``{name: (type, default)}`` of the list-table in ``doc``."""
    return {name: (kind, default.strip()) for name, kind, default in _ROW.findall(doc)}


def documented(cell: str):
    """A default cell's value: a ``:data:`` reference resolved, else the literal text."""
    ref = re.fullmatch(r":data:`~?([\w.]+)\.(\w+)`", cell)
    if ref:
        return getattr(importlib.import_module(ref.group(1)), ref.group(2))
    return cell


def literal(value) -> str:
    return ("true" if value else "false") if isinstance(value, bool) else (
        f"``{value}``" if isinstance(value, str) else f"{value:g}")


class _Recorder:
    """Stands in for a sampler in ``_configure``: records each property read, with its
    checker's type and its default."""

    def __init__(self):
        self.read = {}

    def _param(self, props, prop, default, check, *args, **kwargs):
        self.read[prop] = (_TYPE[check.__name__], default)
        return default


@pytest.mark.parametrize("name", ["elimination", "sobol", "pmj02"])
def test_sampler_tables_list_what_the_sampler_reads(name):
    import mitsuba as mi

    from sampler.mitsuba import elimination, pmj02, sobol

    base = {"elimination": elimination.EliminationSamplerBase, "sobol": sobol.SobolSamplerBase,
            "pmj02": pmj02.Pmj02SamplerBase}[name]
    recorder = _Recorder()
    base._configure(recorder, mi.Properties())
    rows = table(base.__doc__)
    assert rows.pop("sample_count") == ("integer", "64")
    assert sorted(rows) == sorted(recorder.read)
    for prop, (kind, default) in recorder.read.items():
        assert rows[prop][0] == kind, prop
        cell = documented(rows[prop][1])
        assert (cell == default if not isinstance(cell, str) else cell == literal(default)), prop


def test_integrator_table_lists_every_property():
    from render import integrator

    rows = table(integrator.__doc__)
    assert sorted(rows) == sorted(integrator.PROPERTIES)
    for prop, (_, default) in integrator.PROPERTIES.items():
        if isinstance(default, (int, float)) and default and not isinstance(default, bool):
            assert rows[prop][1] == literal(default), prop
