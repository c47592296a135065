// taskkb console: one page, views chosen by the URL fragment. Everything shown comes from the JSON
// endpoints planners use; nothing here talks to the store. No build step, no framework.
"use strict";

const COLOURS = { idle: "#d9d9d9", grasp: "#4e79a7", move: "#f28e2b", handover: "#e15759", screw: "#59a14f", hold: "#b07aa1" };
const EXTRA = ["#76b7b2", "#edc948", "#ff9da7", "#9c755f", "#bab0ac"];
const ROLE_ORDER = { main: 0, assistant: 1 };
const TOKEN_KEY = "taskkb-token";
const PAGE = 20;

const view = () => document.getElementById("view");

// ---- small DOM helpers (text only: never innerHTML with data) ----
function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (k === "dataset") Object.assign(e.dataset, v);
    else e.setAttribute(k, v === true ? "" : String(v));
  }
  for (const c of children.flat(Infinity)) if (c !== null && c !== undefined && c !== false) e.append(c instanceof Node ? c : String(c));
  return e;
}
const SVGNS = "http://www.w3.org/2000/svg";
function sv(tag, attrs, ...children) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) if (v !== undefined && v !== null) e.setAttribute(k, String(v));
  for (const c of children) if (c !== null && c !== undefined) e.append(c instanceof Node ? c : String(c));
  return e;
}
const fmt = (x, d = 2) => (x === null || x === undefined || Number.isNaN(x) ? "" : Number(x).toFixed(d));
function colourOf(motion, extra) {
  if (COLOURS[motion]) return COLOURS[motion];
  if (!extra.has(motion)) extra.set(motion, EXTRA[extra.size % EXTRA.length]);
  return extra.get(motion);
}
function table(headers, rows, attrs) {
  return el("table", Object.assign({ class: "kb" }, attrs), el("thead", {}, el("tr", {}, headers.map((h) => el("th", { class: /^(#|count|support|start|end|duration|mean|min|max|prior|meantime|occurrences)/.test(h) ? "num" : null }, h)))),
    el("tbody", {}, rows));
}
function td(v, num) { return el("td", { class: num ? "num" : null }, v); }
// An API instant (ISO 8601, UTC) in the browser's local time, compact: "2026-12-15 13:30".
function localTime(iso) {
  const t = new Date(iso);
  if (!iso || Number.isNaN(t.getTime())) return "";
  const p = (n) => String(n).padStart(2, "0");
  return `${t.getFullYear()}-${p(t.getMonth() + 1)}-${p(t.getDate())} ${p(t.getHours())}:${p(t.getMinutes())}`;
}
function whenCell(iso) {
  // null: a graph written before ingest times were recorded
  return el("td", { class: "ingested" }, iso ? el("time", { datetime: iso, title: iso }, localTime(iso)) : el("span", { class: "muted", title: "not recorded" }, "—"));
}

// ---- the token (kept for this tab's session only) ----
const token = () => sessionStorage.getItem(TOKEN_KEY) || "";
function showTokenState() {
  const s = document.getElementById("token-state");
  s.textContent = token() ? "token kept" : "reading only";
  s.className = token() ? "ok" : "muted";
}

// ---- the API ----
class ApiError extends Error {
  constructor(status, body) {
    super((body && body.error) || `HTTP ${status}`);
    this.status = status; this.body = body || {};
  }
}
let reachable = true;
function banner(text) {
  const b = document.getElementById("banner");
  b.hidden = !text; b.textContent = text || "";
}
async function api(path, opts = {}) {
  const headers = Object.assign({ Accept: "application/json" }, opts.headers || {});
  if (opts.auth && token()) headers.Authorization = `Bearer ${token()}`;
  let r;
  try {
    r = await fetch(path, Object.assign({}, opts, { headers }));
  } catch (exc) {
    reachable = false;
    banner(`The taskkb server at ${location.origin} cannot be reached (${exc.message}). Is \`taskkb serve\` running? Retry by reloading.`);
    throw new ApiError(0, { error: "server unreachable" });
  }
  if (!reachable) { reachable = true; banner(""); }
  const text = opts.raw ? null : await r.text();
  if (!r.ok) {
    let body; try { body = JSON.parse(text); } catch (_) { body = { error: text || r.statusText }; }
    throw new ApiError(r.status, body);
  }
  if (opts.raw) return r;
  const ct = r.headers.get("content-type") || "";
  return ct.includes("json") ? JSON.parse(text) : text;
}
// An error as the API reported it, field by field.
function errorBox(exc, what) {
  const b = exc.body || {};
  const fields = [["status", exc.status || "no answer"], ["error", b.error || exc.message], ["where", b.where], ["reason", b.reason], ["request id", b.request_id]]
    .filter(([, v]) => v !== undefined && v !== null && v !== "");
  return el("div", { class: "error", role: "alert" }, what ? el("strong", {}, what) : null,
    el("dl", {}, fields.map(([k, v]) => [el("dt", {}, k), el("dd", {}, String(v))])));
}

// ---- readiness: the browser tests measure time to content from this mark ----
// Every route() has a number; a page that is still loading when the next route starts (a quick
// click on, a hash set by hand) must not draw over it: its setView throws Stale and ready is a no-op.
let routeSeq = 0;
class Stale extends Error {}
function ready(seq, name) {
  if (seq !== routeSeq) return;
  document.body.dataset.ready = name;
  window.taskkbReady = { page: name, ms: performance.now() };
}
function setView(seq, title, ...children) {
  if (seq !== routeSeq) throw new Stale();
  const v = view();
  v.replaceChildren(el("h1", {}, title), ...children);
  return v;
}
function activeNav(name) {
  for (const a of document.querySelectorAll("header nav a[data-nav]")) a.classList.toggle("active", a.dataset.nav === name);
}
let tasksCache = null;
async function tasks() { if (!tasksCache) tasksCache = await api("/tasks"); return tasksCache; }

// ================= demonstrations: list, upload, delete =================
async function demosPage(seq, params) {
  activeNav("demos");
  const offset = Math.max(0, parseInt(params.get("offset") || "0", 10) || 0);
  const task = params.get("task") || "";
  const q = new URLSearchParams({ offset, limit: PAGE }); if (task) q.set("task", task);
  const [page, ts] = await Promise.all([api(`/demonstrations?${q}`), tasks()]);
  // Set aside or not: each shown task's model lists the demonstrations it leaves out (PATCH excluded).
  const shownTasks = [...new Set(page.items.map((d) => d.task))];
  const models = await Promise.all(shownTasks.map((t) => api(`/tasks/${encodeURIComponent(t)}/graph`).catch(() => null)));
  const aside = new Set(models.flatMap((m) => (m && m.excluded) || []));
  const filter = el("select", { id: "task-filter", onchange: (e) => go("/", { task: e.target.value }) },
    el("option", { value: "" }, "all tasks"), ts.map((t) => el("option", { value: t.task, selected: t.task === task }, t.task)));
  const rows = page.items.map((d) => el("tr", { dataset: { demo: d.demo_id } },
    el("td", {}, el("a", { href: `#/demo/${encodeURIComponent(d.demo_id)}` }, d.demo_id)),
    el("td", {}, el("a", { href: `#/task/${encodeURIComponent(d.task)}` }, d.task)),
    td(d.format), td(fmt(d.duration, 1), true), td(d.occurrences, true), whenCell(d.ingested),
    el("td", { class: "model-state" }, aside.has(d.demo_id) ? el("span", { class: "error" }, "set aside") : "in the model"),
    el("td", {}, el("button", { class: "aside", onclick: () => setAside(d.demo_id, !aside.has(d.demo_id)) }, aside.has(d.demo_id) ? "restore" : "set aside"),
      " ", el("button", { class: "danger", onclick: () => removeDemo(d.demo_id) }, "delete"))));
  const last = Math.min(page.offset + page.items.length, page.total);
  const pager = el("div", { class: "pager" },
    el("button", { disabled: offset <= 0, onclick: () => go("/", { task, offset: Math.max(0, offset - PAGE) }) }, "← previous"),
    el("span", { id: "page-info" }, page.total ? `${page.offset + 1}–${last} of ${page.total}` : "none stored"),
    el("button", { disabled: last >= page.total, onclick: () => go("/", { task, offset: offset + PAGE }) }, "next →"));
  const taskCards = el("div", { class: "row" }, ts.map((t) => el("div", { class: "card" },
    el("strong", {}, el("a", { href: `#/task/${encodeURIComponent(t.task)}` }, t.task)),
    el("div", { class: "muted" }, `${t.demonstrations} demonstrations · ${t.primitives} primitives · ${t.pairs} cooperative pairs`),
    el("a", { href: `#/skills/${encodeURIComponent(t.task)}` }, "skill library"))));
  setView(seq, "Demonstrations", taskCards,
    el("div", { class: "pager" }, el("label", {}, "task ", filter)),
    table(["demonstration", "task", "format", "duration (s)", "occurrences", "ingested", "learned from", ""], rows, { id: "demos" }),
    pager, uploadCard());
  ready(seq, "demos");
}

function uploadCard() {
  const input = el("input", { type: "file", id: "upload-file", multiple: true, accept: ".json,.npz,application/json" });
  const replace = el("input", { type: "checkbox", id: "upload-replace" });
  // a recording in an importer's format goes with its mapping file (POST /demonstrations?format=...)
  const format = el("select", { id: "upload-format" },
    el("option", { value: "" }, "tracks/1 or segments/1 (one upload per file)"),
    ...IMPORT_FORMATS.map(([v, label]) => el("option", { value: v }, label)));
  const mapping = el("input", { type: "file", id: "upload-mapping", accept: ".yaml,.yml,.json" });
  const chosen = el("span", { class: "muted", id: "upload-mapping-name" }, importChoice.mapping ? importChoice.mapping.name : "");
  const mappingRow = el("label", { class: "mapping" }, "mapping file (mapping/1, YAML or JSON): ", mapping, " ", chosen);
  // the choice outlives the page's redraw after an upload (a file input cannot be refilled)
  const show = () => {
    format.value = importChoice.format;
    mappingRow.hidden = !importChoice.format;
    input.accept = importChoice.format ? "" : ".json,.npz,application/json";
  };
  format.addEventListener("change", () => { importChoice.format = format.value; show(); });
  mapping.addEventListener("change", () => {
    importChoice.mapping = mapping.files[0] || null; chosen.textContent = importChoice.mapping ? importChoice.mapping.name : "";
  });
  show();
  const list = el("ul", { class: "jobs", id: "jobs" });
  const log = () => document.getElementById("jobs") || list; // the log a redraw kept
  const send = (files) => {
    if (importChoice.format) uploadImport(files, importChoice.format, importChoice.mapping, replace.checked, log());
    else uploadAll(files, replace.checked, log());
  };
  const drop = el("div", { class: "drop", id: "drop" },
    el("p", {}, "Drop tracks/1 or segments/1 files (.json, .npz) here, or ", input),
    el("label", {}, "format: ", format), mappingRow,
    el("label", {}, replace, " replace a stored demonstration with the same id"));
  input.addEventListener("change", () => { send([...input.files]); input.value = ""; });
  drop.addEventListener("dragover", (e) => { e.preventDefault(); drop.classList.add("over"); });
  drop.addEventListener("dragleave", () => drop.classList.remove("over"));
  drop.addEventListener("drop", (e) => { e.preventDefault(); drop.classList.remove("over"); send([...e.dataTransfer.files]); });
  return el("div", { class: "card" }, el("h2", {}, "Upload"), drop,
    token() ? null : el("p", { class: "muted" }, "Uploads need the write token (`make serve` prints it): enter it at the top right."), list);
}

// The importers' formats (ingest/parser/importers): the recording's file(s) plus a mapping, one upload.
const importChoice = { format: "", mapping: null };
const IMPORT_FORMATS = [["optitrack", "OptiTrack Motive CSV (one per rigid body)"], ["c3d", "C3D"],
  ["rosbag", "ROS bag (ROS 1 .bag, or a ROS 2 bag's files)"], ["keypoints", "keypoint JSON (MediaPipe, OpenPose)"]];

async function uploadImport(files, format, mapping, replace, list) {
  const form = new FormData();
  for (const f of files) form.append("file", f, f.name);
  if (mapping) form.append("mapping", mapping, mapping.name);
  const q = new URLSearchParams({ format }); if (replace) q.set("replace", "true");
  const name = files.length === 1 ? files[0].name : `${files.length} ${format} files`;
  await track(name, list, () => api(`/demonstrations?${q}`, { method: "POST", body: form, auth: true }));
  tasksCache = null;
  demosRefresh();
}

async function uploadAll(files, replace, list) {
  await Promise.all(files.map((f) => uploadOne(f, replace, list)));
  tasksCache = null;
  if (files.length) demosRefresh();
}
async function demosRefresh() {
  // keep the upload log: re-render only the table part by re-running the page and re-attaching the log
  const log = document.getElementById("jobs");
  await route();
  const fresh = document.getElementById("jobs");
  if (log && fresh) fresh.replaceWith(log);
}
async function uploadOne(file, replace, list) {
  const form = new FormData(); form.append("file", file, file.name);
  await track(file.name, list, () => api(`/demonstrations${replace ? "?replace=true" : ""}`, { method: "POST", body: form, auth: true }));
}
// One upload's line in the log: sent, then its job polled until done or failed.
async function track(name, list, post) {
  const state = el("span", { class: "state" }, "uploading");
  const li = el("li", { dataset: { file: name } }, el("strong", {}, name), ": ", state);
  list.append(li);
  try {
    const job = await post();
    li.dataset.job = job.job;
    for (let i = 0; i < 1200; i++) { // bounded: 10 minutes at most
      const j = await api(`/jobs/${encodeURIComponent(job.job)}`);
      state.textContent = `${j.state}${j.demo_id ? ` (${j.demo_id})` : ""}`;
      if (j.state === "done") {
        li.dataset.state = "done"; state.className = "state ok";
        li.append(" ", el("a", { href: `#/demo/${encodeURIComponent(j.demo_id)}` }, "open"));
        return;
      }
      if (j.state === "failed") {
        li.dataset.state = "failed"; state.className = "state error";
        // the worker's validation: the same status, field and reason a synchronous answer gives
        const p = j.problem || {};
        li.append(errorBox(new ApiError(p.status || 422, { error: j.error, where: p.where || "job " + j.job, reason: p.reason }),
          "ingest failed"));
        return;
      }
      await new Promise((res) => setTimeout(res, i < 20 ? 250 : 1000));
    }
    state.textContent = "still running; see /jobs/" + job.job;
  } catch (exc) {
    li.dataset.state = "failed"; state.textContent = "refused"; state.className = "state error";
    li.append(errorBox(exc, exc.status === 401 ? "the server wants the write token (top right)" : null));
  }
}

async function setAside(id, excluded) {
  // PATCH /demonstrations/{id}: its task is recomputed without it (or with it again).
  try {
    await api(`/demonstrations/${encodeURIComponent(id)}`, { method: "PATCH", auth: true, body: JSON.stringify({ excluded }),
      headers: { "Content-Type": "application/json" } });
    tasksCache = null;
    await route();
  } catch (exc) {
    view().prepend(errorBox(exc, `could not ${excluded ? "set aside" : "restore"} ${id}`));
  }
}

async function removeDemo(id) {
  if (!confirm(`Delete demonstration ${id}? Its task is recomputed from the others.`)) return;
  try {
    await api(`/demonstrations/${encodeURIComponent(id)}`, { method: "DELETE", auth: true });
    tasksCache = null;
    await route();
  } catch (exc) {
    view().prepend(errorBox(exc, `could not delete ${id}`));
  }
}

// ================= one demonstration: timeline, occurrences, pairs =================
function roleOf(demo, agent) { return ((demo.agents || {})[agent] || {}).role || "agent"; }
function timelineRows(demo) {
  // Rows as ingest/export/timeline.py's hand_rows: hands that act, main operator first, labelled by role.
  const agentOf = new Map(); const acting = new Set();
  for (const s of demo.segments) { if (!agentOf.has(s.hand)) agentOf.set(s.hand, s.agent); if (s.motion !== "idle") acting.add(s.hand); }
  const shown = acting.size ? [...acting] : [...agentOf.keys()];
  const side = (h) => { const t = h.includes(".") ? h.split(".").pop() : h; return t === "left" || t === "right" ? t : h; };
  const key = (h) => [ROLE_ORDER[roleOf(demo, agentOf.get(h))] ?? 2, agentOf.get(h), h];
  shown.sort((a, b) => { const ka = key(a), kb = key(b); for (let i = 0; i < 3; i++) { if (ka[i] < kb[i]) return -1; if (ka[i] > kb[i]) return 1; } return 0; });
  const hidden = [...agentOf.keys()].filter((h) => !shown.includes(h)).sort();
  return { rows: shown.map((h) => ({ hand: h, agent: agentOf.get(h), label: `${roleOf(demo, agentOf.get(h))} ${agentOf.get(h)} ${side(h)}` })), hidden };
}

function drawTimeline(demo, zoom) {
  const { rows } = timelineRows(demo);
  const end = Math.max(demo.duration || 0, ...demo.segments.map((s) => s.end));
  const labelW = 150, rowH = 28, top = 8, axisH = 26;
  const width = Math.max(600, 1100 * zoom);
  const scale = (width - labelW - 16) / (end || 1);
  const height = top + rows.length * rowH + axisH;
  const extra = new Map();
  const svg = sv("svg", { class: "timeline", width, height, viewBox: `0 0 ${width} ${height}`, role: "img", "aria-label": `timeline of ${demo.demo_id}` });
  rows.forEach((r, i) => {
    const y = top + i * rowH;
    const g = sv("g", { class: "hand-row", "data-hand": r.hand, "data-role": roleOf(demo, r.agent) });
    g.append(sv("text", { x: 4, y: y + rowH / 2 + 4, class: "row-label" }, r.label));
    for (const s of demo.segments.filter((s) => s.hand === r.hand)) {
      const x = labelW + s.start * scale, w = Math.max(1, (s.end - s.start) * scale);
      const rect = sv("rect", { class: "seg", x, y: y + 3, width: w, height: rowH - 6, rx: 2, fill: colourOf(s.motion, extra), stroke: "#fff",
        "data-motion": s.motion, "data-object": s.object || "", "data-start": s.start, "data-end": s.end });
      rect.addEventListener("mousemove", (e) => tip(e, `${s.motion}${s.object ? " " + s.object : ""}${s.target ? " → " + s.target : ""}\n${fmt(s.start)} s – ${fmt(s.end)} s (${fmt(s.end - s.start)} s)`));
      rect.addEventListener("mouseleave", () => tip(null));
      g.append(rect);
      if (s.object && s.motion !== "idle" && w > 46) g.append(sv("text", { x: x + w / 2, y: y + rowH / 2 + 4, "text-anchor": "middle" }, s.object.replace("table_", "")));
    }
    svg.append(g);
  });
  const axisY = top + rows.length * rowH;
  svg.append(sv("line", { x1: labelW, x2: labelW + end * scale, y1: axisY, y2: axisY, stroke: "#999" }));
  const step = [0.5, 1, 2, 5, 10, 20, 30, 60].find((t) => t * scale >= 60) || 120;
  for (let t = 0; t <= end + 1e-9; t += step) {
    svg.append(sv("line", { x1: labelW + t * scale, x2: labelW + t * scale, y1: axisY, y2: axisY + 4, stroke: "#999" }));
    svg.append(sv("text", { x: labelW + t * scale, y: axisY + 16, "text-anchor": "middle" }, `${Math.round(t * 10) / 10}`));
  }
  svg.append(sv("text", { x: width - 40, y: axisY + 16 }, "time (s)"));
  const used = [...new Set(demo.segments.filter((s) => rows.some((r) => r.hand === s.hand)).map((s) => s.motion))];
  const legend = el("div", { class: "legend", id: "timeline-legend" }, used.map((m) => el("span", { dataset: { motion: m } }, el("span", { class: "sw", style: `background:${colourOf(m, extra)}` }), m)));
  return { svg, legend };
}
function tip(e, text) {
  const t = document.getElementById("tip");
  if (!e) { t.hidden = true; return; }
  t.textContent = text; t.hidden = false;
  t.style.left = `${Math.min(e.clientX + 12, innerWidth - 260)}px`; t.style.top = `${e.clientY + 14}px`;
}

async function demoPage(seq, id) {
  activeNav("demos");
  const demo = await api(`/demonstrations/${encodeURIComponent(id)}`);
  const wrap = el("div", { class: "timeline-wrap", id: "timeline" });
  const legendHolder = el("div");
  let zoom = 1;
  const redraw = () => { const { svg, legend } = drawTimeline(demo, zoom); wrap.replaceChildren(svg); legendHolder.replaceChildren(legend); };
  const zoomInput = el("input", { type: "range", id: "zoom", min: 1, max: 8, step: 0.5, value: 1, oninput: (e) => { zoom = Number(e.target.value); redraw(); } });
  redraw();
  const { hidden } = timelineRows(demo);
  const occRows = demo.occurrences.map((o) => el("tr", { dataset: { occurrence: o.id } },
    td(o.primitive ? el("a", { href: `#/task/${encodeURIComponent(demo.task)}?node=${encodeURIComponent(o.primitive)}` }, o.primitive) : "—"),
    el("td", {}, el("span", { class: `pill role-${o.role}` }, o.role)), td(o.motion), td(o.object), td(o.target || ""),
    td(fmt(o.start), true), td(fmt(o.end), true), td(o.agents.join(", ")), td(o.hands.join(", "))));
  const pairsHolder = el("div", { id: "pairs" }, el("p", { class: "muted" }, "loading the cooperative pairs…"));
  setView(seq, `Demonstration ${demo.demo_id}`,
    el("p", {}, "task ", el("a", { href: `#/task/${encodeURIComponent(demo.task)}` }, demo.task), ` · ${demo.format} · ${fmt(demo.duration, 1)} s · `,
      demo.ingested ? [el("span", { id: "demo-ingested" }, "ingested ", el("time", { datetime: demo.ingested, title: demo.ingested }, localTime(demo.ingested))), " · "] : null,
      el("a", { href: `/demonstrations/${encodeURIComponent(demo.demo_id)}/timeline.svg` }, "timeline.svg"), " · ",
      el("a", { href: `/demonstrations/${encodeURIComponent(demo.demo_id)}/timeline.png` }, "timeline.png")),
    el("h2", {}, "Timeline (Figure 4)"),
    el("div", { class: "pager" }, el("label", {}, "zoom ", zoomInput),
      hidden.length ? el("span", { class: "muted", id: "idle-hands" }, `idle throughout, not drawn: ${hidden.join(", ")}`) : null),
    wrap, legendHolder,
    el("h2", {}, "Occurrences"),
    table(["primitive", "role", "motion", "object", "target", "start (s)", "end (s)", "agents", "hands"], occRows, { id: "occurrences" }),
    el("h2", {}, "Cooperative pairs in this demonstration"), pairsHolder);
  ready(seq, "demo");
  // Pairs: the main actions' assistive actions (GET /actions/{name}/assistive), kept where observed here.
  const mains = [...new Set(demo.occurrences.filter((o) => o.role === "main" && o.primitive).map((o) => o.primitive))];
  const answers = await Promise.all(mains.map((m) => api(`/actions/${encodeURIComponent(m)}/assistive?task=${encodeURIComponent(demo.task)}`).catch(() => null)));
  const rows = [];
  answers.forEach((a, i) => { if (a) for (const p of a.assistive) if ((p.demonstrations || []).includes(demo.demo_id)) rows.push(el("tr", {}, td(mains[i]), td(p.action), td(p.constraint || "—"), td(p.allen), td(p.support, true))); });
  pairsHolder.replaceChildren(rows.length ? table(["main action", "assistive action(s)", "constraint", "Allen relation (most common in the task)", "support"], rows, { id: "pairs-table" })
    : el("p", { class: "muted" }, "no cooperative pair was observed in this demonstration"));
}

// ================= one task: graph, node panel, HTN, PRM, suggestion, /next =================
async function taskPage(seq, name, params) {
  activeNav("task");
  if (!name) {
    const ts = await tasks();
    if (ts.length === 1) return go(`/task/${ts[0].task}`);
    setView(seq, "Tasks", ts.length ? el("ul", {}, ts.map((t) => el("li", {}, el("a", { href: `#/task/${encodeURIComponent(t.task)}` }, t.task))))
      : el("p", { class: "muted" }, "no task learned yet: upload a demonstration"));
    return ready(seq, "tasks");
  }
  const enc = encodeURIComponent(name);
  const [model, svgText] = await Promise.all([api(`/tasks/${enc}/graph`), api(`/tasks/${enc}/graph?format=svg&picture=graph`, { headers: { Accept: "image/svg+xml" } })]);
  const graph = el("div", { class: "graph-wrap", id: "task-graph" });
  const parsed = new DOMParser().parseFromString(svgText, "image/svg+xml").documentElement;
  graph.append(document.importNode(parsed, true));
  const panel = el("div", { class: "card grow wide", id: "node-panel" }, el("p", { class: "muted" }, "Click a node of the graph to see its primitive and assistive actions."));
  const info = new Map(model.nodes.map((n) => [n.id, n]));
  for (const g of graph.querySelectorAll("g.node")) {
    const id = g.id.replace(/^node-/, "");
    g.dataset.node = id;
    g.addEventListener("click", () => showNode(name, info.get(id), graph, panel));
  }
  const nextHolder = el("div", { class: "card grow", id: "steps" });
  setView(seq, `Task ${name}`,
    el("p", { class: "muted" }, `${model.demonstrations} demonstrations · ${model.nodes.length} actions · ${model.edges.length} edges (Hasse diagram, support ≥ ${model.min_support}) · `,
      el("a", { href: `#/skills/${enc}` }, "skill library"), " · ", el("a", { href: `/tasks/${enc}/graph?format=svg` }, "graph.svg"), " · ",
      el("a", { href: `/tasks/${enc}/graph?format=hddl` }, "HDDL")),
    el("h2", {}, "Task graph (Figure 5a)"), graph,
    el("div", { class: "row" }, panel, nextHolder),
    el("div", { class: "row" },
      el("div", { class: "grow" }, el("h2", {}, "Hierarchical task model (Figure 5b)"), htnTree(model.htn, info)),
      el("div", { class: "grow" }, el("h2", {}, "Primitive relationship matrix"), prmHeat(model.prm))),
    el("h2", {}, "Next demonstration to record"), suggestion(model));
  steps(name, nextHolder, []);
  ready(seq, "task");
  const pick = params.get("node");
  if (pick && info.has(pick)) showNode(name, info.get(pick), graph, panel);
}

async function showNode(task, n, graph, panel) {
  for (const g of graph.querySelectorAll("g.node")) g.classList.toggle("selected", g.dataset.node === n.id);
  panel.replaceChildren(el("h2", {}, n.id), el("p", { class: "muted" }, "loading…"));
  panel.dataset.node = n.id;
  const q = new URLSearchParams({ motion: n.motion || "", object: n.object || "", task });
  const [prims, assist] = await Promise.all([
    n.motion && n.object ? api(`/primitives?${q}`) : Promise.resolve([]),
    n.primitive && n.role === "main" ? api(`/actions/${encodeURIComponent(n.primitive)}/assistive?task=${encodeURIComponent(task)}`).catch(() => null) : Promise.resolve(null)]);
  const p = prims.find((x) => x.action.name === n.primitive);
  const parts = [el("h2", {}, n.id),
    el("p", {}, el("span", { class: `pill role-${n.role}` }, n.role || "?"), ` ${n.motion || ""} ${n.object || ""} · seen in ${n.support} demonstrations`,
      n.paired_with ? ` · paired with ${n.paired_with}` : "")];
  if (p) {
    parts.push(el("table", { class: "kb", id: "primitive" }, el("tbody", {},
      el("tr", {}, el("th", {}, "primitive"), td(`${p.action.name} (${p.action.type})`)),
      el("tr", {}, el("th", {}, "motion / object"), td(`${p.motion.name} / ${p.object.name}`)),
      el("tr", {}, el("th", {}, "occurrences"), td(p.count, true)),
      el("tr", {}, el("th", {}, "duration (s)"), td(`mean ${fmt(p.duration.mean)} · min ${fmt(p.duration.min)} · max ${fmt(p.duration.max)}`)))));
    if (p.trajectory && p.trajectory.length) parts.push(el("h2", {}, `Representative trajectory (in the frame of ${p.object.name})`), trajectoryPlot(p.trajectory),
      el("p", { class: "muted" }, "mean wrist path, time-normalised: start green, end red"));
    else parts.push(el("p", { class: "muted" }, "no trajectory (the task was learned from segments only)"));
  }
  if (assist) {
    parts.push(el("h2", {}, "Assistive actions"),
      table(["assistive action(s)", "constraint", "Allen relation", "support", "prior", "meantime"],
        assist.assistive.map((a) => el("tr", { dataset: { assistive: a.action } }, td(a.action), td(a.constraint || "—"), td(a.allen), td(a.support, true), td(a.prior_support, true), td(a.meantime_support, true))),
        { id: "assistive" }));
  } else if (n.role !== "main") {
    parts.push(el("p", { class: "muted", id: "assistive-note" }, n.paired_with ? `an ${n.role} action: it assists ${n.paired_with}` : `an ${n.role || "unpaired"} action`));
  }
  panel.replaceChildren(...parts);
}

function trajectoryPlot(points) {
  // Two projections (x–y, x–z) of the mean wrist path, metres in the object's frame.
  const W = 220, H = 180, pad = 24;
  const out = el("div", { class: "row", id: "trajectory" });
  for (const [a, b, name] of [[0, 1, "x–y"], [0, 2, "x–z"]]) {
    const xs = points.map((p) => p[a]), ys = points.map((p) => p[b]);
    const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
    const s = Math.min((W - 2 * pad) / ((x1 - x0) || 1), (H - 2 * pad) / ((y1 - y0) || 1));
    const px = (x) => pad + (x - x0) * s, py = (y) => H - pad - (y - y0) * s;
    const svg = sv("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}`, class: "traj" },
      sv("rect", { width: W, height: H, fill: "#fff", stroke: "#ddd" }),
      sv("polyline", { points: points.map((p) => `${px(p[a]).toFixed(1)},${py(p[b]).toFixed(1)}`).join(" "), fill: "none", stroke: "#2b4c7e", "stroke-width": 2 }),
      sv("circle", { cx: px(xs[0]), cy: py(ys[0]), r: 4, fill: "#067647" }),
      sv("circle", { cx: px(xs[xs.length - 1]), cy: py(ys[ys.length - 1]), r: 4, fill: "#b42318" }),
      sv("text", { x: 6, y: 14, "font-size": 11 }, `${name}, ${fmt(x1 - x0)} × ${fmt(y1 - y0)} m`));
    out.append(svg);
  }
  return out;
}

function htnTree(t, info) {
  if (!t) return el("p", { class: "muted" }, "no model");
  if (t.type === "primitive") {
    const n = info.get(t.node) || {};
    return el("div", { class: "htn-leaf", dataset: { node: t.node } }, el("span", { class: `pill role-${n.role}` }, t.node));
  }
  return el("details", { class: "htn", open: true, dataset: { kind: t.type } },
    el("summary", {}, el("span", { class: `htn-kind ${t.type}` }, t.type), ` (${(t.children || []).length})`),
    (t.children || []).map((c) => htnTree(c, info)));
}

function prmHeat(prm) {
  if (!prm || !prm.labels) return el("p", { class: "muted" }, "no matrix");
  const colour = (v) => (v < 0 ? `rgba(43,76,126,${Math.min(1, 0.35 + 0.65 * Math.abs(v))})` : v > 0 ? `rgba(242,142,43,${Math.min(1, 0.35 + 0.65 * v)})` : "#f2f4f7");
  const word = (v) => (v < 0 ? "before" : v > 0 ? "after" : "unordered");
  return el("div", { style: "overflow:auto" },
    el("table", { class: "kb prm", id: "prm" },
      el("thead", {}, el("tr", {}, el("th", {}), prm.labels.map((l) => el("th", { class: "col" }, l)))),
      el("tbody", {}, prm.matrix.map((row, i) => el("tr", {}, el("th", {}, prm.labels[i]),
        row.map((v, j) => el("td", { style: `background:${colour(v)}`, title: i === j ? prm.labels[i] : `${prm.labels[i]} ${word(v)} ${prm.labels[j]} (${v})` }, i === j ? "·" : "")))))),
    el("div", { class: "legend" }, el("span", {}, el("span", { class: "sw", style: "background:#2b4c7e" }), "row before column (−1)"),
      el("span", {}, el("span", { class: "sw", style: "background:#f28e2b" }), "row after column (1)"),
      el("span", {}, el("span", { class: "sw", style: "background:#f2f4f7" }), "no order (0)")));
}

function suggestion(model) {
  const s = model.suggestion;
  if (!s || !s.order || !s.order.length) return el("p", { class: "muted", id: "suggestion" }, "every precedence is confirmed: no demonstration to ask for");
  const rev = s.reversed || [];
  return el("div", { class: "card", id: "suggestion" },
    el("p", {}, `Record a demonstration in this order; it would test ${rev.length} precedence(s) seen so far only one way:`),
    el("ol", {}, s.order.map((n) => el("li", {}, n))),
    rev.length ? el("p", { class: "muted" }, "tests: " + rev.map(([a, b]) => `${b} before ${a}`).join("; ")) : null);
}

async function steps(task, holder, done, running = []) {
  // The online planner's loop by hand: GET /next with what is done and what is running; a meantime
  // action (a hold) is started, the others are marked done; "ready" says what may start now.
  const enc = encodeURIComponent(task);
  const q = new URLSearchParams({ done: done.join(","), running: running.join(",") });
  const parts = [el("h2", {}, "Step through (GET /next)"),
    el("p", { class: "muted", id: "steps-state" }, `done (${done.length}): ${done.join(", ") || "nothing yet"}`,
      running.length ? el("span", { id: "steps-running" }, ` · running: ${running.join(", ")}`) : null)];
  let nodes;
  try {
    nodes = await api(`/tasks/${enc}/next?${q}`);
  } catch (exc) {
    holder.replaceChildren(...parts, errorBox(exc), el("button", { id: "steps-reset", onclick: () => steps(task, holder, []) }, "start over"));
    return;
  }
  if (!nodes.length) {
    holder.dataset.state = "complete";
    parts.push(el("p", { class: "ok", id: "steps-complete" }, "All steps done: the task is complete."));
  } else {
    holder.dataset.state = "running";
    parts.push(el("p", {}, "Can come next (", el("strong", {}, "ready"), " ones may start now):"));
    const list = el("ul", { id: "next-nodes" });
    for (const n of nodes) {
      const id = n.id || n.node;
      const starts = Boolean(n.sustains) && !running.includes(id);
      const act = starts ? () => steps(task, holder, done, [...running, id])
        : () => steps(task, holder, [...done, id], running.filter((r) => r !== id));
      const notes = [];
      if ((n.prepare || []).length) notes.push(`first: ${n.prepare.join(" → ")}`);
      if ((n.sustain || []).length) notes.push(`needs running: ${n.sustain.join(", ")}`);
      if (n.sustains) notes.push(`runs while ${n.sustains} runs`);
      if (n.duration) notes.push(`~${fmt(n.duration, 1)} s`);
      list.append(el("li", { dataset: { node: id, ready: String(Boolean(n.ready)) } },
        el("button", { class: n.ready ? "node primary" : "node", disabled: !n.ready, onclick: act }, starts ? `▶ start ${id}` : `✓ ${id} done`),
        " ", el("span", { class: `pill role-${n.role}` }, n.role || "?"), n.ready ? " ready" : " waiting",
        notes.length ? el("span", { class: "muted" }, ` · ${notes.join(" · ")}`) : null));
    }
    parts.push(list);
  }
  parts.push(el("button", { id: "steps-reset", onclick: () => steps(task, holder, []) }, "start over"));
  holder.replaceChildren(...parts);
}

// ================= skill library =================
async function skillsPage(seq, name) {
  activeNav("skills");
  if (!name) {
    const ts = await tasks();
    if (ts.length) return go(`/skills/${ts[0].task}`);
    setView(seq, "Skill library", el("p", { class: "muted" }, "no task learned yet"));
    return ready(seq, "skills");
  }
  const enc = encodeURIComponent(name);
  const model = await api(`/tasks/${enc}/graph`);
  const prims = new Map();
  for (const n of model.nodes) if (n.primitive && !prims.has(n.primitive)) prims.set(n.primitive, n);
  const motions = [...new Set([...prims.values()].map((n) => n.motion))].sort();
  const objects = [...new Set([...prims.values()].map((n) => n.object))].sort();
  const motion = el("select", { id: "skill-motion" }, el("option", { value: "" }, "any motion"), motions.map((m) => el("option", { value: m }, m)));
  const object = el("select", { id: "skill-object" }, el("option", { value: "" }, "any object"), objects.map((o) => el("option", { value: o }, o)));
  const results = el("div", { id: "skill-results" });
  const search = async () => {
    const pairs = [...new Set([...prims.values()].filter((n) => (!motion.value || n.motion === motion.value) && (!object.value || n.object === object.value)).map((n) => `${n.motion}\u0000${n.object}`))];
    results.replaceChildren(el("p", { class: "muted" }, "searching…"));
    // The same lookup as a planner's: GET /primitives?motion=&object=&task= per motion/object asked.
    const found = (await Promise.all(pairs.map((k) => { const [m, o] = k.split("\u0000"); return api(`/primitives?${new URLSearchParams({ motion: m, object: o, task: name })}`); }))).flat();
    found.sort((a, b) => (a.action.name < b.action.name ? -1 : 1));
    results.replaceChildren(table(["primitive", "type", "role", "motion", "object", "count", "duration mean (s)", "min", "max", ""],
      found.map((p) => el("tr", { dataset: { primitive: p.action.name } }, td(p.action.name), td(p.action.type), el("td", {}, el("span", { class: `pill role-${p.role}` }, p.role)),
        td(p.motion.name), td(p.object.name), td(p.count, true), td(fmt(p.duration.mean), true), td(fmt(p.duration.min), true), td(fmt(p.duration.max), true),
        el("td", {}, el("a", { href: `#/task/${enc}?node=${encodeURIComponent(p.action.name)}` }, "in the graph")))), { id: "primitives" }));
    ready(seq, "skills");
  };
  motion.addEventListener("change", search); object.addEventListener("change", search);
  const pairsHolder = el("div", { id: "skill-pairs" }, el("p", { class: "muted" }, "loading…"));
  setView(seq, `Skill library of ${name}`,
    el("div", { class: "pager" }, el("label", {}, "motion ", motion), el("label", {}, "object ", object),
      el("span", { class: "muted" }, "answers of GET /primitives")),
    results, el("h2", {}, "Cooperative pairs (GET /actions/{name}/assistive)"), pairsHolder);
  await search();
  const mains = [...prims.values()].filter((n) => n.role === "main").map((n) => n.primitive);
  const answers = await Promise.all(mains.map((m) => api(`/actions/${encodeURIComponent(m)}/assistive?task=${enc}`).catch(() => null)));
  const rows = [];
  answers.forEach((a, i) => { if (a) for (const p of a.assistive) rows.push(el("tr", { dataset: { main: mains[i] } }, td(mains[i]), td(p.action), td(p.constraint || "—"), td(p.allen), td(p.support, true), td(p.prior_support, true), td(p.meantime_support, true))); });
  pairsHolder.replaceChildren(table(["main action", "assistive action(s)", "constraint", "Allen relation", "support", "prior", "meantime"], rows, { id: "pairs-table" }));
}

// ================= SPARQL (YASGUI, vendored) =================
function loadOnce(tag, attrs) {
  return new Promise((res, rej) => {
    const key = attrs.src || attrs.href;
    if (document.querySelector(`[data-loaded="${key}"]`)) return res();
    const e = el(tag, Object.assign({ dataset: { loaded: key } }, attrs));
    e.addEventListener("load", () => res()); e.addEventListener("error", () => rej(new Error(`could not load ${key}`)));
    document.head.append(e);
  });
}
let yasgui = null;
async function sparqlPage(seq) {
  activeNav("sparql");
  const [ex] = await Promise.all([api("/console/examples.json"),
    loadOnce("link", { rel: "stylesheet", href: "/static/vendor/yasgui/yasgui.min.css" }),
    loadOnce("script", { src: "/static/vendor/yasgui/yasgui.min.js" })]);
  const prefixes = Object.entries(ex.prefixes).map(([p, iri]) => `PREFIX ${p}: <${iri}>`).join("\n");
  // Worked examples get the prefixes above them; cookbook queries (queries/cookbook) carry their own.
  const full = (e) => (e.group === "cookbook" ? e.query : `${prefixes}\n\n# ${e.about}\n${e.query}`);
  const holder = el("div", { id: "yasgui" });
  const worked = ex.examples.map((e, i) => [e, i]).filter(([e]) => e.group !== "cookbook");
  const cookbook = ex.examples.map((e, i) => [e, i]).filter(([e]) => e.group === "cookbook");
  const pick = el("select", { id: "cookbook", onchange: (e) => { if (e.target.value !== "") runExample(ex.examples[Number(e.target.value)]); } },
    el("option", { value: "" }, `cookbook (${cookbook.length} questions)…`),
    cookbook.map(([e, i]) => el("option", { value: i, title: e.about }, e.name)));
  const menu = el("div", { class: "examples", id: "examples" }, el("strong", {}, "examples:"),
    worked.map(([e, i]) => el("button", { title: e.about, dataset: { example: i }, onclick: () => runExample(e) }, e.name)),
    cookbook.length ? pick : null);
  setView(seq, "SPARQL", el("p", { class: "muted" }, "Queries go to this server's ", el("code", {}, "/sparql"),
    " (SPARQL 1.1 Protocol; the union of all graphs). Results as a table, downloadable as CSV from the result bar. The cookbook's questions are explained in docs/queries.md."), menu, holder);
  // Offline: no LOV / prefix.cc look-ups while typing (property and class completion ask the web).
  const Y = window.Yasgui;
  Y.Yasqe.defaults.autocompleters = (Y.Yasqe.defaults.autocompleters || []).filter((a) => a !== "property" && a !== "class");
  yasgui = new Y(holder, {
    requestConfig: { endpoint: `${location.origin}/sparql`, method: "POST" },
    copyEndpointOnNewTab: false, endpointCatalogueOptions: { getData: () => [] }, populateFromUrl: false, persistenceId: null,
    yasqe: { value: full(ex.examples[0]) },
  });
  window.taskkbYasgui = yasgui; // for the browser tests and the curious (devtools)
  window.taskkbAnswers = 0; // answers received, so a caller can wait for the next one
  yasgui.on("queryResponse", () => { window.taskkbAnswers += 1; });
  function runExample(e) {
    const tab = yasgui.getTab();
    tab.setQuery(full(e));
    tab.getYasqe().query();
  }
  const tab = yasgui.getTab();
  tab.setQuery(full(ex.examples[0]));
  ready(seq, "sparql");
}

// ================= the router =================
function go(path, params) {
  const q = new URLSearchParams(Object.entries(params || {}).filter(([, v]) => v !== "" && v !== undefined && v !== 0 && v !== "0"));
  const h = `#${path}${[...q].length ? `?${q}` : ""}`;
  if (location.hash === h) route(); else location.hash = h;
}
async function route() {
  const seq = ++routeSeq;
  delete document.body.dataset.ready;
  const raw = location.hash.replace(/^#/, "") || "/";
  const [path, query] = raw.split("?");
  const params = new URLSearchParams(query || "");
  const parts = path.split("/").filter(Boolean).map(decodeURIComponent);
  tip(null);
  try {
    if (!parts.length) await demosPage(seq, params);
    else if (parts[0] === "demo" && parts[1]) await demoPage(seq, parts.slice(1).join("/"));
    else if (parts[0] === "task") await taskPage(seq, parts[1], params);
    else if (parts[0] === "skills") await skillsPage(seq, parts[1]);
    else if (parts[0] === "sparql") await sparqlPage(seq);
    else { setView(seq, "Not found", el("p", {}, "No such page: ", el("a", { href: "#/" }, "demonstrations"))); ready(seq, "not-found"); }
  } catch (exc) {
    if (exc instanceof Stale || seq !== routeSeq) return; // a later route owns the view
    setView(seq, "Could not load this page", errorBox(exc instanceof ApiError ? exc : new ApiError(0, { error: String(exc) })),
      el("p", {}, el("a", { href: "#/" }, "back to the demonstrations")));
    document.body.dataset.ready = "error";
  }
}

document.getElementById("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const v = document.getElementById("token").value.trim();
  if (v) sessionStorage.setItem(TOKEN_KEY, v);
  document.getElementById("token").value = "";
  showTokenState();
});
document.getElementById("token-forget").addEventListener("click", () => { sessionStorage.removeItem(TOKEN_KEY); showTokenState(); });
window.addEventListener("hashchange", route);
showTokenState();
route();
