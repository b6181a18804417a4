// Image panels: the reference and every method's run side by side, a large panel that flips
// between them, zoom and pan shared by all (in image pixels), and crops of a chosen region.

// The modes of the panels: the name in the menu, and the title of the colour scale.
const MODES = {
  image: ["image", null],
  relerr: ["relative error",
           "relative error of the luminance |Y - Y_ref| / sqrt(Y_ref\u00b2 + \u03b5\u00b2)"],
  flip: ["FLIP", "FLIP error (LDR), 0 to 1"],
  spp: ["samples per pixel", "samples per pixel (log2 scale)"],
};

let paintCounter = 0;

function pending(delta) {
  const body = document.body;
  body.dataset.pending = String(Number(body.dataset.pending || 0) + delta);
}

function element(tag, className, parent) {
  const el = document.createElement(tag);
  if (className) el.className = className;
  if (parent) parent.appendChild(el);
  return el;
}

// One panel: label, viewport, and a stage (transformed) holding the canvas and crop frame.
function makePanel(parent, entry, index) {
  const panel = element("div", "panel", parent);
  panel.dataset.index = String(index);
  panel.dataset.method = entry.name;
  panel.dataset.file = entry.run.file || "";
  panel.title = entry.run.file || entry.run.note || "";
  const label = element("div", "label", panel);
  element("b", null, label).textContent = `${index + 1 <= 9 ? index + 1 + " " : ""}${entry.name}`;
  element("span", "stats", label).textContent = entry.stats;
  const viewport = element("div", "viewport", panel);
  const stage = element("div", "stage", viewport);
  const canvas = element("canvas", null, stage);
  const frame = element("div", "crop-frame", viewport);  // in screen pixels: a thin line
  frame.hidden = true;
  const note = element("div", "note", viewport);
  note.hidden = true;
  return { panel, viewport, stage, canvas, frame, note };
}

// The scale of a false-colour mode: {lo, hi, log, table}.
function colourScale(mode, settings, scene, constants) {
  if (mode === "spp") {
    return { lo: 1, hi: Math.max(2, scene.spp_max), log: true,
             table: constants.colour_maps.spp };
  }
  return { lo: 0, hi: mode === "flip" ? 1 : settings.errMax, log: false,
           table: constants.colour_maps.error };
}

// Values of a false-colour mode for one entry: an array, a constant, or a reason for none.
async function modeValues(mode, entry) {
  const run = entry.run;
  if (run.maps[mode]) return (await getArray(run.maps[mode])).data;
  if (mode in run.constants) return run.constants[mode];
  return mode === "spp" ? "no spp map kept" : "no map: no reference";
}

// Paint one entry into a canvas in the current mode; a newer paint of the canvas wins.
async function paint(view, entry, settings, scene, constants) {
  const token = ++paintCounter;
  view.canvas.token = token;
  pending(+1);
  try {
    const n = scene.res, mode = settings.mode;
    let values = null, note = entry.run.note;
    if (mode === "image") {
      values = entry.run.image ? (await getArray(entry.run.image)).data : null;
    } else if (!note) {
      values = await modeValues(mode, entry);
      if (typeof values === "string") [note, values] = [values, null];
    }
    if (view.canvas.token !== token) return;
    view.canvas.width = n;
    view.canvas.height = n;
    const ctx = view.canvas.getContext("2d", { willReadFrequently: true });
    const pixels = ctx.createImageData(n, n);
    if (values !== null && mode === "image") toneMap(values, settings.ev, pixels.data);
    else if (values !== null) {
      falseColour(values, n * n, colourScale(mode, settings, scene, constants), pixels.data);
    }
    ctx.putImageData(pixels, 0, 0);
    view.note.hidden = !(note && values === null);
    view.note.textContent = note || "";
  } finally {
    pending(-1);
  }
}

// Zoom state {cx, cy, z} (image pixels; z = 1 fits the image) -> CSS transform of a stage.
function placeStage(view, res, zoom, crop) {
  const vw = view.viewport.clientWidth, vh = view.viewport.clientHeight;
  const s = Math.min(vw, vh) / res * zoom.z, tx = vw / 2 - zoom.cx * s, ty = vh / 2 - zoom.cy * s;
  view.scale = s;
  view.stage.style.transform = `translate(${tx}px, ${ty}px) scale(${s})`;
  view.frame.hidden = !crop;
  if (crop) {
    Object.assign(view.frame.style, { left: `${tx + crop.x * s}px`, top: `${ty + crop.y * s}px`,
      width: `${crop.w * s}px`, height: `${crop.h * s}px` });
  }
}

