// embroider serve: the design page. Plain JavaScript and SVG, no build step, no network
// beyond this server. Coordinates in the SVG are the image's pixels, as in the Labelme file.
"use strict";

const SVG = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);
const view = $("view");

// Round trips, newest last: what the benchmark in docs/benchmarks.md reads.
window.embroiderTimings = [];
const TIMINGS_KEPT = 50;

let state = null; // the last state the server sent
let mode = "select";
let selected = null; // {kind: "stroke", shape} | {kind: "vertex", shape, point} | {kind: "region", shape} (a region or a hole)
let box = { x: 0, y: 0, w: 1, h: 1 }; // the SVG's viewBox
let queue = Promise.resolve();
let pending = 0; // requests in flight
let changing = 0; // changes not yet drawn and timed

// ---- requests -------------------------------------------------------------------------

/// One request after another (the server runs one change at a time anyway).
function request(method, url, body) {
  pending++;
  $("busy").hidden = false;
  const run = async () => {
    try {
      const r = await fetch(url, {
        method,
        headers: body === undefined ? {} : { "Content-Type": "application/json" },
        body: body === undefined ? undefined : JSON.stringify(body),
      });
      const data = await r.json().catch(() => ({ error: `${r.status} ${r.statusText}` }));
      if (!r.ok) throw new Error(data.error || `${r.status} ${r.statusText}`);
      return data;
    } finally {
      pending--;
      $("busy").hidden = pending === 0;
    }
  };
  const p = queue.then(run, run);
  queue = p.catch(() => {});
  return p;
}

const frame = () => new Promise((resolve) => requestAnimationFrame(() => resolve()));
/// Resolves once the next frame has been painted: a task queued from the frame's callback
/// runs after its paint.
const painted = () => new Promise((resolve) => requestAnimationFrame(() => setTimeout(resolve, 0)));

/// A change sent to the server, timed from `t0` (the release) to the new stitches drawn.
async function change(kind, url, body, t0 = performance.now()) {
  changing++;
  try {
    const next = await request("POST", url, body);
    const t1 = performance.now();
    showError(null);
    render(next);
    const t2 = performance.now();
    await painted();
    const ms = performance.now() - t0;
    const r = next.rerun || {};
    window.embroiderTimings.push({
      kind, ms, server_ms: r.ms, traced: r.traced, resolved: r.resolved,
      request_ms: t1 - t0, draw_ms: t2 - t1,
    });
    if (window.embroiderTimings.length > TIMINGS_KEPT) window.embroiderTimings.shift();
    showTiming();
    return true;
  } catch (e) {
    showError(e.message);
    // The refused edit snaps back, and so does a refused value in a focused field.
    if (document.activeElement && document.activeElement.closest("aside")) document.activeElement.blur();
    render(state);
    return false;
  } finally {
    changing--;
  }
}

window.embroider = {
  get state() { return state; },
  /// Resolves when no request is in flight.
  idle: async () => { for (;;) { await queue; await frame(); if (pending === 0 && changing === 0) return; } },
  /// A handle's position in the window (CSS px), for tests that drag it.
  clientPos(shape, point) {
    const [x, y] = state.shapes[shape].points[point];
    const m = view.getScreenCTM();
    return { x: m.a * x + m.c * y + m.e, y: m.b * x + m.d * y + m.f };
  },
  /// A digest of the stitches drawn: changes whenever they do.
  stitchDigest() {
    const s = $("stitches").innerHTML;
    let h = 2166136261;
    for (let i = 0; i < s.length; i++) h = Math.imul(h ^ s.charCodeAt(i), 16777619);
    return `${$("stitches").childElementCount}:${s.length}:${(h >>> 0).toString(16)}`;
  },
};

// ---- drawing --------------------------------------------------------------------------

function el(name, attrs, parent) {
  const e = document.createElementNS(SVG, name);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
}

const fmt = (v, d = 1) => Number(v).toLocaleString("en-US", { maximumFractionDigits: d, minimumFractionDigits: d });
const pts = (points) => points.map((p) => `${p[0]},${p[1]}`).join(" ");

function render(s) {
  if (!s) return;
  const first = state === null;
  state = s;
  const pic = $("picture");
  pic.setAttribute("width", s.image.width);
  pic.setAttribute("height", s.image.height);
  if (first) fit();
  drawStitches(s);
  drawShapes(s);
  drawPanel(s);
}

