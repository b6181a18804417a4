"""Ctrl-C that lands inside a render.

Dr.Jit runs ``mi.render`` as a custom operation; a KeyboardInterrupt raised while it runs (in a
Python sampler's code, say) reaches the caller as a RuntimeError whose ``__cause__`` is the
interrupt. Code that records a failed job and goes on, or that maps errors to exit codes, asks
:func:`interrupted` first so that Ctrl-C stops the run instead of being filed as a job's error.
"""

from __future__ import annotations

__all__ = ["interrupted"]


def interrupted(exc: BaseException | None) -> bool:
    """Whether ``exc`` is a KeyboardInterrupt or was raised because of one (one is in its
    chain of ``__cause__`` / ``__context__``)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
