// pkmcheck's page: plain JavaScript, no library, no network but the service itself.
"use strict";

const $ = (id) => document.getElementById(id);
let programText = "";
let lastBody = null;
let objectUrls = [];

function headers(accept) {
  const h = { "Content-Type": "application/json", "Accept": accept };
  const key = $("api-key").value.trim();
  if (key) h["X-API-Key"] = key;
  return h;
}

async function loadMachines() {
  try {
    const r = await fetch("/v1/machines", { headers: headers("application/json") });
    if (!r.ok) return;
    const data = await r.json();
    const select = $("machine");
    select.innerHTML = "";
    for (const m of data.machines) select.add(new Option(m.name, m.name));
    select.add(new Option("custom (paste a description)", "__custom__"));
  } catch (e) { /* the preset list stays as it is */ }
}

$("machine").addEventListener("change", () => {
  const custom = $("machine").value === "__custom__";
  $("machine-json").hidden = !custom;
  $("machine-json-label").hidden = !custom;
  $("machine-help").hidden = !custom;
});

$("program-file").addEventListener("change", async () => {
  const f = $("program-file").files[0];
  if (f) $("program-text").value = await f.text();
});

function requestBody() {
  let machine = $("machine").value;
  if (machine === "__custom__") {
    try { machine = JSON.parse($("machine-json").value); }
    catch (e) { throw new Error("The machine description is not valid JSON: " + e.message); }
  }
  const body = {
    program: $("program-text").value,
    machine: machine,
    offset: ["offset-x", "offset-y", "offset-z"].map((id) => Number($(id).value || 0)),
  };
  const tol = $("tolerance").value;
  if (tol !== "") body.tolerance = Number(tol);
  return body;
}

function setBusy(busy, text) {
  $("validate").disabled = busy;
  $("fit").disabled = busy;
  $("progress").className = busy ? "busy" : "";
  $("progress").textContent = text || "";
}

function fmt(x) {
  if (x === null || x === undefined) return "–";
  if (typeof x !== "number") return String(x);
  return Math.abs(x) >= 1000 || Number.isInteger(x) ? x.toFixed(0) : x.toPrecision(5);
}

function showErrors(problem) {
  $("errors").hidden = false;
  // the field at fault by its path (machine.legs.0.length): what to correct in the box
  const field = problem.field && problem.field !== "program" ? ` (field ${problem.field})` : "";
  $("error-title").textContent = problem.title + (problem.detail ? ": " + problem.detail : "") + field;
  const list = $("error-list");
  list.innerHTML = "";
  const lines = programText.split(/\r\n|\r|\n/);
  for (const e of problem.errors || []) {
    const li = document.createElement("li");
    li.className = "gcode-error";
    li.dataset.line = e.line;
    const where = document.createElement("strong");
    where.textContent = `line ${e.line}, column ${e.column}: `;
    li.append(where, document.createTextNode(e.message));
    const src = lines[e.line - 1];
    // a binary file's "line" is noise: the message says where its binary data starts
    if (src !== undefined && !String(problem.type).endsWith(":not-text")) {
      const pre = document.createElement("pre");
      pre.textContent = `${String(e.line).padStart(5)} | ${src}\n        ${" ".repeat(Math.max(0, e.column - 1))}^`;
      li.append(pre);
    }
    list.append(li);
  }
}

function showSource(line) {
  const lines = programText.split(/\r\n|\r|\n/);
  const pre = $("source");
  pre.innerHTML = "";
  for (let n = Math.max(1, line - 3); n <= Math.min(lines.length, line + 3); n++) {
    const span = document.createElement("span");
    span.textContent = `${String(n).padStart(5)} | ${lines[n - 1]}`;
    if (n === line) span.className = "current";
    pre.append(span);
  }
  $("source-title").textContent = `Source around line ${line}`;
  $("source-view").hidden = false;
}

function selectViolation(k, row, line) {
  for (const tr of document.querySelectorAll("#violations tbody tr")) tr.classList.remove("selected");
  row.classList.add("selected");
  for (const g of document.querySelectorAll("#picture g.highlight")) g.classList.remove("highlight");
  for (const id of [`violation-${k}`, `violation-${k}-joint`]) {
    const g = document.getElementById(id);
    if (g) g.classList.add("highlight");
  }
  showSource(line);
}

