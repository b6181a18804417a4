"""The result viewer in a real browser: headless Chromium (Debian's ``chromium`` package)
driven by Playwright, on the page that ``compare --quick`` writes.

Each test reads back what the page shows (canvas pixels, element geometry, tooltip text) and
compares it with what Python computes from the result folder's own files (EXRs, rows.json,
compare.json). Skipped, with the reason, where Playwright or Chromium is not installed
(``.ci/run`` installs Chromium; Playwright is in the ``test`` extra).
"""

import render  # noqa: F401, I001  first: it points Dr.Jit at a working libLLVM
import io
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from matplotlib import colormaps
from matplotlib import image as mpl_image

from render import images
from render.experiments import equal_error, metrics

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-quic"]
#: Every viewport's geometry: the image point at its centre, the image pixels it spans, its
#: scale (screen px per image px) and the canvas's screen position.
GEOMETRY = """() => [...document.querySelectorAll('.viewport')].map((vp) => {
  const v = vp.getBoundingClientRect(), canvas = vp.querySelector('canvas');
  const c = canvas.getBoundingClientRect(), s = c.width / canvas.width;
  return {cx: (v.left + v.width / 2 - c.left) / s, cy: (v.top + v.height / 2 - c.top) / s,
          span: v.width / s, scale: s, left: c.left, top: c.top};
})"""
PIXELS = """(selector) => {
  const c = document.querySelector(selector);
  return [c.width, c.height,
          Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data)];
}"""


@dataclass
class Viewer:
    page: object
    errors: list
    out: Path
    rows: list


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """A headless Chromium with a fresh profile, for this module."""
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="the browser tests need Playwright (pip install -e "
                                      "'.[test]')")
    if not CHROMIUM.is_file():
        pytest.skip(f"the browser tests need Chromium at {CHROMIUM} (Debian: apt-get install "
                    "chromium; .ci/run installs it)")
    with sync_api.sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=str(CHROMIUM),
            headless=True, args=CHROMIUM_ARGS, viewport={"width": 1400, "height": 1000})
        yield context
        context.close()


def settle(page):
    """Wait until every panel has painted (the page counts its pending paints)."""
    page.wait_for_function("document.body.dataset.pending === '0'", timeout=20000)


@pytest.fixture
def viewer(browser, quick_compare):
    out, rows = quick_compare
    page = browser.new_page()
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type in ("error", "warning")
            else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto((out / "report.html").as_uri())
    settle(page)
    yield Viewer(page, errors, out, rows)
    page.close()


def canvas_rgb(page, selector):
    width, height, data = page.evaluate(PIXELS, selector)
    return np.array(data, dtype=np.uint8).reshape(height, width, 4)[..., :3]


def panels(page, key):
    return page.eval_on_selector_all("#grid .panel", f"els => els.map(e => e.dataset.{key})")


def methods_of(rows):
    return list(dict.fromkeys(r["method"] for r in rows))


def test_page_loads_without_console_errors_and_shows_every_method(viewer):
    page, rows = viewer.page, viewer.rows
    names = panels(page, "method")
    assert names == ["reference", *methods_of(rows)]
    for i in range(len(names)):
        assert canvas_rgb(page, f'#grid .panel[data-index="{i}"] canvas').mean() > 20, i
    legend = page.eval_on_selector_all("#legend .legend-item",
                                       "els => els.map(e => e.dataset.method)")
    assert legend == methods_of(rows)
    per_method = equal_error.curves(rows)["dof"]
    targets = sum(len(equal_error.speedups(per_method, m)) for m in equal_error.METRICS)
    views = page.eval_on_selector_all("#view option", "els => els.map(e => e.value)")
    assert len(views) == len({r["spp"] for r in rows}) + targets >= 5
    for view in views:  # every view in every mode paints without an error
        page.select_option("#view", view)
        for mode in ("image", "relerr", "flip", "spp"):
            page.select_option("#mode", mode)
            settle(page)
        assert panels(page, "method") == ["reference", *methods_of(rows)]
    assert viewer.errors == []


