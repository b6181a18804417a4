"""Weighted sample elimination (Cem Yuksel, Eurographics 2015).

Plain functions over numpy arrays:

- :func:`eliminate` selects ``n`` of ``M`` samples with the Poisson disk property,
  optionally in progressive order (every power-of-two prefix is itself blue noise);
- :func:`r_max`, :func:`rho` and :func:`power_spectrum` are the paper's statistics (Sec. 4);
- :func:`register` registers the Mitsuba 3 sampler plugin ``<sampler type="elimination">``.
"""

from . import _llvm

_llvm.configure()  # before anything can start Dr.Jit's LLVM backend

from .elimination import eliminate  # noqa: E402
from .weights import r_max  # noqa: E402
from .stats import power_spectrum, rho  # noqa: E402


def register() -> None:
    """Register the Mitsuba 3 sampler ``<sampler type="elimination">`` for the current variant.

    Mitsuba is imported here, not at ``import sampler``, so importing the package picks no
    variant; call ``mi.set_variant(...)`` first.
    """
    from . import plugin

    plugin.register()


__all__ = ["eliminate", "power_spectrum", "r_max", "register", "rho"]