function eventViolations(report, ev) {
  // the violations an event groups: its kind, axis and limit, on its motions
  const out = [];
  report.violations.forEach((v, k) => {
    if (v.kind === ev.kind && v.axis === ev.axis && v.limit === ev.limit
        && v.motion >= ev.motions[0] && v.motion <= ev.motions[1]) out.push(k);
  });
  return out;
}

function filterViolations(indices) {
  const keep = indices === null ? null : new Set(indices);
  for (const tr of document.querySelectorAll("#violations tbody tr")) {
    tr.classList.toggle("filtered", keep !== null && !keep.has(Number(tr.dataset.index)));
  }
  $("all-violations").hidden = keep === null;
}

function showEvents(report) {
  const tbody = document.querySelector("#events tbody");
  tbody.innerHTML = "";
  for (const ev of report.events) {
    const tr = document.createElement("tr");
    tr.className = ev.severity;
    tr.dataset.line = ev.first_line;
    const lines = ev.first_line === ev.last_line ? `${ev.first_line}` : `${ev.first_line}–${ev.last_line}`;
    for (const val of [lines, ev.kind, ev.severity, ev.count, fmt(ev.worst), fmt(ev.limit), ev.message]) {
      const td = document.createElement("td"); td.textContent = val; tr.append(td);
    }
    tr.addEventListener("click", () => {
      for (const r of document.querySelectorAll("#events tbody tr")) r.classList.remove("selected");
      tr.classList.add("selected");
      filterViolations(eventViolations(report, ev));
      showSource(ev.worst_line);
    });
    tbody.append(tr);
  }
  $("events").hidden = report.events.length === 0;
  $("events-help").hidden = report.events.length === 0;
  filterViolations(null);
}

$("all-violations").addEventListener("click", (event) => {
  event.preventDefault();
  for (const r of document.querySelectorAll("#events tbody tr")) r.classList.remove("selected");
  filterViolations(null);
});

// h:mm:ss.s, as the command line prints it (report.duration_text)
function durationText(seconds) {
  const tenths = Math.round(seconds * 10);
  const h = Math.floor(tenths / 36000), m = Math.floor((tenths % 36000) / 600);
  const rest = tenths % 600;
  return `${h}:${String(m).padStart(2, "0")}:${String(Math.floor(rest / 10)).padStart(2, "0")}.${rest % 10}`;
}

function showReport(report) {
  $("result").hidden = false;
  const s = report.summary;
  const v = $("verdict");
  if (report.verdict === "no_motion") {
    // nothing was proven: neither the green of a valid program nor the red of a failed one
    v.textContent = "No motion: nothing was checked (the program makes no move)";
    v.className = "neutral";
  } else {
    v.textContent = report.ok
      ? `Valid: the whole path stays inside the machine${s.warnings ? ` (${s.warnings} warning${s.warnings > 1 ? "s" : ""})` : ""}`
      : `Invalid: ${s.errors} error${s.errors !== 1 ? "s" : ""}, ${s.warnings} warning${s.warnings !== 1 ? "s" : ""}`;
    v.className = report.ok ? "ok" : "bad";
  }
  // what is wrong and where, in table terms (the joint terms stay in the events)
  $("headline").hidden = !report.headline;
  const xy = report.events.some((e) => e.severity === "error" && e.kind !== "z_limit");
  $("headline").textContent = !report.headline ? ""
    : `${report.headline}. ${xy ? "Find a placement looks for where it fits."
      : "No XY placement changes it: change the Z offset or the tool length."}`;
  const p = report.program;
  const figs = [
    ["lines", p.lines], ["motions", p.motions], ["length", fmt(p.length_mm) + " mm"],
    ["duration", durationText(p.duration_s)], ["units", p.units],
    ["λ range", s.lambda ? `${fmt(s.lambda[0])} – ${fmt(s.lambda[1])}` : "–"],
    ["joint margin", s.margin_mm === null ? "–" : fmt(s.margin_mm) + " mm"],
    ["machine", report.machine.name],
  ];
  const dl = $("figures");
  dl.innerHTML = "";
  for (const [k, val] of figs) {
    const dt = document.createElement("dt"); dt.textContent = k;
    const dd = document.createElement("dd"); dd.textContent = val;
    dl.append(dt, dd);
  }
  const tbody = document.querySelector("#violations tbody");
  tbody.innerHTML = "";
  report.violations.forEach((viol, k) => {
    const tr = document.createElement("tr");
    tr.className = viol.severity;
    tr.dataset.line = viol.line;
    tr.dataset.index = k;
    for (const val of [viol.line, viol.kind, viol.severity, fmt(viol.worst), fmt(viol.limit), viol.message]) {
      const td = document.createElement("td"); td.textContent = val; tr.append(td);
    }
    tr.addEventListener("click", () => selectViolation(k, tr, viol.line));
    tbody.append(tr);
  });
  // the refused lines (kind gcode): errors of their own, no stretch of a motion to draw;
  // the one where the check stopped says which lines were not checked
  const refused = report.refused || [];
  for (const r of refused) {
    const tr = document.createElement("tr");
    tr.className = "error refused";
    tr.dataset.line = r.line;
    let message = `column ${r.column}: ${r.message}`;
    const u = report.unchecked;
    if (u && u.from_line === r.line) message += `. ${u.message[0].toUpperCase()}${u.message.slice(1)}`;
    for (const val of [r.line, r.kind, r.severity, "–", "–", message]) {
      const td = document.createElement("td"); td.textContent = val; tr.append(td);
    }
    tr.addEventListener("click", () => selectViolation(-1, tr, r.line));
    tbody.append(tr);
  }
  showEvents(report);
  const rows = report.violations.length + refused.length;
  $("no-violations").hidden = rows > 0 || report.verdict === "no_motion";
  $("violations").hidden = rows === 0;
  const notes = $("notices");
  notes.innerHTML = "";
  for (const n of report.notices) {
    const li = document.createElement("li");
    li.textContent = (n.line ? `line ${n.line}: ` : "") + n.message;
    notes.append(li);
  }
  const blob = new Blob([JSON.stringify(report, null, 2)], { type: "application/json" });
  $("download-report").href = track(URL.createObjectURL(blob));
}

