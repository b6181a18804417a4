"""Elimination rounds on numba against Dr.Jit (``backend="llvm"``, or ``"cuda"`` with a GPU).

2D tiled, N = 100K from 300K, warm (compiled first), best of 3, one process; also checks that
both backends select the same samples in the same order.

    python benchmarks/bench_backends.py [--cuda]
"""

import argparse
import time

import numpy as np

import sampler


def best_of(runs: int, fn) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cuda", action="store_true", help="also time backend='cuda'")
    args = parser.parse_args()
    points = np.random.default_rng(0).random((300_000, 2))
    results = {}
    for backend in ("numba", "llvm", *(("cuda",) if args.cuda else ())):
        results[backend] = sampler.eliminate(points, 100_000, backend=backend)  # compile
        seconds = best_of(3, lambda: sampler.eliminate(points, 100_000, backend=backend))
        print(f"{backend:6s} best of 3: {seconds:.3f} s")
    same = all(np.array_equal(results["numba"], r) for r in results.values())
    print("identical output:", same)


if __name__ == "__main__":
    main()
