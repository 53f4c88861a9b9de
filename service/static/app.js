// pkmcheck's page: plain JavaScript, no library, no network but the service itself.
"use strict";

const $ = (id) => document.getElementById(id);
let lastRequest = null;  // what the downloads send again: {fields, file}
let objectUrls = [];
let chosenFile = null;  // a chosen file is uploaded as it is, never copied into the text box
let currentReport = null;
let iniText = null;  // the chosen INI's text: the report is then timed (its `ini` field)

// The program's source lines, for the errors and the source view: a pasted program's
// text, or the chosen file read once its answer is in. The line starts are found on the
// first use (one pass of indexOf, fast on millions of lines).
const source = { text: "", starts: null, sep: "\n" };

function setSource(text) {
  source.text = text;
  source.starts = null;
  source.sep = text.includes("\n") || !text.includes("\r") ? "\n" : "\r";
}

function sourceLineCount() {
  if (source.starts === null) {
    const starts = [0];
    for (let i = source.text.indexOf(source.sep); i !== -1; i = source.text.indexOf(source.sep, i + 1)) {
      starts.push(i + 1);
    }
    source.starts = starts;
  }
  return source.starts.length;
}

function sourceLine(n) {
  if (n < 1 || n > sourceLineCount()) return undefined;
  const end = n < source.starts.length ? source.starts[n] - 1 : source.text.length;
  return source.text.slice(source.starts[n - 1], end).replace(/\r$/, "");
}

function authHeaders(accept) {
  const h = { "Accept": accept };
  const key = $("api-key").value.trim();
  if (key) h["X-API-Key"] = key;
  return h;
}

function headers(accept) {
  return { ...authHeaders(accept), "Content-Type": "application/json" };
}

function megabytes(n) {
  return n >= 1e6 ? `${(n / 1e6).toFixed(1)} MB` : n >= 1e3 ? `${(n / 1e3).toFixed(1)} kB` : `${n} bytes`;
}

// One POST: the fields as JSON, or with a chosen file a multipart form whose `program`
// field is the file itself. XMLHttpRequest for its upload progress: `onUpload(sent,
// total)` while the body goes, `onSent()` once the service has all of it and checks.
// Resolves with {ok, status, type, text, blob}; rejects only when nothing was answered.
function post(url, fields, file, accept, { onUpload, onSent, binary } = {}) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open("POST", url);
    for (const [k, v] of Object.entries(authHeaders(accept))) xhr.setRequestHeader(k, v);
    xhr.responseType = binary ? "blob" : "text";
    let body;
    if (file) {
      body = new FormData();
      body.append("program", file, file.name);
      for (const [k, v] of Object.entries(fields)) {
        if (k === "program" || v === undefined || v === null) continue;
        body.append(k, typeof v === "object" ? (Array.isArray(v) ? v.join(",") : JSON.stringify(v)) : String(v));
      }
    } else {
      xhr.setRequestHeader("Content-Type", "application/json");
      body = JSON.stringify(fields);
    }
    if (onUpload) xhr.upload.addEventListener("progress", (e) => onUpload(e.loaded, e.lengthComputable ? e.total : 0));
    if (onSent) xhr.upload.addEventListener("load", onSent);
    xhr.addEventListener("load", () => resolve({
      ok: xhr.status >= 200 && xhr.status < 300, status: xhr.status,
      type: xhr.getResponseHeader("Content-Type") || "",
      text: binary ? "" : xhr.responseText, blob: binary ? xhr.response : null,
    }));
    xhr.addEventListener("error", () => reject(new Error(
      file ? `the upload of ${file.name} (${megabytes(file.size)}) was cut off: the service may refuse `
        + "files this large (PKMCHECK_MAX_UPLOAD_BYTES) or be unreachable" : "no answer")));
    xhr.addEventListener("timeout", () => reject(new Error("no answer in time")));
    xhr.send(body);
  });
}

// The problem of a refused request as JSON, or one made up from the status.
function problemOf(answer) {
  try {
    const p = JSON.parse(answer.text);
    if (p && typeof p === "object" && p.title) return p;
  } catch (e) { /* not JSON */ }
  return { title: `The service answered ${answer.status}`, detail: answer.text.slice(0, 300) };
}

