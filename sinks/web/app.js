// SPDX-License-Identifier: Apache-2.0
// The live view: keeps the last few seconds of each site's measured acceleration and of the
// forecasts (drawn at the time they are for, so they run ahead of the measurement), and draws
// them on the canvas. window.takensView holds the counts the browser test reads.
"use strict";
const WINDOW_S = 4;          // seconds of history drawn
const KEEP = 2000;           // points kept per site and kind
const COLORS = ["#d62728", "#2ca02c", "#1f77b4"];
const view = window.takensView = {
  events: 0, forecasts: 0, opens: 0, reconnects: 0, open: false, lastT: null, sites: [],
  devices: [], awayBands: [], drawn: 0, method: null, trust: null, restarts: [], recent: {},
};
const RECENT_S = 4;          // the per-site score's window, seconds
const data = {};             // site -> {measured: [[t, ax, ay, az]], forecast: [[t, ...]]}
let latest = null;           // the last forecast event
let latencies = [];
let ages = [];
let dirty = true;
let awaySince = null;        // t_s when a device went away (null: all connected)
let bandOpen = false;        // the last band ends at the first forecast after the device is back

const $ = (id) => document.getElementById(id);
const fmt = (v, d = 3) => (v === null || v === undefined ? "–" : Number(v).toPrecision(d));

function reset() {
  for (const k of Object.keys(data)) delete data[k];
  view.awayBands = [];
  view.restarts = [];
  latencies = [];
}

// Per site over the last RECENT_S seconds: the mean squared error (per axis) of each forecast
// against the frame measured at the time it was for, and of holding (the frame at the forecast's
// origin) against the same frame: the error at the horizon, where the header's score is the
// mean over 1..horizon since the start.
function recentScore(d, horizon_s, tNow) {
  let model = 0, hold = 0, n = 0;
  const byT = new Map(d.measured.map((p) => [p[0].toFixed(4), p]));
  for (const f of d.forecast) {
    if (f[0] < tNow - RECENT_S || f[0] > tNow) continue;
    const m = byT.get(f[0].toFixed(4)), o = byT.get((f[0] - horizon_s).toFixed(4));
    if (!m || !o) continue;
    for (let k = 1; k <= 3; ++k) {
      model += (f[k] - m[k]) ** 2;
      hold += (o[k] - m[k]) ** 2;
    }
    n += 3;
  }
  return n ? { model: model / n, hold: hold / n, n: n / 3 } : null;
}

function onForecast(e) {
  // An anticipator that restarted starts its clock over: start the plot over too.
  if (view.lastT !== null && e.t_s < view.lastT - 0.5) reset();
  view.lastT = e.t_s;
  view.sites = e.sites;
  view.method = e.score.method;
  view.trust = e.gate ? e.gate.trust : null;
  view.forecasts++;
  latest = e;
  for (const s of e.sites) {
    const d = data[s] || (data[s] = { measured: [], forecast: [] });
    const m = e.measured[s], f = e.forecast[s];
    if (m && m.every((v) => v !== null)) d.measured.push([e.t_s, ...m]);
    if (f && f.every((v) => v !== null)) d.forecast.push([e.forecast_t_s, ...f]);
    if (d.measured.length > KEEP) d.measured.splice(0, d.measured.length - KEEP);
    if (d.forecast.length > KEEP) d.forecast.splice(0, d.forecast.length - KEEP);
  }
  // No forecasts come while a device is away (nor while the model refills its window after):
  // the band runs to the first forecast after the device is back.
  for (const r of view.restarts) if (r.t1 === null && e.t_s >= r.t0) r.t1 = e.t_s;
  if (bandOpen && view.awayBands.length) {
    view.awayBands.at(-1)[1] = e.t_s;
    if (awaySince === null) bandOpen = false;
  }
  latencies.push(e.latency_us);
  ages.push(e.age_us);
  if (ages.length > 200) ages.shift();
  if (latencies.length > 200) latencies.shift();
  dirty = true;
}

// A restart of the forecaster's window (or a device event): a band from the restart to the next
// forecast, labelled with its cause.
function onStatus(e) {
  if (e.event !== "restart") return;
  const t = e.t_s === null ? (view.lastT === null ? 0 : view.lastT) : e.t_s;
  view.restarts.push({ t0: t, t1: null, cause: e.detail });
  if (view.restarts.length > 50) view.restarts.shift();
  dirty = true;
}

