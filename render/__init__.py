"""Adaptive per-pixel progressive rendering with Mitsuba 3 (Yuksel 2015, Sec. 5.1)."""

from sampler import _llvm

_llvm.configure()  # before anything can start Dr.Jit's LLVM backend
