"""Every public function and plugin parameter checks its arguments the same way
(:mod:`sampler.checks`): TypeError for a wrong type, ValueError for a wrong value, with a
message that names the argument.

One table row per (target, parameter, bad value, exception, message fragment); every other
argument of the call is a valid default from :data:`VALID`.
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

import sampler
from sampler import checks
from sampler.dart import dart_throwing

P = np.random.default_rng(0).random((50, 2))
P3 = np.random.default_rng(1).random((50, 3))


def sets_load(**kwargs):
    from sampler.mitsuba import sets

    return sets.load(**kwargs)


def elimination_sampler(**params):
    """Construct the plugin class directly: ``mi.load_dict`` would wrap every error of a
    Python plugin in a RuntimeError."""
    import mitsuba as mi

    from sampler.mitsuba.elimination import sampler_class

    props = mi.Properties("elimination")
    for name, value in params.items():
        props[name] = value
    return sampler_class()(props)


def set_sample_count(spp):
    elimination_sampler(sample_count=8).set_sample_count(spp)


def adaptive(**kwargs):
    """Bad parameters are rejected before the scene is used, so no scene is needed."""
    from render.adaptive import adaptive as render_adaptive

    return render_adaptive(None, **kwargs)


def adaptive_integrator(**params):
    import mitsuba as mi

    from render.integrator import integrator_class

    props = mi.Properties("adaptive")
    props["nested"] = mi.load_dict({"type": "direct"})
    for name, value in params.items():
        props[name] = value
    return integrator_class()(props)


#: target -> (function, valid arguments, whether it needs the llvm_variant fixture)
VALID = {
    "eliminate": (sampler.eliminate, {"points": P, "n": 10}, False),
    "r_max": (sampler.r_max, {"dim": 2, "n": 10}, False),
    "rho": (sampler.rho, {"points": P}, False),
    "power_spectrum": (sampler.power_spectrum, {"points": P, "res": 8}, False),
    "dart_throwing": (dart_throwing, {"points": P, "r": 0.05}, False),
    "sets.load": (sets_load, {"sample_count": 8}, False),
    "elimination sampler": (elimination_sampler, {}, True),
    "set_sample_count": (set_sample_count, {}, True),
    "adaptive": (adaptive, {"threshold": 0.01}, True),
    "adaptive budget": (adaptive, {"budget": 16.0}, True),
    "adaptive target": (adaptive, {"target": 0.01}, True),
    "adaptive integrator": (adaptive_integrator, {}, True),
    "adaptive integrator budget": (adaptive_integrator, {"budget": 16.0}, True),
}

T, V = TypeError, ValueError
TABLE = [
    # eliminate
    ("eliminate", "points", np.array([["a", "b"]] * 5), T, "points must be real numbers"),
    ("eliminate", "points", np.zeros(5), V, r"shape \(M, D\)"),
    ("eliminate", "n", 2.5, T, "n must be an integer"),
    ("eliminate", "n", True, T, "n must be an integer"),
    ("eliminate", "n", 0, V, "0 < n < M"),
    ("eliminate", "progressive", "yes", T, "progressive must be a boolean"),
    ("eliminate", "tiling", 1, T, "tiling must be a boolean"),
    ("eliminate", "bounds", ((0, 0), (1,)), V, "bounds must"),
    ("eliminate", "alpha", "8", T, "alpha must be a real number"),
    ("eliminate", "alpha", 0.0, V, "alpha must be positive"),
    ("eliminate", "beta", None, T, "beta must be a real number"),
    ("eliminate", "beta", -0.1, V, "beta must be non-negative"),
    ("eliminate", "gamma", math.nan, V, "gamma must be non-negative"),
    ("eliminate", "d_max", "0.1", T, "d_max must be a real number"),
    ("eliminate", "d_max", math.inf, V, "d_max must be positive and finite"),
    ("eliminate", "dimensions", 1.5, T, "dimensions must be an integer"),
    ("eliminate", "dimensions", 3, V, "dimensions must be in 1..2"),
    ("eliminate", "weight", 3.0, T, "weight must be callable or None"),
    ("eliminate", "backend", 1, T, "backend must be a string"),
    ("eliminate", "backend", "gpu", V, "backend must be one of"),
    # r_max
    ("r_max", "dim", 2.5, T, "dim must be an integer"),
    ("r_max", "dim", 0, V, "dim must be a positive integer"),
    ("r_max", "n", 2.5, T, "n must be an integer"),
    ("r_max", "n", 0, V, "n must be a positive integer"),
    ("r_max", "volume", "1", T, "volume must be a real number"),
    ("r_max", "volume", -1.0, V, "volume must be positive"),
    # rho
    ("rho", "points", P[:1], V, "at least 2 points"),
    ("rho", "tiling", "no", T, "tiling must be a boolean"),
    ("rho", "bounds", ((0, 1), (1, 1)), V, "lo < hi"),
    # power_spectrum
    ("power_spectrum", "points", P3, V, "needs 2D points"),
    ("power_spectrum", "res", 8.0, T, "res must be an integer"),
    ("power_spectrum", "res", 1, V, "res must be an integer >= 2"),
    # dart_throwing
    ("dart_throwing", "points", np.array([["a", "b"]]), T, "points must be real numbers"),
    ("dart_throwing", "r", "0.1", T, "r must be a real number"),
    ("dart_throwing", "r", 0.0, V, "r must be positive"),
    ("dart_throwing", "n", 2.5, T, "n must be an integer"),
    ("dart_throwing", "n", 0, V, "n must be a positive integer"),
    ("dart_throwing", "tiling", None, T, "tiling must be a boolean"),
    ("dart_throwing", "bounds", "unit", V, "bounds must"),
    # the sampler's set families
    ("sets.load", "sample_count", 2.0, T, "sample_count must be an integer"),
    ("sets.load", "sample_count", 12, V, "sample_count must be a power of two"),
    ("sets.load", "seed", 2.5, T, "seed must be an integer"),
    ("sets.load", "mode", None, T, "mode must be a string"),
    ("sets.load", "mode", "dual", V, "mode must be one of 'union2d', 'joint'"),
    ("sets.load", "ratio", "5", T, r"ratio \(M/N\) must be a real number"),
    ("sets.load", "ratio", 1.0, V, r"ratio \(M/N\) must be > 1"),
    ("sets.load", "disk", 1, T, "disk must be a boolean"),
    # <sampler type="elimination">
    ("elimination sampler", "sample_count", 2.5, T, "'sample_count' must be an integer"),
    ("elimination sampler", "sample_count", 0, V, "'sample_count' must be a positive integer"),
    ("elimination sampler", "seed", 2.5, T, "'seed' must be an integer"),
    ("elimination sampler", "seed", True, T, "'seed' must be an integer"),
    ("elimination sampler", "ordered", 1, T, "'ordered' must be a boolean"),
    ("elimination sampler", "mode", 3, T, "'mode' must be a string"),
    ("elimination sampler", "mode", "dual", V, "'mode' must be one of"),
    ("elimination sampler", "ratio", "5", T, "'ratio' must be a real number"),
    ("elimination sampler", "ratio", 1.0, V, "'ratio' must be > 1"),
    ("set_sample_count", "spp", 2.5, T, "'sample_count' must be an integer"),
    ("set_sample_count", "spp", 0, V, "'sample_count' must be a positive integer"),
    # render.adaptive.adaptive
    ("adaptive", "threshold", "0.1", T, "threshold must be a real number"),
    ("adaptive", "threshold", -0.1, V, "threshold must be non-negative"),
    ("adaptive", "threshold", math.nan, V, "threshold must be non-negative"),
    ("adaptive", "min_spp", 8.0, T, "min_spp must be an integer"),
    ("adaptive", "min_spp", 3, V, "min_spp must be a power of two >= 2"),
    ("adaptive", "min_spp", 128, V, r"min_spp \(128\) must not exceed max_spp"),
    ("adaptive", "max_spp", 64.0, T, "max_spp must be an integer"),
    ("adaptive", "max_spp", 48, V, "max_spp must be a power of two"),
    ("adaptive", "dilation", 1.5, T, "dilation must be an integer"),
    ("adaptive", "dilation", -1, V, "dilation must be a non-negative integer"),
    ("adaptive", "estimator", None, T, "estimator must be a string"),
    ("adaptive", "estimator", "guess", V, "estimator must be one of 'difference', 'variance'"),
    ("adaptive", "time_limit", -1.0, V, "time_limit must be non-negative"),
    ("adaptive", "channels", "spp", T, "channels must be a sequence of names"),
    ("adaptive", "channels", ("spp", "noise"), V, "channels must be distinct names"),
    ("adaptive", "budget", 16.0, V, "give one of threshold, budget or target, not threshold "
                                    "and budget"),
    ("adaptive", "target", 0.01, V, "not threshold and target"),
    ("adaptive", "share", 0.0, V, "share must be positive"),
    ("adaptive budget", "budget", 0.0, V, "budget must be >= 1"),
    ("adaptive budget", "budget", -4.0, V, "budget must be >= 1"),
    ("adaptive budget", "budget", math.nan, V, "budget must be >= 1"),
    ("adaptive budget", "budget", 0.5, V, "budget must be >= 1"),
    ("adaptive budget", "budget", "16", T, "budget must be a real number"),
    ("adaptive budget", "budget", 128.0, V, r"budget \(128\) must not exceed max_spp \(64\)"),
    ("adaptive budget", "share", 0.75, V, r"share must be in \(0, 1/2\]"),
    ("adaptive budget", "share", True, T, "share must be a real number"),
    ("adaptive target", "target", 0.0, V, "target must be positive"),
    ("adaptive target", "target", -0.01, V, "target must be positive"),
    ("adaptive target", "target", math.inf, V, "target must be positive and finite"),
    ("adaptive target", "target", "0.01", T, "target must be a real number"),
    # <integrator type="adaptive">: Mitsuba's own rule for the property types (an integer
    # property takes only <integer>, a float one <float> or <integer>)
    ("adaptive integrator", "threshold", -1.0, V, "'threshold' must be non-negative"),
    ("adaptive integrator", "threshold", True, T, "'threshold' must be a real number"),
    ("adaptive integrator", "threshold", "0.01", T, "'threshold' must be a real number"),
    ("adaptive integrator", "min_spp", 3, V, "min_spp must be a power of two"),
    ("adaptive integrator", "min_spp", 8.7, T, "'min_spp' must be an integer"),
    ("adaptive integrator", "min_spp", 8.0, T, "'min_spp' must be an integer"),
    ("adaptive integrator", "max_spp", 48, V, "max_spp must be a power of two"),
    ("adaptive integrator", "max_spp", 64.0, T, "'max_spp' must be an integer"),
    ("adaptive integrator", "dilation", -1, V, "dilation must be a non-negative integer"),
    ("adaptive integrator", "dilation", 1.9, T, "'dilation' must be an integer"),
    ("adaptive integrator", "dilation", True, T, "'dilation' must be an integer"),
    ("adaptive integrator", "estimator", "guess", V, "'estimator' must be one of"),
    ("adaptive integrator", "estimator", 1, T, "'estimator' must be a string"),
    ("adaptive integrator", "time_limit", -1.0, V, "'time_limit' must be non-negative"),
    ("adaptive integrator", "time_limit", False, T, "'time_limit' must be a real number"),
    ("adaptive integrator", "channels", "spp, noise", V, "channels must be distinct names"),
    ("adaptive integrator", "channels", 1, T, "'channels' must be a string"),
    ("adaptive integrator budget", "threshold", 0.01, V, "not threshold and budget"),
    ("adaptive integrator", "share", 0.125, V, "'share' is a property of the budget rule"),
    ("adaptive integrator budget", "budget", 0.0, V, "adaptive integrator: budget must be >= 1"),
    ("adaptive integrator budget", "budget", True, T, "'budget' must be a real number"),
    ("adaptive integrator budget", "budget", math.nan, V, "'budget' must be non-negative"),
    ("adaptive integrator budget", "target", 0.01, V, "not budget and target"),
    ("adaptive integrator budget", "target", "x", T, "'target' must be a real number"),
    ("adaptive integrator budget", "share", 0.9, V, r"share must be in \(0, 1/2\]"),
    ("adaptive integrator budget", "share", True, T, "'share' must be a real number"),
    ("adaptive integrator budget", "estimator", "variance", V,
     "'estimator' is a property of the threshold rule"),
    ("adaptive integrator budget", "dilation", 0, V,
     "'dilation' is a property of the threshold rule"),
]

#: The parameters each plugin target documents (plugins have no Python signature to read).
PLUGIN_PARAMETERS = {
    "elimination sampler": {"sample_count", "seed", "ordered", "mode", "ratio"},
    "set_sample_count": {"spp"},
    "adaptive": {"threshold", "budget", "target", "share", "min_spp", "max_spp", "dilation",
                 "estimator", "time_limit", "channels"},
    "adaptive budget": {"budget", "share"},
    "adaptive target": {"target"},
    "adaptive integrator": {"threshold", "share", "min_spp", "max_spp", "dilation", "estimator",
                            "time_limit", "channels"},
    "adaptive integrator budget": {"threshold", "budget", "target", "share", "estimator",
                                   "dilation"},
}


def call(target: str, parameter: str, value):
    function, valid, _ = VALID[target]
    return function(**{**valid, parameter: value})


@pytest.mark.parametrize("target, parameter, value, error, fragment", TABLE,
                         ids=[f"{t}-{p}-{v!r}"[:60] for t, p, v, _, _ in TABLE])
def test_bad_argument(request, target, parameter, value, error, fragment):
    if VALID[target][2]:
        request.getfixturevalue("llvm_variant")
    with pytest.raises(error, match=fragment) as info:
        call(target, parameter, value)
    assert type(info.value) is error  # not a subclass standing in for the other kind


def parameters(target: str) -> set[str]:
    """The parameters of ``target``: its Python signature, or what a plugin documents."""
    if target in PLUGIN_PARAMETERS:
        return PLUGIN_PARAMETERS[target]
    if target == "sets.load":
        from sampler.mitsuba import sets

        return set(inspect.signature(sets.load).parameters)
    return set(inspect.signature(VALID[target][0]).parameters)


def test_the_table_covers_every_parameter():
    """A parameter added to a public function (or plugin) without a row fails here."""
    covered = {(t, p) for t, p, _, _, _ in TABLE}
    missing = sorted({(t, p) for t in VALID for p in parameters(t)} - covered)
    assert not missing, f"no row for {missing}"


@pytest.mark.parametrize("target", [t for t, (_, _, mitsuba) in VALID.items() if not mitsuba])
def test_valid_defaults_are_accepted(target):
    """Catches a table whose rows fail for another reason than the bad value."""
    function, valid, _ = VALID[target]
    function(**valid)


@pytest.mark.parametrize("check, args, error", [
    (checks.integer, ("k", np.int64(3)), None),
    (checks.integer, ("k", np.bool_(True)), TypeError),
    (checks.integer, ("k", 3.0), TypeError),
    (checks.integer, ("k", -1), None),
    (checks.real, ("x", np.float32(0.5)), None),
    (checks.real, ("x", 3), None),
    (checks.real, ("x", True), TypeError),
    (checks.real, ("x", 1j), TypeError),
    (checks.boolean, ("b", np.bool_(False)), None),
    (checks.boolean, ("b", 0), TypeError),
    (checks.power_of_two, ("p", 1), None),
    (checks.power_of_two, ("p", 0), ValueError),
    (checks.power_of_two, ("p", -4), ValueError),
    (checks.choice, ("c", "a", ("a", "b")), None),
    (checks.choice, ("c", b"a", ("a", "b")), TypeError),
])
def test_checkers_accept_numpy_scalars_and_refuse_look_alikes(check, args, error):
    if error is None:
        check(*args)
    else:
        with pytest.raises(error):
            check(*args)


def test_checkers_return_normalized_values():
    assert type(checks.integer("k", np.int32(4))) is int
    assert type(checks.real("x", np.float32(0.5))) is float
    assert type(checks.boolean("b", np.bool_(True))) is bool
    assert checks.real("t", math.inf, finite=False) == math.inf
    with pytest.raises(ValueError, match="t must be non-negative and finite"):
        checks.real("t", math.inf)
    with pytest.raises(ValueError, match="x must be >= 2"):
        checks.real("x", 1.5, low=2.0)
    assert checks.real("x", -5.0, low=None) == -5.0
