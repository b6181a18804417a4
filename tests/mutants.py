"""Mutation check: each mutant (a plausible bug) must make its named tests fail.

    python tests/mutants.py            # every mutant
    python tests/mutants.py M1 M4      # some of them
    python tests/mutants.py --list

Each mutant replaces one exact snippet of one file in a temporary copy of the tracked files
(numba's on-disk caches are copied along, so nothing else recompiles; a mutated kernel must have
all its compiled callers in its own file, since cached callers in other modules would not see
the change) and runs its tests
there with ``pytest -x``. A mutant is *killed* when pytest exits with failures (status 1);
the first error line is printed, to see that the test failed for the mutant's reason.
The working tree is never modified. Exit status: 0 if every mutant is killed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutant:
    name: str
    what: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


ORACLE = "tests/sampler/test_oracle.py"
PROPERTY = f"{ORACLE}::test_same_selection_and_order_as_the_paper"
WEIGHTS = "tests/render/experiments/test_figure_weights.py"
THRESHOLD = "tests/render/test_threshold.py"
BUDGET = "tests/render/test_budget.py"
ALLOCATION_TESTS = "tests/render/test_allocation.py"
ALLOCATION = "render/allocation.py"
VIEWER = "render/experiments/viewer/static"
BROWSER = "tests/render/experiments/test_viewer_browser.py"
ESTIMATORS = "tests/render/test_estimators.py"
COMMON = "tests/render/experiments/test_common.py"
REFERENCE = f"{COMMON}::test_reference_chunks_and_seeds"
ERROR_MAPS = ("tests/render/experiments/test_experiment.py::"
              "test_error_maps_span_four_times_the_threshold")
EQUAL_ERROR = "tests/render/experiments/test_equal_error.py"
TIES = f"{EQUAL_ERROR}::test_ties_are_five_percent_in_samples_and_ten_in_seconds"
SWEEP = "tests/render/experiments/test_sweep.py"
STORE = "render/experiments/sweep/store.py"
FIGURES = "tests/render/experiments/test_figures.py"
CRITERIA = "tests/render/experiments/test_figure_notes.py::test_each_criterion_sits_where_it_says"
RULES = "tests/test_code_rules.py"
#: The code rules' mutants all change this small module (23 lines, one 10-line function).
RULED = "render/interrupt.py"
RULED_ID = f"[{RULED}]"
INTERRUPTED = "def interrupted(exc: BaseException | None) -> bool:"
LOOP = """        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
"""

KERNEL_CACHE = "tests/sampler/test_kernel_cache.py"

MUTANTS = [
    Mutant("M1", "no reversal of a progressive stage's eliminations", "sampler/schedule.py",
           "out[k, target + c] = members[k, eliminated[k, count - 1 - c]]",
           "out[k, target + c] = members[k, eliminated[k, c]]",
           (f"{ORACLE}::test_each_stage_is_its_eliminations_reversed",
            f"{ORACLE}::test_progressive_prefixes_are_poisson_disk_sets")),
    Mutant("M2", "stop rule err * err >= threshold", "render/levels.py",
           "keep = dilate(err >= plan.threshold,", "keep = dilate(err * err >= plan.threshold,",
           (f"{THRESHOLD}::test_a_pixel_goes_on_exactly_when_its_estimate_reaches_the_threshold",)),
    Mutant("M3", "progressive d_max grows by 2**(1/D), not 2**(1/dimensions)",
           "sampler/elimination.py",
           "stage_schedule(args.n, args.d_max, args.dim, args.progressive",
           "stage_schedule(args.n, args.d_max, args.x.shape[2], args.progressive",
           (f"{ORACLE}::test_dimensions_with_progressive",)),
    Mutant("M4", "box period hi instead of hi - lo (offset boxes)", "sampler/elimination.py",
           "    extent = args.hi - args.lo\n", "    extent = args.hi\n",
           (f"{ORACLE}::test_shifted_box_is_the_unit_box",)),
    Mutant("M5", "one period for every axis (anisotropic boxes)", "sampler/elimination.py",
           "    extent = args.hi - args.lo\n",
           "    extent = np.full_like(args.hi, np.max(args.hi - args.lo))\n",
           (f"{ORACLE}::test_anisotropic_box_from_the_origin",)),
    Mutant("M6", "negative weights select the first n points", "sampler/elimination.py",
           "            if np.any(w < 0):\n                return reference.eliminate_stage(",
           "            if np.any(w < 0):\n"
           "                return (np.tile(np.arange(s - 1, target - 1, -1), (k_sets, 1)),\n"
           "                        np.tile(np.arange(target), (k_sets, 1)))\n"
           "                return reference.eliminate_stage(",
           (f"{WEIGHTS}::test_magenta_noise_clusters_with_low_frequency_power",)),
    Mutant("M7", "negative weights select random points", "sampler/elimination.py",
           "            if np.any(w < 0):\n                return reference.eliminate_stage(",
           "            if np.any(w < 0):\n"
           "                e = np.stack([np.random.default_rng(k).permutation(s)\n"
           "                              for k in range(k_sets)])\n"
           "                return e[:, :s - target], np.sort(e[:, s - target:], axis=1)\n"
           "                return reference.eliminate_stage(",
           (f"{WEIGHTS}::test_magenta_noise_clusters_with_low_frequency_power",)),
    Mutant("M8", "weight protocol: receiver and contributor swapped", "sampler/elimination.py",
           "pair_weights(weight, dist, flat_ids[rows], flat_ids[nbr], d_max)",
           "pair_weights(weight, dist, flat_ids[nbr], flat_ids[rows], d_max)",
           (f"{WEIGHTS}::test_density_weight_three_points_by_hand",
            f"{WEIGHTS}::test_density_follows_three_minus_two_intensity_squared",
            f"{ORACLE}::test_custom_weights_as_the_paper")),
    Mutant("M9", "density weight scales by the contributor's intensity",
           "render/experiments/figures.py", "dhat = np.minimum(d * scale[i], d_max)",
           "dhat = np.minimum(d * scale[j], d_max)",
           (f"{WEIGHTS}::test_density_follows_three_minus_two_intensity_squared",)),
    Mutant("M10", "joint mode made of independent 2D sets", "sampler/mitsuba/sets.py",
           '    if mode == "joint":\n', "    if False:\n",
           ("tests/sampler/mitsuba/test_joint.py::test_joint_prefixes_are_6d_poisson_disk_sets",)),
    Mutant("M11", "unordered joint mode permutes each pair on its own",
           "sampler/mitsuba/elimination.py", "        if t.joint:\n",
           "        if t.joint and self.m_ordered:\n",
           ("tests/sampler/mitsuba/test_joint.py::"
            "test_unordered_joint_keeps_pixel_lens_and_light_together",)),
    Mutant("M12", "alpha ignored (always 8)", "sampler/arguments.py",
           'alpha = checks.real("alpha", alpha, strict=True)', "alpha = 8.0", (PROPERTY,)),
    Mutant("M13", "gamma ignored (always 1.5)", "sampler/arguments.py",
           "d_min = d_min_default(d_max, n, m, beta, gamma)",
           "d_min = d_min_default(d_max, n, m, beta, 1.5)", (PROPERTY,)),
    Mutant("M14", "eq. (2) with 3 instead of 2 sqrt(3)", "sampler/weights.py",
           "return math.sqrt(volume / (2.0 * math.sqrt(3.0) * n))",
           "return math.sqrt(volume / (3.0 * n))",
           (f"{ORACLE}::test_oracle_radius_is_the_paper_recursion", PROPERTY)),
    Mutant("M15", "eq. (5) r_min halved", "sampler/weights.py",
           "return d_max * (1.0 - (n / m) ** gamma) * beta",
           "return d_max * (1.0 - (n / m) ** gamma) * beta * 0.5", (PROPERTY,)),
    Mutant("M16", "keys that do not fit int64 are not sent to the reference",
           "sampler/elimination.py",
           "        bits = key_bits(s)\n        if not keys_fit(max_degree(indptr), bits):\n",
           "        bits = key_bits(s)\n        if False:\n",
           ("tests/sampler/test_fallbacks.py::test_keys_that_do_not_fit_int64_run_the_reference",)),
    Mutant("M17", "sets whose keys do not fit are not sent to the stage path",
           "sampler/elimination.py", "    return out if fit else None", "    return out",
           ("tests/sampler/test_fallbacks.py::test_sets_whose_keys_do_not_fit_run_the_stage_path",)),
    Mutant("M18", "cache values outside [0, 1) trusted", "sampler/mitsuba/sets.py",
           "    return all(np.all(array >= 0) and np.all(array < 1) for array in (pairs, singles))",
           "    return True",
           ("tests/sampler/mitsuba/test_sets.py::test_corrupt_cache_file_is_regenerated",)),
    Mutant("M19", "stats ignores --no-tiling", "sampler/cli.py",
           "r, rh = rho(points, tiling=not args.no_tiling)", "r, rh = rho(points, tiling=True)",
           ("tests/sampler/test_cli.py::test_stats_no_tiling",)),
    Mutant("M20", "bench --json writes nothing", "render/experiments/bench.py",
           "    if json_out:", "    if False:",
           ("tests/render/experiments/test_bench.py::test_bench_quick",)),
    Mutant("M21", "experiment CLI drops --min-spp", "render/cli.py",
           "min_spp=args.min_spp,", "min_spp=DEFAULT_MIN_SPP,",
           ("tests/render/test_cli.py::test_experiment_through_the_cli",)),
    Mutant("M22", "compare CLI ignores --scene", "render/cli.py",
           "compare(args.scene, out=args.out", "compare(None, out=args.out",
           ("tests/render/test_cli.py::test_compare_quick_through_the_cli",)),
    Mutant("M23", "dilation ignored (always 1)", "render/levels.py",
           "radius=plan.dilation)", "radius=1)",
           (f"{THRESHOLD}::test_a_pixel_goes_on_exactly_when_its_estimate_reaches_the_threshold",)),
    Mutant("M24", "sequential path (negative weights) adds a removed sample's contributions",
           "sampler/reference.py", "total[r] -= v", "total[r] += v",
           (f"{ORACLE}::test_custom_weights_as_the_paper",)),
    Mutant("M25", "viewer: key n shows panel n + 1", f"{VIEWER}/main.js",
           "app.select(Number(e.key) - 1)", "app.select(Number(e.key) % n)",
           (f"{BROWSER}::test_keys_flip_the_large_panel_to_each_methods_pixels",)),
    Mutant("M26", "viewer: zoom and pan move the large panel only", f"{VIEWER}/main.js",
           "for (const v of [...this.views, this.flipView]) {",
           "for (const v of [this.flipView]) {",
           (f"{BROWSER}::test_zoom_and_pan_keep_every_panel_aligned_and_pixels_sharp",)),
    Mutant("M27", "viewer: zoomed pixels smoothed", f"{VIEWER}/viewer.css",
           ".stage canvas { display: block; image-rendering: pixelated; }",
           ".stage canvas { display: block; }",
           (f"{BROWSER}::test_zoom_and_pan_keep_every_panel_aligned_and_pixels_sharp",)),
    Mutant("M28", "viewer: the chart's tooltip gives relMSE for every metric",
           f"{VIEWER}/chart.js",
           "lines.push(`${name} ${formatNumber(point[key])}`);",
           "lines.push(`${name} ${formatNumber(point.relmse)}`);",
           (f"{BROWSER}::test_chart_shows_every_methods_curve_and_hover_values_equal_the_json",)),
    Mutant("M29", "viewer: the relative-error scale ignores its control", f"{VIEWER}/panels.js",
           'hi: mode === "flip" ? 1 : settings.errMax', "hi: 1",
           (f"{BROWSER}::test_error_views_colours_follow_the_values",)),
    Mutant("M30", "viewer: a method whose pick is the first run is left out", f"{VIEWER}/main.js",
           "if (!(method.name in view.picks)) continue;", "if (!view.picks[method.name]) continue;",
           (f"{BROWSER}::test_page_loads_without_console_errors_and_shows_every_method",)),
    Mutant("M31", "viewer: crops with x and y swapped", f"{VIEWER}/panels.js",
           "ctx.drawImage(views[i].canvas, crop.x, crop.y,",
           "ctx.drawImage(views[i].canvas, crop.y, crop.x,",
           (f"{BROWSER}::test_shift_drag_crops_the_region_in_every_panel",)),
    Mutant("M32", "viewer: a script error in the colour modes", f"{VIEWER}/panels.js",
           'textContent = MODES[mode][1];', 'textContent = MODE[mode][1];',
           (f"{BROWSER}::test_page_loads_without_console_errors_and_shows_every_method",)),
    Mutant("M33", "plot styles: kinds beyond the second look alike",
           "render/experiments/styles.py", "KIND_LOOKS[kinds[kind] % len(KIND_LOOKS)]",
           "KIND_LOOKS[kinds[kind] % 2]",
           ("tests/render/experiments/test_styles.py",)),
    Mutant("M34", "error estimates' dark-pixel offset 0.3, not 0.1", "render/estimators.py",
           "EPSILON = 0.1\n", "EPSILON = 0.3\n", (ESTIMATORS,)),
    Mutant("M35", "variance estimate divides by N, not N - 1", "render/estimators.py",
           "centred, 0.0) / (n_f - 1.0)", "centred, 0.0) / n_f",
           (f"{ESTIMATORS}::test_estimates_by_hand",)),
    Mutant("M36", "variance estimate without the clamp of a negative float32 sum",
           "render/estimators.py", "var = dr.select(centred > 0.0, centred, 0.0) / (n_f - 1.0)",
           "var = centred / (n_f - 1.0)",
           (f"{ESTIMATORS}::test_a_pixel_whose_samples_agree_has_no_error",)),
    Mutant("M37", "relMSE's offset 0.1, not 1e-2", "render/experiments/metrics.py",
           "RELMSE_EPSILON = EPSILON**2", "RELMSE_EPSILON = EPSILON",
           (f"{COMMON}::test_relmse_by_hand",)),
    Mutant("M38", "true relative error with the offset unsquared",
           "render/experiments/metrics.py", "np.sqrt(ref_y * ref_y + EPSILON**2)",
           "np.sqrt(ref_y * ref_y + EPSILON)", (f"{COMMON}::test_true_relative_error_by_hand",)),
    Mutant("M39", "missed pixels counted at max_spp too", "render/experiments/metrics.py",
           "wrong = (spp < max_spp) & (relative_error(image, reference) > threshold)",
           "wrong = relative_error(image, reference) > threshold",
           (f"{COMMON}::test_missed_pixels_by_hand",)),
    Mutant("M40", "reference chunks seeded from 0", "render/experiments/common.py",
           "REFERENCE_SEED = 10_000", "REFERENCE_SEED = 0", (REFERENCE,)),
    Mutant("M41", "reference chunks of 128 spp", "render/experiments/common.py",
           "REFERENCE_CHUNK = 256", "REFERENCE_CHUNK = 128", (REFERENCE,)),
    Mutant("M42", "cached reference served whatever seed and chunk size made it",
           "render/experiments/common.py",
           "if (all(stored.get(k) == v for k, v in tags.items()) and image.ndim == 3",
           "if (image.ndim == 3", (REFERENCE,)),
    Mutant("M43", "error maps span 2x the threshold", "render/experiments/experiment.py",
           "ERROR_MAP_RANGE = 4.0", "ERROR_MAP_RANGE = 2.0", (ERROR_MAPS,)),
    Mutant("M44", "error maps' threshold floor 1e-2", "render/experiments/experiment.py",
           "ERROR_MAP_FLOOR = 1e-3", "ERROR_MAP_FLOOR = 1e-2", (ERROR_MAPS,)),
    Mutant("M45", "error verdicts tie within 6%", "render/experiments/verdicts.py",
           "ERROR_TOLERANCE = 0.05", "ERROR_TOLERANCE = 0.06", (TIES,)),
    Mutant("M46", "time verdicts tie within 9%", "render/experiments/verdicts.py",
           "TIME_TOLERANCE = 0.10", "TIME_TOLERANCE = 0.09", (TIES,)),
    Mutant("M47", "best uniform sampler: 0.1% more samples count as the same",
           "render/experiments/equal_error.py", "fewest * (1 + 1e-9)", "fewest * (1 + 1e-3)",
           (f"{EQUAL_ERROR}::test_best_uniform_counts_float_noise_as_the_same_samples",)),
    Mutant("M48", "same_results tolerates 1e-5", STORE,
           "RESULT_RTOL = 1e-6", "RESULT_RTOL = 1e-5", (f"{SWEEP}::test_same_results",)),
    Mutant("M49", "job keys of the fields in declaration order", STORE,
           "config = json.dumps(dataclasses.asdict(job), sort_keys=True)",
           "config = json.dumps(dataclasses.asdict(job))",
           (f"{SWEEP}::test_job_keys_and_fingerprints_are_pinned",)),
    Mutant("M50", "code fingerprint without the sweep package", STORE,
           '"render/experiments/sweep/*.py", ', "",
           (f"{SWEEP}::test_key_covers_configuration_and_code",)),
    Mutant("M51", "a Ctrl-C while a scene loads is filed as the job's failure",
           "render/experiments/sweep/driver.py", "if interrupted(exc) or sigint():",
           "if interrupted(exc):",
           (f"{SWEEP}::test_interrupt_inside_a_job_stops_the_inline_sweep",)),
    Mutant("M52", "Table 1 predicts a cell at 10x the previous one",
           "render/experiments/figures.py", "TABLE1_GROWTH = 10 * 1.3", "TABLE1_GROWTH = 10",
           (f"{FIGURES}::test_table1_skips_a_cell_predicted_over_the_budget",)),
    Mutant("M53", "Table 1 repeats only cells under half a second",
           "render/experiments/figures.py", "TABLE1_REPEAT_BELOW_S = 1.0",
           "TABLE1_REPEAT_BELOW_S = 0.5",
           (f"{FIGURES}::test_table1_cells_take_the_best_of_short_calls",)),
    Mutant("M54", "Table 1's default budget 30 s, the CLI still says 60",
           "render/experiments/figures.py", "TABLE1_BUDGET_S = 60.0", "TABLE1_BUDGET_S = 30.0",
           (f"{FIGURES}::test_the_cli_states_table1_s_default_budget",)),
    *[Mutant(name, f"figure notes: {constant} {new}, not {old}",
             "render/experiments/figure_notes.py", f"{constant} = {old}\n",
             f"{constant} = {new}\n", (CRITERIA,))
      for name, constant, old, new in (
          ("M55", "RHO_TOLERANCE", "0.01", "0.02"), ("M56", "DROP_TOLERANCE", "1.0", "1.2"),
          ("M57", "DART_TOLERANCE", "0.005", "0.003"),
          ("M58", "MONOTONE_TOLERANCE", "0.005", "0.007"), ("M59", "POISSON_RHO", "0.5", "0.45"),
          ("M60", "FLAT_GROWTH", "0.02", "0.018"), ("M61", "SPECTRUM_TOLERANCE", "0.05", "0.07"),
          ("M62", "FOLLOWS_MAP", "0.9", "0.85"), ("M63", "NLOGN_EXPONENT", "1.3", "1.35"),
          ("M64", "WHITE_TOLERANCE", "0.2", "0.3"), ("M65", "LOW_PILE", "2.0", "1.9"))],
    Mutant("M80", "budget rule: items ranked by v / n, not by the gain per sample v / n^2",
           ALLOCATION, "    gain = alloc / (2.0 * n * n)", "    gain = alloc / (2.0 * n)",
           (f"{BUDGET}::test_the_allocation_follows_the_optimum",)),
    Mutant("M81", "budget rule: no pooling with the neighbourhood", ALLOCATION,
           "OWN_WEIGHT = 0.5", "OWN_WEIGHT = 1.0",
           (f"{BUDGET}::test_equal_variance_everywhere_is_uniform_rendering",
            f"{ALLOCATION_TESTS}::test_pilot_level_by_hand")),
    Mutant("M82", "budget rule: no shrinkage of the estimates' noise", ALLOCATION,
           "    kappa = max(0.0, 1.0 - 0.25 * noise_sq / spread) if spread > 0 else 0.0",
           "    kappa = 1.0", (f"{BUDGET}::test_equal_variance_everywhere_is_uniform_rendering",)),
    Mutant("M83", "budget rule: a round's cut lets 10% more than the budget left through",
           ALLOCATION, "    fits = np.flatnonzero(above <= remaining)",
           "    fits = np.flatnonzero(above <= 1.1 * remaining)",
           (f"{ALLOCATION_TESTS}::test_budget_cut_by_hand",)),
    Mutant("M84", "budget rule: the fill overspends by one doubling", ALLOCATION,
           "        fits = spent <= dr.opaque(mi.UInt64, remaining)",
           "        fits = spent <= dr.opaque(mi.UInt64, remaining + 8)",
           (f"{BUDGET}::test_the_budget_is_never_exceeded_and_spent",)),
    Mutant("M85", "budget rule: the pilot without the defensive share", ALLOCATION,
           "    return max(1, min(max(min_spp, floor_share), half))",
           "    return max(1, min(min_spp, half))",
           (f"{BUDGET}::test_the_pilot_is_the_defensive_share",)),
    Mutant("M86", "budget rule: a pass's doublings restart their pixels' sequences at 0",
           "render/trace.py",
           "    return Lanes(pixel, count + (local & (count - 1)), count << 1, groups, lanes)",
           "    return Lanes(pixel, (local & (count - 1)), count << 1, groups, lanes)",
           (f"{BUDGET}::test_pixels_keep_the_prefixes_of_their_sequences",)),
    Mutant("M87", "budget rule: estimates not calibrated to the sampler's convergence",
           ALLOCATION, "    u *= calibration(d2 / 3.0, u / n, width, height)\n", "",
           (f"{BUDGET}::test_the_estimate_follows_the_samplers_convergence",)),
    Mutant("M88", "budget rule: the calibration floor at 0.05", ALLOCATION,
           "CALIBRATION_RANGE = (0.001, 4.0)", "CALIBRATION_RANGE = (0.05, 4.0)",
           (f"{BUDGET}::test_the_estimate_follows_the_samplers_convergence",)),
    Mutant("M89", "filter noise factor not squared for the second axis", "render/splat.py",
           "    return float(np.sum(share * share) ** 2)", "    return float(np.sum(share * share))",
           (f"{ALLOCATION_TESTS}::test_noise_factor_by_hand",)),
    Mutant("M90", "a module of 501 lines", RULED, '__all__ = ["interrupted"]\n',
           '__all__ = ["interrupted"]\n' + "".join(f"_PAD_{i} = {i}\n" for i in range(478)),
           (f"{RULES}::test_module_size{RULED_ID}",)),
    Mutant("M91", "a function of 81 lines", RULED, "    seen = set()\n",
           "    seen = set()\n" + "".join(f"    _{i} = {i}\n" for i in range(71)),
           (f"{RULES}::test_function_size{RULED_ID}",)),
    Mutant("M92", "a function with 11 positional parameters", RULED, INTERRUPTED,
           INTERRUPTED.replace("None)", "None, " + ", ".join(f"a{i}=0" for i in range(10)) + ")"),
           (f"{RULES}::test_parameter_count{RULED_ID}",)),
    Mutant("M93", "a numba kernel with 10 positional and 1 keyword-only parameters", RULED,
           '__all__ = ["interrupted"]\n',
           '__all__ = ["interrupted"]\n\nimport numba\n\n\n@numba.njit(cache=True)\n'
           "def _kernel(" + ", ".join(f"a{i}" for i in range(10)) + ", *, a10=0):\n"
           "    return a0\n",
           (f"{RULES}::test_parameter_count{RULED_ID}",)),
    Mutant("M94", "six lines copied into a new function (the loop and the return)", RULED, LOOP,
           LOOP + """    return False


