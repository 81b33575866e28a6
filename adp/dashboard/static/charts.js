// The dashboard's own small SVG charts (no chart library, no CDN: the page must work offline).
// lineChart(el, spec) draws series of (x, y) points with axes, ticks, a legend and a hover
// read-out; heatmap(el, spec) draws a matrix of coloured cells.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const PALETTE = ["#1565c0", "#0b9b0d", "#c62828", "#8e24aa", "#ef6c00", "#00838f", "#6d4c41", "#546e7a"];

function svgEl(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
}

function niceTicks(lo, hi, count) {
  if (!isFinite(lo) || !isFinite(hi)) return [];
  if (hi === lo) { hi = lo + 1; lo = lo - 1; }
  const raw = (hi - lo) / Math.max(1, count);
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 2.5, 5, 10].map(m => m * mag).find(s => s >= raw) || raw;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(+v.toPrecision(12));
  return out;
}

function fmtNum(v, digits) {
  if (v === null || v === undefined || !isFinite(v)) return "–";
  const a = Math.abs(v);
  if (digits !== undefined) return v.toFixed(digits);
  if (a >= 1e6) return (v / 1e6).toFixed(a >= 1e7 ? 0 : 1) + "M";
  if (a >= 1e4) return (v / 1e3).toFixed(a >= 1e5 ? 0 : 1) + "k";
  if (a >= 100) return v.toFixed(0);
  if (a >= 1) return v.toFixed(2);
  if (a === 0) return "0";
  return v.toPrecision(2);
}

// spec: {title, xLabel, yLabel, series: [{name, x: [], y: [], color?, dash?}], yMin?, yMax?,
//        yFormat?: v => string, width?, height?, gaps?: break lines at missing values}
function lineChart(el, spec) {
  el.innerHTML = "";
  const W = spec.width || 460, H = spec.height || 220;
  const m = {l: 52, r: 12, t: 22, b: 34};
  const svg = svgEl("svg", {viewBox: `0 0 ${W} ${H}`, role: "img"}, el);
  svg.dataset.series = String(spec.series.length);
  svgEl("text", {x: 4, y: 14, class: "title"}, svg).textContent = spec.title || "";
  let xs = [], ys = [];
  for (const s of spec.series) {
    for (let i = 0; i < s.x.length; i++) {
      if (s.y[i] === null || s.y[i] === undefined || !isFinite(s.y[i])) continue;
      xs.push(s.x[i]); ys.push(s.y[i]);
    }
  }
  if (!xs.length) {
    svgEl("text", {x: W / 2, y: H / 2, "text-anchor": "middle"}, svg).textContent = "no data yet";
    return svg;
  }
  let x0 = Math.min(...xs), x1 = Math.max(...xs);
  let y0 = spec.yMin !== undefined ? spec.yMin : Math.min(...ys);
  let y1 = spec.yMax !== undefined ? spec.yMax : Math.max(...ys);
  if (x1 === x0) { x1 = x0 + 1; }
  if (y1 === y0) { y1 = y0 + Math.max(1e-9, Math.abs(y0) * 0.1 || 1); }
  const pad = (y1 - y0) * 0.05;
  if (spec.yMin === undefined) y0 -= pad;
  if (spec.yMax === undefined) y1 += pad;
  const px = v => m.l + (v - x0) / (x1 - x0) * (W - m.l - m.r);
  const py = v => H - m.b - (v - y0) / (y1 - y0) * (H - m.t - m.b);
  const yf = spec.yFormat || (v => fmtNum(v));
  for (const t of niceTicks(y0, y1, 5)) {
    svgEl("line", {x1: m.l, x2: W - m.r, y1: py(t), y2: py(t), class: "grid"}, svg);
    svgEl("text", {x: m.l - 4, y: py(t) + 4, "text-anchor": "end"}, svg).textContent = yf(t);
  }
  for (const t of niceTicks(x0, x1, 6)) {
    svgEl("line", {x1: px(t), x2: px(t), y1: H - m.b, y2: H - m.b + 4, class: "axis"}, svg);
    svgEl("text", {x: px(t), y: H - m.b + 15, "text-anchor": "middle"}, svg).textContent = fmtNum(t);
  }
  svgEl("line", {x1: m.l, x2: W - m.r, y1: H - m.b, y2: H - m.b, class: "axis"}, svg);
  svgEl("line", {x1: m.l, x2: m.l, y1: m.t, y2: H - m.b, class: "axis"}, svg);
  if (spec.xLabel) svgEl("text", {x: W - m.r, y: H - 4, "text-anchor": "end"}, svg).textContent = spec.xLabel;
  spec.series.forEach((s, k) => {
    const color = s.color || PALETTE[k % PALETTE.length];
    let d = "", pen = false, n = 0;
    for (let i = 0; i < s.x.length; i++) {
      const y = s.y[i];
      // A missing value is skipped (the line joins its neighbours) unless spec.gaps is set.
      if (y === null || y === undefined || !isFinite(y)) { if (spec.gaps) pen = false; continue; }
      d += (pen ? "L" : "M") + px(s.x[i]).toFixed(1) + "," + py(y).toFixed(1);
      pen = true; n++;
    }
    const path = svgEl("path", {d, fill: "none", stroke: color, "stroke-width": 1.6,
      "stroke-dasharray": s.dash || "", class: "series"}, svg);
    path.dataset.name = s.name; path.dataset.points = String(n);
    if (n === 1) svgEl("circle", {cx: px(xs[0]), cy: py(ys[0]), r: 2.5, fill: color}, svg);
  });
  // The legend is HTML under the chart: it wraps instead of running over the plot.
  if (spec.series.length > 1) {
    const lg = document.createElement("div");
    lg.className = "chart-legend";
    spec.series.forEach((s, k) => {
      const item = document.createElement("span");
      const color = s.color || PALETTE[k % PALETTE.length];
      item.innerHTML = `<svg width="18" height="8"><line x1="0" y1="4" x2="18" y2="4" stroke="${color}" stroke-width="2.5" stroke-dasharray="${s.dash || ""}"/></svg>`;
      item.appendChild(document.createTextNode(s.name));
      lg.appendChild(item);
    });
    el.appendChild(lg);
  }
  const cross = svgEl("line", {y1: m.t, y2: H - m.b, stroke: "#999", "stroke-dasharray": "3,3", visibility: "hidden"}, svg);
  const readout = svgEl("text", {x: m.l + 4, y: m.t + 10, visibility: "hidden"}, svg);
  svg.addEventListener("mousemove", ev => {
    const r = svg.getBoundingClientRect();
    const xv = x0 + ((ev.clientX - r.left) * W / r.width - m.l) / (W - m.l - m.r) * (x1 - x0);
    const parts = [];
    for (const s of spec.series) {
      let best = -1, bd = Infinity;
      for (let i = 0; i < s.x.length; i++) { const dd = Math.abs(s.x[i] - xv); if (dd < bd) { bd = dd; best = i; } }
      if (best >= 0) parts.push(`${spec.series.length > 1 ? s.name + " " : ""}${yf(s.y[best])}`);
    }
    cross.setAttribute("x1", px(xv)); cross.setAttribute("x2", px(xv));
    cross.setAttribute("visibility", "visible");
    readout.textContent = `${spec.xLabel || "x"} ${fmtNum(xv)}: ` + parts.join(", ");
    readout.setAttribute("visibility", "visible");
  });
  svg.addEventListener("mouseleave", () => { cross.setAttribute("visibility", "hidden"); readout.setAttribute("visibility", "hidden"); });
  return svg;
}

