// The page: its state, controls and keys; scenes, views and panels come from the data
// element written by render/experiments/viewer.

const data = JSON.parse(document.getElementById("viewer-data").textContent);
const $ = (id) => document.getElementById(id);

const app = {
  state: { scene: 0, view: 0, mode: "image", ev: 0, errMax: 0.1, current: 0, zoom: null,
           crop: null, chartX: "samples", chartY: "relmse", hidden: new Set() },
  entries: [],
  views: [],
  flipView: null,

  scene() { return data.scenes[this.state.scene]; },

  settings() { return { mode: this.state.mode, ev: this.state.ev, errMax: this.state.errMax }; },

  setScene(index) {
    Object.assign(this.state, { scene: index, current: 0, zoom: null, crop: null });
    const scene = this.scene();
    document.querySelectorAll("#scenes button")
      .forEach((b, i) => b.classList.toggle("on", i === index));
    const select = $("view");
    select.replaceChildren();
    const groups = {};
    scene.views.forEach((view, i) => {
      if (!groups[view.group]) groups[view.group] = element("optgroup", null, select);
      groups[view.group].label = view.group;
      const option = element("option", null, groups[view.group]);
      option.value = String(i);
      option.textContent = view.label;
    });
    this.state.view = scene.default_view;
    select.value = String(scene.default_view);
    this.drawChart();
    speedupTables($("tables"), scene, data.constants);
    runInfo($("info"), data, scene);
    this.showView();
  },

  // Rebuild the panels for the current view: the reference first, then each method's pick.
  showView() {
    const scene = this.scene(), view = scene.views[this.state.view];
    const ref = { method: "reference", image: scene.reference.image, file: scene.reference.file,
                  maps: {}, constants: { relerr: 0, flip: 0, spp: scene.reference.spp },
                  note: scene.reference.note };
    this.entries = [{ name: "reference", run: ref, stats: `${scene.reference.spp} spp` }];
    for (const method of scene.methods) {
      if (!(method.name in view.picks)) continue;
      const run = scene.runs[view.picks[method.name]];
      const stats = runStats(run, scene.parameters[method.name]);
      this.entries.push({ name: method.name, run, stats });
    }
    const grid = $("grid");
    grid.replaceChildren();
    this.views = this.entries.map((entry, i) => {
      const v = makePanel(grid, entry, i);
      attachMouse(v, this, i);
      return v;
    });
    this.state.current = Math.min(this.state.current, this.entries.length - 1);
    this.paintAll();
  },

  paintAll() {
    const scene = this.scene(), settings = this.settings();
    const jobs = this.entries.map(
      (entry, i) => paint(this.views[i], entry, settings, scene, data.constants));
    this.select(this.state.current);
    paintScale($("scale"), settings.mode, settings, scene, data.constants);
    this.placeAll();
    Promise.all(jobs).then(() => paintCrops($("crops"), this.entries, this.views, this.state.crop));
  },

  // Show entry `index` in the large panel (keys 1-9, arrows, a click on a panel).
  select(index) {
    const scene = this.scene();
    this.state.current = index;
    this.views.forEach((v, i) => v.panel.classList.toggle("current", i === index));
    const root = $("flip");
    root.replaceChildren();
    this.flipView = makePanel(root, this.entries[index], index);
    this.flipView.panel.classList.add("big");
    attachMouse(this.flipView, this, null);
    paint(this.flipView, this.entries[index], this.settings(), scene, data.constants);
    this.placeAll();
  },

  setZoom(zoom) {
    const res = this.scene().res;
    this.state.zoom = zoom || { cx: res / 2, cy: res / 2, z: 1 };
    this.placeAll();
  },

  placeAll() {
    if (!this.state.zoom) this.setZoom(null);
    for (const v of [...this.views, this.flipView]) {
      if (v) placeStage(v, this.scene().res, this.state.zoom, this.state.crop);
    }
  },

  // The crop region between image points p and q (whole pixels inside the image).
  setCrop(p, q, final) {
    const res = this.scene().res, clamp = (v) => Math.max(0, Math.min(res, v));
    const x0 = Math.floor(clamp(Math.min(p.x, q.x))), x1 = Math.ceil(clamp(Math.max(p.x, q.x)));
    const y0 = Math.floor(clamp(Math.min(p.y, q.y))), y1 = Math.ceil(clamp(Math.max(p.y, q.y)));
    this.state.crop = { x: x0, y: y0, w: Math.max(1, x1 - x0), h: Math.max(1, y1 - y0) };
    this.placeAll();
    if (final) paintCrops($("crops"), this.entries, this.views, this.state.crop);
  },

  drawChart() {
    drawChart($("chart"), $("legend"), $("tooltip"), this.scene(),
              { chartX: this.state.chartX, chartY: this.state.chartY }, data.constants,
              this.state.hidden, () => this.drawChart());
  },
};