function drawStitches(s) {
  // One string, one parse: tens of thousands of stitches redraw in a few ms.
  let out = "";
  for (const layer of s.layers) {
    const colour = layer.thread ? layer.thread.hex : "#808080";
    for (const run of layer.runs) {
      let p = "";
      for (let i = 0; i < run.length; i += 2) p += `${run[i]},${run[i + 1]} `;
      out += `<polyline stroke="${colour}" stroke-width="${layer.width_px}" points="${p}"/>`;
    }
  }
  $("stitches").innerHTML = out;
}

/// Region outlines and holes: polygons whose vertices are edited alike.
function isPolygon(sh) {
  return sh.role === "region" || sh.role === "hole";
}

function regionOf(s, number) {
  return s.shapes.find((sh) => sh.role === "region" && sh.number === number);
}

function drawShapes(s) {
  const g = $("shapes");
  const h = $("handles");
  g.replaceChildren();
  h.replaceChildren();
  for (const sh of s.shapes) {
    if (isPolygon(sh)) {
      const sel = selected && selected.shape === sh.index;
      const hole = sh.role === "hole" ? " hole" : "";
      el("polygon", { class: "halo", points: pts(sh.points) }, g);
      el("polygon", { class: "outline" + hole + (sel ? " selected" : ""), points: pts(sh.points) }, g);
      const hit = el("polygon", { class: "outline-hit", points: pts(sh.points), "data-shape": sh.index }, g);
      hit.addEventListener("pointerdown", (e) => {
        if (mode !== "select" || e.button !== 0) return;
        e.stopPropagation();
        if (!selected || selected.shape !== sh.index) select({ kind: "region", shape: sh.index });
      });
      // A hole is told by its dashed outline; its label would sit on its region's (the
      // centroid of a ring lies in its hole).
      if (hole) continue;
      const c = centroid(sh.points);
      const t = el("text", { class: "label", x: c[0], y: c[1], "text-anchor": "middle" }, g);
      t.textContent = sh.label;
    }
  }
  for (const sh of s.shapes) {
    if (sh.role === "direction" && sh.points.length >= 2) {
      const sel = selected && selected.kind === "stroke" && selected.shape === sh.index;
      el("polyline", { class: "halo", points: pts(sh.points) }, g);
      el("polyline", { class: "stroke" + (sel ? " selected" : ""), points: pts(sh.points) }, g);
      const hit = el("polyline", { class: "stroke-hit", points: pts(sh.points) }, g);
      hit.addEventListener("pointerdown", (e) => {
        if (mode !== "select") return;
        e.stopPropagation();
        select({ kind: "stroke", shape: sh.index });
      });
    }
  }
  const r = handleRadius();
  for (const sh of s.shapes) {
    if (!isPolygon(sh) && sh.role !== "direction") continue;
    // An outline's vertices show once it is selected (a traced outline has hundreds).
    if (isPolygon(sh) && !(selected && selected.shape === sh.index)) continue;
    const last = sh.points.length - 1;
    sh.points.forEach((p, i) => {
      if (sh.role === "direction" && i !== 0 && i !== last) return;
      const isSel = selected && selected.shape === sh.index &&
        (selected.kind === "stroke" || (selected.kind === "vertex" && selected.point === i));
      const c = el("circle", {
        class: `handle ${isPolygon(sh) ? "vertex" : "end"}${isSel ? " selected" : ""}`,
        cx: p[0], cy: p[1], r: isPolygon(sh) ? r * 0.75 : r,
        "data-shape": sh.index, "data-point": i,
      }, h);
      c.addEventListener("pointerdown", (e) => startDrag(e, sh, i, c));
    });
  }
}

function centroid(points) {
  let a = 0, x = 0, y = 0;
  for (let i = 0, j = points.length - 1; i < points.length; j = i++) {
    const f = points[j][0] * points[i][1] - points[i][0] * points[j][1];
    a += f; x += (points[j][0] + points[i][0]) * f; y += (points[j][1] + points[i][1]) * f;
  }
  if (Math.abs(a) < 1e-9) return points[0] || [0, 0];
  return [x / (3 * a), y / (3 * a)];
}

