"""Ctrl-C inside ``mi.render``: recognised through Dr.Jit's wrapping, mapped to exit 130."""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
import mitsuba as mi
import pytest

from render import cli
from render.experiments import experiment
from render.interrupt import interrupted


def _wrapped_interrupt() -> RuntimeError:
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as stop:
            raise RuntimeError("error while performing a custom operation") from stop
    except RuntimeError as exc:
        return exc


def test_ctrl_c_inside_mi_render_comes_back_wrapped_and_is_recognised():
    """What the sweep met: a KeyboardInterrupt raised in a Python sampler while ``mi.render``
    runs reaches the caller as a RuntimeError (Dr.Jit's custom operation wraps it)."""
    mi.set_variant("llvm_ad_rgb")

    class Interrupting(mi.Sampler):
        def seed(self, seed, wavefront_size=2**32 - 1):
            raise KeyboardInterrupt

        def clone(self):
            return self

    mi.register_sampler("interrupting_test", lambda props: Interrupting(props))
    scene = mi.load_dict({"type": "scene", "integrator": {"type": "direct"}, "sensor": {
        "type": "perspective", "film": {"type": "hdrfilm", "width": 4, "height": 4},
        "sampler": {"type": "interrupting_test"}}})
    with pytest.raises(RuntimeError) as caught:
        mi.render(scene, spp=1)
    assert interrupted(caught.value)


def test_what_counts_as_an_interrupt():
    assert interrupted(KeyboardInterrupt())
    assert interrupted(_wrapped_interrupt())
    try:  # raised while handling one (its __context__), not from it
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise OSError("cleanup failed")  # noqa: B904
    except OSError as exc:
        assert interrupted(exc)
    assert not interrupted(None)
    assert not interrupted(RuntimeError("boom"))
    try:
        raise RuntimeError("wrapped") from ValueError("bad")
    except RuntimeError as exc:
        assert not interrupted(exc)
    a, b = RuntimeError("a"), RuntimeError("b")
    a.__context__, b.__context__ = b, a  # a cycle ends the walk
    assert not interrupted(a)


@pytest.mark.parametrize("error, code", [(_wrapped_interrupt(), 130),
                                         (KeyboardInterrupt(), 130),
                                         (RuntimeError("lost the device"), 2)])
def test_cli_exit_code_of_an_interrupt_inside_a_render(monkeypatch, capsys, error, code):
    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(experiment, "experiment", fail)
    assert cli.main(["experiment", "--res", "16"]) == code
    err = capsys.readouterr().err
    assert ("interrupted" in err) == (code == 130) and ("lost the device" in err) == (code == 2)
