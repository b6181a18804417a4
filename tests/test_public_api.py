"""The public interface: names that say what they are, and every public module's ``__all__``
listing what it defines for others."""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

import pytest

from render.experiments.sweep.config import tomllib


def test_render_adaptive_is_the_module_and_its_function_is_reached_through_it():
    """Catches a package that binds the function over its own submodule's name (then
    ``import render.adaptive as m`` gives the function, and ``m.AdaptiveResult`` fails)."""
    import render
    import render.adaptive as module

    assert inspect.ismodule(module) and module is importlib.import_module("render.adaptive")
    assert render.adaptive is module
    assert inspect.isfunction(module.adaptive) and module.adaptive.__module__ == "render.adaptive"


ROOT = Path(__file__).resolve().parents[1]
#: Modules held to the rule: every public module of the renderer and of the experiments (the
#: viewer and the sweep packages among them).
MODULES = sorted(path for path in (ROOT / "render").rglob("*.py")
                 if not path.name.startswith("_") or path.name == "__init__.py")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def declared_all(path: Path) -> list[str] | None:
    """The literal ``__all__`` of a module's source, None where it has none."""
    for node in ast.parse(path.read_text()).body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return list(ast.literal_eval(node.value))
    return None


def public_definitions(path: Path) -> list[str]:
    """The functions and classes a module defines at its top level without a leading ``_``."""
    return [node.name for node in ast.parse(path.read_text()).body
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_")]


def test_the_rule_sees_the_modules():
    """Catches a walker that misses modules (then the check below would pass vacuously)."""
    names = {module_name(path) for path in MODULES}
    assert {"render", "render.cli", "render.experiments.sweep", "render.experiments.sweep.store",
            "render.experiments.viewer.page", "render.experiments.figures"} <= names


@pytest.mark.parametrize("path", MODULES, ids=module_name)
def test_every_public_module_declares_what_it_offers(path):
    """``__all__`` names only what the module has, once each, and every function and class
    it defines without a leading underscore."""
    names = declared_all(path)
    assert names is not None, f"{module_name(path)} has no __all__"
    assert len(names) == len(set(names))
    module = importlib.import_module(module_name(path))
    assert [n for n in names if not hasattr(module, n)] == []
    assert [n for n in public_definitions(path) if n not in names] == []


def test_every_package_is_installed():
    """Catches a package folder that ``pip install .`` would leave out (setuptools installs
    only the packages that pyproject.toml lists)."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {module_name(init.parent / "__init__.py") for top in ("sampler", "render", "scenes")
             for init in (ROOT / top).rglob("__init__.py")}
    assert found - listed == set()