def _copy(exc):
    seen = set([])
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
""" + LOOP, (f"{RULES}::test_no_repeated_blocks{RULED_ID}",)),
    Mutant("M95", "a timing in a comment", RULED, "    seen = set()\n",
           "    seen = set()  # 0.21 s before, 0.17 s after\n",
           (f"{RULES}::test_no_measurements_in_comments_or_docstrings{RULED_ID}",)),
    Mutant("M96", "a speed factor in a docstring", RULED,
           "chain of ``__cause__`` / ``__context__``)",
           "chain of ``__cause__`` / ``__context__``; 3x faster than a traceback walk)",
           (f"{RULES}::test_no_measurements_in_comments_or_docstrings{RULED_ID}",)),
    Mutant("M97", "kernel-cache digest blind to a module's contents", "sampler/kernel_cache.py",
           'digest.update(path.read_bytes() + b"\\0")', 'digest.update(b"\\0")',
           (f"{KERNEL_CACHE}::test_caches_stay_while_sources_stay_and_go_when_one_changes",)),
    Mutant("M98", "kernel caches emptied at every import", "sampler/kernel_cache.py",
           "if stamp.is_file() and stamp.read_text() == digest:", "if False:",
           (f"{KERNEL_CACHE}::test_caches_stay_while_sources_stay_and_go_when_one_changes",)),
]


def copy_tree(dest: Path) -> None:
    """The tracked files (with their modification times) and numba's caches."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    for cache in ROOT.glob("sampler/**/__pycache__"):
        shutil.copytree(cache, dest / cache.relative_to(ROOT), dirs_exist_ok=True)


