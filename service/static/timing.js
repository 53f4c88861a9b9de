// The joints' velocity and acceleration against time, for a report with timing: one chart
// per timed check of checks.js (its quantity, unit and limits named there), drawn as SVG.
// Each motion is a step at its peak |ρ̇| or |ρ̈| (the report's timing.peak_velocity...)
// over its time (timing.duration_s, in order from t = 0); each joint's limit
// (timing.dynamics) a dashed line; each timed violation's window (t_start_s … t_end_s)
// shaded. Pointing at a chart says the time, the motion's line and its source, and the
// three joints' peaks; clicking shows the source around that line.
// Loaded before app.js, whose fmt() (the tables' numbers) it calls when drawing.
"use strict";

const TIMED_AXES = ["rho1", "rho2", "rho3"];
const TIMED_NAMES = { rho1: "ρ1", rho2: "ρ2", rho3: "ρ3" };
const SVG_NS = "http://www.w3.org/2000/svg";
// beyond this many motions a chart draws, per column of pixels, the largest peak of the
// motions it holds (the steps of 100,000 motions would be more points than pixels)
const TIMED_COLUMNS = 1200;

function svgEl(name, attrs, parent) {
  const el = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, String(v));
  if (parent) parent.append(el);
  return el;
}

// the timed checks of checks.js, in their declared order
function timedChecks() {
  if (typeof CHECKS !== "object") return [];
  return Object.entries(CHECKS).filter(([, c]) => c.family === "timed");
}

// each motion's start time, s: the running sum of the durations before it
function motionStarts(durations) {
  const starts = new Float64Array(durations.length + 1);
  for (let k = 0; k < durations.length; k++) starts[k + 1] = starts[k] + durations[k];
  return starts;
}

// the motion running at time t (the last that starts at or before it)
function motionAt(starts, t) {
  let lo = 0, hi = starts.length - 2;
  if (hi < 0) return -1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (starts[mid] <= t) lo = mid; else hi = mid - 1;
  }
  return lo;
}

// The polyline of one joint's peaks: a step a motion, or an envelope a column.
function stepPoints(starts, peaks, x, y) {
  const n = peaks.length;
  const pts = [];
  if (n <= TIMED_COLUMNS) {
    for (let k = 0; k < n; k++) pts.push(`${x(starts[k])},${y(peaks[k])}`, `${x(starts[k + 1])},${y(peaks[k])}`);
    return pts.join(" ");
  }
  const total = starts[n] || 1;
  const col = new Float64Array(TIMED_COLUMNS);
  for (let k = 0; k < n; k++) {
    const a = Math.min(TIMED_COLUMNS - 1, Math.floor((starts[k] / total) * TIMED_COLUMNS));
    const b = Math.min(TIMED_COLUMNS - 1, Math.floor((starts[k + 1] / total) * TIMED_COLUMNS));
    for (let c = a; c <= b; c++) if (peaks[k] > col[c]) col[c] = peaks[k];
  }
  for (let c = 0; c < TIMED_COLUMNS; c++) {
    pts.push(`${x((c / TIMED_COLUMNS) * total)},${y(col[c])}`, `${x(((c + 1) / TIMED_COLUMNS) * total)},${y(col[c])}`);
  }
  return pts.join(" ");
}

function niceStep(range, count) {
  const raw = range / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  return [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) || raw;
}

