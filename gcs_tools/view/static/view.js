// The live page of `sitl-gcs view`: telemetry from /api/stream (Server-Sent Events), drawn with
// plot.js; buttons POST /api/command with the token of the URL (?token=...), which the server
// requires. window.sitlView tells a test what the page shows and how old its telemetry is.
"use strict";
(() => {
  const TOKEN = new URLSearchParams(location.search).get("token") || "";
  const MAX_ROWS = 6000;
  const TRACK_S = 120;
  const DRAW_MIN_MS = 66;
  const LAG_EVERY_MS = 100;
  const DEG = 180 / Math.PI;
  const R_EARTH_M = 6378137;
  const api = (window.sitlView = { shown: {}, lagSamples: {}, errors: [], draws: 0, updates: 0, answers: [] });
  window.addEventListener("error", (e) => api.errors.push(String(e.message)));
  api.times = (sys) => (V[sys] ? V[sys].cols.t_s.slice() : []);  // the vehicle times of the rows held

  let F = {};
  let meta = null;
  const V = {};
  let dirty = false;
  let lastDraw = 0;
  let fresh = true;
  const $ = (id) => document.getElementById(id);

  function fmt(v, d) {
    return v === null || v === undefined ? "-" : Number(v).toFixed(d);
  }

  function vehicle(sys) {
    let v = V[sys];
    if (v) return v;
    const color = Plot.PALETTE[Object.keys(V).length % Plot.PALETTE.length];
    v = V[sys] = { sys: Number(sys), color, cols: {}, events: [], texts: [], status: {}, el: {} };
    for (const name of meta.fields) v.cols[name] = [];
    buildCard(v);
    const opt = document.createElement("option");
    opt.value = sys;
    opt.textContent = "system " + sys;
    $("pick").appendChild(opt);
    api.lagSamples[sys] = [];
    return v;
  }

  function buildCard(v) {
    const card = document.createElement("div");
    card.className = "card";
    card.id = "vehicle-" + v.sys;
    card.style.setProperty("--c", v.color);
    const rows = [["t", "vehicle time [s]"], ["pos", "N E D [m]"], ["vel", "|v| [m/s]"], ["mode", "mode"],
      ["armed", "armed"], ["battery", "battery"], ["link", "link"], ["sim", "simulator"], ["mass", "mass [kg]"],
      ["lag", "page lag [s]"]];
    const h = document.createElement("h2");
    h.textContent = "system " + v.sys;
    card.appendChild(h);
    const table = document.createElement("table");
    for (const [key, name] of rows) {
      const tr = table.insertRow();
      tr.insertCell().textContent = name;
      const td = tr.insertCell();
      td.className = "v-" + key;
      v.el[key] = td;
    }
    card.appendChild(table);
    if (meta.commands) {
      const bar = document.createElement("div");
      bar.className = "buttons";
      const alt = document.createElement("input");
      alt.type = "number"; alt.value = "2"; alt.min = "0.5"; alt.step = "0.5"; alt.title = "take-off altitude [m]";
      for (const name of ["arm", "takeoff", "land", "rtl", "pause", "resume"]) {
        const b = document.createElement("button");
        b.textContent = name === "rtl" ? "RTL" : name;
        b.dataset.command = name;
        b.addEventListener("click", () => command(v, name, name === "takeoff" ? { altitude_m: Number(alt.value) } : {}));
        bar.appendChild(b);
        if (name === "takeoff") bar.appendChild(alt);
      }
      card.appendChild(bar);
      v.el.answer = document.createElement("div");
      v.el.answer.className = "answer";
      card.appendChild(v.el.answer);
    }
    $("vehicles").appendChild(card);
  }

  async function command(v, name, extra) {
    const body = JSON.stringify(Object.assign({ system: v.sys, command: name }, extra));
    v.el.answer.textContent = name + " ...";
    v.el.answer.className = "answer";
    let status = 0, doc = {};
    try {
      const r = await fetch("/api/command", {
        method: "POST", headers: { "Content-Type": "application/json", "X-View-Token": TOKEN }, body,
      });
      status = r.status;
      doc = await r.json();
    } catch (e) {
      doc = { error: String(e) };
    }
    const refused = status !== 200;
    v.el.answer.textContent = refused ? `${name}: refused (${status}): ${doc.error}` : doc.line;
    v.el.answer.className = refused || !doc.ok ? "answer refused" : "answer";
    api.answers.push({ system: v.sys, command: name, status, doc });
  }

  function addRows(v, rows) {
    const names = meta.fields, t = v.cols.t_s;
    for (const r of rows) {
      if (t.length && r[0] < t[t.length - 1]) {  // the vehicle's clock went back (restarted): start over
        for (const a of Object.values(v.cols)) a.length = 0;
        v.events = [];
      }
      for (let i = 0; i < names.length; i++) v.cols[names[i]].push(r[i]);
    }
    const n = v.cols.t_s.length;
    if (n > MAX_ROWS * 1.2) for (const a of Object.values(v.cols)) a.splice(0, n - MAX_ROWS);
  }

  function showStatus(v) {
    const s = v.status, c = v.cols, n = c.t_s.length, el = v.el;
    if (n) {
      const i = n - 1;
      el.t.textContent = fmt(c.t_s[i], 2);
      el.pos.textContent = `${fmt(c.x_m[i], 2)} ${fmt(c.y_m[i], 2)} ${fmt(c.z_m[i], 2)}`;
      Object.assign(el.pos.dataset, { t: c.t_s[i], x: c.x_m[i], y: c.y_m[i], z: c.z_m[i] });
      const sp = Math.hypot(c.vx_m_s[i], c.vy_m_s[i], c.vz_m_s[i]);
      el.vel.textContent = fmt(sp, 2);
      api.shown[v.sys] = { t_s: c.t_s[i], x: c.x_m[i], y: c.y_m[i], z: c.z_m[i], rx_wall_s: c.rx_wall_s[i],
        shown_wall_s: Date.now() / 1000 };
    }
    el.mode.textContent = s.mode || "?";
    el.armed.innerHTML = "";
    const a = document.createElement("span");
    a.className = "flag" + (s.armed ? " armed" : "");
    a.textContent = s.armed === null || s.armed === undefined ? "?" : s.armed ? "ARMED" : "disarmed";
    el.armed.appendChild(a);
    el.battery.textContent = s.battery_pct === null ? "no battery reported"
      : `${fmt(s.battery_pct, 0)} %` + (s.battery_v ? ` ${fmt(s.battery_v, 2)} V` : "");
    el.link.innerHTML = "";
    const l = document.createElement("span");
    l.className = "flag" + (s.link === "LOST" ? " lost" : "");
    l.textContent = `${s.link} (heartbeat ${fmt(s.heartbeat_age_s, 1)} s ago)`;
    el.link.appendChild(l);
    el.sim.innerHTML = "";
    const p = document.createElement("span");
    p.className = "flag" + (s.sim === "PAUSED" || s.sim === "NO SIM" ? " paused" : "");
    p.textContent = s.sim;
    el.sim.appendChild(p);
    el.mass.textContent = fmt(s.mass_kg, 3) + (s.tether_n !== null && s.tether_n !== undefined ? `, tether ${fmt(s.tether_n, 1)} N` : "");
  }

  function logLine(list, text, warn) {
    const li = document.createElement("li");
    li.textContent = text;
    if (warn) li.className = "warn";
    list.insertBefore(li, list.firstChild);
    while (list.childNodes.length > 300) list.removeChild(list.lastChild);
  }

  function apply(msg) {
    if (fresh) {  // a new stream starts with the whole history: forget the old copy
      for (const v of Object.values(V)) { for (const a of Object.values(v.cols)) a.length = 0; v.events = []; }
      $("events").innerHTML = "";
      $("texts").innerHTML = "";
      fresh = false;
    }
    for (const [sys, u] of Object.entries(msg.vehicles)) {
      const v = vehicle(sys);
      v.status = u.status;
      if (u.rows.length) addRows(v, u.rows);
      for (const e of u.events) {
        v.events.push(e);
        logLine($("events"), `[${sys}] t ${fmt(e[0], 2)} s  ${e[1]}: ${e[2]}`, e[1] !== "mode" && e[1] !== "armed");
      }
      for (const t of u.texts) logLine($("texts"), `[${sys}/${t[1]}] t ${fmt(t[0], 2)} s  ${t[3]}`, t[2] <= 4);
      showStatus(v);
    }
    api.updates++;
    dirty = true;
  }

  function sampleLag() {
    const now = Date.now() / 1000;
    for (const v of Object.values(V)) {
      const w = v.cols.rx_wall_s;
      if (!w.length) continue;
      const age = now - w[w.length - 1];
      const s = api.lagSamples[v.sys];
      s.push(age);
      if (s.length > 3000) s.splice(0, 1000);
      v.el.lag.textContent = fmt(age, 3);
    }
  }

  function lowerBound(a, x) {
    let lo = 0, hi = a.length;
    while (lo < hi) { const m = (lo + hi) >> 1; if (a[m] < x) lo = m + 1; else hi = m; }
    return lo;
  }

  function offsets() {  // each vehicle's local NED origin relative to the first one's home [m]
    const homes = Object.values(V).map((v) => v.status.home).filter((h) => h);
    const out = {};
    for (const v of Object.values(V)) {
      const h = v.status.home, h0 = homes[0];
      if (!h || !h0) { out[v.sys] = [0, 0, 0]; continue; }
      const k = (Math.PI / 180) * R_EARTH_M;
      out[v.sys] = [(h[0] - h0[0]) * k, (h[1] - h0[1]) * k * Math.cos(h0[0] * Math.PI / 180), h[2] - h0[2]];
    }
    return out;
  }

  function decimated(a, from, f) {
    const n = a.length - from, step = Math.max(1, Math.floor(n / 2000)), out = [];
    for (let i = from; i < a.length; i += step) out.push(a[i] === null ? null : f(a[i]));
    if ((a.length - 1 - from) % step) out.push(a[a.length - 1] === null ? null : f(a[a.length - 1]));
    return out;
  }

  function drawMaps() {
    const off = offsets();
    const top = [], side = [];
    for (const v of Object.values(V)) {
      const c = v.cols, n = c.t_s.length;
      if (!n) continue;
      const from = lowerBound(c.t_s, c.t_s[n - 1] - TRACK_S);
      const [dn, de, du] = off[v.sys];
      const east = decimated(c.y_m, from, (y) => y + de), north = decimated(c.x_m, from, (x) => x + dn);
      const up = decimated(c.z_m, from, (z) => du - z);
      const eastD = decimated(c.yd_m, from, (y) => y + de), northD = decimated(c.xd_m, from, (x) => x + dn);
      const upD = decimated(c.zd_m, from, (z) => du - z);
      const i = n - 1;
      const m = { x: c.y_m[i] + de, y: c.x_m[i] + dn, heading: c.yaw_rad[i] };
      top.push({ label: "system " + v.sys, color: v.color, x: east, y: north, marker: m });
      top.push({ color: v.color, x: eastD, y: northD, dash: [5, 4] });
      side.push({ label: "system " + v.sys, color: v.color, x: east, y: up, marker: { x: m.x, y: du - c.z_m[i] } });
      side.push({ color: v.color, x: eastD, y: upD, dash: [5, 4] });
    }
    Plot.xyChart($("top"), { title: "top view (dashed: asked x_d)", xName: "east [m]", yName: "north [m]", series: top, minSpan: 2 });
    Plot.xyChart($("side"), { title: "side view from the south", xName: "east [m]", yName: "up [m]", series: side, minSpan: 2 });
  }

  function drawCharts() {
    const v = V[$("pick").value];
    if (!v || !v.cols.t_s.length) return;
    const c = v.cols, t = c.t_s, t1 = t[t.length - 1], t0 = Math.max(t[0], t1 - Number($("window").value));
    const from = lowerBound(t, t0);
    const ts = t.slice(from);
    const col = (name, f) => (f ? c[name].slice(from).map((x) => (x === null ? null : f(x))) : c[name].slice(from));
    const deg = (x) => x * DEG;
    const events = v.events.map((e) => ({ t: e[0], text: e[2], color: e[1] === "mode" || e[1] === "armed" ? "#607d8b" : "#e08000" }));
    const P = Plot.PALETTE;
    Plot.timeChart($("c-att"), { title: "attitude", yName: "[deg]", t0, t1, events, series: [
      { label: "roll", color: P[0], t: ts, v: col("roll_rad", deg) },
      { label: "pitch", color: P[1], t: ts, v: col("pitch_rad", deg) },
      { label: "yaw", color: P[2], t: ts, v: col("yaw_rad", deg) }] });
    Plot.timeChart($("c-err"), { title: "errors against x_d(t1), v_1", yName: "[m], [m/s]", t0, t1, events, series: [
      { label: "|x - x_d| [m]", color: P[0], t: ts, v: col("pos_err_m") },
      { label: "|v - v_1| [m/s]", color: P[1], t: ts, v: col("vel_err_m_s") }] });
    Plot.timeChart($("c-att-err"), { title: "attitude error (ATT_ERR)", yName: "[rad]", t0, t1, events, series: [
      { label: "att err", color: P[3], t: ts, v: col("att_err_rad") }] });
    Plot.timeChart($("c-motor"), { title: "commanded rotor speeds", yName: "[rad/s]", t0, t1, events, series:
      [1, 2, 3, 4].map((k) => ({ label: "motor " + k, color: P[k - 1], t: ts, v: col(`m${k}_rad_s`) })) });
  }

  function frame(now) {
    if (dirty && now - lastDraw >= DRAW_MIN_MS) {
      dirty = false;
      lastDraw = now;
      try {
        drawMaps();
        drawCharts();
        api.draws++;
      } catch (e) {
        api.errors.push(String(e));
        throw e;
      }
    }
    requestAnimationFrame(frame);
  }

  function connect() {
    const es = new EventSource("/api/stream");
    es.onopen = () => { fresh = true; $("conn").textContent = "live"; $("conn").className = "badge ok"; };
    es.onerror = () => { $("conn").textContent = "reconnecting"; $("conn").className = "badge bad"; };
    es.onmessage = (e) => apply(JSON.parse(e.data));
  }

  async function start() {
    meta = await (await fetch("/api/meta")).json();
    document.title = meta.title;
    F = Object.fromEntries(meta.fields.map((f, i) => [f, i]));
    $("cmdmode").textContent = !meta.commands ? "read-only: commands are off"
      : TOKEN ? "buttons on (token given)" : "no token in the URL: buttons are refused";
    for (const sys of meta.systems) vehicle(String(sys));
    $("pick").addEventListener("change", () => { dirty = true; });
    $("window").addEventListener("change", () => { dirty = true; });
    window.addEventListener("resize", () => { dirty = true; });
    connect();
    setInterval(sampleLag, LAG_EVERY_MS);
    requestAnimationFrame(frame);
  }

  start().catch((e) => { api.errors.push(String(e)); throw e; });
})();
