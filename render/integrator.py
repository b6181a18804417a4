"""``<integrator type="adaptive">``: the adaptive loop as a Mitsuba integrator plugin.

It wraps one nested integrator (which computes each camera sample's radiance and AOVs) and
renders with :func:`render.levels.render_levels` through the sensor's film (its
reconstruction filter, crop window, ``sample_border``, every llvm/cuda variant), so
``mi.render(scene)`` works unchanged::

    <integrator type="adaptive">
        <float name="budget" value="16"/>
        <string name="channels" value="spp, error"/>
        <integrator type="path"/>
    </integrator>

.. list-table::
   :header-rows: 1

   * - Parameter
     - Type
     - Default
     - Description
   * - ``threshold``
     - float
     - 0.0035
     - Threshold rule: a pixel goes on while its estimated relative error is at least this
       (0: uniform). The rule used when neither ``budget`` nor ``target`` is given.
   * - ``budget``
     - float
     - none
     - Budget rule: mean samples per pixel over the image (``1 <= budget <= max_spp``), spent
       where they lower the estimated relMSE most (:mod:`render.allocation`).
   * - ``target``
     - float
     - none
     - Target rule: the image relMSE to reach (estimated); allocates as ``budget`` does.
   * - ``min_spp``
     - integer
     - 8
     - Samples of the pilot before the first estimate, a power of two >= 2.
   * - ``max_spp``
     - integer
     - the render's spp
     - Most samples a pixel takes, a power of two up to 2^16; by default the ``spp`` given
       to ``mi.render`` or else the sensor's sampler's sample count.
   * - ``estimator``
     - string
     - ``difference``
     - Threshold rule only: ``difference`` (the paper's) or ``variance``.
   * - ``dilation``
     - integer
     - 1
     - Threshold rule only: a pixel also goes on when one within this many pixels does.
   * - ``share``
     - float
     - 0.125
     - Budget rule: the defensive share of the budget the pilot spreads uniformly, in
       ``(0, 1/2]``.
   * - ``time_limit``
     - float
     - 0
     - Seconds after which no new level starts (0: none).
   * - ``channels``
     - string
     - none
     - Extra film channels, comma separated: ``spp`` (samples per pixel), ``error`` (the
       pixel's last estimate), after the nested integrator's AOVs (so they land in the EXR).

Properties are read with Mitsuba's own rule: an integer property takes only ``<integer>``,
a float one ``<float>`` or ``<integer>``, a string one ``<string>``; anything else is an error
naming the property, and Mitsuba rejects a property no plugin reads. ``threshold`` with
``budget`` or ``target``, or ``estimator``/``dilation`` with either of them, is an error.

``set_callback(f)`` installs a per-level callback (see :data:`render.levels.Callback`);
after a render, ``last_spp`` holds the (H, W) samples per pixel, ``last_samples`` the camera
samples traced and ``last_prediction`` the budget and target rules' estimated image relMSE
and predicted gain (None, None for the threshold rule). Like Mitsuba 0.6's ``adaptive``
meta-integrator and the interface of the Mitsuba 3 pull request 1731 (threshold, nested
integrator, callback).

AOVs: ``adaptive`` around ``aov`` keeps every AOV channel. ``aov`` around ``adaptive`` works
as well (``aov`` renders each nested integrator with its ``render()``, so its colour channels are
the adaptive image), but ``aov``'s own pass then calls :meth:`sample` for every camera sample
and discards the radiance: nest ``adaptive`` outside for speed.
"""

from __future__ import annotations

import dataclasses

import drjit as dr
import mitsuba as mi
import numpy as np

from sampler import checks
from sampler.mitsuba.variants import variant_subclass

from .levels import Callback, render_levels
from .levels import develop as develop_film
from .plan import (DEFAULT_MIN_SPP, DEFAULT_THRESHOLD, ESTIMATORS, MAX_SPP, Plan,
                   check_channels, check_variant)

__all__ = ["AdaptiveIntegratorBase", "PROPERTIES", "integrator_class", "read_properties",
           "register"]

#: The properties, each with its checker of :mod:`sampler.checks` and its default
#: (None: not given). An integer property takes only ``<integer>``, a float one
#: ``<float>`` or ``<integer>``, a string one ``<string>``, as Mitsuba's own plugins.
PROPERTIES = {
    "threshold": (lambda name, v: checks.real(name, v, finite=False), None),
    "budget": (checks.real, None),
    "target": (checks.real, None),
    "min_spp": (checks.integer, DEFAULT_MIN_SPP),
    "max_spp": (checks.integer, 0),
    "estimator": (lambda name, v: checks.choice(name, v, ESTIMATORS), "difference"),
    "dilation": (checks.integer, 1),
    "time_limit": (checks.real, 0.0),
    "share": (checks.real, None),
    "channels": (lambda name, v: _text(name, v), ""),
}
#: Properties of the threshold rule alone, and of the budget rule alone.
THRESHOLD_ONLY = ("estimator", "dilation")
BUDGET_ONLY = ("share",)