function onDevices(e) {
  view.devices = e.devices;
  const away = e.devices.some((d) => !d.connected);
  const t = view.lastT === null ? 0 : view.lastT;
  if (away && awaySince === null) {
    awaySince = t;
    bandOpen = true;
    view.awayBands.push([t, t]);
  } else if (!away && awaySince !== null) {
    awaySince = null;
  }
  const box = $("devices");
  box.textContent = "";
  for (const d of e.devices) {
    const p = document.createElement("div");
    p.className = "pill " + (d.connected ? "on" : "off");
    p.textContent = d.spec + (d.connected ? " connected" : " disconnected") +
      (d.reconnects ? ` (came back ${d.reconnects}×)` : "");
    box.appendChild(p);
  }
  dirty = true;
}

function setStream(open, text) {
  view.open = open;
  const el = $("stream");
  el.className = "pill " + (open ? "on" : "off");
  el.textContent = text;
}

function connect() {
  const es = new EventSource("/events");
  es.onopen = () => {
    view.opens++;
    if (view.opens > 1) view.reconnects++;
    setStream(true, view.reconnects ? `streaming (reconnected ${view.reconnects}×)` : "streaming");
  };
  es.onmessage = (m) => {
    let e;
    try { e = JSON.parse(m.data); } catch (err) { return; }
    view.events++;
    if (e.type === "forecast") onForecast(e);
    else if (e.type === "devices") onDevices(e);
    else if (e.type === "status") onStatus(e);
  };
  es.onerror = () => {
    setStream(false, "anticipator gone: reconnecting");
    // The browser retries by itself; a stream it gave up on (CLOSED) is opened again here.
    if (es.readyState === EventSource.CLOSED) setTimeout(connect, 1000);
  };
}

function drawSite(ctx, s, x0, y0, w, h, tEnd) {
  const d = data[s];
  const tStart = tEnd - WINDOW_S;
  const pts = d.measured.filter((p) => p[0] >= tStart).concat(d.forecast.filter((p) => p[0] >= tStart));
  let lo = Infinity, hi = -Infinity;
  for (const p of pts) for (let k = 1; k <= 3; ++k) { lo = Math.min(lo, p[k]); hi = Math.max(hi, p[k]); }
  if (!isFinite(lo)) { lo = -1; hi = 1; }
  const pad = Math.max(0.5, 0.08 * (hi - lo));
  lo -= pad; hi += pad;
  const X = (t) => x0 + ((t - tStart) / WINDOW_S) * w;
  const Y = (v) => y0 + h - ((v - lo) / (hi - lo)) * h;
  ctx.fillStyle = "#fafafa";
  ctx.fillRect(x0, y0, w, h);
  ctx.fillStyle = "#fee2e2";
  for (const [a, b] of view.awayBands) {
    if (b < tStart) continue;
    const xa = Math.max(x0, X(a)), xb = Math.min(x0 + w, X(b) + 3);
    ctx.fillRect(xa, y0, Math.max(3, xb - xa), h);
  }
  // Restarts: shaded to the first forecast after them, labelled with the cause.
  for (const r of view.restarts) {
    const t1 = r.t1 === null ? tEnd : r.t1;
    if (t1 < tStart) continue;
    const xa = Math.max(x0, X(r.t0)), xb = Math.min(x0 + w, X(t1));
    ctx.fillStyle = "#fef3c7";
    ctx.fillRect(xa, y0, Math.max(3, xb - xa), h);
    ctx.fillStyle = "#92400e"; ctx.font = "10px system-ui, sans-serif";
    ctx.fillText("restart: " + r.cause, xa + 3, y0 + h - 18);
  }
  ctx.strokeStyle = "#e5e7eb"; ctx.lineWidth = 1;
  ctx.strokeRect(x0, y0, w, h);
  // Time ticks: every second, labelled in seconds of the stream.
  ctx.fillStyle = "#9ca3af"; ctx.font = "10px system-ui, sans-serif";
  for (let t = Math.ceil(tStart); t <= tEnd; t += 1) {
    ctx.fillRect(X(t), y0 + h - 4, 1, 4);
    ctx.fillText(`${t} s`, X(t) + 2, y0 + h - 6);
  }
  if (lo < 0 && hi > 0) { ctx.beginPath(); ctx.moveTo(x0, Y(0)); ctx.lineTo(x0 + w, Y(0)); ctx.stroke(); }
  if (latest) {  // now: the newest measured frame
    ctx.strokeStyle = "#9ca3af"; ctx.setLineDash([2, 3]);
    ctx.beginPath(); ctx.moveTo(X(latest.t_s), y0); ctx.lineTo(X(latest.t_s), y0 + h); ctx.stroke();
    ctx.setLineDash([]);
  }
  const line = (arr, k, dash, width) => {
    ctx.strokeStyle = COLORS[k - 1]; ctx.lineWidth = width; ctx.setLineDash(dash);
    ctx.beginPath();
    let started = false, prev = null;
    for (const p of arr) {
      if (p[0] < tStart) continue;
      // A gap longer than 0.1 s (an outage, a restart) is not bridged.
      if (!started || p[0] - prev > 0.1) ctx.moveTo(X(p[0]), Y(p[k])); else ctx.lineTo(X(p[0]), Y(p[k]));
      started = true; prev = p[0];
    }
    ctx.stroke(); ctx.setLineDash([]);
  };
  for (let k = 1; k <= 3; ++k) line(d.measured, k, [], 1.6);
  for (let k = 1; k <= 3; ++k) line(d.forecast, k, [5, 3], 1.2);
  ctx.fillStyle = "#1d2330"; ctx.font = "bold 13px system-ui, sans-serif";
  ctx.fillText(s, x0 + 8, y0 + 16);
  if (latest) {  // the recent score at the horizon, per site
    const r = recentScore(d, latest.forecast_t_s - latest.t_s, latest.t_s);
    view.recent[s] = r;
    ctx.fillStyle = "#374151"; ctx.font = "11px system-ui, sans-serif";
    ctx.fillText(r === null ? "last 4 s: –"
      : `last ${RECENT_S} s: ${fmt(r.model)} vs hold ${fmt(r.hold)} (m/s²)² at the horizon`,
      x0 + w - 330, y0 + 16);
  }
  if (latest && latest.gate && latest.gate.trust[s]) {  // which expert the gate trusts here
    ctx.fillStyle = "#374151"; ctx.font = "11px system-ui, sans-serif";
    ctx.fillText(trustText(latest.gate.trust[s]), x0 + 16 + ctx.measureText(s).width * 1.2, y0 + 16);
  }
  ctx.fillStyle = "#6b7280"; ctx.font = "11px system-ui, sans-serif";
  ctx.fillText(`${hi.toFixed(1)} m/s²`, x0 + 8, y0 + 30);
  ctx.fillText(`${lo.toFixed(1)} m/s²`, x0 + 8, y0 + h - 6);
}

