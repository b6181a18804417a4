"""Command line: ``python -m render [experiment | compare | sweep | view | figures | bench |
image] ...``.

``python -m render`` with no arguments runs the experiment on the default scene into
``results/<scene>/``; ``python -m render image SCENE.xml`` renders a scene file with the
project's plugins (:mod:`render.render_image`); ``python -m render view DIR`` writes and opens
a result folder's viewer page (:mod:`render.experiments.viewer`). Bad input (unknown scene or
sampler, invalid scene file or sweep config, res <= 0, threshold < 0, max_spp not a power of
two, unwritable output folder, a folder without results) prints one clear message and exits
with status 2; Ctrl-C exits with 130 and leaves no half-written file (a sweep keeps every
finished job: rerun it to continue).
"""

from __future__ import annotations

import argparse
import sys

from .plan import DEFAULT_MIN_SPP, DEFAULT_THRESHOLD
from .estimators import ESTIMATORS
from .experiments import scenes
from .interrupt import interrupted

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m render",
        description="Adaptive progressive rendering with weighted sample elimination "
                    "(Yuksel 2015, Sec. 5.1). Without a command: the experiment on the "
                    f"default scene ({scenes.DEFAULT_SCENE!r}) into results/<scene>/.")
    sub = parser.add_subparsers(dest="command")
    for add in (_add_experiment, _add_comparison, _add_figures, _add_view, _add_bench,
                _add_image):
        add(sub)
    return parser


def _add_experiment(sub: argparse._SubParsersAction) -> None:
    exp = sub.add_parser("experiment", help="reference, uniform and adaptive renders, "
                                            "compared (summary.json, README.md, pictures)")
    exp.add_argument("--scene", default=scenes.DEFAULT_SCENE,
                     help=f"shipped scene name ({', '.join(scenes.available())}) or an XML "
                          f"file (default: %(default)s)")
    exp.add_argument("--res", type=int, default=512, help="width = height in pixels "
                                                          "(default: %(default)s)")
    exp.add_argument("--spp", type=int, default=64, help="max samples per pixel, a power of "
                                                         "two (default: %(default)s)")
    exp.add_argument("--threshold", type=float, default=DEFAULT_THRESHOLD,
                     help="stop a pixel when its estimated relative error is below this "
                          "(default: %(default)s, the same for every scene)")
    exp.add_argument("--min-spp", type=int, default=DEFAULT_MIN_SPP,
                     help="samples before the first estimate (default: %(default)s)")
    exp.add_argument("--estimator", choices=ESTIMATORS, default="difference",
                     help="per-pixel error estimate (default: %(default)s)")
    exp.add_argument("--seed", type=int, default=0, help="render seed (default: %(default)s)")
    exp.add_argument("--out", default=None, help="output folder (default: results/<scene>)")


def _add_comparison(sub: argparse._SubParsersAction) -> None:
    """``compare`` and ``sweep``: the comparison's sweep, and any sweep config."""
    cmp = sub.add_parser("compare", help="uniform and adaptive rendering with every sampler: "
                                         "a sweep and its report (rows.json, compare.json, "
                                         "README.md, plots)")
    cmp.add_argument("--scene", default=None,
                     help="one scene of the sweep (default: all of render/experiments/"
                          "compare.toml)")
    cmp.add_argument("--out", default="results/compare",
                     help="output folder (default: %(default)s)")
    cmp.add_argument("--quick", action="store_true",
                     help="the small sweep of compare-quick.toml (32x32, about a minute)")
    _sweep_options(cmp)
    swp = sub.add_parser("sweep", help="run a sweep config (TOML or JSON): one row per job "
                                       "in OUT/sweep.sqlite, rows.json and README.md")
    swp.add_argument("config", help="sweep config file (.toml or .json)")
    swp.add_argument("--out", required=True, help="output folder (store, images, report)")
    _sweep_options(swp)


def _add_figures(sub: argparse._SubParsersAction) -> None:
    fig = sub.add_parser("figures", help="regenerate the paper's point-set figures")
    fig.add_argument("--out", default="results/figures", help="output folder")
    fig.add_argument("--quick", action="store_true", help="few trials (about 2 minutes)")
    fig.add_argument("--only", nargs="+", metavar="NAME",
                     help="run only these parts (fig3 ... fig13, table1); the others' numbers "
                          "come from OUT/figures.json")
    fig.add_argument("--budget", type=float, default=None, metavar="SECONDS",
                     help="Table 1: skip a cell predicted to take longer (default 60)")


def _add_view(sub: argparse._SubParsersAction) -> None:
    view = sub.add_parser("view", help="write a result folder's viewer page (DIR/report.html: "
                                       "images, error and spp maps, curves, tables), open it")
    view.add_argument("folder", help="output folder of experiment, compare or sweep")
    view.add_argument("--no-open", action="store_true", help="write the page, open nothing")


def _add_bench(sub: argparse._SubParsersAction) -> None:
    bench = sub.add_parser("bench", help="the speed benchmark of the elimination")
    bench.add_argument("--quick", action="store_true", help="small cases only (seconds)")
    bench.add_argument("--out", help="also write the Markdown table here")
    bench.add_argument("--json", help="also write the raw timings here")