// While a request runs: the upload's share, then "checking… N s" until the answer.
function progressFor(what) {
  const started = performance.now();
  let sentAt = null;
  const bar = $("upload-progress");
  const tick = setInterval(() => {
    if (sentAt !== null) $("progress").textContent = `${what}: checking… ${((performance.now() - sentAt) / 1000).toFixed(0)} s`;
  }, 250);
  return {
    onUpload(sent, total) {
      if (!total) return;
      bar.hidden = false; bar.max = total; bar.value = sent;
      $("progress").textContent = `${what}: uploading… ${Math.floor((100 * sent) / total)} % of ${megabytes(total)}`;
    },
    onSent() {
      sentAt = performance.now(); bar.hidden = true;
      $("progress").textContent = `${what}: checking… 0 s`;
    },
    stop() { clearInterval(tick); bar.hidden = true; return (performance.now() - started) / 1000; },
  };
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
  showZone($("machine").value);
}

$("machine").addEventListener("change", () => {
  const custom = $("machine").value === "__custom__";
  $("machine-json").hidden = !custom;
  $("machine-json-label").hidden = !custom;
  $("machine-help").hidden = !custom;
  showZone($("machine").value);
});

function showChosenFile(f) {
  chosenFile = f || null;
  $("file-chosen").hidden = !chosenFile;
  $("file-name").textContent = chosenFile ? `${chosenFile.name}, ${megabytes(chosenFile.size)}: uploaded as it is` : "";
  if (!chosenFile) $("program-file").value = "";
  else $("program-text").value = "";
}

$("program-file").addEventListener("change", () => showChosenFile($("program-file").files[0]));
$("file-clear").addEventListener("click", () => showChosenFile(null));
// typing a program in the box replaces the chosen file
$("program-text").addEventListener("input", () => { if (chosenFile && $("program-text").value) showChosenFile(null); });

// The chosen INI is read at once (a few kB) and sent as the `ini` field; its name is shown
// once it is read, so that what is shown is what is sent.
function showChosenIni(f) {
  iniText = null;
  $("ini-chosen").hidden = true;
  $("ini-name").textContent = "";
  if (!f) { $("ini-file").value = ""; return; }
  f.text().then((text) => {
    iniText = text;
    $("ini-name").textContent = `${f.name}: the program is timed under its limits`;
    $("ini-chosen").hidden = false;
  });
}

$("ini-file").addEventListener("change", () => showChosenIni($("ini-file").files[0]));
$("ini-clear").addEventListener("click", () => showChosenIni(null));

function requestBody() {
  let machine = $("machine").value;
  if (machine === "__custom__") {
    try { machine = JSON.parse($("machine-json").value); }
    catch (e) { throw new Error("The machine description is not valid JSON: " + e.message); }
  }
  const body = {
    program: chosenFile ? undefined : $("program-text").value,
    machine: machine,
    offset: ["offset-x", "offset-y", "offset-z"].map((id) => Number($(id).value || 0)),
  };
  const tol = $("tolerance").value;
  if (tol !== "") body.tolerance = Number(tol);
  if (iniText !== null) body.ini = iniText;
  return body;
}

