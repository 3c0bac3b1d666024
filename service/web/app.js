// uav-route mission map: no external assets. Posts to POST /route, downloads from POST /web/export.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const EARTH_R = 6371008.8; // display-only projection; the server projects exactly
const PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                 "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#393b79", "#ad494a"];
const UAV_FIELDS = ["speed_mps", "battery_wh", "soc_min"];
const CHARGER_FIELDS = ["tx_power_dbw", "tx_gain_dbi", "rx_gain_dbi", "frequency_hz", "rf_dc_efficiency",
                        "activation_power_dbw", "hover_height_m", "max_charge_power_w"];
const EXPORT_NAMES = { geojson: "route.geojson", plan: "route.plan", wpl: "route.waypoints" };

const $ = (id) => document.getElementById(id);
const state = {
  mode: "xy",                 // "xy": {x, y} metres; "latlon": {lat, lon} degrees
  base: { x: 0, y: 0 },
  points: [],                 // [{x, y, id} | {lat, lon, id}]
  view: { cx: 0, cy: 0, half: 8000 },  // map centre and half-extent, metres (local frame)
  result: null,               // the last POST /route body
  solvedRequest: null,        // the request that produced it
  stale: false,
  bad: new Set(),             // route indices named by the last error
};
window.uavRoute = state;      // for debugging and the browser test

function tripColour(k) {
  return k < PALETTE.length ? PALETTE[k] : `hsl(${(k * 137.508) % 360}, 65%, 45%)`;
}

// --- coordinates ---

function toLocal(p) {
  if (state.mode === "xy") return { x: p.x, y: p.y };
  const lat0 = state.base.lat, lon0 = state.base.lon;
  const rad = Math.PI / 180;
  return { x: EARTH_R * Math.cos(lat0 * rad) * (p.lon - lon0) * rad, y: EARTH_R * (p.lat - lat0) * rad };
}

function fromLocal(q) {
  if (state.mode === "xy") return { x: Math.round(q.x), y: Math.round(q.y) };
  const lat0 = state.base.lat, lon0 = state.base.lon;
  const deg = 180 / Math.PI;
  const lat = lat0 + (q.y / EARTH_R) * deg;
  const lon = lon0 + (q.x / (EARTH_R * Math.max(Math.cos(lat0 / deg), 1e-6))) * deg;
  return { lat: +lat.toFixed(7), lon: +(((lon + 540) % 360) - 180).toFixed(7) };
}

function mapSize() {
  const svg = $("map");
  return { w: svg.clientWidth || 800, h: svg.clientHeight || 600 };
}

function scale() {
  const { w, h } = mapSize();
  return Math.min(w, h) / (2 * state.view.half);
}

function project(q) {
  const { w, h } = mapSize();
  const k = scale();
  return [w / 2 + (q.x - state.view.cx) * k, h / 2 - (q.y - state.view.cy) * k];
}

function unproject(px, py) {
  const { w, h } = mapSize();
  const k = scale();
  return { x: state.view.cx + (px - w / 2) / k, y: state.view.cy - (py - h / 2) / k };
}

function niceStep(span) {
  const raw = span / 5;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  for (const m of [1, 2, 5, 10]) if (m * mag >= raw) return m * mag;
  return 10 * mag;
}

function fmtDist(m) {
  return Math.abs(m) >= 1000 ? `${(m / 1000).toFixed(m % 1000 === 0 ? 0 : 2)} km` : `${Math.round(m)} m`;
}

function fmtTime(s) {
  if (!Number.isFinite(s)) return String(s);
  if (s < 60) return `${s.toFixed(1)} s`;
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), sec = Math.round(s % 60);
  return h > 0 ? `${h} h ${String(m).padStart(2, "0")} min` : `${m} min ${String(sec).padStart(2, "0")} s`;
}

const pct = (v) => `${(100 * v).toFixed(1)} %`;

// --- parameters ---

function readNumber(id, { optional = false } = {}) {
  const el = $(id);
  const text = el.value.trim();
  el.classList.remove("invalid");
  if (text === "") {
    if (optional) return null;
    el.classList.add("invalid");
    throw new Error(`${id.replace("-", ".")}: a number is required`);
  }
  const value = Number(text);
  if (!Number.isFinite(value)) {
    el.classList.add("invalid");
    throw new Error(`${id.replace("-", ".")}: "${text}" is not a number`);
  }
  return value;
}

