"""Two versions of the elimination, timed in one run: a git revision against the working tree.

For each case of ``python -m render bench`` (:data:`render.experiments.bench.BENCH_CASES`), the
base revision (checked out in a temporary git worktree) and this tree run one after the other
in fresh processes, ``--rounds`` times, alternating so that the machine's load weighs on both
alike; each run is :func:`render.experiments.bench.bench_case` (kernels compiled first, best of
the case's repeats). The table gives each side's best and their ratio: what a change costs,
independent of how fast the machine is that day.

    python benchmarks/bench_compare.py --base REV [--rounds 3] [--cases 2d-100k 6d-10k]
                                       [--quick] [--out table.md]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from render.experiments.bench import BENCH_CASES, QUICK_CASES

ROOT = Path(__file__).resolve().parents[1]


def run_case(tree: Path, case: tuple) -> float:
    """Best time of one case, run by the code of ``tree`` in a fresh process."""
    _, dims, n, m, sets, tiling, progressive, repeats, *_ = case
    code = ("import json; from render.experiments.bench import bench_case; "
            f"print(json.dumps(bench_case({dims}, {n}, {m}, {sets}, {tiling}, {progressive}, "
            f"{repeats})))")
    env = dict(os.environ, PYTHONPATH=str(tree))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=tree, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"{tree}: the case failed:\n{proc.stderr.strip()}")
    return json.loads(proc.stdout.strip().splitlines()[-1])["best"]


def compare(base: Path, cases: dict, rounds: int) -> list[tuple[str, float, float]]:
    """``(label, base best, tree best)`` for each case, alternating the two trees."""
    rows = []
    for name, case in cases.items():
        best = {base: float("inf"), ROOT: float("inf")}
        for _ in range(rounds):
            for tree in (base, ROOT):
                best[tree] = min(best[tree], run_case(tree, case))
                print(f"{name}: {'base' if tree == base else 'tree'} {best[tree]:.4g} s",
                      file=sys.stderr)
        rows.append((case[0], best[base], best[ROOT]))
    return rows


def table(revision: str, rows: list[tuple[str, float, float]]) -> str:
    lines = [f"Base: {revision}; tree: the working tree. Best of each side, alternating in "
             "fresh processes.", "", "| case | base (s) | tree (s) | tree / base |",
             "|---|---|---|---|"]
    lines += [f"| {label} | {a:.4g} | {b:.4g} | {b / a:.3f} |" for label, a, b in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the git revision to compare against")
    parser.add_argument("--rounds", type=int, default=3, help="alternations per case")
    parser.add_argument("--cases", nargs="+", help="case names (default: all)")
    parser.add_argument("--quick", action="store_true", help="the small cases")
    parser.add_argument("--out", help="also write the Markdown table here")
    args = parser.parse_args()
    cases = QUICK_CASES if args.quick else BENCH_CASES
    unknown = set(args.cases or ()) - set(cases)
    if unknown:
        parser.error(f"unknown cases {sorted(unknown)}; known: {sorted(cases)}")
    cases = {k: v for k, v in cases.items() if not args.cases or k in args.cases}
    revision = subprocess.run(["git", "rev-parse", args.base], cwd=ROOT, check=True,
                              capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", "-q", str(base), revision],
                       cwd=ROOT, check=True)
        try:
            text = table(revision, compare(base, cases, args.rounds))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