// A panel's second line: mean spp, the parameters that vary within the method (its spp
// only where the render took another count), errors.
function runStats(run, parameters) {
  const varying = Object.entries(parameters || {})
    .filter(([k, vs]) => vs.length > 1 && !(k === "spp" && run.parameters.spp === run.mean_spp))
    .map(([k]) => `${k} ${run.parameters[k]}`);
  return [`${formatNumber(run.mean_spp, 3)} spp`, ...varying,
          `relMSE ${formatNumber(run.relmse, 3)}`, `FLIP ${formatNumber(run.flip, 3)}`]
    .join(" · ");
}

function onKey(e) {
  if (["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName)) return;
  const n = app.entries.length;
  if (/^[1-9]$/.test(e.key) && Number(e.key) <= n) app.select(Number(e.key) - 1);
  else if (e.key === "ArrowRight" || e.key === "ArrowDown") app.select((app.state.current + 1) % n);
  else if (e.key === "ArrowLeft" || e.key === "ArrowUp") {
    app.select((app.state.current + n - 1) % n);
  }
  else return;
  e.preventDefault();
}

// Upper ends offered for the relative-error colour scale.
const ERROR_SCALES = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2];

function options(select, entries) {
  for (const [value, text] of entries) {
    const option = element("option", null, select);
    option.value = String(value);
    option.textContent = text;
  }
}

function init() {
  options($("mode"), Object.entries(MODES).map(([k, [name]]) => [k, name]));
  options($("chart-y"), Object.entries(data.constants.metrics));
  options($("chart-x"), Object.entries(data.constants.axes));
  options($("error-max"), ERROR_SCALES.map((v) => [v, String(v)]));
  $("error-max").value = String(app.state.errMax);
  document.title = $("title").textContent = `Result viewer: ${data.title}`;
  data.scenes.forEach((scene, i) => {
    const b = element("button", null, $("scenes"));
    b.textContent = scene.name;
    b.addEventListener("click", () => app.setScene(i));
  });
  const on = (id, change) => $(id).addEventListener("change", (e) => change(e.target.value));
  on("view", (v) => { app.state.view = Number(v); app.showView(); });
  on("mode", (v) => { app.state.mode = v; app.paintAll(); });
  on("error-max", (v) => { app.state.errMax = Number(v); app.paintAll(); });
  on("chart-x", (v) => { app.state.chartX = v; app.drawChart(); });
  on("chart-y", (v) => { app.state.chartY = v; app.drawChart(); });
  $("exposure").addEventListener("input", (e) => {
    app.state.ev = Number(e.target.value);
    $("exposure-value").textContent = `${app.state.ev > 0 ? "+" : ""}${app.state.ev} EV`;
    if (app.state.mode === "image") app.paintAll();
  });
  $("reset").addEventListener("click", () => app.setZoom(null));
  document.addEventListener("keydown", onKey);
  window.addEventListener("resize", () => app.placeAll());
  app.setScene(0);
}

init();