def test_keys_flip_the_large_panel_to_each_methods_pixels(viewer):
    page, out = viewer.page, viewer.out
    names, files = panels(page, "method"), panels(page, "file")
    previous = None

    def check(index, ev=0.0):
        settle(page)
        assert page.get_attribute("#flip .panel", "data-method") == names[index]
        assert page.get_attribute(f'#grid .panel[data-index="{index}"]', "class").endswith(
            "current")
        shown = canvas_rgb(page, "#flip canvas")
        expected = images.to_srgb8(images.read_exr(out / files[index]) * 2.0**ev)
        assert np.abs(shown.astype(int) - expected).max() <= 1, names[index]
        return shown

    for key in range(1, 10):
        page.keyboard.press(str(key))
        shown = check(key - 1)
        assert previous is None or not np.array_equal(shown, previous)  # the image changed
        previous = shown
    for index in [*range(9, len(names)), 0]:  # the arrows step on, and round to the start
        page.keyboard.press("ArrowRight")
        check(index)
    page.keyboard.press("ArrowLeft")
    check(len(names) - 1)
    page.fill("#exposure", "1.5")  # the exposure control scales the linear image
    page.dispatch_event("#exposure", "input")
    check(len(names) - 1, ev=1.5)
    assert viewer.errors == []


def test_zoom_and_pan_keep_every_panel_aligned_and_pixels_sharp(viewer):
    page = viewer.page
    res = viewer.rows[0]["res"]
    big = page.locator("#flip .viewport").bounding_box()
    mx, my = round(big["x"] + 0.3 * big["width"]), round(big["y"] + 0.6 * big["height"])
    flip = page.evaluate(GEOMETRY)[0]  # the large panel comes first
    under = ((mx - flip["left"]) / flip["scale"], (my - flip["top"]) / flip["scale"])
    page.mouse.move(mx, my)
    page.mouse.wheel(0, -500)
    page.wait_for_timeout(200)
    zoomed = page.evaluate(GEOMETRY)
    assert zoomed[0]["span"] < res / 2  # zoomed in
    assert ((mx - zoomed[0]["left"]) / zoomed[0]["scale"],
            (my - zoomed[0]["top"]) / zoomed[0]["scale"]) == pytest.approx(under, abs=0.01)
    for key in ("cx", "cy", "span"):  # every panel shows the same image region
        assert [g[key] for g in zoomed] == pytest.approx([zoomed[0][key]] * len(zoomed),
                                                         abs=1e-3), key
    third = page.locator('#grid .panel[data-index="3"] .viewport').bounding_box()
    page.mouse.move(third["x"] + 90, third["y"] + 90)
    page.mouse.down()
    page.mouse.move(third["x"] + 130, third["y"] + 115, steps=5)
    page.mouse.up()
    panned = page.evaluate(GEOMETRY)
    assert panned[0]["cx"] == pytest.approx(zoomed[0]["cx"] - 40 / zoomed[4]["scale"], abs=1e-3)
    for key in ("cx", "cy", "span"):
        assert [g[key] for g in panned] == pytest.approx([panned[0][key]] * len(panned),
                                                         abs=1e-3), key
    # Pixel-exact at high zoom: each image pixel a uniform block, edges between neighbours
    # sharp (smoothing would blend them). The pixel with the strongest edge to its right.
    page.dblclick("#flip .viewport")
    rgb = canvas_rgb(page, "#flip canvas").astype(int)
    edge = np.abs(rgb[:, 1:] - rgb[:, :-1]).sum(axis=2)[1:-1, 1:-2]
    y, x = np.unravel_index(np.argmax(edge), edge.shape)
    y, x = y + 1, x + 1
    g = page.evaluate(GEOMETRY)[0]
    page.mouse.move(g["left"] + (x + 1) * g["scale"], g["top"] + (y + 0.5) * g["scale"])
    page.mouse.wheel(0, -600)
    page.wait_for_timeout(200)
    g = page.evaluate(GEOMETRY)[0]
    assert 40 < g["scale"] < 200
    shot = mpl_image.imread(io.BytesIO(page.screenshot()), format="png")[..., :3]
    shot = np.round(shot * 255).astype(int)
    for dx in (0, 1):  # the pixel and its right neighbour
        x0 = g["left"] + (x + dx) * g["scale"]
        y0 = g["top"] + y * g["scale"]
        block = shot[math.ceil(y0) + 2:math.floor(y0 + g["scale"]) - 2,
                     math.ceil(x0) + 2:math.floor(x0 + g["scale"]) - 2]
        assert np.abs(block - rgb[y, x + dx]).max() <= 2, dx
    assert viewer.errors == []


