// The comparison file of `sitl-gcs compare` (and report.html): draws the runs embedded in
// <script id="runs"> with plot.js. window.sitlCompare tells a test what was drawn.
"use strict";
(() => {
  const api = (window.sitlCompare = { runs: 0, drawn: false, errors: [] });
  window.addEventListener("error", (e) => api.errors.push(String(e.message)));
  const runs = JSON.parse(document.getElementById("runs").textContent);
  const color = (k) => Plot.PALETTE[k % Plot.PALETTE.length];
  const $ = (id) => document.getElementById(id);
  document.querySelectorAll(".swatch").forEach((el) => { el.style.background = color(Number(el.dataset.run)); });

  function draw() {
    const top = [], side = [];
    runs.forEach((r, k) => {
      const last = r.t_s.length - 1;
      top.push({ label: String(k + 1), color: color(k), x: r.east_m, y: r.north_m,
        marker: last >= 0 ? { x: r.east_m[last], y: r.north_m[last] } : null });
      top.push({ color: color(k), x: r.east_d_m, y: r.north_d_m, dash: [5, 4] });
      side.push({ label: String(k + 1), color: color(k), x: r.east_m, y: r.up_m });
      side.push({ color: color(k), x: r.east_d_m, y: r.up_d_m, dash: [5, 4] });
    });
    Plot.xyChart($("top"), { title: "tracks from above", xName: "east [m]", yName: "north [m]", series: top, minSpan: 1 });
    Plot.xyChart($("side"), { title: "from the south", xName: "east [m]", yName: "up [m]", series: side, minSpan: 1 });
    let t0 = Infinity, t1 = -Infinity;
    for (const r of runs) if (r.t_s.length) { t0 = Math.min(t0, r.t_s[0]); t1 = Math.max(t1, r.t_s[r.t_s.length - 1]); }
    if (!isFinite(t0)) { t0 = 0; t1 = 1; }
    const byKey = new Map();  // one line for an event several runs share (the same change at the same time)
    runs.forEach((r, k) => r.events.forEach((e) => {
      const key = e[0].toFixed(3) + " " + e[1];
      if (!byKey.has(key)) byKey.set(key, { t: e[0], what: e[1], runs: [], color: color(k) });
      byKey.get(key).runs.push(k + 1);
    }));
    const events = [...byKey.values()].map((e) => ({ t: e.t, text: `${e.runs.join(",")}: ${e.what}`, color: e.runs.length > 1 ? "#e08000" : e.color }));
    const chart = (id, title, yName, key, dashKey) => {
      const series = [];
      runs.forEach((r, k) => {
        series.push({ label: String(k + 1), color: color(k), t: r.t_s, v: r[key] });
        if (dashKey) series.push({ color: color(k), t: r.t_s, v: r[dashKey], dash: [5, 4] });
      });
      Plot.timeChart($(id), { title, yName, t0, t1, series, events });
    };
    chart("c-track", "track error |x - x_d(t)|", "[m]", "track_err_m");
    chart("c-att", "attitude error", "[rad]", "att_err_rad");
    chart("c-speed", "speed |v|", "[m/s]", "speed_m_s");
    chart("c-alt", "altitude (dashed: asked)", "up [m]", "up_m", "up_d_m");
    api.runs = runs.length;
    api.drawn = true;
  }

  try { draw(); } catch (e) { api.errors.push(String(e)); throw e; }
  window.addEventListener("resize", draw);
})();