def run_pytest(tree: Path, tests) -> subprocess.CompletedProcess:
    """``pytest -x -q`` on ``tests`` in ``tree``, importing the packages from there."""
    env = {**os.environ, "PYTHONPATH": str(tree), "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                           "--hypothesis-profile=mutants", *tests], cwd=tree, env=env,
                          capture_output=True, text=True)


def run(mutant: Mutant, tree: Path) -> tuple[bool, float, str]:
    """Apply ``mutant`` in ``tree``, run its tests, restore; (killed, seconds, why): killed
    when tests fail (status 1), ``why`` the first error line pytest printed."""
    path = tree / mutant.path
    original = path.read_text()
    if original.count(mutant.old) != 1:
        raise SystemExit(f"{mutant.name}: the snippet to replace is not found exactly once "
                         f"in {mutant.path} (the code changed; update the mutant)")
    stat = path.stat()
    path.write_text(original.replace(mutant.old, mutant.new))
    start = time.perf_counter()
    try:
        proc = run_pytest(tree, mutant.tests)
    finally:
        path.write_text(original)
        os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    errors = [line[1:].strip() for line in proc.stdout.splitlines() if line.startswith("E ")]
    lines = proc.stdout.strip().splitlines()
    why = errors[0] if errors else (lines[-1] if lines else "")
    return proc.returncode == 1, time.perf_counter() - start, why[:100]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="mutants to run (default: all)")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--no-baseline", action="store_true",
                        help="skip the unmutated run of the named tests")
    args = parser.parse_args(argv)
    chosen = [m for m in MUTANTS if not args.names or m.name in args.names]
    if args.list or not chosen:
        for m in MUTANTS:
            print(f"{m.name:4} {m.path}: {m.what}\n     -> {', '.join(m.tests)}")
        return 0 if args.list else 2
    survivors = []
    with tempfile.TemporaryDirectory(prefix="mutants-") as tmp:
        tree = Path(tmp)
        copy_tree(tree)
        if not args.no_baseline:
            tests = sorted({t for m in chosen for t in m.tests})
            baseline = run_pytest(tree, tests)
            if baseline.returncode != 0:
                print(baseline.stdout[-3000:])
                raise SystemExit("the named tests fail without any mutant: fix them first")
            print(f"baseline: {baseline.stdout.strip().splitlines()[-1]}", flush=True)
        for m in chosen:
            killed, seconds, why = run(m, tree)
            print(f"{m.name:4} {'killed  ' if killed else 'SURVIVED'} {seconds:6.1f} s  "
                  f"{m.what}\n     {why}", flush=True)
            if not killed:
                survivors.append(m.name)
    print(f"{len(chosen) - len(survivors)} of {len(chosen)} mutants killed"
          + (f"; survived: {', '.join(survivors)}" if survivors else ""))
    return 1 if survivors else 0


if __name__ == "__main__":
    sys.exit(main())