def _text(name: str, value) -> str:
    """``value`` if it is a string (Mitsuba's ``<string>``)."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, got {type(value).__name__}")
    return value


def read_properties(props: mi.Properties) -> dict:
    """Every property of :data:`PROPERTIES`, checked, with its default where not given."""
    out = {}
    for name, (check, default) in PROPERTIES.items():
        # Not props.get(name, default): Mitsuba raises its own error when the stored type
        # differs from the default's.
        value = props[name] if name in props else default
        out[name] = value if value is None else check(f"adaptive integrator: {name!r}", value)
    if out["budget"] is None and out["target"] is None and out["threshold"] is None:
        out["threshold"] = DEFAULT_THRESHOLD
    rule = next(name for name in ("budget", "target", "threshold") if out[name] is not None)
    for owner, names in (("threshold", THRESHOLD_ONLY), ("budget", BUDGET_ONLY)):
        for name in names:
            if name in props and rule != owner:
                raise ValueError(f"adaptive integrator: {name!r} is a property of the {owner} "
                                 f"rule; it does not apply with {rule!r}")
    if out["share"] is None:
        del out["share"]
    return out


class AdaptiveIntegratorBase:
    """Methods of the integrator; :func:`integrator_class` puts them on a subclass of the
    current variant's ``mi.SamplingIntegrator`` (Mitsuba's classes exist per variant)."""

    def __init__(self, props: mi.Properties) -> None:
        self._base.__init__(self, props)
        check_variant()
        nested = [obj for _, obj in props.objects() if isinstance(obj, mi.Integrator)]
        if len(nested) != 1:
            raise ValueError(
                f"<integrator type=\"adaptive\"> needs exactly one nested integrator, "
                f"got {len(nested)}")
        self.nested = nested[0]
        values = read_properties(props)
        self.channels = check_channels([c.strip() for c in values.pop("channels").split(",")
                                        if c.strip()])
        self.max_spp = values.pop("max_spp")
        # A plan with the largest max_spp checks every other value now; render() makes the
        # real one (max_spp defaults to the render's spp).
        try:
            self.plan = Plan(max_spp=self.max_spp or MAX_SPP, **values)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"adaptive integrator: {exc}") from None
        self.callback: Callback | None = None
        self.last_spp: np.ndarray | None = None
        self.last_samples = 0
        self.last_prediction: tuple[float | None, float | None] = (None, None)

    def set_callback(self, callback: Callback | None) -> None:
        self.callback = callback

    def plan_for(self, sampler: mi.Sampler, spp: int = 0) -> Plan:
        """The :class:`render.plan.Plan` of a render with ``spp`` (0: the sampler's count):
        ``max_spp`` is the property, else that count; ValueError if it is not a power of two
        up to 2^16, is below ``min_spp`` or below the budget."""
        max_spp = self.max_spp or int(spp) or sampler.sample_count()
        try:
            return dataclasses.replace(self.plan, max_spp=max_spp)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"adaptive integrator: {exc}") from None

    def max_spp_for(self, sampler: mi.Sampler, spp: int = 0) -> int:
        """The ``max_spp`` of :meth:`plan_for`."""
        return self.plan_for(sampler, spp).max_spp

    def sample(self, scene, sampler, ray, medium=None, active=True):
        # Only a parent integrator calls this (the adaptive loop calls the nested one).
        return self.nested.sample(scene, sampler, ray, medium, active)

    def aov_names(self) -> list[str]:
        return list(self.nested.aov_names()) + list(self.channels)

    def render(self, scene: mi.Scene, sensor: mi.Sensor | int = 0, seed: int = 0,
               spp: int = 0, develop: bool = True, evaluate: bool = True) -> mi.TensorXf:
        if not develop:
            raise ValueError("the adaptive integrator always develops its image (develop=True)")
        if isinstance(sensor, int):
            sensors = scene.sensors()
            if not 0 <= sensor < len(sensors):
                raise ValueError(f"sensor must be an index below {len(sensors)}, got {sensor}")
            sensor = sensors[sensor]
        sampler = sensor.sampler()
        plan = self.plan_for(sampler, spp)
        if sampler.sample_count() != plan.max_spp:  # as mi.render does with its spp argument
            sampler.set_sample_count(plan.max_spp)
        aovs = list(self.nested.aov_names())
        levels = render_levels(scene, sensor, sampler, self.nested, plan, seed=_scalar(seed),
                               callback=self.callback, aovs=aovs)
        image = develop_film(sensor.film(), aovs + list(self.channels),
                             levels.block(self.channels))
        if evaluate:
            dr.eval(image)
        self.last_spp = levels.frame.crop(np.asarray(levels.spp, dtype=np.int64))
        self.last_samples = int(sum(levels.wavefronts))
        self.last_prediction = (levels.predicted_error, levels.predicted_gain)
        return image

    def to_string(self) -> str:
        plan = self.plan
        rule = f"{plan.mode}={getattr(plan, plan.mode)}"
        if plan.mode == "threshold":
            rule += f", estimator={plan.estimator!r}, dilation={plan.dilation}"
        else:
            rule += f", share={plan.share}"
        return (f"AdaptiveIntegrator[{rule}, min_spp={plan.min_spp}, "
                f"max_spp={self.max_spp or 'spp'}, time_limit={plan.time_limit}, "
                f"channels={list(self.channels)}, nested={self.nested}]")


def _scalar(seed) -> int:
    """``seed`` as a Python int (a parent integrator, e.g. ``aov``, passes an ``mi.UInt32``)."""
    return int(seed[0]) if dr.is_array_v(seed) else int(seed)


def integrator_class() -> type:
    """The ``adaptive`` integrator class of the current Mitsuba variant (made once per variant)."""
    return variant_subclass(AdaptiveIntegratorBase, "SamplingIntegrator", "AdaptiveIntegrator")


def register() -> None:
    """Register ``<integrator type="adaptive">`` for the current Mitsuba variant."""
    cls = integrator_class()
    mi.register_integrator("adaptive", lambda props: cls(props))