function readOrigin() {
  const lat = readNumber("origin-lat", { optional: true });
  const lon = readNumber("origin-lon", { optional: true });
  if ((lat === null) !== (lon === null)) throw new Error("base position: give both lat and lon, or neither");
  return lat === null ? null : { lat, lon };
}

function activationRadius() {
  // PROBLEM.md section 3: horizontal radius within which the charger's harvest is active.
  try {
    const v = (f) => readNumber(`charger-${f}`);
    const omega = v("tx_power_dbw") + v("tx_gain_dbi") + v("rx_gain_dbi") - 20 * Math.log10(v("frequency_hz")) + 147.55;
    const dAct = Math.pow(10, (omega - v("activation_power_dbw")) / 20);
    const dh = v("hover_height_m");
    return dAct > dh ? Math.sqrt(dAct * dAct - dh * dh) : 0;
  } catch (err) {
    return 0;
  }
}

function buildRequest() {
  if (state.points.length === 0) throw new Error("add at least one task point (click the map)");
  const clean = (p) => {
    const out = state.mode === "xy" ? { x: p.x, y: p.y } : { lat: p.lat, lon: p.lon };
    if (p.id) out.id = p.id;
    return out;
  };
  const request = { base: clean(state.base), points: state.points.map(clean), uav: {}, charger: {} };
  for (const f of UAV_FIELDS) request.uav[f] = readNumber(`uav-${f}`);
  for (const f of CHARGER_FIELDS) request.charger[f] = readNumber(`charger-${f}`, { optional: f === "max_charge_power_w" });
  const budget = readNumber("latency_budget_ms", { optional: true });
  if (budget !== null) request.latency_budget_ms = budget;
  request.decoding = $("decoding").value;
  request.recharge_after_last_trip = $("recharge_after_last_trip").checked;
  request.altitude_m = readNumber("altitude_m");
  if (state.mode === "xy") {
    const origin = readOrigin();
    if (origin) request.origin = origin;
  }
  return request;
}

function authHeaders() {
  const headers = { "Content-Type": "application/json" };
  const key = $("api-key").value.trim();
  if (key) headers.Authorization = `Bearer ${key}`;
  return headers;
}

function setStatus(text, kind = "") {
  const el = $("status");
  el.textContent = text;
  el.className = kind;
}

async function errorText(response) {
  try {
    const body = await response.json();
    let text = `${response.status}: ${body.error || JSON.stringify(body)}`;
    if (body.field) text += `\nfield: ${body.field}`;
    if (body.point_indices && body.point_indices.length) text += `\npoints: ${body.point_indices.join(", ")}`;
    return { text, indices: body.point_indices || [] };
  } catch (err) {
    return { text: `${response.status} ${response.statusText}`, indices: [] };
  }
}

// --- solving and exporting ---

async function solve() {
  let request;
  try {
    request = buildRequest();
  } catch (err) {
    setStatus(err.message, "error");
    return;
  }
  const button = $("solve");
  button.disabled = true;
  setStatus("solving…");
  const started = performance.now();
  try {
    const response = await fetch("/route", { method: "POST", headers: authHeaders(), body: JSON.stringify(request) });
    if (!response.ok) {
      const { text, indices } = await errorText(response);
      state.bad = new Set(indices);
      setStatus(text, "error");
      draw();
      renderTable();
      return;
    }
    state.result = await response.json();
    state.solvedRequest = request;
    state.stale = false;
    state.bad = new Set();
    const ms = performance.now() - started;
    setStatus(`solved: ${state.result.trips.length} trip(s) in ${ms.toFixed(0)} ms round trip`, "ok");
    renderResults();
    renderTable();
    draw();
  } catch (err) {
    setStatus(`request failed: ${err.message}`, "error");
  } finally {
    button.disabled = false;
  }
}