function thread(t) {
  if (!t) return "";
  const name = t.name ? ` ${esc(t.name)}` : "";
  return `<div class="thread"><span class="swatch" data-hex="${esc(t.hex)}"></span>` +
    `<span>${esc(t.code)}${name}<br><small>${esc(t.brand)} · ${esc(t.hex)}</small></span></div>`;
}

const esc = (v) => String(v).replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);

function drawPanel(s) {
  $("file").textContent = s.file || "";
  $("dirty").hidden = !s.dirty;
  const o = s.options;
  setValue("trade-off", o.trade_off);
  $("trade-off-value").textContent = fmt(o.trade_off, 2);
  setValue("thread-mm", o.thread_mm);
  setValue("size-mm", o.size_mm);
  setValue("max-threads", o.max_threads);
  setValue("background-angle", o.background_angle_deg);
  const pal = $("palette");
  if (pal.options.length !== s.palettes.length) {
    pal.replaceChildren(...s.palettes.map((p) => new Option(p, p)));
  }
  if (!s.palettes.includes(o.palette)) pal.appendChild(new Option(o.palette, o.palette));
  pal.value = o.palette;

  const body = $("regions").tBodies[0];
  body.innerHTML = s.regions.map((r) => {
    const sel = selected && state.shapes[selected.shape] && state.shapes[selected.shape].number === r.number;
    return `<tr class="${sel ? "selected" : ""}"><td>${esc(r.label)}</td>` +
      `<td>${thread(r.background)}${r.foreground ? thread(r.foreground) : ""}</td>` +
      `<td class="num">${fmt(r.predicted_delta_e, 1)}</td><td class="num">${r.stitches.toLocaleString("en-US")}</td></tr>`;
  }).join("");
  // Colours through the CSSOM: the page's policy forbids inline style attributes.
  for (const sw of body.querySelectorAll(".swatch")) sw.style.backgroundColor = sw.dataset.hex;

  const t = s.totals;
  const minutes = t.sewing_minutes;
  const time = minutes >= 60 ? `${Math.floor(minutes / 60)} h ${Math.round(minutes % 60)} min` : `${fmt(minutes, 1)} min`;
  $("totals").innerHTML = [
    ["Size", `${fmt(t.size_mm[0])} × ${fmt(t.size_mm[1])} mm`],
    ["Stitches", t.stitches.toLocaleString("en-US")],
    ["Threads", t.threads],
    ["Colour changes", t.color_changes],
    ["Trims", t.trims],
    ["Jumps", t.jumps],
    ["Thread on top", `${fmt(t.thread_length_mm / 1000, 1)} m`],
    ["Sewing time", `≈ ${time} <small>at ${t.stitches_per_minute} stitches/min</small>`],
  ].map(([k, v]) => `<dt>${k}</dt><dd>${v}</dd>`).join("");
  const r = s.rerun;
  $("rerun").textContent = r
    ? `Last change: ${r.traced.length ? `traced ${r.traced.map((n) => `region-${n}`).join(", ")}` : "nothing traced"}` +
      `${r.resolved ? `, ${r.resolved} layers re-solved` : ""}, ${fmt(r.ms, 0)} ms on the server.`
    : `Opened in ${fmt(s.pipeline_ms, 0)} ms.`;
  $("warnings").innerHTML = s.warnings.map((w) => `<li>${esc(w)}</li>`).join("");
  $("delete").disabled = !canDelete();
}

function setValue(id, v) {
  const e = $(id);
  if (document.activeElement !== e || e.type === "range") e.value = v;
}

function showError(msg) {
  $("error").hidden = !msg;
  $("error").textContent = msg || "";
  if (msg) $("message").hidden = true;
}

function showMessage(msg) {
  $("message").hidden = !msg;
  $("message").textContent = msg || "";
}

function showTiming() {
  const t = window.embroiderTimings;
  if (!t.length) return;
  const last = t[t.length - 1];
  const sorted = t.filter((x) => x.kind === last.kind).map((x) => x.ms).sort((a, b) => a - b);
  const median = sorted[Math.floor(sorted.length / 2)];
  $("timing").textContent = `${last.kind}: ${fmt(last.ms, 0)} ms (median ${fmt(median, 0)} of ${sorted.length})` +
    (last.server_ms !== undefined ? ` · server ${fmt(last.server_ms, 0)} ms` : "");
}

