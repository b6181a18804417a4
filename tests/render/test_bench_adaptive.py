"""The renderer benchmark's pixel-cost measurement (``benchmarks/bench_adaptive.py``)."""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM before drjit loads
import importlib.util
import math
from pathlib import Path

import mitsuba as mi
import pytest

pytestmark = pytest.mark.usefixtures("llvm_variant")


def _bench():
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_adaptive.py"
    spec = importlib.util.spec_from_file_location("bench_adaptive", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_pixel_cost_traces_each_level_on_the_pixels_it_sampled():
    """Each level is traced on as many pixels as the render traced in it (lanes equal the
    render's wavefronts: catches a level's pixels taken from the wrong spp), and the ratios
    weigh every level's lanes by its measured cost (catches the random or all-pixel cost
    taken for the own one)."""
    mi.set_variant("llvm_ad_rgb")
    from render.adaptive import adaptive
    from render.plan import DEFAULT_MIN_SPP, DEFAULT_THRESHOLD
    from sampler.mitsuba import register

    register()
    bench = _bench()
    res = 32
    scene = bench.load_scenes(res)["box"][1]
    result = adaptive(scene, threshold=DEFAULT_THRESHOLD, max_spp=bench.SPP, seed=0)
    assert 1 < result.passes and (result.spp < bench.SPP).any()
    cost = bench.pixel_cost(scene, 1)
    levels = cost["levels"]
    counts = [DEFAULT_MIN_SPP] + [x["level"] for x in levels[:-1]]
    assert [x["level"] for x in levels] == [DEFAULT_MIN_SPP * 2**k for k in range(len(levels))]
    assert [x["pixels"] * c for x, c in zip(levels, counts)] == list(result.wavefronts)
    for x in levels:
        assert all(math.isfinite(x[k]) and x[k] > 0 for k in ("ns_own", "ns_random", "ns_all"))
    every = sum(res * res * c * x["ns_all"] for x, c in zip(levels, counts))
    for name, key in (("trace_ratio", "ns_own"), ("random_ratio", "ns_random")):
        weighted = sum(x["pixels"] * c * x[key] for x, c in zip(levels, counts))
        assert cost[name] == pytest.approx(weighted / every, abs=1e-4)
