// Go-Zone ground station: draws the mission and polls the run (GET /api/live) every 200 ms.
// Everything comes from this page's own server: no CDN, no network at sea.
"use strict";
const token = new URLSearchParams(location.search).get("token");
let S = null;            // the mission: zones, steps, bathymetry, net (GET /api/static)
const seen = {track: 0, depth: 0, event: 0};
const track = [], depths = [];
let state = null, where = null, ended = false, view = null, bathyLayer = null;

const $ = (id) => document.getElementById(id);

function fit(canvas) {   // metres -> pixels, same scale both ways
  const xs = [], ys = [];
  if (S.bathymetry) { xs.push(S.bathymetry.x[0], S.bathymetry.x.at(-1)); ys.push(S.bathymetry.y[0], S.bathymetry.y.at(-1)); }
  for (const [e, n] of Object.values(S.zones)) { xs.push(e); ys.push(n); }
  if (!xs.length) { xs.push(-10, 10); ys.push(-10, 10); }
  const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  const pad = 20, w = canvas.width - 2 * pad, h = canvas.height - 2 * pad;
  const k = Math.min(w / Math.max(x1 - x0, 1e-6), h / Math.max(y1 - y0, 1e-6));
  const ox = pad + (w - k * (x1 - x0)) / 2, oy = pad + (h - k * (y1 - y0)) / 2;
  return {px: (e) => ox + k * (e - x0), py: (n) => canvas.height - (oy + k * (n - y0)), k};
}

function depthColour(d) {
  if (d === null) return null;
  if (d <= 0) return "#d8c79a";            // land: the same colour as the plots
  const f = Math.max(0, Math.min(1, d / (S.maxDepth || 1)));
  const c = (a, b) => Math.round(a + (b - a) * f);
  return `rgb(${c(198, 8)},${c(232, 69)},${c(255, 148)})`;
}

function drawBathymetry(canvas) {
  const layer = document.createElement("canvas");
  layer.width = canvas.width; layer.height = canvas.height;
  const g = layer.getContext("2d"), B = S.bathymetry;
  if (B) {
    S.maxDepth = Math.max(1e-6, ...B.depths.flat().filter((v) => v !== null));
    const dx = (B.x[1] - B.x[0]) || 1, dy = (B.y[1] - B.y[0]) || 1;
    for (let j = 0; j < B.y.length; j++) for (let i = 0; i < B.x.length; i++) {
      const col = depthColour(B.depths[j][i]);
      if (!col) continue;
      g.fillStyle = col;
      const x = view.px(B.x[i] - dx / 2), y = view.py(B.y[j] + dy / 2);
      g.fillRect(x, y, view.k * dx + 1, view.k * dy + 1);
    }
    g.strokeStyle = "#8338ec"; g.lineWidth = 1.5;
    for (const [level, lines] of Object.entries(S.isobaths)) {
      for (const line of lines) {
        g.beginPath();
        line.forEach(([e, n], i) => (i ? g.lineTo(view.px(e), view.py(n)) : g.moveTo(view.px(e), view.py(n))));
        g.stroke();
      }
      const first = lines[0] && lines[0][0];
      if (first) { g.fillStyle = "#8338ec"; g.fillText(`${level} m`, view.px(first[0]) + 3, view.py(first[1]) - 3); }
    }
  }
  bathyLayer = layer;
}

function drawMap() {
  const canvas = $("map"), g = canvas.getContext("2d");
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (bathyLayer) g.drawImage(bathyLayer, 0, 0);
  const current = state ? state.step : null;
  S.steps.forEach((s, i) => {   // the plan's legs, the current one thicker
    const a = S.zones[s.from], b = S.zones[s.to];
    if (!a || !b) return;
    g.strokeStyle = "#1d3557"; g.lineWidth = (i + 1 === current) ? 4 : 1.5;
    g.setLineDash(s.kind === "leg" ? [] : [6, 4]);
    g.beginPath(); g.moveTo(view.px(a[0]), view.py(a[1])); g.lineTo(view.px(b[0]), view.py(b[1])); g.stroke();
  });
  g.setLineDash([]);
  if (where && where.cells && where.cells.length) {  // the proof's cells: where it can be
    g.fillStyle = "rgba(255, 183, 3, 0.45)";
    const c = where.cell_size, w = Math.max(1, view.k * c);
    for (const [e, n] of where.cells) g.fillRect(view.px(e), view.py(n + c), w, w);
  } else if (where && where.polygon) {  // a box around the step: no proof
    g.fillStyle = "rgba(255, 183, 3, 0.35)"; g.strokeStyle = "#fb8500"; g.lineWidth = 1;
    for (const ring of where.polygon.coordinates) {
      g.beginPath();
      ring.forEach(([e, n], i) => (i ? g.lineTo(view.px(e), view.py(n)) : g.moveTo(view.px(e), view.py(n))));
      g.closePath(); g.fill(); g.stroke();
    }
  }
  g.font = "12px sans-serif";
  const placed = [];
  for (const [z, [e, n]] of Object.entries(S.zones)) {
    const x = view.px(e), y = view.py(n);
    g.fillStyle = "#1d3557"; g.beginPath(); g.arc(x, y, 4, 0, 2 * Math.PI); g.fill();
    let dy = -6;   // labels of coinciding zones do not overwrite each other
    while (placed.some(([px, py]) => Math.abs(px - x) < 30 && Math.abs(py - (y + dy)) < 12)) dy -= 12;
    placed.push([x, y + dy]);
    g.fillText(z, x + 6, y + dy);
  }
  if (track.length) {
    g.strokeStyle = "#d62828"; g.lineWidth = 2; g.beginPath();
    track.forEach(([, e, n], i) => (i ? g.lineTo(view.px(e), view.py(n)) : g.moveTo(view.px(e), view.py(n))));
    g.stroke();
    const [, e, n] = track.at(-1);
    g.fillStyle = "#d62828"; g.beginPath(); g.arc(view.px(e), view.py(n), 5, 0, 2 * Math.PI); g.fill();
  }
}