// One chart: the SVG of a timed check's peaks against time.
function timedChart(kind, check, timing, { onPoint, onChoose }) {
  const W = 720, H = 230, L = 62, R = 12, T = 12, B = 34;
  const total = timing.cycle_time_s || 1;
  const limits = timing.dynamics[check.limits];
  const peaks = timing[check.peaks] || null;  // none beyond the per-motion cap
  const starts = timing.duration_s ? motionStarts(timing.duration_s) : null;
  let top = Math.max(...limits);
  if (peaks) for (const a of TIMED_AXES) for (const v of peaks[a]) if (v > top) top = v;
  top *= 1.08;
  const x = (t) => (L + ((W - L - R) * t) / total).toFixed(2);
  const y = (v) => (T + (H - T - B) * (1 - v / top)).toFixed(2);
  const svg = svgEl("svg", { viewBox: `0 0 ${W} ${H}`, class: "timed-chart", "data-kind": kind, role: "img",
    "aria-label": `${check.label}, ${check.unit}, against time` });
  // the windows over a limit first, under the lines: per joint, windows less than a
  // pixel apart are one rectangle (tens of thousands of short ones would be as many
  // elements for a few hundred pixels)
  const windows = svgEl("g", { class: "windows" }, svg);
  for (const a of TIMED_AXES) {
    const runs = [];
    timing.violations.forEach((v, i) => {
      if (v.kind !== kind || v.axis !== a) return;
      const last = runs[runs.length - 1];
      if (last && x(v.t_start_s) - x(last.t1) < 1) {
        last.t1 = Math.max(last.t1, v.t_end_s); last.n += 1; last.lastLine = v.last_line;
      } else runs.push({ i, t0: v.t_start_s, t1: v.t_end_s, n: 1, line: v.line, lastLine: v.last_line });
    });
    for (const r of runs) {
      const rect = svgEl("rect", {
        class: `window ${a}`, x: x(r.t0), y: T, height: H - T - B,
        width: Math.max(1, x(r.t1) - x(r.t0)).toFixed(2),
        "data-index": r.i, "data-count": r.n, "data-axis": a, "data-t0": r.t0, "data-t1": r.t1,
      }, windows);
      const v = timing.violations[r.i];
      svgEl("title", {}, rect).textContent = (r.n === 1 ? v.message : `${r.n} violations of ${TIMED_NAMES[a]}'s limit`)
        + `, t = ${r.t0.toFixed(3)}–${r.t1.toFixed(3)} s (lines ${r.line}–${r.lastLine})`;
    }
  }
  // axes and their ticks
  const axes = svgEl("g", { class: "axes" }, svg);
  svgEl("line", { x1: L, y1: H - B, x2: W - R, y2: H - B }, axes);
  svgEl("line", { x1: L, y1: T, x2: L, y2: H - B }, axes);
  const ty = niceStep(top, 4);
  for (let v = 0; v <= top; v += ty) {
    svgEl("line", { class: "grid", x1: L, y1: y(v), x2: W - R, y2: y(v) }, axes);
    svgEl("text", { x: L - 4, y: Number(y(v)) + 4, "text-anchor": "end" }, axes).textContent = fmt(v);
  }
  const tx = niceStep(total, 8);
  for (let t = 0; t <= total + 1e-9; t += tx) {
    svgEl("text", { x: x(t), y: H - B + 14, "text-anchor": "middle" }, axes).textContent = fmt(Number(t.toPrecision(6)));
  }
  svgEl("text", { x: W - R, y: H - 4, "text-anchor": "end" }, axes).textContent = "t (s)";
  svgEl("text", { x: 4, y: T + 2, "dominant-baseline": "hanging" }, axes).textContent = check.unit;
  // the limits, then each joint's peaks
  TIMED_AXES.forEach((a, j) => {
    const line = svgEl("line", { class: `limit ${a}`, x1: L, x2: W - R, y1: y(limits[j]), y2: y(limits[j]),
      "data-axis": a, "data-value": limits[j] }, svg);
    svgEl("title", {}, line).textContent = `${TIMED_NAMES[a]} limit ${fmt(limits[j])} ${check.unit}`;
  });
  if (peaks && starts) {
    for (const a of TIMED_AXES) {
      svgEl("polyline", { class: `series ${a}`, "data-axis": a, points: stepPoints(starts, peaks[a], x, y) }, svg);
    }
  }
  // the legend, in the joints' colours, top right
  TIMED_AXES.forEach((a, j) => {
    svgEl("text", { class: `legend ${a}`, x: W - R - 8 - 36 * (2 - j), y: T + 12, "text-anchor": "end",
      stroke: "none" }, svg).textContent = TIMED_NAMES[a];
  });
  const cursor = svgEl("line", { class: "cursor", x1: 0, x2: 0, y1: T, y2: H - B, visibility: "hidden" }, svg);
  // the time under the pointer, from the SVG's own scale
  const timeAt = (e) => {
    const box = svg.getBoundingClientRect();
    const px = ((e.clientX - box.left) / box.width) * W;
    return Math.min(total, Math.max(0, ((px - L) / (W - L - R)) * total));
  };
  const pointed = (e) => {
    const t = timeAt(e);
    const k = starts ? motionAt(starts, t) : -1;
    return { t, k, line: k >= 0 ? timing.line[k] : null };
  };
  svg.addEventListener("pointermove", (e) => {
    const p = pointed(e);
    cursor.setAttribute("x1", x(p.t)); cursor.setAttribute("x2", x(p.t));
    cursor.setAttribute("visibility", "visible");
    const values = p.k >= 0 ? TIMED_AXES.map((a) => `${TIMED_NAMES[a]} ${fmt(peaks[a][p.k])}`).join(", ") + ` ${check.unit}` : "";
    onPoint(p, values);
  });
  svg.addEventListener("pointerleave", () => cursor.setAttribute("visibility", "hidden"));
  svg.addEventListener("click", (e) => {
    const p = pointed(e);
    const win = e.target.closest ? e.target.closest("rect.window") : null;
    onChoose(p, win ? timing.violations[Number(win.dataset.index)] : null);
  });
  return svg;
}

// The charts of a report's timing into `box` (emptied first); `hooks.onPoint(p, values)`
// when the pointer moves over a chart, `hooks.onChoose(p, violation)` on a click.
function showTimingCharts(box, timing, hooks) {
  box.innerHTML = "";
  for (const [kind, check] of timedChecks()) {
    const fig = document.createElement("figure");
    fig.className = "timed";
    const cap = document.createElement("figcaption");
    const over = timing.violations.filter((v) => v.kind === kind).length;
    cap.textContent = `${check.label} (${check.unit}): peaks of each motion, limits dashed`
      + (over ? `, ${over} window${over > 1 ? "s" : ""} over a limit shaded` : "");
    fig.append(cap, timedChart(kind, check, timing, hooks));
    box.append(fig);
  }
}

// Mark the window of a timed violation (an event chosen in the table), unmark the others.
function markTimedWindow(box, violation) {
  for (const r of box.querySelectorAll("rect.window.chosen")) r.classList.remove("chosen");
  if (!violation) return null;
  const chart = box.querySelector(`svg[data-kind="${violation.kind}"]`);
  if (!chart) return null;
  // the rectangle that holds its window (one of it alone, or of windows a pixel apart)
  const rect = [...chart.querySelectorAll("rect.window")].find(
    (r) => r.dataset.axis === violation.axis && Number(r.dataset.t0) <= violation.t_start_s
      && violation.t_end_s <= Number(r.dataset.t1));
  if (rect) rect.classList.add("chosen");
  return rect || null;
}
