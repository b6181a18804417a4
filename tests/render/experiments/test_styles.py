"""Plot styles: every method of the shipped sweeps, and every kind with every sampler of the
registry, has a look of its own, the same in every plot."""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
import pytest

from render.experiments import common, compare, styles, sweep


def _looks(methods):
    return [(s.colour, s.dash, s.marker) for s in styles.style_map(methods).values()]


@pytest.mark.parametrize("config", [compare.CONFIG, compare.QUICK_CONFIG],
                         ids=lambda p: p.name)
def test_no_two_methods_of_a_shipped_config_look_alike(config):
    methods = sorted({job.method for job in sweep.jobs(sweep.load_config(config))})
    looks = _looks(methods)
    assert len(methods) >= 13 and len(set(looks)) == len(looks)


def test_every_kind_with_every_sampler_looks_different():
    """Kinds beside the sweeps' (the 2x experiment's target run, any later one) included."""
    kinds = [*sweep.KINDS, "target", "zeta"]
    methods = [f"{kind}-{s}" for kind in kinds for s in common.SAMPLERS]
    looks = _looks(methods)
    assert len(set(looks)) == len(looks) == len(kinds) * len(common.SAMPLERS)


def test_a_method_looks_the_same_whatever_else_is_plotted():
    alone = styles.style_map(["adaptive-pmj02"])["adaptive-pmj02"]
    among = styles.style_map(["uniform-sobol", "budget-x", "adaptive-pmj02"])["adaptive-pmj02"]
    assert alone == among
    assert styles.style_map(["uniform-elimination"])["uniform-elimination"].width > alone.width


def test_bad_method_names_are_refused():
    for name in ("uniform", "-sobol", "uniform-"):
        with pytest.raises(ValueError, match="kind-sampler"):
            styles.style_map([name])
    assert styles.split_method("adaptive-elimination-unordered") == (
        "adaptive", "elimination-unordered")