function drawNet() {   // the step places in order, the token where the marking is
  const places = S.net.places.filter((p) => ["step", "arming", "done", "abort"].includes(p.role));
  const chain = places.filter((p) => p.role !== "abort");
  const abort = places.find((p) => p.role === "abort");
  const perRow = 8, dx = 66, dy = 70, r = 14;
  const rows = Math.ceil(chain.length / perRow);
  const W = perRow * dx + 20, H = rows * dy + 80;
  const marked = (state && state.marking) || {};
  const pos = {};
  chain.forEach((p, i) => { pos[p.id] = [20 + (i % perRow) * dx + r, 30 + Math.floor(i / perRow) * dy]; });
  if (abort) pos[abort.id] = [W / 2, rows * dy + 40];
  let svg = `<svg xmlns="http://www.w3.org/2000/svg" width="${W}" height="${H}" font-size="10">`;
  chain.forEach((p, i) => {
    const [x, y] = pos[p.id];
    if (abort && p.role !== "done") svg += `<line x1="${x}" y1="${y + r}" x2="${pos[abort.id][0]}" y2="${pos[abort.id][1] - r}" stroke="#e6394633" stroke-dasharray="3 3"/>`;
    const next = chain[i + 1];
    if (next) {
      const [x2, y2] = pos[next.id];
      if (y2 === y) {
        svg += `<line x1="${x + r}" y1="${y}" x2="${x2 - r}" y2="${y2}" stroke="#555"/>`;
        svg += `<rect x="${(x + x2) / 2 - 2}" y="${y - 8}" width="4" height="16" fill="#333"/>`;
      } else {   // the chain wraps: down the right side, back along the gap between rows
        const mid = (y + y2) / 2 - 4, right = x + r + 10, left = x2 - r - 10;
        svg += `<polyline points="${x + r},${y} ${right},${y} ${right},${mid} ${left},${mid} ${left},${y2} ${x2 - r},${y2}" fill="none" stroke="#555"/>`;
        svg += `<rect x="${right - 8}" y="${mid - 2}" width="16" height="4" fill="#333"/>`;
      }
    }
  });
  for (const p of places) {
    const [x, y] = pos[p.id];
    const on = marked[p.id] > 0;
    const fill = p.role === "abort" ? "#fde2e4" : p.role === "done" ? "#e0f0e3" : "#fff";
    svg += `<circle class="place${on ? " marked" : ""}" data-place="${p.id}" cx="${x}" cy="${y}" r="${r}" fill="${fill}" stroke="${on ? "#d62828" : "#333"}" stroke-width="${on ? 3 : 1}"/>`;
    if (on) svg += `<circle class="token" cx="${x}" cy="${y}" r="5" fill="#111"/>`;
    const label = p.role === "step" || p.role === "arming" ? `${p.step}${p.role === "arming" ? "a" : ""} ${p.source}→${p.target}` : p.role;
    svg += `<text x="${x}" y="${y + r + 12}" text-anchor="middle">${label}</text>`;
  }
  $("net").innerHTML = svg + "</svg>";
}

