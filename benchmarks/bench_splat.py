"""Cost of the filtered splat alone (``render.splat.splat_groups``), split per sample and per
pixel and pass.

Random samples, ``count`` to a pixel, on a ``--res`` x ``--res`` block with a border of 2;
for each filter and channel count, the CPU time of one splat (best of ``--repeats``, after a
compiling run) at several ``count``; the fit ``t / samples = a + b / count`` splits it into
``a`` ns a sample (filter weights, multiply-adds into the running sums, loads) and ``b`` ns a
pixel and pass (the sums' adds into the block). CPU time, so that other jobs on a shared
machine weigh less; Dr.Jit's LLVM threads all count.

    python benchmarks/bench_splat.py [--res 512] [--repeats 4] [--counts 2 8 32]
                                     [--channels 1 2 4] [--filters gaussian tent]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

import sampler  # noqa: F401  (LLVM setup before mitsuba)
import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402
from render import splat  # noqa: E402

BORDER = 2


def samples(res: int, count: int, n_channels: int) -> tuple:
    """``count`` random samples in each pixel of a ``res`` x ``res`` film: positions, channel
    values and each pixel's corner (evaluated)."""
    groups = res * res
    lane = dr.arange(mi.UInt32, groups * count)
    pixel = lane // count
    rng = mi.PCG32(dr.width(lane), lane)
    pos = mi.Point2f(mi.Float(pixel % res) + rng.next_float32(),
                     mi.Float(pixel // res) + rng.next_float32())
    values = [rng.next_float32() for _ in range(n_channels)]
    g = dr.arange(mi.UInt32, groups)
    corner = mi.Point2i(mi.Int32(g % res), mi.Int32(g // res))
    dr.eval(pos, values, corner)
    return pos, values, corner


def splat_seconds(res: int, count: int, drawn: tuple, n_channels: int, rfilter,
                  repeats: int) -> float:
    """Best CPU seconds of one ``splat_groups`` call (after one untimed call) of the first
    ``n_channels`` channels of ``drawn`` (:func:`samples`)."""
    pos, values, corner = drawn
    values = values[:n_channels]
    size = (res + 2 * BORDER, res + 2 * BORDER)
    best = float("inf")
    for _ in range(repeats + 1):
        target = dr.zeros(mi.Float, size[0] * size[1] * splat.pixel_stride(n_channels))
        dr.eval(target)
        dr.sync_thread()
        t0 = time.process_time()
        splat.splat_groups(target, size, n_channels, rfilter, (-BORDER, -BORDER), pos, values,
                           corner, count, 1.0)
        dr.eval(target)
        dr.sync_thread()
        best = min(best, time.process_time() - t0)
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--res", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=4)
    parser.add_argument("--counts", type=int, nargs="+", default=[2, 8, 32])
    parser.add_argument("--channels", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--filters", nargs="+", default=["gaussian", "tent"])
    parser.add_argument("--variant", default="llvm_ad_rgb")
    args = parser.parse_args(argv)
    if len(set(args.counts)) < 2:
        parser.error("--counts needs at least two different sample counts for the fit")
    mi.set_variant(args.variant)
    drawn = {c: samples(args.res, c, max(args.channels)) for c in args.counts}
    rows = []
    print(f"splat_groups alone, {args.res} x {args.res}, CPU ns ({args.variant}):")
    print("| filter | channels | " + " | ".join(f"{c} a pixel, a sample" for c in args.counts)
          + " | fit: a sample | fit: a pixel and pass |")
    print("|---|---:|" + "---:|" * (len(args.counts) + 2))
    for name in args.filters:
        rfilter = mi.load_dict({"type": name})
        for n_channels in args.channels:
            per_sample = [splat_seconds(args.res, c, drawn[c], n_channels, rfilter,
                                        args.repeats) / (args.res ** 2 * c) * 1e9
                          for c in args.counts]
            b, a = np.polyfit(1.0 / np.array(args.counts), per_sample, 1)
            rows.append({"filter": name, "channels": n_channels, "counts": args.counts,
                         "ns_per_sample": [round(t, 1) for t in per_sample],
                         "fit_ns_per_sample": round(a, 1), "fit_ns_per_pixel_pass": round(b, 1)})
            print(f"| {name} | {n_channels} | " + " | ".join(f"{t:.1f}" for t in per_sample)
                  + f" | {a:.1f} | {b:.0f} |", flush=True)
    print(json.dumps({"res": args.res, "variant": args.variant, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