// ---- view: fit, zoom, pan -------------------------------------------------------------

function setBox(b) {
  box = b;
  view.setAttribute("viewBox", `${b.x} ${b.y} ${b.w} ${b.h}`);
  const r = handleRadius();
  for (const c of $("handles").children) c.setAttribute("r", c.classList.contains("vertex") ? r * 0.75 : r);
}

function fit() {
  if (!state) return;
  const { width, height } = state.image;
  const pad = 0.03 * Math.max(width, height);
  setBox({ x: -pad, y: -pad, w: width + 2 * pad, h: height + 2 * pad });
}

/// Handles stay about 4.5 screen pixels in radius at any zoom.
function handleRadius() {
  const m = view.getScreenCTM();
  return m && m.a > 0 ? 4.5 / m.a : 4.5;
}

function toImage(e) {
  const m = view.getScreenCTM().inverse();
  return [m.a * e.clientX + m.c * e.clientY + m.e, m.b * e.clientX + m.d * e.clientY + m.f];
}

view.addEventListener("wheel", (e) => {
  e.preventDefault();
  const [x, y] = toImage(e);
  const k = Math.exp(Math.sign(e.deltaY) * 0.15);
  setBox({ x: x - (x - box.x) * k, y: y - (y - box.y) * k, w: box.w * k, h: box.h * k });
}, { passive: false });

// ---- editing --------------------------------------------------------------------------

function select(s) {
  selected = s;
  render(state);
}

function canDelete() {
  return !!selected;
}

function startDrag(e, sh, i, handle) {
  if (mode !== "select" || e.button !== 0) return;
  e.stopPropagation();
  e.preventDefault();
  selected = isPolygon(sh) ? { kind: "vertex", shape: sh.index, point: i } : { kind: "stroke", shape: sh.index };
  try { handle.setPointerCapture(e.pointerId); } catch { /* a synthetic event has no pointer to capture */ }
  const start = toImage(e);
  const orig = sh.points[i];
  const points = sh.points.map((p) => p.slice());
  let moved = false;
  // The shape's drawn lines follow the handle while it moves.
  const lines = [...$("shapes").querySelectorAll("polygon, polyline")].filter((l) => l.getAttribute("points") === pts(sh.points));
  const move = (ev) => {
    const p = toImage(ev);
    const to = [orig[0] + p[0] - start[0], orig[1] + p[1] - start[1]];
    moved = moved || Math.hypot(p[0] - start[0], p[1] - start[1]) * view.getScreenCTM().a > 2;
    points[i] = to;
    handle.setAttribute("cx", to[0]);
    handle.setAttribute("cy", to[1]);
    for (const l of lines) l.setAttribute("points", pts(points));
  };
  const up = (ev) => {
    handle.removeEventListener("pointermove", move);
    handle.removeEventListener("pointerup", up);
    handle.removeEventListener("pointercancel", up);
    const t0 = performance.now();
    if (!moved || ev.type === "pointercancel") { render(state); return; }
    const to = points[i].map((v) => Math.round(v * 100) / 100);
    change(isPolygon(sh) ? "vertex" : "stroke", "/api/edit", { op: "move_point", shape: sh.index, point: i, to }, t0);
  };
  handle.addEventListener("pointermove", move);
  handle.addEventListener("pointerup", up);
  handle.addEventListener("pointercancel", up);
  // Show the selection without rebuilding the handles (the drag holds this one).
  for (const c of $("handles").querySelectorAll(".selected")) c.classList.remove("selected");
  handle.classList.add("selected");
  $("delete").disabled = !canDelete();
}

/// A double-click near an edge of the selected outline inserts a vertex there.
function insertVertex(e) {
  if (!selected || selected.kind === "stroke") return;
  const sh = state.shapes[selected.shape];
  if (!sh || !isPolygon(sh)) return;
  const p = toImage(e);
  let best = 0, bestD = Infinity;
  for (let i = 0; i < sh.points.length; i++) {
    const a = sh.points[i], b = sh.points[(i + 1) % sh.points.length];
    const d = segmentDistance(p, a, b);
    if (d < bestD) { bestD = d; best = i; }
  }
  if (bestD * view.getScreenCTM().a > 10) return;
  const at = p.map((v) => Math.round(v * 100) / 100);
  selected = { kind: "vertex", shape: sh.index, point: best + 1 };
  change("vertex", "/api/edit", { op: "insert_point", shape: sh.index, before: best + 1, at });
}

