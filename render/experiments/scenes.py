"""Scenes by name (XML shipped in the :mod:`scenes` package) or by file path.

A scene is loaded with its ``res`` and ``spp`` parameters and, for the experiment, with the
sensor's ``<sampler>`` replaced by another plugin (the XML stays the single description of
the scene; only the sampler element changes).
"""

from __future__ import annotations

import hashlib
import importlib.resources
import xml.etree.ElementTree as ET
from pathlib import Path

import mitsuba as mi

__all__ = ["DEFAULT_SCENE", "available", "fingerprint", "load", "scene_file", "with_rfilter",
           "with_sampler"]

#: The scene ``python -m render`` uses.
DEFAULT_SCENE = "dof"

_XML_TYPES = {bool: "boolean", int: "integer", float: "float", str: "string"}


def available() -> list[str]:
    """Names of the scenes shipped with the project."""
    files = importlib.resources.files("scenes").iterdir()
    return sorted(f.name[:-4] for f in files if f.name.endswith(".xml"))


def scene_file(scene: str) -> tuple[str, str]:
    """``(name, xml text)`` of a shipped scene name or an XML file path.

    Raises ValueError for an unknown name or a file that does not exist or is not readable.
    """
    if scene.endswith(".xml") or "/" in scene:
        path = Path(scene)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ValueError(f"scene file {scene!r} cannot be read: {exc.strerror}") from None
        # As mi.load_file does: meshes and textures named relative to the file resolve there.
        mi.file_resolver().prepend(str(path.resolve().parent))
        return path.stem, text
    resource = importlib.resources.files("scenes") / f"{scene}.xml"
    if not resource.is_file():
        raise ValueError(f"unknown scene {scene!r}; shipped scenes: {', '.join(available())}")
    return scene, resource.read_text(encoding="utf-8")


def fingerprint(xml: str) -> str:
    """Short content hash of a scene description (keys the reference cache)."""
    return hashlib.sha256(xml.encode()).hexdigest()[:12]


def with_sampler(xml: str, plugin: dict) -> str:
    """The scene XML with every sensor's sampler replaced by ``plugin``.

    ``plugin`` is a flat Mitsuba dict, e.g. ``{"type": "elimination", "ordered": False}``;
    ``sample_count`` defaults to the scene's ``$spp`` parameter.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ValueError(f"invalid scene XML: {exc}") from None
    sensors = root.findall("sensor")
    if not sensors:
        raise ValueError("the scene has no <sensor>")
    if "spp" not in {d.get("name") for d in root.iter("default")}:
        root.insert(0, ET.Element("default", name="spp", value="64"))  # load() then sets it
    for sensor in sensors:
        for old in sensor.findall("sampler"):
            sensor.remove(old)
        element = ET.SubElement(sensor, "sampler", type=plugin["type"])
        props = {"sample_count": "$spp", **{k: v for k, v in plugin.items() if k != "type"}}
        for name, value in props.items():
            tag = "integer" if value == "$spp" else _XML_TYPES[type(value)]
            text = str(value).lower() if isinstance(value, bool) else str(value)
            ET.SubElement(element, tag, name=name, value=text)
    return ET.tostring(root, encoding="unicode")


def with_rfilter(xml: str, rfilter: str) -> str:
    """The scene XML with every film's reconstruction filter replaced by type ``rfilter``.

    For comparisons with :func:`render.adaptive.adaptive`, whose pixel value is the plain
    mean of its samples (a one-pixel box): ``with_rfilter(xml, "box")`` (``cornell-box``
    ships with Mitsuba's Gaussian). The reference is keyed by the XML, so it follows the filter.
    """
    if not isinstance(rfilter, str):
        raise TypeError(f"rfilter must be a filter type name, got {type(rfilter).__name__}")
    if not rfilter:
        raise ValueError("rfilter must be a filter type name, got ''")
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ValueError(f"invalid scene XML: {exc}") from None
    films = [f for sensor in root.findall("sensor") for f in sensor.findall("film")]
    if not films:
        raise ValueError("the scene has no <sensor> with a <film>")
    for film in films:
        for old in film.findall("rfilter"):
            film.remove(old)
        ET.SubElement(film, "rfilter", type=rfilter)
    return ET.tostring(root, encoding="unicode")


def load(xml: str, *, res: int, spp: int) -> mi.Scene:
    """Load scene XML text at ``res`` x ``res`` pixels with ``spp`` samples per pixel.

    Only parameters the scene declares (``<default name="res"/>``, ``"spp"``) are passed,
    so any Mitsuba scene file loads (at its own size where it has no ``res``).
    """
    try:
        declared = {d.get("name") for d in ET.fromstring(xml).iter("default")}
    except ET.ParseError as exc:
        raise ValueError(f"invalid scene XML: {exc}") from None
    params = {k: v for k, v in {"res": res, "spp": spp}.items() if k in declared}
    try:
        return mi.load_string(xml, **params)
    except Exception as exc:  # Mitsuba raises plain RuntimeError/ValueError from C++
        raise ValueError(f"the scene does not load: {exc}") from None