def _add_image(sub: argparse._SubParsersAction) -> None:
    img = sub.add_parser("image", help="render a scene file with the elimination sampler and "
                                        "adaptive integrator available (EXR + PNG preview)")
    img.add_argument("scene", help="Mitsuba scene file (.xml)")
    img.add_argument("-o", "--out", default=None,
                     help="output EXR file, every film channel (default: SCENE.exr); the sRGB "
                          "preview goes next to it as .png")
    img.add_argument("--variant", default="llvm_ad_rgb",
                     help="Mitsuba variant (default: %(default)s)")
    img.add_argument("--spp", type=int, default=0,
                     help="samples per pixel; adaptive: the maximum (default: the scene's)")
    img.add_argument("--seed", type=int, default=0, help="render seed (default: %(default)s)")
    img.add_argument("--adaptive", action="store_true",
                     help="wrap the scene's integrator in <integrator type=\"adaptive\"> "
                          "(adds an spp channel)")
    rule = img.add_mutually_exclusive_group()
    rule.add_argument("--threshold", type=float, default=None,
                      help="with --adaptive: stop a pixel when its estimated relative error is "
                           f"below this (the default rule, {DEFAULT_THRESHOLD})")
    rule.add_argument("--budget", type=float, default=None, metavar="SPP",
                      help="with --adaptive: mean samples per pixel, spent where they lower "
                           "the estimated relMSE most (--spp: the most a pixel takes)")
    rule.add_argument("--target", type=float, default=None, metavar="RELMSE",
                      help="with --adaptive: render until the estimated image relMSE is at "
                           "most this")
    img.add_argument("--time-limit", type=float, default=0.0, metavar="SEC",
                     help="with --adaptive: start no level after SEC seconds (default: none)")
    img.add_argument("-D", dest="defines", action="append", default=[], metavar="NAME=VALUE",
                     help="set a scene parameter, as mitsuba -D does (repeatable)")


def _sweep_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--cluster", default=None, metavar="ADDRESS",
                        help="Dask scheduler, e.g. tcp://HOST:8786 (default: run here)")
    parser.add_argument("--retries", type=int, default=0,
                        help="resubmit a failed job up to N times (default: %(default)s)")
    parser.add_argument("--workers", type=int, default=1,
                        help="local worker processes without --cluster (default: %(default)s)")
    parser.add_argument("--report-only", action="store_true",
                        help="redraw the report from the store, render nothing")


def _sweep(args: argparse.Namespace) -> None:
    """``python -m render sweep``: run the config's jobs (or read them), write its report and
    its viewer page."""
    from .experiments import compare, sweep
    from .experiments.viewer import write_page

    config = sweep.load_config(args.config)
    rows = (sweep.stored_rows(config, args.out) if args.report_only else
            sweep.run(config, args.out, cluster=args.cluster, retries=args.retries,
                      workers=args.workers))
    (compare.report if config.report == "compare" else sweep.report_table)(rows, args.out)
    write_page(args.out)


def _view(args: argparse.Namespace) -> int:
    """``python -m render view``: write DIR/report.html, print its size, open it.

    The page holds everything it shows, so the browser opens the file itself: no server.
    """
    import webbrowser

    from .experiments.viewer import write_page

    path = write_page(args.folder)
    print(f"wrote {path} ({path.stat().st_size / 2**20:.1f} MiB)")
    if not args.no_open and not webbrowser.open(path.resolve().as_uri()):
        print("no browser found here: open that file in one")
    return 0


def _image(args: argparse.Namespace) -> int:
    """``python -m render image``: render, write, print samples, seconds and mean spp."""
    from .render_image import render_image

    done = render_image(args.scene, out=args.out, variant=args.variant, spp=args.spp,
                        seed=args.seed, adaptive=args.adaptive, threshold=args.threshold,
                        budget=args.budget, target=args.target, time_limit=args.time_limit,
                        defines=args.defines)
    predicted = ("" if done.predicted_error is None else
                 f"; estimated relMSE {done.predicted_error:.3g}, predicted gain over uniform "
                 f"{done.predicted_gain:.2f}x")
    print(f"wrote {done.exr} and {done.png}: {done.samples:,} samples in {done.seconds:.2f} s, "
          f"mean {done.mean_spp:.2f} spp{predicted}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    if args.command is None:
        args = _parser().parse_args(["experiment"])
    try:
        if args.command == "figures":
            from .experiments import figures

            budget = figures.TABLE1_BUDGET_S if args.budget is None else args.budget
            figures.run(args.out, quick=args.quick, only=args.only, budget_s=budget)
            return 0
        if args.command == "bench":
            from .experiments import bench

            bench.run(quick=args.quick, out=args.out, json_out=args.json)
            return 0
        if args.command == "image":
            return _image(args)
        if args.command == "view":
            return _view(args)
        import mitsuba as mi

        mi.set_variant("llvm_ad_rgb")
        if args.command == "compare":
            from .experiments.compare import compare

            compare(args.scene, out=args.out, quick=args.quick, cluster=args.cluster,
                    retries=args.retries, workers=args.workers, report_only=args.report_only)
            print(f"wrote {args.out}/README.md")
            return 0
        if args.command == "sweep":
            _sweep(args)
            print(f"wrote {args.out}/README.md")
            return 0
        from .experiments.experiment import experiment, table

        summary = experiment(args.scene, res=args.res, max_spp=args.spp,
                             threshold=args.threshold, min_spp=args.min_spp,
                             estimator=args.estimator, seed=args.seed, out=args.out)
    except (KeyboardInterrupt, ValueError, TypeError, RuntimeError, OSError) as exc:
        if interrupted(exc):  # also the RuntimeError of a Ctrl-C inside mi.render
            print("interrupted; finished files are complete, nothing half-written is left",
                  file=sys.stderr)
            return 130
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(table(summary), end="")
    return 0
