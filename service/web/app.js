// uav-route mission map: no external assets. Posts to POST /route, downloads from POST /web/export
// (the routes shown, re-checked and rendered: a fleet's GeoJSON, or one UAV's .plan / .waypoints).
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const EARTH_R = 6371008.8; // display-only projection; the server projects exactly
const PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                 "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#393b79", "#ad494a"];
const UAV_FIELDS = ["speed_mps", "battery_wh", "soc_min"];
const CHARGER_FIELDS = ["tx_power_dbw", "tx_gain_dbi", "rx_gain_dbi", "frequency_hz", "rf_dc_efficiency",
                        "activation_power_dbw", "hover_height_m", "max_charge_power_w"];
const EXPORT_NAMES = { geojson: "route.geojson", plan: "route.plan", wpl: "route.waypoints" };
const FLEET_EXPORT_NAMES = { geojson: () => "fleet.geojson",
  plan: (uav) => `${uav}.plan`, wpl: (uav) => `${uav}.waypoints` };
const TIMELINE_KINDS = ["flight", "charge", "wait"];

const $ = (id) => document.getElementById(id);
const state = {
  mode: "xy",                 // "xy": {x, y} metres; "latlon": {lat, lon} degrees
  base: { x: 0, y: 0 },
  points: [],                 // [{x, y, id} | {lat, lon, id}]
  view: { cx: 0, cy: 0, half: 8000 },  // map centre and half-extent, metres (local frame)
  result: null,               // the last POST /route body (a FleetResponse when it has `fleet`)
  solvedRequest: null,        // the request that produced it
  stale: false,
  bad: new Set(),             // route indices named by the last error
};
window.uavRoute = state;      // for debugging and the browser test

function tripColour(k) {
  return k < PALETTE.length ? PALETTE[k] : `hsl(${(k * 137.508) % 360}, 65%, 45%)`;
}

const uavColour = tripColour;  // a fleet: one colour per UAV (request order), for its trips and points
const isFleet = (result) => !!result && Array.isArray(result.fleet);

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

function readInteger(id, lo, hi) {
  const el = $(id);
  const text = el.value.trim();
  const value = Number(text);
  el.classList.remove("invalid");
  if (text === "" || !Number.isInteger(value) || value < lo || value > hi) {
    el.classList.add("invalid");
    throw new Error(`${id.replace("fleet-", "")}: a whole number from ${lo} to ${hi} is required`);
  }
  return value;
}

function fleetSize() {
  return readInteger("fleet-uavs", 1, 100);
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
  const k = fleetSize();
  if (k > 1) {  // a fleet (docs/API.md "Fleets"): `uavs` in place of `uav`, and the base's pads
    const uav = request.uav;
    delete request.uav;
    request.uavs = Array.from({ length: k }, (_, u) => ({ id: `uav-${u + 1}`, ...uav }));
    request.pads = readInteger("fleet-pads", 1, 1000);
    request.objective = $("fleet-objective").value;
  }
  return request;
}

function syncFleetInputs() {
  let k = 1;
  try { k = fleetSize(); } catch (err) { k = 1; }
  $("fleet-pads").disabled = k <= 1;
  $("fleet-objective").disabled = k <= 1;
  $("fleet-hint").hidden = k <= 1;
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
    if (isFleet(state.result)) {
      const r = state.result;
      const trips = r.fleet.reduce((n, u) => n + u.trips.length, 0);
      setStatus(`solved: ${r.fleet.length} UAVs, ${trips} trip(s), makespan ${fmtTime(r.makespan_s)} `
        + `in ${ms.toFixed(0)} ms round trip`, "ok");
    } else {
      setStatus(`solved: ${state.result.trips.length} trip(s) in ${ms.toFixed(0)} ms round trip`, "ok");
    }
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
  // POST /web/export re-checks the routes shown and renders them (no new plan: the file matches the
  // map); a fleet's GeoJSON covers every UAV, its .plan / .waypoints are the chosen UAV's mission.
  const fleet = isFleet(state.result);
  const uav = $("export-uav").value;
  const body = fleet
    ? { request: state.solvedRequest, routes: state.result.fleet.map((u) => u.route), uav_id: uav }
    : { request: state.solvedRequest, route: state.result.route,
        decoding: state.result.decoding, model: state.result.model };
  const name = fleet ? FLEET_EXPORT_NAMES[format](uav) : EXPORT_NAMES[format];
  try {
    const response = await fetch(`/web/export?format=${format}`, {
      method: "POST", headers: authHeaders(), body: JSON.stringify(body) });
    if (!response.ok) {
      status.textContent = (await errorText(response)).text;
      return;
    }
    const blob = await response.blob();
    saveBlob(blob, name);
    status.textContent = `${name}: ${blob.size} bytes`;
  } catch (err) {
    status.textContent = `export failed: ${err.message}`;
  }
}