// Fidelity colours as in the paper's figure: deep green = fine dt, light green = coarse dt.
function fidelityColor(dt, lo, hi) {
  const f = hi > lo ? Math.min(1, Math.max(0, (dt - lo) / (hi - lo))) : 0.5;
  const a = [11, 107, 13], b = [191, 240, 180];
  const c = a.map((v, i) => Math.round(v + (b[i] - v) * f));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

// spec: {title, rows: [[v...]...] (ragged ok), xLabel, yLabel, lo, hi, color(v, lo, hi), marker?}
function heatmap(el, spec) {
  el.innerHTML = "";
  const W = spec.width || 460, H = spec.height || 200;
  const m = {l: 52, r: 12, t: 22, b: 34};
  const svg = svgEl("svg", {viewBox: `0 0 ${W} ${H}`}, el);
  svgEl("text", {x: 4, y: 14, class: "title"}, svg).textContent = spec.title || "";
  const n = spec.rows.length, k = Math.max(1, ...spec.rows.map(r => r.length));
  const cw = (W - m.l - m.r) / Math.max(1, n), ch = (H - m.t - m.b) / k;
  spec.rows.forEach((row, i) => row.forEach((v, j) => {
    svgEl("rect", {x: m.l + i * cw, y: m.t + j * ch, width: cw + 0.3, height: ch + 0.3,
      fill: spec.color(v, spec.lo, spec.hi)}, svg);
  }));
  svgEl("text", {x: m.l - 4, y: m.t + 8, "text-anchor": "end"}, svg).textContent = "1";
  svgEl("text", {x: m.l - 4, y: H - m.b, "text-anchor": "end"}, svg).textContent = String(k);
  if (spec.yLabel) svgEl("text", {x: 4, y: (H + m.t - m.b) / 2}, svg).textContent = spec.yLabel;
  if (spec.xLabel) svgEl("text", {x: W - m.r, y: H - 4, "text-anchor": "end"}, svg).textContent = spec.xLabel;
  svgEl("text", {x: m.l, y: H - m.b + 15}, svg).textContent = "0";
  svgEl("text", {x: W - m.r, y: H - m.b + 15, "text-anchor": "end"}, svg).textContent = String(n);
  if (spec.marker !== undefined) {
    svgEl("rect", {x: m.l + spec.marker * cw, y: m.t, width: Math.max(1.5, cw), height: H - m.t - m.b,
      fill: "none", stroke: "#c62828", "stroke-width": 1.2, class: "marker"}, svg);
  }
  return svg;
}