function segmentDistance(p, a, b) {
  const dx = b[0] - a[0], dy = b[1] - a[1];
  const l = dx * dx + dy * dy;
  const t = l > 0 ? Math.max(0, Math.min(1, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l)) : 0;
  return Math.hypot(p[0] - a[0] - t * dx, p[1] - a[1] - t * dy);
}

function deleteSelected() {
  if (!canDelete()) return;
  const s = selected;
  selected = null;
  if (s.kind === "stroke") change("delete", "/api/edit", { op: "delete_shape", shape: s.shape });
  else if (s.kind === "vertex") {
    selected = { kind: "region", shape: s.shape };
    change("delete", "/api/edit", { op: "delete_point", shape: s.shape, point: s.point });
  } else if (state.shapes[s.shape].role === "hole") {
    change("delete", "/api/edit", { op: "delete_shape", shape: s.shape });
  } else change("delete", "/api/edit", { op: "delete_region", region: state.shapes[s.shape].number });
}

function inside(poly, p) {
  let c = false;
  for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) {
    const a = poly[i], b = poly[j];
    if ((a[1] > p[1]) !== (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0])) c = !c;
  }
  return c;
}

function area(poly) {
  let a = 0;
  for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) a += poly[j][0] * poly[i][1] - poly[i][0] * poly[j][1];
  return Math.abs(a / 2);
}

/// The region a new stroke starting at `p` belongs to: the smallest containing it (a point
/// in one of a region's holes is outside it).
function regionAt(p) {
  const inHole = (n) => state.shapes.some((s) => s.role === "hole" && s.number === n && inside(s.points, p));
  const hits = state.shapes.filter((s) => s.role === "region" && inside(s.points, p) && !inHole(s.number));
  hits.sort((a, b) => area(a.points) - area(b.points));
  return hits[0];
}

let draft = null; // region being drawn: its points

function drawDraft(extra) {
  const g = $("draft");
  g.replaceChildren();
  if (!draft) return;
  const points = extra ? [...draft, extra] : draft;
  el("polyline", { class: "draft", points: pts(points) }, g);
}

view.addEventListener("pointerdown", (e) => {
  if (!state || e.button !== 0) return;
  const p = toImage(e);
  if (mode === "select") {
    // Background: clear the selection and pan.
    if (selected) select(null);
    const start = { x: e.clientX, y: e.clientY, box: { ...box } };
    view.setPointerCapture(e.pointerId);
    $("stage").classList.add("panning");
    const scale = 1 / view.getScreenCTM().a;
    const move = (ev) => {
      setBox({ ...start.box, x: start.box.x - (ev.clientX - start.x) * scale, y: start.box.y - (ev.clientY - start.y) * scale });
    };
    const up = () => {
      view.removeEventListener("pointermove", move);
      view.removeEventListener("pointerup", up);
      $("stage").classList.remove("panning");
    };
    view.addEventListener("pointermove", move);
    view.addEventListener("pointerup", up);
  } else if (mode === "stroke") {
    const region = regionAt(p);
    if (!region) {
      showError(`the stroke starts at (${fmt(p[0])}, ${fmt(p[1])}) px, outside every region`);
      return;
    }
    view.setPointerCapture(e.pointerId);
    const line = el("line", { class: "draft", x1: p[0], y1: p[1], x2: p[0], y2: p[1] }, $("draft"));
    let end = p;
    const move = (ev) => {
      end = toImage(ev);
      line.setAttribute("x2", end[0]);
      line.setAttribute("y2", end[1]);
    };
    const up = () => {
      view.removeEventListener("pointermove", move);
      view.removeEventListener("pointerup", up);
      $("draft").replaceChildren();
      const t0 = performance.now();
      if (Math.hypot(end[0] - p[0], end[1] - p[1]) * view.getScreenCTM().a < 4) return;
      const r2 = (q) => q.map((v) => Math.round(v * 100) / 100);
      change("stroke", "/api/edit", { op: "add_stroke", region: region.number, points: [r2(p), r2(end)] }, t0);
    };
    view.addEventListener("pointermove", move);
    view.addEventListener("pointerup", up);
  } else if (mode === "region") {
    draft = draft || [];
    const last = draft[draft.length - 1];
    if (!last || Math.hypot(last[0] - p[0], last[1] - p[1]) > 0.5) draft.push(p.map((v) => Math.round(v * 100) / 100));
    drawDraft();
  }
});