// The gate's shares as "prior 62% · adaptive 30% · hold 8%".
function trustText(shares) {
  return Object.entries(shares)
    .map(([k, v]) => `${k} ${v === null ? "–" : Math.round(100 * v) + "%"}`).join(" · ");
}

function draw() {
  if (!dirty) return;
  dirty = false;
  const c = $("plot");
  const dpr = window.devicePixelRatio || 1;
  const w = c.clientWidth, h = c.clientHeight;
  if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
    c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
  }
  const ctx = c.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  const sites = view.sites.filter((s) => data[s]);
  if (!sites.length || !latest) {
    ctx.fillStyle = "#6b7280"; ctx.font = "14px system-ui, sans-serif";
    ctx.fillText("waiting for forecasts…", 12, 24);
    return;
  }
  const tEnd = latest.forecast_t_s + 0.05;
  const gap = 8, rowH = (h - 18 - gap * (sites.length - 1)) / sites.length;
  sites.forEach((s, i) => drawSite(ctx, s, 0, i * (rowH + gap), w, rowH, tEnd));
  ctx.fillStyle = "#6b7280"; ctx.font = "11px system-ui, sans-serif";
  ctx.fillText(`t = ${latest.t_s.toFixed(2)} s; forecast ${(latest.forecast_t_s - latest.t_s).toFixed(2)} s ahead; last ${WINDOW_S} s`, 4, h - 4);
  const sc = latest.score;
  $("score").textContent = sc.model_mse === null ? "not scored yet"
    : `${sc.method} ${fmt(sc.model_mse)}, hold ${fmt(sc.hold_mse)} (${sc.scored} forecasts)`;
  const sorted = latencies.filter((v) => v !== null).sort((a, b) => a - b);
  const med = sorted.length ? sorted[Math.floor(sorted.length / 2)] : null;
  $("latency").textContent = med === null ? "–"
    : `${(latest.latency_us / 1000).toFixed(2)} ms (median ${(med / 1000).toFixed(2)} ms)`;
  const ageSorted = ages.filter((v) => v !== null && v !== undefined).sort((a, b) => a - b);
  $("age").textContent = ageSorted.length
    ? `${(ageSorted[Math.floor(ageSorted.length / 2)] / 1000).toFixed(1)} ms` : "–";
  $("events").textContent = String(view.events);
  $("method").textContent = sc.method;
  $("gate-stat").hidden = !latest.gate;
  if (latest.gate) {
    $("gate").textContent = `${trustText(latest.gate.trust.all)} (${latest.gate.horizon_frames} frames ahead)`;
  }
  view.drawn++;
}

setInterval(draw, 50);
window.addEventListener("resize", () => { dirty = true; });
connect();
