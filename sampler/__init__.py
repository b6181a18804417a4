"""Weighted sample elimination (Cem Yuksel, Eurographics 2015).

Plain functions over numpy arrays:

- :func:`eliminate` selects ``n`` of ``M`` samples with the Poisson disk property,
  optionally in progressive order (every power-of-two prefix is itself blue noise);
- :func:`r_max`, :func:`rho` and :func:`power_spectrum` are the paper's statistics (Sec. 4);
- :func:`register` registers the Mitsuba 3 sampler plugins (:mod:`sampler.mitsuba`).
"""

from . import llvm

llvm.configure()  # before anything can start Dr.Jit's LLVM backend

from . import kernel_cache  # noqa: E402

kernel_cache.refresh()  # before any kernel is loaded from numba's cache
kernel_cache.launch_threads()  # before a cached kernel that links parallel code is loaded

from .elimination import eliminate  # noqa: E402
from .weights import r_max  # noqa: E402
from .stats import power_spectrum, rho  # noqa: E402


def register() -> None:
    """Register the Mitsuba 3 sampler plugins (:mod:`sampler.mitsuba`) for the current variant.

    Mitsuba is imported here, not at ``import sampler``: the library needs no Mitsuba, and
    importing it picks no variant; call ``mi.set_variant(...)`` first.
    """
    from .mitsuba import register as register_samplers

    register_samplers()


__all__ = ["eliminate", "power_spectrum", "r_max", "register", "rho"]