function track(url) { objectUrls.push(url); return url; }

async function fetchDownload(format, anchor) {
  anchor.textContent = anchor.textContent.replace(/ …$/, "") + " …";
  try {
    const r = await fetch("/v1/trajectory", {
      method: "POST", headers: headers("*/*"), body: JSON.stringify({ ...lastBody, format: format }),
    });
    if (!r.ok) throw new Error((await r.json()).detail || r.statusText);
    return await r.blob();
  } finally {
    anchor.textContent = anchor.textContent.replace(/ …$/, "");
  }
}

for (const [id, format] of [["download-csv", "csv"], ["download-gcode", "gcode"]]) {
  $(id).addEventListener("click", async (event) => {
    const a = event.currentTarget;
    if (a.dataset.ready === "1") return;  // the second, programmatic click downloads
    event.preventDefault();
    if (!lastBody) return;
    try {
      const blob = await fetchDownload(format, a);
      a.href = track(URL.createObjectURL(blob));
      a.dataset.ready = "1";
      a.click();
    } catch (e) { $("progress").textContent = "Download failed: " + e.message; }
  });
}

function resetResults() {
  $("errors").hidden = true;
  $("result").hidden = true;
  $("placement").hidden = true;
  $("source-view").hidden = true;
}

function showPlacement(fit) {
  $("placement").hidden = false;
  const v = $("placement-verdict");
  const o = fit.offset;
  const where = o ? `G54 X${o[0].toFixed(3)} Y${o[1].toFixed(3)} Z${o[2].toFixed(3)} mm` : "";
  const turn = fit.rotation_deg ? `, turned ${fit.rotation_deg}°` : "";
  const noMotion = fit.report.verdict === "no_motion";
  const [dx, dy] = fit.shift || [0, 0];
  const signed = (d) => (d >= 0 ? "+" : "") + d.toFixed(3);
  const moved = dx === 0 && dy === 0 ? "where it is"
    : `if moved X${signed(dx)} Y${signed(dy)} mm (${Math.hypot(dx, dy).toFixed(1)} mm)`;
  v.textContent = noMotion ? "No motion: nothing to place"
    : fit.fits && fit.nearest ? `Fits ${moved}: ${where}${turn}`
    : fit.fits ? `Fits at ${where}${turn}` : "Does not fit anywhere on this machine";
  v.className = noMotion ? "neutral" : fit.fits ? "ok" : "bad";
  $("placement-reason").hidden = fit.fits;
  $("placement-reason").textContent = fit.reason ? `Why: ${fit.reason}.` : "";
  const figs = [
    [fit.fits ? "margin" : "least bad margin", fit.margin_mm === null ? "–" : fit.margin_mm.toFixed(3) + " mm (ρ1, ρ2 to their limits over the whole path)"],
  ];
  if (!fit.fits && o) figs.push(["least bad offset", where + turn]);
  if (fit.region) {
    const xs = fit.region.polygon.map((p) => p[0]);
    const ys = fit.region.polygon.map((p) => p[1]);
    const w = Math.max(...xs) - Math.min(...xs), h = Math.max(...ys) - Math.min(...ys);
    figs.push(["valid offsets", `a region of ${fit.region.area_mm2.toFixed(1)} mm² (${w.toFixed(1)} × ${h.toFixed(1)} mm), green in the picture`]);
  }
  const dl = $("placement-figures");
  dl.innerHTML = "";
  for (const [k, val] of figs) {
    const dt = document.createElement("dt"); dt.textContent = k;
    const dd = document.createElement("dd"); dd.textContent = val;
    dl.append(dt, dd);
  }
  $("placement-gcode").textContent = fit.gcode || "";
  if (fit.fits && o) {
    ["offset-x", "offset-y", "offset-z"].forEach((id, i) => { $(id).value = String(o[i]); });
  }
}

