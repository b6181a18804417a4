// The equal-error curves of a scene as an SVG chart: log-log, each method in its look of the
// plots (render/experiments/styles.py), methods toggled in the legend, and the numbers of
// the point nearest the mouse in a tooltip.

const SVG_NS = "http://www.w3.org/2000/svg";
const CHART = { width: 760, height: 430, left: 72, right: 16, top: 14, bottom: 46 };
const POINT_KEYS = ["samples", "seconds", "relmse", "flip", "seeds"];

function svgElement(tag, attrs, parent) {
  const el = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, String(v));
  if (parent) parent.appendChild(el);
  return el;
}

// Numbers as the tables print them: 6 significant digits; samples with thousands commas.
function formatNumber(v, digits = 6) {
  return Number(v.toPrecision(digits)).toString();
}

function formatSamples(v) {
  return v.toLocaleString("en-US", { maximumFractionDigits: 1 });
}

// Tick positions m 10^k in [lo, hi] (decades, else 1-2-5, else denser), as equal_error.py's.
function logTicks(lo, hi) {
  const k0 = Math.floor(Math.log10(lo)), k1 = Math.ceil(Math.log10(hi));
  let ticks = [];
  for (const mantissas of [[1], [1, 2, 5], [1, 1.5, 2, 3, 5, 7]]) {
    ticks = [];
    for (let k = k0; k <= k1; k++) {
      for (const m of mantissas) {
        const t = Number((m * 10 ** k).toPrecision(6));
        if (t >= lo && t <= hi) ticks.push(t);
      }
    }
    if (ticks.length >= 3) break;
  }
  return ticks.length >= 2 ? ticks : [lo, hi];
}

function compact(x) {
  for (const [scale, suffix] of [[1e9, "G"], [1e6, "M"], [1e3, "K"]]) {
    if (x >= scale) return `${formatNumber(x / scale, 3)}${suffix}`;
  }
  return formatNumber(x, 3);
}

// An SVG path of a Matplotlib marker letter centred on (x, y), radius r.
function markerPath(marker, x, y, r) {
  const poly = (pts) => "M" + pts.map(([a, b]) => `${x + a * r},${y + b * r}`).join("L") + "Z";
  switch (marker) {
    case "s": return poly([[-0.8, -0.8], [0.8, -0.8], [0.8, 0.8], [-0.8, 0.8]]);
    case "^": return poly([[0, -1], [0.95, 0.75], [-0.95, 0.75]]);
    case "v": return poly([[0, 1], [0.95, -0.75], [-0.95, -0.75]]);
    case "D": return poly([[0, -1], [0.85, 0], [0, 1], [-0.85, 0]]);
    case "P": return poly([[-0.3, -1], [0.3, -1], [0.3, -0.3], [1, -0.3], [1, 0.3], [0.3, 0.3],
                           [0.3, 1], [-0.3, 1], [-0.3, 0.3], [-1, 0.3], [-1, -0.3], [-0.3, -0.3]]);
    default: return `M${x - r},${y}a${r},${r} 0 1,0 ${2 * r},0a${r},${r} 0 1,0 ${-2 * r},0`;
  }
}

function dashArray(style) {
  return style.dash.length ? style.dash.map((d) => d * style.width).join(",") : "none";
}

// A small sample of a method's look (for the legend).
function swatch(style, parent) {
  const s = svgElement("svg", { width: 34, height: 12, class: "swatch" }, parent);
  svgElement("path", { d: "M1,6L33,6", stroke: style.colour, "stroke-width": style.width,
                       "stroke-dasharray": dashArray(style), fill: "none" }, s);
  svgElement("path", { d: markerPath(style.marker, 17, 6, 3.5), fill: style.colour }, s);
}

function tooltipText(method, point, constants) {
  const lines = [method];
  const params = Object.entries(point).filter(([k, v]) => !POINT_KEYS.includes(k) && v !== null);
  if (params.length) lines.push(params.map(([k, v]) => `${k} ${v}`).join(", "));
  lines.push(`samples ${formatSamples(point.samples)}`, `seconds ${formatNumber(point.seconds)}`);
  for (const [key, name] of Object.entries(constants.metrics)) {
    lines.push(`${name} ${formatNumber(point[key])}`);
  }
  lines.push(`seeds ${point.seeds}`);
  return lines;
}

function axes(svg, x, y, settings, constants, frame) {
  const { left, top, width, height } = frame;
  svgElement("rect", { x: left, y: top, width, height, class: "frame" }, svg);
  for (const t of logTicks(x.lo, x.hi)) {
    const px = x.map(t);
    svgElement("line", { x1: px, x2: px, y1: top, y2: top + height, class: "grid" }, svg);
    svgElement("text", { x: px, y: top + height + 16, class: "tick", "text-anchor": "middle" },
               svg).textContent = compact(t);
  }
  for (const t of logTicks(y.lo, y.hi)) {
    const py = y.map(t);
    svgElement("line", { x1: left, x2: left + width, y1: py, y2: py, class: "grid" }, svg);
    svgElement("text", { x: left - 6, y: py + 4, class: "tick", "text-anchor": "end" },
               svg).textContent = compact(t);
  }
  svgElement("text", { x: left + width / 2, y: top + height + 38, class: "axis-label",
                       "text-anchor": "middle" }, svg)
    .textContent = constants.axes[settings.chartX];
  svgElement("text", { x: 16, y: top + height / 2, class: "axis-label", "text-anchor": "middle",
                       transform: `rotate(-90 16 ${top + height / 2})` },
             svg).textContent = constants.metrics[settings.chartY];
}

