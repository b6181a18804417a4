"""Adaptive per-pixel progressive rendering with Mitsuba 3 (Yuksel 2015, Sec. 5.1)."""

from sampler import _llvm

_llvm.configure()  # before anything can start Dr.Jit's LLVM backend

from .adaptive import AdaptiveResult, adaptive  # noqa: E402
from .integrator import integrator_class, register  # noqa: E402

__all__ = ["AdaptiveResult", "adaptive", "integrator_class", "register"]
