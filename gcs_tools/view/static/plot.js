// Small canvas charts for the live view and the comparison file (plain JS, no library, offline).
// Plot.timeChart: signals against time with events as vertical lines; Plot.xyChart: tracks in a
// plane with equal scales (top and side views). Data are parallel arrays; null breaks a line.
"use strict";
const Plot = (() => {
  const FONT = "11px sans-serif";
  const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"];

  function setup(canvas) {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(50, canvas.clientWidth), h = Math.max(50, canvas.clientHeight);
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    ctx.font = FONT;
    return { ctx, w, h };
  }

  function ticks(lo, hi, n) {
    const span = hi - lo;
    if (!(span > 0)) return [lo];
    const raw = span / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((k) => k * mag).find((s) => s >= raw) || raw;
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    return out;
  }

  function label(v) {
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e5) ? v.toExponential(1) : String(+v.toPrecision(4));
  }

  function extent(series, key, lo0, hi0) {
    let lo = Infinity, hi = -Infinity;
    for (const s of series) {
      const a = s[key];
      for (let i = s.from || 0; i < a.length; i++) {
        const v = a[i];
        if (v === null || v === undefined || !isFinite(v)) continue;
        if (v < lo) lo = v;
        if (v > hi) hi = v;
      }
    }
    if (lo0 !== undefined) { lo = Math.min(lo, lo0); hi = Math.max(hi, hi0); }
    if (!isFinite(lo)) return [0, 1];
    if (hi - lo < 1e-9) { const d = Math.max(Math.abs(lo) * 0.05, 0.05); return [lo - d, hi + d]; }
    return [lo, hi];
  }

  function line(ctx, xs, ys, sx, sy, from, dash) {
    ctx.setLineDash(dash || []);
    ctx.beginPath();
    let pen = false;
    for (let i = from; i < xs.length; i++) {
      const x = xs[i], y = ys[i];
      if (x === null || y === null || x === undefined || y === undefined) { pen = false; continue; }
      if (pen) ctx.lineTo(sx(x), sy(y)); else { ctx.moveTo(sx(x), sy(y)); pen = true; }
    }
    ctx.stroke();
    ctx.setLineDash([]);
  }

  function frame(ctx, box, title, xt, yt, sx, sy, xName, yName) {
    ctx.strokeStyle = "#ccc";
    ctx.fillStyle = "#555";
    ctx.lineWidth = 1;
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (const t of xt) {
      const x = sx(t);
      ctx.beginPath(); ctx.moveTo(x, box.top); ctx.lineTo(x, box.bottom); ctx.stroke();
      ctx.fillText(label(t), x, box.bottom + 3);
    }
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    for (const t of yt) {
      const y = sy(t);
      ctx.beginPath(); ctx.moveTo(box.left, y); ctx.lineTo(box.right, y); ctx.stroke();
      ctx.fillText(label(t), box.left - 4, y);
    }
    ctx.strokeStyle = "#888";
    ctx.strokeRect(box.left, box.top, box.right - box.left, box.bottom - box.top);
    ctx.fillStyle = "#222";
    ctx.textAlign = "left";
    ctx.textBaseline = "top";
    ctx.font = "bold " + FONT;
    ctx.fillText(title || "", box.left, 3);
    ctx.font = FONT;
    ctx.fillStyle = "#555";
    ctx.textAlign = "right";
    ctx.fillText(xName || "", box.right, box.bottom + 16);
    ctx.save();
    ctx.translate(11, (box.top + box.bottom) / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = "center";
    ctx.fillText(yName || "", 0, -8);
    ctx.restore();
  }

  function legend(ctx, box, series) {
    let x = box.right - 4;
    ctx.textAlign = "right";
    ctx.textBaseline = "top";
    for (let i = series.length - 1; i >= 0; i--) {
      const s = series[i];
      if (!s.label) continue;
      const w = ctx.measureText(s.label).width;
      ctx.fillStyle = s.color;
      ctx.fillText(s.label, x, 3);
      x -= w + 12;
    }
  }

  // opts: {title, yName, t0, t1, series: [{label, color, t, v, dash, from}], events: [{t, text, color}]}
  function timeChart(canvas, opts) {
    const { ctx, w, h } = setup(canvas);
    const box = { left: 52, right: w - 8, top: 18, bottom: h - 30 };
    const series = opts.series || [];
    const t0 = opts.t0, t1 = opts.t1 > opts.t0 ? opts.t1 : opts.t0 + 1;
    const [lo, hi] = extent(series, "v");
    const pad = (hi - lo) * 0.05;
    const y0 = lo - pad, y1 = hi + pad;
    const sx = (t) => box.left + ((t - t0) / (t1 - t0)) * (box.right - box.left);
    const sy = (v) => box.bottom - ((v - y0) / (y1 - y0)) * (box.bottom - box.top);
    frame(ctx, box, opts.title, ticks(t0, t1, 6), ticks(y0, y1, 4), sx, sy, "t [s]", opts.yName);
    ctx.save();
    ctx.beginPath();
    ctx.rect(box.left, box.top, box.right - box.left, box.bottom - box.top);
    ctx.clip();
    const taken = [];  // [x end of label] per label row: a label that would overlap goes a row down
    for (const ev of opts.events || []) {
      if (ev.t === null || ev.t < t0 || ev.t > t1) continue;
      const x = sx(ev.t);
      const text = ev.text.slice(0, 28);
      let row = 0;
      while (row < taken.length && taken[row] > x) row++;
      taken[row] = x + ctx.measureText(text).width + 6;
      ctx.strokeStyle = ev.color || "#e08000";
      ctx.setLineDash([4, 3]);
      ctx.beginPath(); ctx.moveTo(x, box.top); ctx.lineTo(x, box.bottom); ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = ev.color || "#e08000";
      ctx.textAlign = "left";
      ctx.textBaseline = "top";
      ctx.fillText(text, x + 2, box.top + 2 + 12 * row);
    }
    ctx.lineWidth = 1.5;
    for (const s of series) {
      ctx.strokeStyle = s.color;
      line(ctx, s.t, s.v, sx, sy, s.from || 0, s.dash);
    }
    ctx.restore();
    legend(ctx, box, series);
  }

  // opts: {title, xName, yName, flipY, minSpan, series: [{label, color, x, y, dash, from, marker: {x, y, heading}}]}
  // Equal scales on both axes, at least minSpan wide; y grows upward (flipY: downward).
  function xyChart(canvas, opts) {
    const { ctx, w, h } = setup(canvas);
    const box = { left: 52, right: w - 8, top: 18, bottom: h - 30 };
    const series = opts.series || [];
    let [x0, x1] = extent(series, "x");
    let [y0, y1] = extent(series, "y");
    const span = opts.minSpan || 0;
    if (x1 - x0 < span) { const m = (x0 + x1) / 2; x0 = m - span / 2; x1 = m + span / 2; }
    if (y1 - y0 < span) { const m = (y0 + y1) / 2; y0 = m - span / 2; y1 = m + span / 2; }
    const bw = box.right - box.left, bh = box.bottom - box.top;
    const scale = Math.min(bw / ((x1 - x0) * 1.1 || 1), bh / ((y1 - y0) * 1.1 || 1));
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    x0 = cx - bw / 2 / scale; x1 = cx + bw / 2 / scale;
    y0 = cy - bh / 2 / scale; y1 = cy + bh / 2 / scale;
    const sx = (x) => box.left + (x - x0) * scale;
    const sy = opts.flipY ? (y) => box.top + (y - y0) * scale : (y) => box.bottom - (y - y0) * scale;
    frame(ctx, box, opts.title, ticks(x0, x1, 6), ticks(y0, y1, 5), sx, sy, opts.xName, opts.yName);
    ctx.save();
    ctx.beginPath();
    ctx.rect(box.left, box.top, bw, bh);
    ctx.clip();
    ctx.lineWidth = 1.5;
    for (const s of series) {
      ctx.strokeStyle = s.color;
      line(ctx, s.x, s.y, sx, sy, s.from || 0, s.dash);
      const m = s.marker;
      if (m && m.x !== null && m.y !== null) {
        const px = sx(m.x), py = sy(m.y);
        ctx.fillStyle = s.color;
        ctx.beginPath(); ctx.arc(px, py, 5, 0, 2 * Math.PI); ctx.fill();
        if (m.heading !== null && m.heading !== undefined) {  // heading [rad] from the chart's +y axis toward +x
          ctx.beginPath(); ctx.moveTo(px, py);
          ctx.lineTo(px + 16 * Math.sin(m.heading), py + (opts.flipY ? 16 : -16) * Math.cos(m.heading));
          ctx.stroke();
        }
      }
    }
    ctx.restore();
    legend(ctx, box, series);
  }

  return { timeChart, xyChart, PALETTE };
})();
