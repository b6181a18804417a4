"""Adaptive per-pixel progressive rendering with Mitsuba 3 (Yuksel 2015, Sec. 5.1).

Layers: :mod:`render.adaptive` (the loop as a function, :func:`render.adaptive.adaptive`),
:mod:`render.estimators` and :mod:`render.integrator` (``<integrator type="adaptive">``,
:func:`register`) are the renderer (:mod:`render.render_image`: ``python -m render image
SCENE.xml``); :mod:`render.experiments` holds the experiments built on it (the 2x experiment,
the sampler comparison, the paper's figures, the benchmark).
"""

from sampler import llvm

llvm.configure()  # before anything can start Dr.Jit's LLVM backend

from .integrator import integrator_class, register  # noqa: E402

__all__ = ["integrator_class", "register"]