function logScale(values, from, to) {
  const lo = Math.min(...values), hi = Math.max(...values);
  const pad = (Math.log(hi) - Math.log(lo) || 1) * 0.04;
  const a = Math.log(lo) - pad, b = Math.log(hi) + pad;
  return { lo, hi, map: (v) => from + (Math.log(v) - a) / (b - a) * (to - from) };
}

// Draw the chart of `scene` into `root` and its legend into `legend`; `hidden` holds the
// methods toggled off (changed by clicks on the legend, which redraw through `redraw`).
function drawChart(root, legend, tooltip, scene, settings, constants, hidden, redraw) {
  const frame = { left: CHART.left, top: CHART.top, width: CHART.width - CHART.left - CHART.right,
                  height: CHART.height - CHART.top - CHART.bottom };
  const svg = svgElement("svg", { width: CHART.width, height: CHART.height, class: "chart" });
  root.replaceChildren(svg);
  const all = Object.values(scene.curves).flat();
  const x = logScale(all.map((p) => p[settings.chartX]), frame.left, frame.left + frame.width);
  const y = logScale(all.map((p) => p[settings.chartY]), frame.top + frame.height, frame.top);
  axes(svg, x, y, settings, constants, frame);
  for (const entry of scene.speedups[settings.chartY] || []) {
    const py = y.map(entry.target);
    svgElement("line", { x1: frame.left, x2: frame.left + frame.width, y1: py, y2: py,
                         class: "target" }, svg);
    svgElement("text", { x: frame.left + 4, y: py - 3, class: "target-label" },
               svg).textContent = `${entry.spp} spp target`;
  }
  const points = [];
  for (const method of scene.methods) {
    const g = svgElement("g", { class: "curve", "data-method": method.name }, svg);
    g.style.display = hidden.has(method.name) ? "none" : "";
    const pts = [...scene.curves[method.name]]
      .sort((a, b) => a[settings.chartX] - b[settings.chartX]);
    const xy = pts.map((p) => [x.map(p[settings.chartX]), y.map(p[settings.chartY])]);
    svgElement("path", { d: "M" + xy.map(([a, b]) => `${a},${b}`).join("L"), fill: "none",
                         stroke: method.style.colour, "stroke-width": method.style.width,
                         "stroke-dasharray": dashArray(method.style) }, g);
    pts.forEach((p, i) => {
      svgElement("path", { d: markerPath(method.style.marker, xy[i][0], xy[i][1], 3.5),
                           fill: method.style.colour, class: "point", "data-index": i }, g);
      if (!hidden.has(method.name)) points.push({ method: method.name, point: p, xy: xy[i] });
    });
  }
  const ring = svgElement("circle", { r: 7, class: "hover-ring", visibility: "hidden" }, svg);
  svg.addEventListener("mousemove", (e) => {
    const box = svg.getBoundingClientRect(), mx = e.clientX - box.left, my = e.clientY - box.top;
    let best = null, bestD = 14;
    for (const p of points) {
      const d = Math.hypot(p.xy[0] - mx, p.xy[1] - my);
      if (d < bestD) [best, bestD] = [p, d];
    }
    ring.setAttribute("visibility", best ? "visible" : "hidden");
    tooltip.hidden = !best;
    if (!best) return;
    ring.setAttribute("cx", best.xy[0]);
    ring.setAttribute("cy", best.xy[1]);
    tooltip.replaceChildren(...tooltipText(best.method, best.point, constants).map((line) => {
      const div = document.createElement("div");
      div.textContent = line;
      return div;
    }));
    tooltip.style.left = `${e.pageX + 14}px`;
    tooltip.style.top = `${e.pageY + 10}px`;
  });
  svg.addEventListener("mouseleave", () => {
    tooltip.hidden = true;
    ring.setAttribute("visibility", "hidden");
  });
  drawLegend(legend, scene, hidden, redraw);
}

function drawLegend(legend, scene, hidden, redraw) {
  legend.replaceChildren();
  for (const [action, text] of [["all", "show all"], ["none", "hide all"]]) {
    const button = element("button", "legend-all", legend);
    button.dataset.action = action;
    button.textContent = text;
    button.addEventListener("click", () => {
      hidden.clear();
      if (action === "none") scene.methods.forEach((m) => hidden.add(m.name));
      redraw();
    });
  }
  for (const method of scene.methods) {
    const item = document.createElement("button");
    item.className = "legend-item" + (hidden.has(method.name) ? " off" : "");
    item.dataset.method = method.name;
    item.title = "show or hide this method";
    swatch(method.style, item);
    item.append(method.name);
    item.addEventListener("click", () => {
      if (hidden.has(method.name)) hidden.delete(method.name);
      else hidden.add(method.name);
      redraw();
    });
    legend.appendChild(item);
  }
}
