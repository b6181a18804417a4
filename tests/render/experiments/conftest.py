"""Fixtures of the experiments' tests: one ``compare --quick`` run for all of them."""

import pytest


@pytest.fixture(scope="package")
def quick_compare(tmp_path_factory):
    """``compare.compare(quick=True)`` run once: its output folder (with ``report.html``) and
    its rows. Tests only read the folder, or restore what they change."""
    import mitsuba as mi

    from render.experiments import compare

    mi.set_variant("llvm_ad_rgb")
    out = tmp_path_factory.mktemp("compare-quick")
    return out, compare.compare("dof", out=out, quick=True)
