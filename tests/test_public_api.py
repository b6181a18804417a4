"""The public interface: names that say what they are, and every public module's ``__all__``
listing what it defines for others."""

from __future__ import annotations

import importlib
import inspect


def test_render_adaptive_is_the_module_and_its_function_is_reached_through_it():
    """Catches a package that binds the function over its own submodule's name (then
    ``import render.adaptive as m`` gives the function, and ``m.AdaptiveResult`` fails)."""
    import render
    import render.adaptive as module

    assert inspect.ismodule(module) and module is importlib.import_module("render.adaptive")
    assert render.adaptive is module
    assert inspect.isfunction(module.adaptive) and module.adaptive.__module__ == "render.adaptive"