async function download(format) {
  if (!state.result) return;
  const status = $("download-status");
  status.textContent = "";
  const body = { request: state.solvedRequest, route: state.result.route,
                 decoding: state.result.decoding, model: state.result.model };
  try {
    const response = await fetch(`/web/export?format=${format}`, {
      method: "POST", headers: authHeaders(), body: JSON.stringify(body) });
    if (!response.ok) {
      status.textContent = (await errorText(response)).text;
      return;
    }
    const blob = await response.blob();
    const url = URL.createObjectURL(blob);
    const link = document.createElement("a");
    link.href = url;
    link.download = EXPORT_NAMES[format];
    document.body.appendChild(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
    status.textContent = `${EXPORT_NAMES[format]}: ${blob.size} bytes`;
  } catch (err) {
    status.textContent = `export failed: ${err.message}`;
  }
}

function markStale() {
  if (state.result && !state.stale) {
    state.stale = true;
    setStatus("inputs changed since the last solve: press Solve again (downloads are of the route shown)");
  }
  state.bad = new Set();
}

// --- drawing ---

function el(tag, attrs = {}, parent = null, text = null) {
  const node = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  if (text !== null) node.textContent = text;
  if (parent) parent.appendChild(node);
  return node;
}

function pointLabel(i) {
  const p = state.points[i - 1];
  return p && p.id ? p.id : String(i);
}

function draw() {
  const svg = $("map");
  const { w, h } = mapSize();
  svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  svg.replaceChildren();
  const k = scale();

  // grid
  const grid = el("g", { class: "grid" }, svg);
  const tl = unproject(0, 0), br = unproject(w, h);
  const step = niceStep(Math.max(br.x - tl.x, tl.y - br.y) / 1.6);
  for (let x = Math.ceil(tl.x / step) * step; x <= br.x; x += step) {
    const [px] = project({ x, y: 0 });
    el("line", { x1: px, y1: 0, x2: px, y2: h }, grid);
    el("text", { x: px + 3, y: h - 4 }, grid, fmtDist(x));
  }
  for (let y = Math.ceil(br.y / step) * step; y <= tl.y; y += step) {
    const [, py] = project({ x: 0, y });
    el("line", { x1: 0, y1: py, x2: w, y2: py }, grid);
    el("text", { x: 3, y: py - 3 }, grid, fmtDist(y));
  }

  const base = toLocal(state.base);
  const [bx, by] = project(base);
  const zone = activationRadius();
  if (zone > 0) {
    el("circle", { class: "zone", cx: bx, cy: by, r: zone * k }, svg);
    el("text", { class: "zone-label", x: bx + zone * k * 0.72 + 4, y: by - zone * k * 0.72 }, svg, "charging zone");
  }
  if (state.result) {
    const reach = state.result.max_trip_distance_m / 2;
    el("circle", { class: "reach", cx: bx, cy: by, r: reach * k }, svg);
    el("text", { class: "reach-label", x: bx + 4, y: by - reach * k - 4 }, svg, `reach ${fmtDist(reach)} (one trip out and back)`);
  }

  // trips
  const soc = new Map();
  if (state.result) {
    const nodes = [state.base, ...state.points];
    const routeOk = state.result.route.every((i) => i < nodes.length);
    state.result.trips.forEach((trip, t) => {
      if (!routeOk) return;
      const colour = tripColour(t);
      const seq = [0, ...trip.points, 0].map((i) => project(toLocal(nodes[i])));
      const line = el("polyline", { class: `trip${state.stale ? " stale" : ""}`, "data-trip": t, stroke: colour,
                                    points: seq.map(([x, y]) => `${x.toFixed(1)},${y.toFixed(1)}`).join(" ") }, svg);
      el("title", {}, line, `trip ${t + 1}: ${trip.points.length} point(s), ${fmtDist(trip.distance_m)}, `
        + `SOC at return ${pct(trip.soc_at_return)}, hover charge ${fmtTime(trip.hover_charge_s)}`);
      for (let j = 0; j + 1 < seq.length; j++) {  // a direction arrow at each leg's midpoint
        const [x1, y1] = seq[j], [x2, y2] = seq[j + 1];
        if (Math.hypot(x2 - x1, y2 - y1) < 24) continue;
        const angle = (Math.atan2(y2 - y1, x2 - x1) * 180) / Math.PI;
        el("path", { class: `arrow${state.stale ? " stale" : ""}`, d: "M -6 -4.5 L 6 0 L -6 4.5 z", fill: colour,
                     transform: `translate(${((x1 + x2) / 2).toFixed(1)},${((y1 + y2) / 2).toFixed(1)}) rotate(${angle.toFixed(1)})` }, svg);
      }
    });
    for (const leg of state.result.legs) if (leg.to !== 0) soc.set(leg.to, leg.soc_arrive);
  }

  // points
  const many = state.points.length > 60;
  state.points.forEach((p, i) => {
    const index = i + 1;
    const [px, py] = project(toLocal(p));
    const dot = el("circle", { class: `task${state.bad.has(index) ? " bad" : ""}`, cx: px, cy: py, r: many ? 3 : 5,
                               "data-index": index }, svg);
    el("title", {}, dot, `point ${index}${p.id ? ` (${p.id})` : ""}: ${describe(p)} — right-click to remove`);
    dot.addEventListener("contextmenu", (event) => {
      event.preventDefault();
      state.points.splice(i, 1);
      markStale();
      renderTable();
      draw();
    });
    if (!many) {
      el("text", { class: "point-label", x: px + 7, y: py - 5 }, svg, pointLabel(index));
      if (soc.has(index) && !state.stale) el("text", { class: "soc-label", x: px + 7, y: py + 10 }, svg, pct(soc.get(index)));
    }
  });
  const size = 7;
  const baseMark = el("rect", { class: `base${state.bad.has(0) ? " bad" : ""}`, x: bx - size, y: by - size,
                                width: 2 * size, height: 2 * size, "data-index": 0 }, svg);
  el("title", {}, baseMark, `base station: ${describe(state.base)}`);
  el("text", { class: "point-label", x: bx + 10, y: by + 16 }, svg, "base");

  // scale bar
  const bar = niceStep(state.view.half);
  const sb = el("g", { class: "scalebar" }, svg);
  el("line", { x1: 16, y1: h - 24, x2: 16 + bar * k, y2: h - 24 }, sb);
  el("text", { x: 16, y: h - 30 }, sb, fmtDist(bar));
  if (state.points.length === 0) {
    el("text", { class: "empty-hint", x: w / 2, y: 30, "text-anchor": "middle" }, svg,
       "click to add task points around the base");
  }
}

function describe(p) {
  return state.mode === "xy" ? `x ${p.x} m, y ${p.y} m` : `lat ${p.lat}, lon ${p.lon}`;
}

// --- tables ---

function renderTable() {
  const tbody = document.querySelector("#points tbody");
  tbody.replaceChildren();
  const [a, b] = state.mode === "xy" ? ["x", "y"] : ["lat", "lon"];
  $("col-a").textContent = state.mode === "xy" ? "x (m)" : "lat (°)";
  $("col-b").textContent = state.mode === "xy" ? "y (m)" : "lon (°)";
  $("point-count").textContent = String(state.points.length);
  const rows = [state.base, ...state.points];
  rows.forEach((p, index) => {
    const tr = document.createElement("tr");
    if (index === 0) tr.className = "base-row";
    if (state.bad.has(index)) tr.classList.add("bad");
    const cell = (child) => { const td = document.createElement("td"); if (child) td.append(child); tr.append(td); return td; };
    cell(document.createTextNode(index === 0 ? "base" : String(index)));
    if (index === 0) cell(null);
    else {
      const id = document.createElement("input");
      id.value = p.id || "";
      id.placeholder = "—";
      id.addEventListener("change", () => { p.id = id.value.trim() || undefined; markStale(); draw(); });
      cell(id);
    }
    for (const key of [a, b]) {
      const input = document.createElement("input");
      input.value = String(p[key]);
      input.addEventListener("change", () => {
        const value = Number(input.value.trim());
        if (input.value.trim() === "" || !Number.isFinite(value)) { input.classList.add("invalid"); return; }
        input.classList.remove("invalid");
        p[key] = value;
        markStale();
        draw();
      });
      cell(input);
    }
    if (index === 0) cell(null);
    else {
      const remove = document.createElement("button");
      remove.type = "button";
      remove.textContent = "×";
      remove.title = "remove this point";
      remove.addEventListener("click", () => { state.points.splice(index - 1, 1); markStale(); renderTable(); draw(); });
      cell(remove);
    }
    tbody.append(tr);
  });
}

function renderResults() {
  const r = state.result;
  const results = $("results");
  results.dataset.trips = String(r.trips.length);
  const summary = $("summary");
  summary.replaceChildren();
  const dl = document.createElement("dl");
  const item = (label, value, title = "") => {
    const div = document.createElement("div");
    const dt = document.createElement("dt"); dt.textContent = label;
    const dd = document.createElement("dd"); dd.textContent = value;
    if (title) div.title = title;
    div.append(dt, dd); dl.append(div);
  };
  item("mission time", fmtTime(r.mission_time_s), `${r.mission_time_s.toFixed(1)} s`);
  item("flight", fmtTime(r.flight_time_s), `${r.flight_time_s.toFixed(1)} s`);
  item("hover charging", fmtTime(r.hover_charge_time_s), "hover before each departure after the first");
  item("final recharge", fmtTime(r.final_recharge_s), r.final_recharge_s > 0 && !state.solvedRequest.recharge_after_last_trip
    ? "after landing; not counted in the mission" : "");
  item("distance", fmtDist(r.distance_m));
  item("trips", String(r.trips.length));
  const d = r.decoding || {};
  item("decoding", `${d.strategy || "?"}${d.width ? ` ×${d.width}` : ""}${d.refined ? " + refine" : ""}`);
  item("compute", `${(d.compute_ms ?? 0).toFixed(1)} ms`, d.budget_ms ? `budget ${d.budget_ms} ms` : "");
  item("model", (r.model && r.model.name) || "?", (r.model && r.model.version) || "");
  summary.append(dl);
  if (d.fallback) {
    const note = document.createElement("p");
    note.className = "note";
    note.textContent = `classical fallback: ${d.fallback_reason || "the learned policy was not used"}`;
    summary.append(note);
  }
  document.querySelectorAll("#downloads button").forEach((b) => { b.disabled = false; });
  const origin = state.solvedRequest.origin;
  $("download-status").textContent = state.mode === "xy" && !origin
    ? "set the base position (WGS84) to export geographic files" : "";

  const trips = $("trips");
  trips.replaceChildren();
  const table = document.createElement("table");
  const head = document.createElement("tr");
  for (const label of ["trip / leg", "points", "distance", "flight", "SOC depart", "SOC arrive", "harvested", "hover charge"]) {
    const th = document.createElement("th"); th.textContent = label; head.append(th);
  }
  table.append(head);
  const td = (tr, text, cls = "") => { const c = document.createElement("td"); c.textContent = text; if (cls) c.className = cls; tr.append(c); return c; };
  const showLegs = r.legs.length <= 120;
  let legIndex = 0;
  r.trips.forEach((trip, t) => {
    const tr = document.createElement("tr");
    tr.className = "trip-row";
    const first = td(tr, "");
    const sw = document.createElement("span"); sw.className = "swatch"; sw.style.background = tripColour(t);
    first.append(sw, document.createTextNode(`trip ${t + 1}`));
    td(tr, trip.points.map(pointLabel).join(" → "), "pts");
    td(tr, fmtDist(trip.distance_m));
    td(tr, fmtTime(trip.flight_s));
    td(tr, pct(1));
    td(tr, pct(trip.soc_at_return));
    td(tr, "");
    td(tr, fmtTime(trip.hover_charge_s));
    table.append(tr);
    const legRows = [];
    for (let j = 0; j <= trip.points.length; j++, legIndex++) {
      const leg = r.legs[legIndex];
      const lr = document.createElement("tr");
      lr.className = "leg-row";
      const name = (i) => (i === 0 ? "base" : pointLabel(i));
      td(lr, `  ${name(leg.from)} → ${name(leg.to)}`);
      td(lr, "", "pts");
      td(lr, fmtDist(leg.distance_m));
      td(lr, fmtTime(leg.flight_s));
      td(lr, pct(leg.soc_depart));
      td(lr, pct(leg.soc_arrive));
      td(lr, leg.harvested_j > 0 ? `${(leg.harvested_j / 1000).toFixed(1)} kJ` : "");
      td(lr, "");
      if (!showLegs) lr.hidden = true;
      legRows.push(lr);
      table.append(lr);
    }
    const hr = document.createElement("tr");
    hr.className = "hover-row";
    const last = t === r.trips.length - 1;
    const counted = !last || state.solvedRequest.recharge_after_last_trip;
    td(hr, "  hover at base");
    td(hr, last ? (counted ? "final recharge (counted)" : "final recharge after the mission (not counted)")
                : `to full before trip ${t + 2}`, "pts");
    for (let j = 0; j < 5; j++) td(hr, "");
    td(hr, fmtTime(trip.hover_charge_s));
    if (!showLegs) hr.hidden = true;
    legRows.push(hr);
    table.append(hr);
    first.addEventListener("click", () => legRows.forEach((row) => { row.hidden = !row.hidden; }));
  });
  trips.append(table);
}

// --- interaction ---

function fitView() {
  const all = [state.base, ...state.points].map(toLocal);
  const xs = all.map((q) => q.x), ys = all.map((q) => q.y);
  const minX = Math.min(...xs), maxX = Math.max(...xs), minY = Math.min(...ys), maxY = Math.max(...ys);
  state.view.cx = (minX + maxX) / 2;
  state.view.cy = (minY + maxY) / 2;
  state.view.half = Math.max(500, 0.58 * Math.max(maxX - minX, maxY - minY));
  draw();
}

function switchMode(mode) {
  if (mode === state.mode) return;
  let origin;
  try {
    origin = readOrigin();
  } catch (err) {
    setStatus(err.message, "error");
  }
  const radios = document.querySelectorAll("input[name=mode]");
  if (mode === "latlon") {
    if (!origin) {
      setStatus("set the base position (WGS84 lat, lon) first: lat/lon points are placed around it", "error");
      radios.forEach((r) => { r.checked = r.value === state.mode; });
      return;
    }
    const local = state.points.map((p) => ({ x: p.x - state.base.x, y: p.y - state.base.y, id: p.id }));
    state.mode = "latlon";
    state.base = { lat: origin.lat, lon: origin.lon };
    state.points = local.map((q) => ({ ...fromLocal(q), id: q.id }));
  } else {
    const local = state.points.map((p) => ({ ...toLocal(p), id: p.id }));
    $("origin-lat").value = String(state.base.lat);
    $("origin-lon").value = String(state.base.lon);
    state.mode = "xy";
    state.base = { x: 0, y: 0 };
    state.points = local.map((q) => ({ ...fromLocal(q), id: q.id }));
  }
  $("origin-section").hidden = state.mode !== "xy";
  state.view.cx = 0;
  state.view.cy = 0;
  state.result = null;
  state.solvedRequest = null;
  $("results").dataset.trips = "0";
  $("summary").replaceChildren();
  $("trips").replaceChildren();
  document.querySelectorAll("#downloads button").forEach((b) => { b.disabled = true; });
  setStatus("");
  renderTable();
  draw();
}

function onMapClick(event) {
  if (event.button !== 0 || event.target.closest(".task")) return;
  const rect = $("map").getBoundingClientRect();
  const q = unproject(event.clientX - rect.left, event.clientY - rect.top);
  const place = document.querySelector("input[name=place]:checked").value;
  if (place === "base") {
    state.base = fromLocal(q);  // points keep their positions
    if (state.mode === "latlon") {  // the display frame is centred on the base: keep the view still
      state.view.cx -= q.x;
      state.view.cy -= q.y;
    }
  } else {
    state.points.push(fromLocal(q));
  }
  markStale();
  renderTable();
  draw();
}

function onWheel(event) {
  event.preventDefault();
  const rect = $("map").getBoundingClientRect();
  const px = event.clientX - rect.left, py = event.clientY - rect.top;
  const before = unproject(px, py);
  state.view.half = Math.min(2e5, Math.max(50, state.view.half * Math.pow(1.15, Math.sign(event.deltaY))));
  const after = unproject(px, py);
  state.view.cx += before.x - after.x;
  state.view.cy += before.y - after.y;
  draw();
}

function addRandom() {
  const n = Math.max(1, Math.min(1000, Math.round(Number($("random-n").value) || 10)));
  const base = toLocal(state.base);
  const spread = state.view.half * 0.8;
  for (let i = 0; i < n; i++) {
    const q = { x: base.x + (Math.random() * 2 - 1) * spread, y: base.y + (Math.random() * 2 - 1) * spread };
    state.points.push(fromLocal(q));
  }
  markStale();
  renderTable();
  draw();
}

function init() {
  $("map").addEventListener("click", onMapClick);
  $("map").addEventListener("wheel", onWheel, { passive: false });
  $("solve").addEventListener("click", solve);
  $("fit").addEventListener("click", fitView);
  $("random").addEventListener("click", addRandom);
  $("clear").addEventListener("click", () => { state.points = []; markStale(); renderTable(); draw(); });
  document.querySelectorAll("input[name=mode]").forEach((r) => r.addEventListener("change", () => switchMode(r.value)));
  document.querySelectorAll("#downloads button").forEach((b) => b.addEventListener("click", () => download(b.dataset.format)));
  document.querySelectorAll("#panel details input, #panel details select, #origin-section input").forEach((input) => {
    input.addEventListener("change", () => { markStale(); draw(); });
  });
  window.addEventListener("resize", draw);
  renderTable();
  draw();
}

init();