function saveBlob(blob, name) {
  const url = URL.createObjectURL(blob);
  const link = document.createElement("a");
  link.href = url;
  link.download = name;
  document.body.appendChild(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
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
    const reach = (isFleet(state.result)
      ? Math.max(0, ...state.result.fleet.map((u) => u.max_trip_distance_m || 0))
      : state.result.max_trip_distance_m) / 2;
    el("circle", { class: "reach", cx: bx, cy: by, r: reach * k }, svg);
    el("text", { class: "reach-label", x: bx + 4, y: by - reach * k - 4 }, svg, `reach ${fmtDist(reach)} (one trip out and back)`);
  }

  // trips
  const soc = new Map();
  const servedBy = new Map();  // a fleet: point index -> [UAV index, trip]
  const drawTrip = (trip, colour, attrs, title) => {
    const nodes = [state.base, ...state.points];
    const seq = [0, ...trip.points, 0].map((i) => project(toLocal(nodes[i])));
    const line = el("polyline", { class: `trip${state.stale ? " stale" : ""}`, ...attrs, stroke: colour,
                                  points: seq.map(([x, y]) => `${x.toFixed(1)},${y.toFixed(1)}`).join(" ") }, svg);
    el("title", {}, line, title);
    for (let j = 0; j + 1 < seq.length; j++) {  // a direction arrow at each leg's midpoint
      const [x1, y1] = seq[j], [x2, y2] = seq[j + 1];
      if (Math.hypot(x2 - x1, y2 - y1) < 24) continue;
      const angle = (Math.atan2(y2 - y1, x2 - x1) * 180) / Math.PI;
      el("path", { class: `arrow${state.stale ? " stale" : ""}`, d: "M -6 -4.5 L 6 0 L -6 4.5 z", fill: colour,
                   transform: `translate(${((x1 + x2) / 2).toFixed(1)},${((y1 + y2) / 2).toFixed(1)}) rotate(${angle.toFixed(1)})` }, svg);
    }
  };
  const tripText = (trip) => `${trip.points.length} point(s), ${fmtDist(trip.distance_m)}, `
    + `SOC at return ${pct(trip.soc_at_return)}, hover charge ${fmtTime(trip.hover_charge_s)}`;
  const routeFits = (route) => route.every((i) => i >= 0 && i <= state.points.length);
  if (isFleet(state.result)) {
    state.result.fleet.forEach((u, k) => {
      if (!routeFits(u.route)) return;  // a start (-1) or a charging site: not drawn by this page
      const colour = uavColour(k);
      u.trips.forEach((trip, t) => {
        drawTrip(trip, colour, { "data-uav": u.uav, "data-trip": t },
                 `${u.uav}, trip ${t + 1} of ${u.trips.length}: ${tripText(trip)}`
                 + (trip.wait_s > 0 ? `, then waits ${fmtTime(trip.wait_s)} for a pad` : ""));
        for (const i of trip.points) servedBy.set(i, [k, t]);
      });
      for (const leg of u.legs) if (leg.to > 0) soc.set(leg.to, leg.soc_arrive);
    });
  } else if (state.result) {
    const routeOk = state.result.route.every((i) => i <= state.points.length);
    state.result.trips.forEach((trip, t) => {
      if (!routeOk) return;
      drawTrip(trip, tripColour(t), { "data-trip": t }, `trip ${t + 1}: ${tripText(trip)}`);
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
    let servedText = "";
    if (servedBy.has(index) && !state.stale) {  // a fleet: the dot's ring in the colour of the UAV serving it
      const [k, t] = servedBy.get(index);
      const u = state.result.fleet[k];
      dot.setAttribute("data-uav", u.uav);
      dot.setAttribute("data-trip", String(t));
      dot.classList.add("served");
      if (!state.bad.has(index)) dot.style.stroke = uavColour(k);
      servedText = `, served by ${u.uav} (trip ${t + 1})`;
    }
    el("title", {}, dot, `point ${index}${p.id ? ` (${p.id})` : ""}: ${describe(p)}${servedText} — right-click to remove`);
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
  if (isFleet(state.result)) {  // a legend: one swatch per UAV
    const legend = el("g", { class: "legend" }, svg);
    const rows = state.result.fleet.slice(0, 24);
    el("rect", { class: "legend-box", x: w - 130, y: 8, width: 122, height: 10 + 16 * rows.length, rx: 4 }, legend);
    rows.forEach((u, k) => {
      el("rect", { x: w - 122, y: 15 + 16 * k, width: 12, height: 12, rx: 2, fill: uavColour(k) }, legend);
      el("text", { x: w - 104, y: 25 + 16 * k }, legend, `${u.uav}: ${u.trips.length} trip(s)`);
    });
  }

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

function summaryList() {
  const dl = document.createElement("dl");
  const item = (label, value, title = "") => {
    const div = document.createElement("div");
    const dt = document.createElement("dt"); dt.textContent = label;
    const dd = document.createElement("dd"); dd.textContent = value;
    if (title) div.title = title;
    div.append(dt, dd); dl.append(div);
  };
  return [dl, item];
}

function decodingItems(item, r) {
  const d = r.decoding || {};
  item("decoding", `${d.strategy || "?"}${d.width ? ` ×${d.width}` : ""}${d.refined ? " + refine" : ""}`);
  item("compute", `${(d.compute_ms ?? 0).toFixed(1)} ms`, d.budget_ms ? `budget ${d.budget_ms} ms` : "");
  item("model", (r.model && r.model.name) || "?", (r.model && r.model.version) || "");
  return d;
}

function fallbackNote(d) {
  const note = document.createElement("p");
  note.className = "note";
  note.textContent = `classical fallback: ${d.fallback_reason || "the learned policy was not used"}`;
  return note;
}

function setDownloads(fleet) {
  document.querySelectorAll("#downloads button").forEach((b) => { b.disabled = false; });
  const pick = $("export-uav");
  pick.replaceChildren(...(fleet ? state.result.fleet : []).map((u) => {
    const option = document.createElement("option");
    option.value = option.textContent = u.uav;
    return option;
  }));
  pick.hidden = !fleet;
  const origin = state.solvedRequest.origin;
  $("download-status").textContent = state.mode === "xy" && !origin
    ? "set the base position (WGS84) to export geographic files" : "";
}

function clearResults() {
  const results = $("results");
  results.dataset.trips = "0";
  results.dataset.uavs = "0";
  $("summary").replaceChildren();
  $("trips").replaceChildren();
  $("timeline-wrap").replaceChildren();
  $("timeline-wrap").hidden = true;
  document.querySelectorAll("#downloads button").forEach((b) => { b.disabled = true; });
  $("export-uav").hidden = true;
}

function renderResults() {
  const r = state.result;
  if (isFleet(r)) {
    renderFleetResults();
    return;
  }
  const results = $("results");
  results.dataset.trips = String(r.trips.length);
  results.dataset.uavs = "1";
  $("timeline-wrap").replaceChildren();
  $("timeline-wrap").hidden = true;
  const summary = $("summary");
  summary.replaceChildren();
  const [dl, item] = summaryList();
  item("mission time", fmtTime(r.mission_time_s), `${r.mission_time_s.toFixed(1)} s`);
  item("flight", fmtTime(r.flight_time_s), `${r.flight_time_s.toFixed(1)} s`);
  item("hover charging", fmtTime(r.hover_charge_time_s), "hover before each departure after the first");
  item("final recharge", fmtTime(r.final_recharge_s), r.final_recharge_s > 0 && !state.solvedRequest.recharge_after_last_trip
    ? "after landing; not counted in the mission" : "");
  item("distance", fmtDist(r.distance_m));
  item("trips", String(r.trips.length));
  const d = decodingItems(item, r);
  summary.append(dl);
  if (d.fallback) summary.append(fallbackNote(d));
  setDownloads(false);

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

function renderFleetResults() {
  const r = state.result;
  const results = $("results");
  const nTrips = r.fleet.reduce((n, u) => n + u.trips.length, 0);
  results.dataset.trips = String(nTrips);
  results.dataset.uavs = String(r.fleet.length);
  const summary = $("summary");
  summary.replaceChildren();
  const [dl, item] = summaryList();
  item("makespan", fmtTime(r.makespan_s), `${r.makespan_s.toFixed(1)} s: when the last UAV finishes`);
  item("total time", fmtTime(r.total_time_s), `${r.total_time_s.toFixed(1)} s: every UAV's finish time, summed`);
  item("flight", fmtTime(r.flight_time_s), `${r.flight_time_s.toFixed(1)} s, all UAVs`);
  const waited = r.fleet.reduce((s, u) => s + (u.wait_s || 0), 0);
  item("pad waits", fmtTime(waited), "time landed waiting for a free pad, all UAVs");
  item("UAVs", String(r.fleet.length));
  item("pads", String(r.pads));
  item("trips", String(nTrips));
  item("objective", r.objective === "total_time" ? "total time" : r.objective || "?");
  const d = decodingItems(item, r);
  summary.append(dl);
  if (d.fallback) summary.append(fallbackNote(d));
  setDownloads(true);
  renderTimeline();

  const trips = $("trips");
  trips.replaceChildren();
  const table = document.createElement("table");
  table.className = "fleet";
  const head = document.createElement("tr");
  for (const label of ["UAV / trip", "points", "distance", "flight", "SOC at return", "hover charge",
                       "pad wait", "charge starts", "finish"]) {
    const th = document.createElement("th"); th.textContent = label; head.append(th);
  }
  table.append(head);
  const td = (tr, text, cls = "") => { const c = document.createElement("td"); c.textContent = text; if (cls) c.className = cls; tr.append(c); return c; };
  const showTrips = nTrips <= 60;
  r.fleet.forEach((u, k) => {
    const tr = document.createElement("tr");
    tr.className = "uav-row";
    tr.dataset.uav = u.uav;
    const first = td(tr, "");
    const sw = document.createElement("span"); sw.className = "swatch"; sw.style.background = uavColour(k);
    first.append(sw, document.createTextNode(u.uav));
    const nPoints = u.trips.reduce((n, t) => n + t.points.length, 0);
    td(tr, `${u.trips.length} trip(s), ${nPoints} point(s)`, "pts");
    td(tr, fmtDist(u.distance_m));
    td(tr, fmtTime(u.flight_time_s));
    td(tr, "");
    td(tr, fmtTime(u.hover_charge_time_s));
    td(tr, fmtTime(u.wait_s));
    td(tr, "");
    td(tr, fmtTime(u.finish_s)).title = `${u.finish_s.toFixed(1)} s on the fleet clock`;
    table.append(tr);
    const tripRows = [];
    u.trips.forEach((trip, t) => {
      const row = document.createElement("tr");
      row.className = "fleet-trip-row";
      row.dataset.uav = u.uav;
      td(row, `  trip ${t + 1}`);
      td(row, trip.points.map(pointLabel).join(" → "), "pts");
      td(row, fmtDist(trip.distance_m));
      td(row, fmtTime(trip.flight_s));
      td(row, pct(trip.soc_at_return));
      td(row, fmtTime(trip.hover_charge_s));
      td(row, trip.wait_s > 0 ? fmtTime(trip.wait_s) : "");
      td(row, trip.charge_start_s == null ? "" : fmtTime(trip.charge_start_s));
      td(row, "");
      if (!showTrips) row.hidden = true;
      tripRows.push(row);
      table.append(row);
    });
    first.addEventListener("click", () => tripRows.forEach((row) => { row.hidden = !row.hidden; }));
  });
  trips.append(table);
}

function renderTimeline() {
  // A Gantt chart of r.timeline: one row per UAV, one rect per stretch, x and width in proportion to time.
  const r = state.result;
  const wrap = $("timeline-wrap");
  wrap.replaceChildren();
  wrap.hidden = false;
  const heading = document.createElement("h2");
  heading.textContent = "Timeline ";
  const sub = document.createElement("span");
  sub.className = "sub";
  sub.textContent = `${r.fleet.length} UAVs, ${r.pads} pad(s) at the base; hover a bar for its times`;
  heading.append(sub);
  wrap.append(heading);
  const labelW = 64, rowH = 16, gap = 6, top = 4, axisH = 22, right = 14;
  const W = Math.max(480, (wrap.clientWidth || $("results").clientWidth || 900) - 4);
  const plotW = W - labelW - right;
  const H = top + r.fleet.length * (rowH + gap) + axisH;
  const end = Math.max(r.makespan_s, ...r.timeline.map((e) => e.end_s), 1e-9);
  const sx = plotW / end;
  const svg = el("svg", { id: "timeline", width: W, height: H, viewBox: `0 0 ${W} ${H}`,
                          "data-scale": String(sx), "aria-label": "fleet timeline" });
  wrap.append(svg);
  const rowOf = new Map(r.fleet.map((u, k) => [u.uav, k]));
  const y = (k) => top + k * (rowH + gap);
  // axis in minutes
  const axis = el("g", { class: "axis" }, svg);
  const minutes = end / 60;
  const step = niceStep(minutes);
  const yAxis = top + r.fleet.length * (rowH + gap);
  for (let m = 0; m <= minutes + 1e-9; m += step) {
    const x = labelW + m * 60 * sx;
    el("line", { x1: x, y1: top - 2, x2: x, y2: yAxis + 3 }, axis);
    el("text", { x, y: yAxis + 15, "text-anchor": "middle" }, axis, `${+m.toFixed(2)}`);
  }
  el("text", { class: "unit", x: W - 2, y: yAxis + 15, "text-anchor": "end" }, axis, "min");
  r.fleet.forEach((u, k) => {
    el("text", { class: "uav-label", x: labelW - 6, y: y(k) + rowH - 4, "text-anchor": "end" }, svg, u.uav);
    el("line", { class: "row-line", x1: labelW, y1: y(k) + rowH / 2, x2: labelW + u.finish_s * sx, y2: y(k) + rowH / 2 }, svg);
  });
  for (const e of r.timeline) {
    const k = rowOf.get(e.uav);
    if (k === undefined) continue;
    const kind = TIMELINE_KINDS.includes(e.kind) ? e.kind : "other";
    const inset = kind === "flight" ? 0 : 3;
    const rect = el("rect", { class: kind, x: (labelW + e.start_s * sx).toFixed(3), y: y(k) + inset,
                              width: ((e.end_s - e.start_s) * sx).toFixed(3), height: rowH - 2 * inset,
                              "data-uav": e.uav, "data-kind": e.kind, "data-trip": e.trip,
                              "data-start": e.start_s, "data-end": e.end_s }, svg);
    if (kind !== "wait") rect.setAttribute("fill", uavColour(k));
    const trip = () => document.querySelectorAll(`#map polyline.trip[data-uav="${CSS.escape(e.uav)}"][data-trip="${e.trip}"]`);
    rect.addEventListener("mouseenter", () => trip().forEach((line) => line.classList.add("hl")));
    rect.addEventListener("mouseleave", () => trip().forEach((line) => line.classList.remove("hl")));
    const what = e.kind === "flight" ? `trip ${e.trip + 1}`
      : e.kind === "charge" ? `charges after trip ${e.trip + 1}` : `waits for a pad after trip ${e.trip + 1}`;
    const where = [e.site ? `at ${e.site}` : "", e.pad == null ? "" : `pad ${e.pad + 1}`].filter(Boolean).join(", ");
    el("title", {}, rect, `${e.uav} ${e.kind}: ${what}${where ? ` (${where})` : ""}\n`
      + `${fmtTime(e.start_s)} → ${fmtTime(e.end_s)} (${fmtTime(e.end_s - e.start_s)})`);
  }
  const legend = document.createElement("p");
  legend.className = "hint timeline-legend";
  for (const [cls, text] of [["flight", "flight"], ["charge", "charging on a pad"], ["wait", "landed, waiting for a pad"]]) {
    const sw = document.createElement("span");
    sw.className = `swatch ${cls}`;
    legend.append(sw, document.createTextNode(`${text}   `));
  }
  wrap.append(legend);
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
  clearResults();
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
  $("fleet-uavs").addEventListener("input", syncFleetInputs);
  window.addEventListener("resize", () => { draw(); if (isFleet(state.result)) renderTimeline(); });
  syncFleetInputs();
  renderTable();
  draw();
}

init();