$("fit").addEventListener("click", async () => {
  resetResults();
  let body;
  try { body = requestBody(); } catch (e) { setBusy(false, e.message); return; }
  body.rotate = $("rotate").checked;
  body.nearest = $("nearest").checked;
  if (body.nearest) body.margin = Number($("margin").value || "1");
  delete body.tolerance;
  programText = body.program;
  const started = performance.now();
  setBusy(true, "Searching…");
  const tick = setInterval(() => {
    $("progress").textContent = `Searching… ${((performance.now() - started) / 1000).toFixed(1)} s`;
  }, 200);
  try {
    const [res, pic] = await Promise.all([
      fetch("/v1/fit", { method: "POST", headers: headers("application/json"), body: JSON.stringify(body) }),
      fetch("/v1/fit", { method: "POST", headers: headers("image/svg+xml"), body: JSON.stringify({ ...body, format: "svg" }) }),
    ]);
    if (!res.ok) { showErrors(await res.json()); setBusy(false, ""); return; }
    const fit = await res.json();
    showPlacement(fit);
    lastBody = { ...body, offset: fit.offset || body.offset };
    delete lastBody.rotate;
  delete lastBody.nearest;
  delete lastBody.margin;
    showReport(fit.report);
    $("picture").innerHTML = pic.ok ? await pic.text() : "<p>(no picture: " + pic.status + ")</p>";
    setBusy(false, `Done in ${((performance.now() - started) / 1000).toFixed(1)} s`);
  } catch (e) {
    setBusy(false, "The service did not answer: " + e.message);
  } finally {
    clearInterval(tick);
  }
});

$("request").addEventListener("submit", async (event) => {
  event.preventDefault();
  resetResults();
  for (const url of objectUrls) URL.revokeObjectURL(url);
  objectUrls = [];
  for (const id of ["download-csv", "download-gcode"]) { $(id).dataset.ready = ""; $(id).href = "#"; }
  let body;
  try { body = requestBody(); } catch (e) { setBusy(false, e.message); return; }
  programText = body.program;
  lastBody = body;
  const started = performance.now();
  setBusy(true, "Validating…");
  const tick = setInterval(() => {
    $("progress").textContent = `Validating… ${((performance.now() - started) / 1000).toFixed(1)} s`;
  }, 200);
  try {
    const [rep, pic] = await Promise.all([
      fetch("/v1/validate", { method: "POST", headers: headers("application/json"), body: JSON.stringify(body) }),
      fetch("/v1/plot", { method: "POST", headers: headers("image/svg+xml"), body: JSON.stringify(body) }),
    ]);
    if (!rep.ok) { showErrors(await rep.json()); setBusy(false, ""); return; }
    showReport(await rep.json());
    $("picture").innerHTML = pic.ok ? await pic.text() : "<p>(no picture: " + pic.status + ")</p>";
    setBusy(false, `Done in ${((performance.now() - started) / 1000).toFixed(1)} s`);
  } catch (e) {
    setBusy(false, "The service did not answer: " + e.message);
  } finally {
    clearInterval(tick);
  }
});

// With PKMCHECK_API_KEYS set, the machine list needs the key: reload it once typed.
$("api-key").addEventListener("change", loadMachines);
loadMachines();