def test_shift_drag_crops_the_region_in_every_panel(viewer):
    page, res = viewer.page, viewer.rows[0]["res"]
    box = page.locator('#grid .panel[data-index="2"] .viewport').bounding_box()
    at = lambda fx, fy: (box["x"] + fx * box["width"], box["y"] + fy * box["height"])  # noqa: E731
    page.keyboard.down("Shift")
    page.mouse.move(*at(0.2, 0.45))  # not on the diagonal: x and y must not be swapped
    page.mouse.down()
    page.mouse.move(*at(0.6, 0.7), steps=4)
    page.mouse.up()
    page.keyboard.up("Shift")
    x0, y0 = math.floor(0.2 * res), math.floor(0.45 * res)
    x1, y1 = math.ceil(0.6 * res), math.ceil(0.7 * res)
    crops = page.eval_on_selector_all("#crops figure", "els => els.map(e => e.dataset.method)")
    assert crops == panels(page, "method")
    for i in range(len(crops)):
        crop = canvas_rgb(page, f"#crops figure:nth-child({i + 1}) canvas")
        k = crop.shape[1] // (x1 - x0)
        source = canvas_rgb(page, f'#grid .panel[data-index="{i}"] canvas')[y0:y1, x0:x1]
        assert k >= 2 and np.array_equal(crop, source.repeat(k, 0).repeat(k, 1)), crops[i]
    assert viewer.errors == []


def _compact(text):
    """A tick label (500, 2K, 1.5M, 0.002) as its number."""
    scale = {"K": 1e3, "M": 1e6, "G": 1e9}.get(text[-1], 1.0)
    return float(text[:-1] if scale != 1.0 else text) * scale


def test_chart_shows_every_methods_curve_and_hover_values_equal_the_json(viewer):
    page, out = viewer.page, viewer.out
    means = json.loads((out / "compare.json").read_text())["means"]["dof"]
    curves = page.eval_on_selector_all(
        "#chart g.curve",
        "gs => gs.map(g => [g.dataset.method, g.querySelectorAll('.point').length])")
    assert dict(curves) == {m: len(p["samples"]) for m, p in means.items()}
    # log axes: tick positions are linear in the logarithm of their labels
    ticks = page.eval_on_selector_all(
        "#chart text.tick", "ts => ts.map(t => [t.textContent, +t.getAttribute('x'), "
                            "+t.getAttribute('y'), t.getAttribute('text-anchor')])")
    for anchor, coord in (("middle", 1), ("end", 2)):
        pos = np.array([t[coord] for t in ticks if t[3] == anchor])
        logs = np.log10([_compact(t[0]) for t in ticks if t[3] == anchor])
        fit = np.polyval(np.polyfit(logs, pos, 1), logs)
        assert len(pos) >= 3 and np.abs(fit - pos).max() < 0.5
    for method, p in means.items():
        page.click('#legend [data-action="none"]')
        page.click(f'#legend .legend-item[data-method="{method}"]')
        shown = page.eval_on_selector_all("#chart g.curve", "gs => gs.filter(g => "
                                          "g.style.display !== 'none').map(g => g.dataset.method)")
        assert shown == [method]
        page.locator("#chart svg").scroll_into_view_if_needed()
        points = sorted(zip(p["samples"], p["seconds"], p["relmse"], p["flip"]))
        for i, (samples, seconds, relmse, flip) in enumerate(points):
            box = page.locator(f'#chart g.curve[data-method="{method}"] .point'
                               f'[data-index="{i}"]').bounding_box()
            page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
            lines = page.eval_on_selector_all("#tooltip div", "ds => ds.map(d => d.textContent)")
            assert page.is_visible("#tooltip") and lines[0] == method
            values = dict(re.fullmatch(r"(\S+) ([-+0-9.,e]+)", line).groups() for line in lines
                          if re.fullmatch(r"(samples|seconds|relMSE|FLIP) \S+", line))
            assert float(values["samples"].replace(",", "")) == pytest.approx(samples, abs=0.05)
            for name, value in (("seconds", seconds), ("relMSE", relmse), ("FLIP", flip)):
                assert float(values[name]) == pytest.approx(value, rel=1e-5), (method, i, name)
    page.click('#legend [data-action="all"]')
    assert len(page.eval_on_selector_all("#chart g.curve", "gs => gs.filter(g => "
                                         "g.style.display !== 'none')")) == len(means)
    assert viewer.errors == []