function setBusy(busy, text) {
  $("validate").disabled = busy;
  $("fit").disabled = busy;
  $("optimize").disabled = busy;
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
  for (const e of problem.errors || []) {
    const li = document.createElement("li");
    li.className = "gcode-error";
    li.dataset.line = e.line;
    const where = document.createElement("strong");
    where.textContent = `line ${e.line}, column ${e.column}: `;
    li.append(where, document.createTextNode(e.message));
    const src = sourceLine(e.line);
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
  const pre = $("source");
  pre.innerHTML = "";
  for (let n = Math.max(1, line - 3); n <= Math.min(sourceLineCount(), line + 3); n++) {
    const span = document.createElement("span");
    span.textContent = `${String(n).padStart(5)} | ${sourceLine(n)}`;
    if (n === line) span.className = "current";
    pre.append(span);
  }
  $("source-title").textContent = `Source around line ${line}`;
  $("source-view").hidden = false;
}

// Scroll `el` into view inside its scrolling `box` only, never the window.
function revealIn(box, el) {
  const b = box.getBoundingClientRect(), r = el.getBoundingClientRect();
  if (r.top < b.top) box.scrollTop -= b.top - r.top + 8;
  else if (r.bottom > b.bottom) box.scrollTop += r.bottom - b.bottom + 8;
}

// The picture into view only when it is off-screen (the narrow, one-column layout).
function revealPicture() {
  const r = $("picture").getBoundingClientRect();
  if (r.bottom < 0 || r.top > window.innerHeight) $("picture").scrollIntoView({ block: "nearest" });
}

function selectViolation(k) {
  const row = document.querySelector(`#violations tbody tr[data-index="${k}"]`);
  if (!row) return;
  if (row.classList.contains("filtered")) clearEvent();
  for (const tr of document.querySelectorAll("#violations tbody tr")) tr.classList.remove("selected");
  row.classList.add("selected");
  revealIn($("lists"), row);
  for (const g of document.querySelectorAll("#picture g.highlight")) g.classList.remove("highlight");
  const groups = stretches(k);
  for (const g of groups) g.classList.add("highlight");
  picture.label(groups[0], `L${currentReport.violations[k].line}`);
  picture.keepVisible(groups);
  revealPicture();
  showSource(currentReport.violations[k].line);
}

// A refused line has no stretch in the picture: its row and its source line only.
function selectRefused(row, line) {
  for (const tr of document.querySelectorAll("#violations tbody tr")) tr.classList.remove("selected");
  row.classList.add("selected");
  revealIn($("lists"), row);
  for (const g of document.querySelectorAll("#picture g.highlight")) g.classList.remove("highlight");
  showSource(line);
}

function clearEvent() {
  for (const r of document.querySelectorAll("#events tbody tr")) r.classList.remove("selected");
  for (const g of document.querySelectorAll("#picture g.in-event")) g.classList.remove("in-event");
  markTimedWindow($("timing-charts"), null);
  filterViolations(null);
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

// a check's declaration from checks.js (the built-in checks'); a kind it does not list (a
// check added where the report was made) is known by its name only
function checkOf(kind) {
  const check = typeof CHECKS === "object" ? CHECKS[kind] : undefined;
  return check === undefined ? { label: kind, unit: "", leaves: null, family: "path" } : check;
}

// what a check asks: the kind cell's tooltip
function kindTitle(kind) {
  const check = checkOf(kind);
  return check.unit ? `${check.label} (${check.unit})` : check.label;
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
    tr.children[1].title = kindTitle(ev.kind);
    if (ev.t_start_s !== undefined) {
      // a timed event: its window in its chart (no stretch of a path to show)
      tr.addEventListener("click", () => {
        clearEvent();
        tr.classList.add("selected");
        filterViolations([]);
        const tv = (report.timing.violations || []).find((v) => v.kind === ev.kind && v.axis === ev.axis
          && v.motions[0] === ev.motions[0] && v.motions[1] === ev.motions[1]);
        const rect = markTimedWindow($("timing-charts"), tv);
        if (rect) rect.closest("figure").scrollIntoView({ block: "nearest" });
        showSource(ev.worst_line);
      });
      tbody.append(tr);
      continue;
    }
    tr.addEventListener("click", () => {
      clearEvent();
      tr.classList.add("selected");
      const ks = eventViolations(report, ev);
      filterViolations(ks);
      // its stretches stand out in the picture, kept in view
      const groups = ks.flatMap(stretches);
      for (const g of groups) g.classList.add("in-event");
      picture.keepVisible(groups);
      revealPicture();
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
  clearEvent();
});

// h:mm:ss.s, as the command line prints it (report.duration_text)
function durationText(seconds) {
  const tenths = Math.round(seconds * 10);
  const h = Math.floor(tenths / 36000), m = Math.floor((tenths % 36000) / 600);
  const rest = tenths % 600;
  return `${h}:${String(m).padStart(2, "0")}:${String(Math.floor(rest / 10)).padStart(2, "0")}.${rest % 10}`;
}

function showReport(report) {
  currentReport = report;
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
  const xy = report.events.some((e) => e.severity === "error" && checkOf(e.kind).leaves !== "z_travel");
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
    tr.children[1].title = kindTitle(viol.kind);
    tr.addEventListener("click", () => selectViolation(k));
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
    tr.addEventListener("click", () => selectRefused(tr, r.line));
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
  showTiming(report);
  const blob = new Blob([JSON.stringify(report, null, 2)], { type: "application/json" });
  $("download-report").href = track(URL.createObjectURL(blob));
}

// The timing (with an INI, or a machine with dynamics): the planner's cycle time and the
// joints' velocity and acceleration charts (timing.js).
function showTiming(report) {
  const t = report.timing;
  $("timing").hidden = !t;
  if (!t) { $("timing-charts").innerHTML = ""; return; }
  $("timing-summary").textContent = `Timed as LinuxCNC's planner runs it (exact stop): ${durationText(t.cycle_time_s)}`
    + ` (constant feed: ${durationText(t.constant_feed_estimate_s)}), ${fmt(t.accelerating_s)} s accelerating;`
    + ` ${t.violations.length} joint velocity/acceleration warning${t.violations.length !== 1 ? "s" : ""}`
    + (t.per_motion ? "" : ". Beyond 100,000 motions the report has no per-motion peaks: the charts show the limits and the windows only");
  showTimingCharts($("timing-charts"), t, {
    onPoint(p, values) {
      const src = p.line === null ? undefined : sourceLine(p.line);
      $("timing-tip").textContent = `t = ${p.t.toFixed(3)} s`
        + (p.line === null ? "" : ` · line ${p.line}${src === undefined ? "" : " | " + src.trim()} — ${values}`);
    },
    onChoose(p, violation) {
      markTimedWindow($("timing-charts"), violation);
      if (violation) showSource(violation.worst_line);
      else if (p.line !== null) showSource(p.line);
    },
  });
}

function track(url) { objectUrls.push(url); return url; }

async function fetchDownload(format, anchor) {
  anchor.textContent = anchor.textContent.replace(/ …$/, "") + " …";
  try {
    const { fields, file } = lastRequest;
    const r = await post("/v1/trajectory", { ...fields, format: format }, file, "*/*", { binary: true });
    if (!r.ok) throw new Error(problemOf({ ...r, text: await r.blob.text() }).detail || `status ${r.status}`);
    return r.blob;
  } finally {
    anchor.textContent = anchor.textContent.replace(/ …$/, "");
  }
}

for (const [id, format] of [["download-csv", "csv"], ["download-gcode", "gcode"]]) {
  $(id).addEventListener("click", async (event) => {
    const a = event.currentTarget;
    if (a.dataset.ready === "1") return;  // the second, programmatic click downloads
    event.preventDefault();
    if (!lastRequest) return;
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
  $("optimized").hidden = true;
  $("source-view").hidden = true;
}

function showPlacement(fit) {
  $("placement").hidden = false;
  const v = $("placement-verdict");
  const o = fit.offset;
  const where = o ? `G54 X${o[0].toFixed(3)} Y${o[1].toFixed(3)} Z${o[2].toFixed(3)} mm` : "";
  const turn = fit.rotation_deg ? `, turned ${fit.rotation_deg}°` : "";
  const noMotion = fit.report.verdict === "no_motion";
  // a spatial machine (three joints) searches and moves the offset in X, Y and Z
  const joints = fit.report.machine.joint_limits.length === 3 ? "ρ1, ρ2, ρ3" : "ρ1, ρ2";
  const shift = fit.shift || [0, 0];
  const signed = (d) => (d >= 0 ? "+" : "") + d.toFixed(3);
  const moved = shift.every((d) => d === 0) ? "where it is"
    : `if moved ${shift.map((d, i) => "XYZ"[i] + signed(d)).join(" ")} mm (${Math.hypot(...shift).toFixed(1)} mm)`;
  v.textContent = noMotion ? "No motion: nothing to place"
    : fit.fits && fit.nearest ? `Fits ${moved}: ${where}${turn}`
    : fit.fits ? `Fits at ${where}${turn}` : "Does not fit anywhere on this machine";
  v.className = noMotion ? "neutral" : fit.fits ? "ok" : "bad";
  $("placement-reason").hidden = fit.fits;
  $("placement-reason").textContent = fit.reason ? `Why: ${fit.reason}.` : "";
  const figs = [
    [fit.fits ? "margin" : "least bad margin", fit.margin_mm === null ? "–" : fit.margin_mm.toFixed(3) + ` mm (${joints} to their limits over the whole path)`],
  ];
  if (!fit.fits && o) figs.push(["least bad offset", where + turn]);
  if (fit.region) {
    // The region is of G54 offsets (machine coordinates); the picture is in program
    // coordinates at the offset found, where the region is drawn as the places the part
    // zero may go: the same region seen from the found zero, each range in its own terms.
    const range = (pts, i) => `${Math.min(...pts.map((q) => q[i])).toFixed(1)} … ${Math.max(...pts.map((q) => q[i])).toFixed(1)}`;
    const poly = fit.region.polygon;
    const r = -(fit.rotation_deg || 0) * Math.PI / 180;
    const seen = poly.map(([x, y]) => {
      const dx = x - o[0], dy = y - o[1];
      return [dx * Math.cos(r) - dy * Math.sin(r), dx * Math.sin(r) + dy * Math.cos(r)];
    });
    figs.push(["valid offsets", `a region of ${fit.region.area_mm2.toFixed(1)} mm²: G54 X ${range(poly, 0)}, Y ${range(poly, 1)} mm (machine coordinates)`]);
    figs.push(["in the picture", `green, in the picture's program coordinates: X ${range(seen, 0)}, Y ${range(seen, 1)} mm (the part zero may go anywhere in it)`]);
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

// The parts of a multipart/mixed answer (the JSON answer, then the picture or the problem
// that stands for it), each { type, text }.
function partsOf(answer) {
  const m = /boundary="?([^";]+)"?/.exec(answer.type);
  if (!m) throw new Error(`the service answered ${answer.type || "nothing"} where two parts were asked for`);
  // the body: --B CRLF headers CRLF CRLF body CRLF --B ... --B-- (the service draws B so
  // that it occurs in no part)
  return answer.text.split("--" + m[1]).slice(1, -1).map((chunk) => {
    const at = chunk.indexOf("\r\n\r\n");
    const type = (/^content-type:\s*(.+)$/im.exec(chunk.slice(0, at)) || ["", ""])[1].trim();
    return { type, text: chunk.slice(at + 4, -2) };
  });
}

// From this size of program (bytes) the page asks for a validation's report and picture
// in one request: uploading and checking it twice costs more than the report waiting
// for its picture (a small program's verdict is shown at once, its picture after it).
const ONE_REQUEST_BYTES = 1 << 20;

// Ask for the JSON answer and (unless `picture` is false) its picture. A placement, and a
// large program's validation, in one request (two parts: the JSON of /v1/fit, or the
// report of /v1/validate from /v1/plot, then the picture), so that the program is
// uploaded and checked or placed once; a small program's report, then its picture.
async function run(url, fields, label, onAnswer, { picture: drawn = true } = {}) {
  const file = chosenFile;
  const size = file ? file.size : (fields.program || "").length;
  const together = drawn && (url === "/v1/fit" || size >= ONE_REQUEST_BYTES);
  let prog = progressFor(label);
  setBusy(true, file ? `${label}: uploading ${file.name}…` : `${label}…`);
  try {
    const answer = together
      ? await post(url === "/v1/fit" ? url : "/v1/plot", { ...fields, format: "svg" }, file, "multipart/mixed", prog)
      : await post(url, fields, file, "application/json", prog);
    const seconds = prog.stop();
    if (file) setSource(await file.text());
    if (!answer.ok) {
      showErrors(problemOf(answer));
      setBusy(false, `Refused (${answer.status}) after ${seconds.toFixed(1)} s`);
      return;
    }
    const [first, pic] = together ? partsOf(answer) : [answer, null];
    lastRequest = { fields: onAnswer(JSON.parse(first.text)), file: file };
    if (together) {
      if (pic && pic.type.startsWith("image/svg+xml")) picture.show(pic.text);
      else $("picture").textContent = `(no picture: ${pic ? problemOf({ text: pic.text, status: 0 }).detail : "none sent"})`;
      setBusy(false, `Done in ${seconds.toFixed(1)} s`);
      return;
    }
    if (!drawn) {
      setBusy(false, `Done in ${seconds.toFixed(1)} s`);
      return;
    }
    prog = progressFor("Drawing the picture");
    setBusy(true, "Drawing the picture…");
    const drawing = await post("/v1/plot", { ...fields, format: "svg" }, file, "image/svg+xml", prog);
    if (drawing.ok) picture.show(drawing.text);
    else $("picture").textContent = `(no picture: ${problemOf(drawing).title})`;
    setBusy(false, `Done in ${(prog.stop() + seconds).toFixed(1)} s`);
  } catch (e) {
    prog.stop();
    setBusy(false, "The service did not answer: " + e.message);
  }
}

function startRequest() {
  resetResults();
  currentReport = null;
  picture.svg = null;
  $("picture").innerHTML = "";
  for (const url of objectUrls) URL.revokeObjectURL(url);
  objectUrls = [];
  for (const id of ["download-csv", "download-gcode"]) { $(id).dataset.ready = ""; $(id).href = "#"; }
  const body = requestBody();
  setSource(chosenFile ? "" : body.program);
  return body;
}

$("fit").addEventListener("click", async () => {
  let body;
  try { body = startRequest(); } catch (e) { setBusy(false, e.message); return; }
  body.rotate = $("rotate").checked;
  body.nearest = $("nearest").checked;
  if (body.nearest) body.margin = Number($("margin").value || "1");
  delete body.tolerance;
  delete body.ini;  // the placement search does not time the program (it refuses an INI)
  await run("/v1/fit", body, "Searching", (fit) => {
    showPlacement(fit);
    showReport(fit.report);
    const { rotate, nearest, margin, ...rest } = body;
    return { ...rest, offset: fit.offset || body.offset };
  });
});

function percent(x) { return (100 * x).toFixed(1) + " %"; }

// The answer of /v1/optimize: the cycle times, the joints' worst use, the lines changed
// and the program to download; or the motions no feed holds.
function showOptimized(result, name) {
  $("optimized").hidden = false;
  const v = $("optimized-verdict");
  v.className = result.holds ? "ok" : "bad";
  v.textContent = !result.holds ? "Cannot be made to run within the joints' limits"
    : result.lines_changed ? `Runs within the joints' limits with ${result.lines_changed} line(s) changed`
    : "Runs within the joints' limits as it is";
  const figs = [["cycle time before", result.cycle_time_before_s.toFixed(3) + " s"]];
  if (result.holds) figs.push(["cycle time after", result.cycle_time_after_s.toFixed(3) + " s"]);
  const w = result.holds ? result.worst_after : result.worst_before;
  if (w) {
    figs.push([`worst joint velocity ${result.holds ? "after" : "before"}`, `${percent(w.velocity)} of its limit (${w.velocity_axis}, line ${w.velocity_line})`]);
    figs.push([`worst joint acceleration ${result.holds ? "after" : "before"}`, `${percent(w.acceleration)} of its limit (${w.acceleration_axis}, line ${w.acceleration_line})`]);
  }
  const dl = $("optimized-figures");
  dl.innerHTML = "";
  for (const [k, val] of figs) {
    const dt = document.createElement("dt"), dd = document.createElement("dd");
    dt.textContent = k;
    dd.textContent = val;
    dl.append(dt, dd);
  }
  const list = $("optimized-lines");
  list.innerHTML = "";
  const rows = result.holds
    ? result.changes.map((c) => [c.line, `${c.before}  →  ${c.after}`])
    : result.cannot_hold.map((c) => [c.line, `column ${c.column}: ${c.message}`]);
  for (const [line, text] of rows) {
    const li = document.createElement("li");
    const where = document.createElement("strong");
    where.textContent = `line ${line}: `;
    li.append(where, document.createTextNode(text));
    list.append(li);
  }
  const a = $("download-optimized");
  a.hidden = !result.holds;
  if (result.holds) {
    a.href = track(URL.createObjectURL(new Blob([result.program], { type: "text/plain" })));
    a.download = name.replace(/(\.[^.]*)?$/, "-optimized$1");
  }
}

$("optimize").addEventListener("click", async () => {
  let body;
  try { body = startRequest(); } catch (e) { setBusy(false, e.message); return; }
  delete body.tolerance;
  const name = chosenFile ? chosenFile.name : "program.ngc";
  await run("/v1/optimize", body, "Optimising", (result) => {
    showOptimized(result, name);
    return body;
  }, { picture: false });
});

$("request").addEventListener("submit", async (event) => {
  event.preventDefault();
  let body;
  try { body = startRequest(); } catch (e) { setBusy(false, e.message); return; }
  await run("/v1/validate", body, "Validating", (report) => { showReport(report); return body; });
});

// With PKMCHECK_API_KEYS set, the machine list needs the key: reload it once typed.
$("api-key").addEventListener("change", loadMachines);
loadMachines();
