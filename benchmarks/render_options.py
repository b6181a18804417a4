"""The options the render benchmarks share: resolution, samples, rounds, variant, threads.

Imported by the scripts beside it (``python benchmarks/NAME.py`` puts this folder on the path),
after ``import sampler`` (which points Dr.Jit at its LLVM before Mitsuba loads).
"""

from __future__ import annotations

import argparse

import drjit as dr
import mitsuba as mi

import sampler


def add_render_options(parser: argparse.ArgumentParser) -> None:
    """``--res``, ``--spp``, ``--repeats``, ``--variant`` and ``--threads``."""
    parser.add_argument("--res", type=int, default=512)
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--variant", default="llvm_ad_rgb")
    parser.add_argument("--threads", type=int, default=0,
                        help="Dr.Jit LLVM worker threads (0: all cores); 1 is steadier on a "
                             "shared machine")


def apply_render_options(args: argparse.Namespace) -> None:
    """Set the variant and the thread count, then register the project's sampler plugins."""
    mi.set_variant(args.variant)
    if args.threads:
        dr.set_thread_count(args.threads)
    sampler.register()