def _indices(rgb, table):
    """Each pixel's nearest entry of a colour table (256 x 3 bytes)."""
    d = ((rgb[..., None, :].astype(int) - table[None, None].astype(int)) ** 2).sum(axis=-1)
    return d.argmin(axis=-1)


def _table(name):
    return np.round(colormaps[name].resampled(256)(np.arange(256))[:, :3] * 255).astype(int)


def _scale_index(values, lo, hi, log=False):
    if log:
        values, lo, hi = np.log2(np.maximum(values, 1e-30)), math.log2(lo), math.log2(hi)
    return np.minimum(255, np.floor(np.clip((values - lo) / (hi - lo), 0, 1) * 256))


def _follows(page, index, expected, table, *, spread=12):
    """At least 99% of the panel's pixels within one colour-table step of ``expected``, and
    the expected values spread over ``spread`` steps at least (else the test could hardly
    fail)."""
    observed = _indices(canvas_rgb(page, f'#grid .panel[data-index="{index}"] canvas'), table)
    assert np.mean(np.abs(observed - expected) <= 1) >= 0.99
    assert len(np.unique(expected)) >= spread


def test_error_views_colours_follow_the_values(viewer):
    page, out, rows = viewer.page, viewer.out, viewer.rows
    names, files = panels(page, "method"), panels(page, "file")
    ref = images.read_exr(out / files[0])
    i = next(k for k, n in enumerate(names) if n == "adaptive-elimination")
    image = images.read_exr(out / files[i])
    page.select_option("#mode", "relerr")
    relerr = metrics.relative_error(image, ref)
    for top in ("0.1", "0.5"):
        page.select_option("#error-max", top)
        settle(page)
        _follows(page, i, _scale_index(relerr, 0.0, float(top)), _table("magma"))
        ticks = page.eval_on_selector_all("#scale .scale-ticks span",
                                          "s => s.map(e => e.textContent)")
        assert [float(t) for t in ticks] == [0.0, float(top) / 2, float(top)]
    page.select_option("#mode", "flip")
    settle(page)
    _follows(page, i, _scale_index(metrics.flip_map(image, ref), 0.0, 1.0), _table("magma"))
    page.select_option("#mode", "spp")
    settle(page)
    spp = images.read_exr_channel(out / files[i], "spp")
    top = max(r["spp"] for r in rows)
    _follows(page, i, _scale_index(spp, 1, top, log=True), _table("viridis"), spread=3)
    u = names.index("uniform-elimination")  # a uniform render: one colour, its spp
    observed = _indices(canvas_rgb(page, f'#grid .panel[data-index="{u}"] canvas'),
                        _table("viridis"))
    spp_u = next(r["spp"] for r in rows if r["image"] == files[u])
    assert set(observed.ravel()) == {int(_scale_index(np.array(spp_u), 1, top, log=True))}
    assert viewer.errors == []