// The image point under a mouse event in a view.
function imagePoint(view, event, zoom) {
  const box = view.viewport.getBoundingClientRect();
  return { x: zoom.cx + (event.clientX - box.left - box.width / 2) / view.scale,
           y: zoom.cy + (event.clientY - box.top - box.height / 2) / view.scale };
}

// Mouse on a view: the wheel zooms about the cursor, a drag pans, a shift-drag chooses the
// crop, a click selects the panel, a double click fits the image again.
function attachMouse(view, app, index) {
  const vp = view.viewport;
  vp.addEventListener("wheel", (e) => {
    e.preventDefault();
    const zoom = app.state.zoom, p = imagePoint(view, e, zoom);
    const z = Math.min(256, Math.max(0.5, zoom.z * Math.exp(-e.deltaY * 0.002)));
    const s = view.scale * z / zoom.z, box = vp.getBoundingClientRect();
    app.setZoom({ z, cx: p.x - (e.clientX - box.left - box.width / 2) / s,
                  cy: p.y - (e.clientY - box.top - box.height / 2) / s });
  }, { passive: false });
  vp.addEventListener("dblclick", () => app.setZoom(null));
  vp.addEventListener("mousedown", (e) => {
    e.preventDefault();
    const start = { x: e.clientX, y: e.clientY, zoom: { ...app.state.zoom },
                    p: imagePoint(view, e, app.state.zoom) };
    const move = (m) => {
      if (e.shiftKey) {
        const q = imagePoint(view, m, app.state.zoom);
        app.setCrop(start.p, q, false);
      } else {
        app.setZoom({ ...start.zoom, cx: start.zoom.cx - (m.clientX - start.x) / view.scale,
                      cy: start.zoom.cy - (m.clientY - start.y) / view.scale });
      }
    };
    const up = (u) => {
      window.removeEventListener("mousemove", move);
      window.removeEventListener("mouseup", up);
      const moved = Math.hypot(u.clientX - start.x, u.clientY - start.y) > 3;
      if (e.shiftKey && moved) app.setCrop(start.p, imagePoint(view, u, app.state.zoom), true);
      else if (!moved && index !== null) app.select(index);
    };
    window.addEventListener("mousemove", move);
    window.addEventListener("mouseup", up);
  });
}

// Crops of the chosen region of every panel, enlarged by a whole factor, no smoothing.
function paintCrops(root, entries, views, crop) {
  root.replaceChildren();
  if (!crop) return;
  const k = Math.max(1, Math.floor(192 / Math.max(crop.w, crop.h)));
  entries.forEach((entry, i) => {
    const box = element("figure", "crop", root);
    box.dataset.method = entry.name;
    const canvas = element("canvas", null, box);
    canvas.width = crop.w * k;
    canvas.height = crop.h * k;
    const ctx = canvas.getContext("2d");
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(views[i].canvas, crop.x, crop.y, crop.w, crop.h, 0, 0, crop.w * k, crop.h * k);
    element("figcaption", null, box).textContent = entry.name;
  });
}

// The colour bar of a false-colour mode, with its ends and middle labelled.
function paintScale(root, mode, settings, scene, constants) {
  root.replaceChildren();
  root.hidden = mode === "image";
  if (mode === "image") return;
  const scale = colourScale(mode, settings, scene, constants);
  element("div", "scale-title", root).textContent = MODES[mode][1];
  const bar = element("canvas", "scale-bar", root);
  bar.width = 256;
  bar.height = 14;
  const ctx = bar.getContext("2d");
  scale.table.forEach((rgb, i) => {
    ctx.fillStyle = `rgb(${rgb[0]},${rgb[1]},${rgb[2]})`;
    ctx.fillRect(i, 0, 1, 14);
  });
  const ticks = element("div", "scale-ticks", root);
  const mid = scale.log ? 2 ** ((Math.log2(scale.lo) + Math.log2(scale.hi)) / 2)
    : (scale.lo + scale.hi) / 2;
  for (const v of [scale.lo, mid, scale.hi]) {
    element("span", null, ticks).textContent = Number(v.toPrecision(3)).toString();
  }
}
