// Arrays of the page and the pixels made from them: tone-mapped images and false colours.
// Every array is a <script type="application/octet-stream"> element (zlib, base64) with its
// kind ("f16" half floats, "u32") and shape; it is inflated once, when first needed.

const HALF = (() => {
  // Half float bits -> value, for all 65536 patterns.
  const table = new Float32Array(65536);
  for (let h = 0; h < 65536; h++) {
    const sign = h & 0x8000 ? -1 : 1, e = (h >> 10) & 0x1f, f = h & 0x3ff;
    table[h] = e === 0 ? sign * f * 2 ** -24
      : e === 31 ? (f ? NaN : sign * Infinity) : sign * (1 + f / 1024) * 2 ** (e - 15);
  }
  return table;
})();

const arrayCache = new Map();

async function inflate(text) {
  const bytes = Uint8Array.from(atob(text), (c) => c.charCodeAt(0));
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Response(stream).arrayBuffer();
}

// {kind, shape, data}: data a Float32Array (f16) or Uint32Array (u32), row-major.
function getArray(id) {
  if (!arrayCache.has(id)) {
    const el = document.getElementById(id);
    arrayCache.set(id, inflate(el.textContent.trim()).then((buffer) => {
      const kind = el.dataset.kind, shape = el.dataset.shape.split(",").map(Number);
      let data;
      if (kind === "f16") {
        const bits = new Uint16Array(buffer);
        data = new Float32Array(bits.length);
        for (let i = 0; i < bits.length; i++) data[i] = HALF[bits[i]];
      } else {
        data = new Uint32Array(buffer);
      }
      return { kind, shape, data };
    }));
  }
  return arrayCache.get(id);
}

function srgb8(x) {
  const c = x <= 0 ? 0 : x >= 1 ? 1 : x;
  const v = c <= 0.0031308 ? 12.92 * c : 1.055 * c ** (1 / 2.4) - 0.055;
  return Math.round(v * 255);
}

// Linear RGB (H, W, 3) -> RGBA bytes: scaled by 2^ev, clipped, sRGB, rounded (as the
// project's PNG previews at ev 0).
function toneMap(image, ev, out) {
  const k = 2 ** ev, n = out.length / 4;
  for (let i = 0; i < n; i++) {
    out[4 * i] = srgb8(image[3 * i] * k);
    out[4 * i + 1] = srgb8(image[3 * i + 1] * k);
    out[4 * i + 2] = srgb8(image[3 * i + 2] * k);
    out[4 * i + 3] = 255;
  }
}

// Where value v falls on a colour scale, 0..1: linear between lo and hi, or log2.
function scalePosition(v, scale) {
  const t = scale.log ? (Math.log2(Math.max(v, 1e-30)) - Math.log2(scale.lo))
    / (Math.log2(scale.hi) - Math.log2(scale.lo)) : (v - scale.lo) / (scale.hi - scale.lo);
  return t <= 0 ? 0 : t >= 1 ? 1 : t;
}

// Values (one per pixel, or a single constant) -> RGBA bytes through the scale's table,
// indexed as Matplotlib indexes its colour maps (floor(256 t), the top end in the last).
function falseColour(values, count, scale, out) {
  for (let i = 0; i < count; i++) {
    const v = typeof values === "number" ? values : values[i];
    const rgb = scale.table[Math.min(255, Math.floor(scalePosition(v, scale) * 256))];
    out[4 * i] = rgb[0];
    out[4 * i + 1] = rgb[1];
    out[4 * i + 2] = rgb[2];
    out[4 * i + 3] = 255;
  }
}
