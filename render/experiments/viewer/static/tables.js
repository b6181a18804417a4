// The speedup tables of a scene (equal_error.speedups: the cost each method needs to reach
// each target, and the cost ratios) and what the page was made from (parameters, code,
// machine).

function table(parent, header, rows, className) {
  const t = element("table", className, parent);
  const head = element("tr", null, element("thead", null, t));
  for (const h of header) element("th", null, head).textContent = h;
  const body = element("tbody", null, t);
  for (const row of rows) {
    const tr = element("tr", null, body);
    for (const cell of row) element("td", null, tr).textContent = cell;
  }
  return t;
}

// A cost as the README's tables write it: 12.3K / 1.20M samples, 0.5 s; "<= " an upper
// bound; "not reached (best 1.05x)".
function formatCost(reach, axis) {
  if (reach.cost === null) {
    return "not reached" + (reach.closest === null ? "" : ` (best ${reach.closest.toFixed(3)}x)`);
  }
  const c = reach.cost;
  const samples = c >= 1e6 ? `${(c / 1e6).toFixed(2)}M` : `${(c / 1e3).toFixed(1)}K`;
  const text = axis === "samples" ? samples : `${formatNumber(c, 3)} s`;
  return reach.status === "at most" ? `<= ${text}` : text;
}

function formatRatio(verdict) {
  return verdict.ratio === null ? verdict.word : `${verdict.ratio.toFixed(2)} (${verdict.word})`;
}

function speedupTables(root, scene, constants) {
  root.replaceChildren();
  element("h2", null, root).textContent = "Speedup tables";
  for (const [metric, name] of Object.entries(constants.metrics)) {
    const entries = scene.speedups[metric] || [];
    element("h3", null, root).textContent = name;
    if (!entries.length) {
      element("p", null, root).textContent =
        `No uniform method at the target spp: no ${name} target.`;
      continue;
    }
    element("p", null, root).textContent = `Targets (the best uniform sampler's ${name}): `
      + entries.map((e) => `${e.spp} spp: ${formatNumber(e.target, 4)} (${e.best_uniform})`)
        .join("; ") + ". Cost each method needs to reach it, interpolated log-log:";
    const axes = Object.keys(constants.axes);
    const heads = entries.flatMap((e) => axes.map((a) => `${a} @ ${e.spp} spp`));
    const methods = scene.methods.map((m) => m.name).filter((m) => m in entries[0].costs);
    table(root, ["method", ...heads], methods.map((m) => [m, ...entries.flatMap(
      (e) => axes.map((a) => formatCost(e.costs[m][a], a)))]), "costs");
    // ratios[subject][against][axis]: one table per subject compared.
    const subjects = [...new Set(entries.flatMap((e) => Object.keys(e.ratios)))];
    for (const subject of subjects) {
      const against = [...new Set(entries.flatMap((e) => Object.keys(e.ratios[subject] || {})))];
      element("p", null, root).textContent = `Cost ratio ${subject} / method (below 1: `
        + `${subject} needs less; - where not compared at that target):`;
      table(root, ["against", ...heads], against.map((m) => [m, ...entries.flatMap(
        (e) => axes.map((a) => {
          const row = (e.ratios[subject] || {})[m];
          return row ? formatRatio(row[a]) : "-";
        }))]), "ratios");
    }
  }
}

function recorded(values) {
  const known = values.filter((v) => v !== null);
  return known.length ? known.join("; ") : "not recorded in the rows";
}

function runInfo(root, data, scene) {
  root.replaceChildren();
  element("h2", null, root).textContent = "What made this page";
  const facts = [
    ["folder", `${data.folder}: ${data.source}, ${data.rows} rows`],
    ["scene", `${scene.name}, ${scene.res}x${scene.res} pixels, `
      + `reference ${scene.reference.spp} spp`],
    ["images", `seed ${scene.seed} (seeds measured: ${scene.seeds.join(", ")}); the curves and `
      + "tables average all seeds"],
    ["code", recorded(scene.code)],
    ["machine", recorded(scene.machine)],
    ["page built with", data.built_with],
  ];
  table(root, ["", ""], facts, "facts");
  element("h3", null, root).textContent = "Parameters per method";
  table(root, ["method", "parameters"], Object.entries(scene.parameters).map(([m, params]) => [
    m, Object.entries(params).map(([k, vs]) => `${k}: ${vs.map(String).join(", ")}`).join("; ")]),
  "parameters");
}