function drawDepth() {
  const canvas = $("depth"), g = canvas.getContext("2d");
  g.clearRect(0, 0, canvas.width, canvas.height);
  if (!depths.length) return;
  const pts = depths.slice(-3000);
  const t0 = pts[0][0], t1 = Math.max(pts.at(-1)[0], t0 + 1);
  const until = state && state.until;
  const wait = until && until.crosses !== undefined ? until.crosses : null;
  const dmax = Math.max(...pts.map((p) => p[1]), wait || 0) * 1.1 || 1;
  const X = (t) => 30 + (canvas.width - 40) * (t - t0) / (t1 - t0);
  const Y = (d) => 10 + (canvas.height - 30) * d / dmax;     // depth down
  g.fillStyle = "#555"; g.font = "10px sans-serif";
  g.fillText("0 m", 2, Y(0) + 4); g.fillText(`${dmax.toFixed(1)} m`, 2, Y(dmax));
  g.fillText(`${t0.toFixed(0)} s`, 30, canvas.height - 4); g.fillText(`${t1.toFixed(0)} s`, canvas.width - 50, canvas.height - 4);
  g.strokeStyle = "#1d3557"; g.lineWidth = 1.2; g.beginPath();
  pts.forEach(([t, d], i) => (i ? g.lineTo(X(t), Y(d)) : g.moveTo(X(t), Y(d))));
  g.stroke();
  if (wait !== null) {   // the isobath the step waits for
    g.strokeStyle = "#8338ec"; g.setLineDash([5, 4]); g.beginPath();
    g.moveTo(X(t0), Y(wait)); g.lineTo(X(t1), Y(wait)); g.stroke(); g.setLineDash([]);
    g.fillStyle = "#8338ec"; g.fillText(`isobath ${wait} m${until.going ? " going " + until.going : ""}`, X(t0) + 4, Y(wait) - 4);
  }
}

function untilText(u) {
  if (!u) return "";
  if (u.crosses !== undefined) return `until the ${u.crosses} m isobath${u.going ? " going " + u.going : ""}`;
  if (u.elapsed !== undefined) return `for ${u.elapsed} s`;
  if (u.elapsed_as) return `as long as ${u.elapsed_as.join(" → ")}`;
  return "";
}

function showState() {
  if (!state) return;
  const st = $("status");
  st.textContent = state.status + (state.abort_reason ? ` (${state.abort_reason})` : "");
  st.className = "badge " + state.status;
  const el = $("step");
  el.dataset.step = state.step === null ? "" : String(state.step);
  el.textContent = state.step === null ? state.place
    : `step ${state.step}/${S.steps.length}: ${state.from} → ${state.to}` + (state.heading !== null ? `, heading ${state.heading.toFixed(0)}°` : "");
  $("waits").textContent = untilText(state.until);
  $("clock").textContent = `mission time ${state.time.toFixed(1)} s`;
}

function addEvents(events) {
  for (const e of events) {
    if (e.kind === "fire") {
      const li = document.createElement("li");
      li.textContent = `${(e.time ?? 0).toFixed(1)} s  ${e.transition} → ${e.to}`;
      $("firings").prepend(li);
    } else if (e.kind !== "end") {
      const list = $("alarms");
      const none = list.querySelector(".none");
      if (none) none.remove();
      const li = document.createElement("li");
      li.textContent = `${e.t === null ? "" : e.t.toFixed(1) + " s: "}${e.kind}: ${e.message}`;
      list.prepend(li);
    }
  }
}

async function poll() {
  try {
    const r = await fetch(`/api/live?track=${seen.track}&depth=${seen.depth}&event=${seen.event}`, {cache: "no-store"});
    const d = await r.json();
    track.push(...d.track); depths.push(...d.depths);
    seen.track = d.track_total; seen.depth = d.depth_total; seen.event = d.event_total;
    const before = JSON.stringify(state && state.marking);
    if (d.state) state = d.state;
    where = d.where || where;
    addEvents(d.events);
    showState();
    if (JSON.stringify(state && state.marking) !== before) drawNet();
    drawMap(); drawDepth();
    $("abort").disabled = !token || d.ended;
    if (d.ended && !ended) {
      ended = true;
      $("end").hidden = false;
      $("report").textContent = JSON.stringify(d.report, null, 1);
      const link = $("log-link");
      if (d.log) link.href = d.log; else link.hidden = true;
    }
  } catch (err) {
    $("message").textContent = `station: ${err}`;
  }
  if (!ended) setTimeout(poll, 200);
}

async function abort() {
  $("confirm").hidden = true;
  const r = await fetch("/abort", {method: "POST", headers: {"Content-Type": "application/json", "X-Gozone-Token": token || ""}, body: JSON.stringify({token})});
  const d = await r.json();
  $("message").textContent = d.accepted ? "abort sent: the net aborts at the next observation" : `abort refused: ${d.error}`;
}

async function start() {
  S = await (await fetch("/api/static")).json();
  $("mission").textContent = `Go-Zone: ${S.name} — ${S.query}`;
  view = fit($("map"));
  drawBathymetry($("map"));
  drawNet();
  $("abort").addEventListener("click", () => { $("confirm").hidden = false; });
  $("cancel-abort").addEventListener("click", () => { $("confirm").hidden = true; });
  $("confirm-abort").addEventListener("click", abort);
  if (!token) $("message").textContent = "read-only: open the URL with ?token=T to be able to abort";
  poll();
}
start();