view.addEventListener("pointermove", (e) => {
  if (mode === "region" && draft && draft.length) drawDraft(toImage(e));
});

view.addEventListener("dblclick", (e) => {
  e.preventDefault();
  if (mode === "region") finishRegion();
  else if (mode === "select") insertVertex(e);
});

function finishRegion() {
  if (!draft) return;
  const points = draft;
  draft = null;
  drawDraft();
  if (points.length < 3) { showError("an outline needs at least 3 points"); return; }
  change("region", "/api/edit", { op: "add_region", points });
}

function setMode(m) {
  mode = m;
  draft = null;
  drawDraft();
  for (const b of document.querySelectorAll("[data-mode]")) b.classList.toggle("on", b.dataset.mode === m);
  $("stage").className = `mode-${m}${$("show-shapes").checked ? "" : " hide-shapes"}`;
}

for (const b of document.querySelectorAll("[data-mode]")) b.addEventListener("click", () => setMode(b.dataset.mode));
$("delete").addEventListener("click", deleteSelected);

document.addEventListener("keydown", (e) => {
  if (e.target.closest("input, select, textarea")) return;
  if (e.key === "Delete" || e.key === "Backspace") { e.preventDefault(); deleteSelected(); }
  else if (e.key === "Escape") { draft = null; drawDraft(); if (selected) select(null); }
  else if (e.key === "Enter" && mode === "region") finishRegion();
  else if (e.key === "v" || e.key === "V") setMode("select");
  else if (e.key === "s" || e.key === "S") setMode("stroke");
  else if (e.key === "r" || e.key === "R") setMode("region");
  else if (e.key === "f" || e.key === "F") fit();
});

// ---- options --------------------------------------------------------------------------

const slider = $("trade-off");
slider.addEventListener("input", () => { $("trade-off-value").textContent = fmt(slider.value, 2); });
// Re-run on release, not on every step of a drag.
slider.addEventListener("change", () => change("slider", "/api/options", { trade_off: Number(slider.value) }));

function option(id, key, parse) {
  $(id).addEventListener("change", () => {
    const v = parse($(id).value);
    if (typeof v === "number" && !Number.isFinite(v)) { showError(`${key}: not a number`); render(state); return; }
    change("options", "/api/options", { [key]: v });
  });
}
option("thread-mm", "thread_mm", (v) => (v === "" ? NaN : Number(v)));
option("size-mm", "size_mm", (v) => (v === "" ? NaN : Number(v)));
option("max-threads", "max_threads", (v) => (/^\d+$/.test(v) ? Number(v) : NaN));
option("background-angle", "background_angle_deg", (v) => (v === "" ? NaN : Number(v)));
option("palette", "palette", (v) => v);

$("opacity").addEventListener("input", () => { $("stitches").setAttribute("opacity", $("opacity").value); });
$("show-image").addEventListener("change", () => { $("picture").style.display = $("show-image").checked ? "" : "none"; });
$("show-shapes").addEventListener("change", () => setMode(mode));
$("fit").addEventListener("click", fit);

$("save").addEventListener("click", async () => {
  try {
    const r = await request("POST", "/api/save");
    showError(null);
    showMessage(`Saved ${r.saved} (the previous version is ${r.backup}).`);
    state.dirty = false;
    $("dirty").hidden = true;
    window.embroiderSaved = (window.embroiderSaved || 0) + 1;
  } catch (e) {
    showError(e.message);
  }
});

window.addEventListener("beforeunload", (e) => { if (state && state.dirty) e.preventDefault(); });
window.addEventListener("resize", () => setBox(box));

// ---- start ----------------------------------------------------------------------------

window.embroiderReady = request("GET", "/api/state").then((s) => { render(s); return true; }, (e) => { showError(e.message); return false; });
