// Supervisor console (thesis chapters 3 and 6): the page's entry module.
// Everything goes through the public API: REST for reading and acting,
// the WebSocket /api/stream for what happens (the page sends nothing on it).

import { $, api, ApiError, esc, explainError, fmtTime, withToken } from "./util.js";
import { MapView } from "./map.js";
import {
  isIncumbent, readPolicyForm, renderCommands, renderDeadlines, renderDecisions, renderGantt,
  renderPolicies, renderPrefer, renderQueries, renderReplans, renderRobots, renderTasks,
  robotProblems, unplannedCount, updateCountdowns,
} from "./panels.js";

const MAX_EVENTS = 20000;   // kept in memory (the server's log has them all)
const MAX_ROWS = 200;       // timeline rows in the DOM (older ones: scroll the slider or filter)
const MAX_MAP_EVENTS = 200; // warning and error markers on the map
const MAX_MAP_INFO = 40;    // information markers on the map (the newest)

// window.__console.events: id -> {received_at, shown_at} in epoch seconds
// (the same clock as the server's sent_at), read by bench/console_latency.py.
const probe = {
  events: new Map(), state: null, connected: false, messages: 0, lookup: (id) => S.events.get(id),
  cost: {}, // where the page spends its time: name -> [calls, total ms]
};

function timed(name, fn) {
  const t0 = performance.now();
  try {
    return fn();
  } finally {
    const c = probe.cost[name] || (probe.cost[name] = [0, 0]);
    c[0] += 1;
    c[1] += performance.now() - t0;
  }
}
window.__console = probe;

const S = {
  arena: null,
  state: null,
  stateWall: 0,          // performance.now() when state arrived
  events: new Map(),     // id -> event
  eventList: [],         // the same events in arrival order (newest last)
  tags: new Set(),
  filterTags: new Set(), // empty: every tag
  maxAge: Infinity,
  viewTime: null,        // null: live
  queries: { open: [], decisions: [], veto_rates: {}, promotions: {} },
  policies: null,
  errorQueue: [],
  acked: new Set(),
  selectedTasks: [],
  selectedEvent: null,
  addMode: false,
  robotOrder: new Map(),
  readOnly: false,
  replayStart: null,
  replayEnd: null,
  ws: null,
  wsRetry: 500,
  connected: false,
  lastEventTime: null,
};

const map = new MapView($("#map"), $("#map-legend"));

// --- clock ---------------------------------------------------------------------

/** Mission time now, extrapolated from the last state with the mission's speed. */
function missionNow() {
  if (!S.state) return 0;
  const m = S.state.mission;
  if (m.status !== "running" || S.readOnly) return m.time;
  return m.time + (m.speed * (performance.now() - S.stateWall)) / 1000;
}

function viewNow() {
  return S.viewTime != null ? S.viewTime : missionNow();
}

// --- rendering -----------------------------------------------------------------

// Panels and map redraw at most every RENDER_MS (state messages come at up to
// 10 a second; a supervisor reads no faster, and the browser stays free for input).
const RENDER_MS = 200;
let renderQueued = false;
let renderGen = 0;
let lastRender = -Infinity;
function scheduleRender() {
  if (renderQueued) return;
  renderQueued = true;
  const gen = ++renderGen;
  const wait = Math.max(0, lastRender + RENDER_MS - performance.now());
  setTimeout(() => {
    const run = () => {
      if (!renderQueued || gen !== renderGen) return; // this request was served already
      renderQueued = false;
      lastRender = performance.now();
      timed("render", renderAll);
    };
    requestAnimationFrame(run);
    setTimeout(run, 100); // rAF does not run in a hidden tab
  }, wait);
}

function openQueries() {
  return S.queries.open || [];
}

function renderAll() {
  if (!S.state || !S.arena) return;
  const st = S.state;
  const now = missionNow();
  document.body.classList.toggle("read-only", S.readOnly);
  $("#mission-name").textContent = st.mission.name;
  $("#method").textContent = st.mission.method || "";
  const status = $("#mission-status");
  status.textContent = S.readOnly ? `replay · ${st.mission.status}` : st.mission.status;
  status.className = `status st-${String(st.mission.status).replace(/\s+/g, "-")}`;
  $("#tasks-done").textContent = st.mission.tasks_done;
  const deleted = st.tasks.filter((t) => t.state === "deleted").length;
  $("#tasks-left").textContent = Math.max(0, st.mission.tasks_total - st.mission.tasks_done - deleted);
  $("#btn-pause").hidden = st.mission.status !== "running";
  $("#btn-resume").hidden = st.mission.status !== "paused";
  const sp = $("#speed-select");
  if (document.activeElement !== sp) {
    const v = String(st.mission.speed);
    if (![...sp.options].some((o) => o.value === v)) sp.add(new Option(v, v));
    sp.value = v;
  }
  st.robots.forEach((r) => {
    if (!S.robotOrder.has(r.id)) S.robotOrder.set(r.id, S.robotOrder.size);
  });
  const q = openQueries();
  timed("map", () => map.render({
    state: st, viewTime: S.viewTime, robotOrder: S.robotOrder, incumbents: q.filter(isIncumbent),
    events: null, selectedTasks: S.selectedTasks, selectedEvent: S.selectedEvent,
  }));
  scheduleMapEvents();
  timed("robots", () => renderRobots($("#robots"), st, now, S.readOnly, S.robotOrder));
  timed("mission", () => {
    renderDeadlines($("#deadlines"), st);
    renderGantt($("#gantt"), st, now, S.robotOrder);
    renderReplans($("#replans"), st);
  });
  const plain = q.filter((x) => !isIncumbent(x));
  const inc = q.filter(isIncumbent);
  renderQueries($("#queries"), plain, S.readOnly, now);
  $("#incumbents-panel").hidden = inc.length === 0;
  renderQueries($("#incumbents"), inc, S.readOnly, now);
  $("#queries-count").textContent = q.length ? `${q.length} open` : "none open";
  $("#queries-panel").classList.toggle("has-open", q.length > 0);
  if (!$("#queries").children.length) $("#queries").innerHTML = "";
  timed("tasks", () => renderTasks($("#tasks"), st, S.readOnly, S.selectedTasks));
  if (!S.readOnly) renderPrefer($("#prefer"), st);
  timed("commands", () => renderCommands($("#commands"), st.commands));
  renderPolicies($("#policies"), S.policies, S.tags, S.readOnly);
  $("#policies-version").textContent = S.policies ? `version ${S.policies.version}` : "";
  renderDecisions($("#decisions"), S.queries, S.readOnly ? st.mission.time : Infinity);
  const types = Array.from(new Set(st.tasks.map((t) => t.type)));
  const dl = $("#task-types");
  const dlh = types.map((t) => `<option value="${esc(t)}">`).join("");
  if (dl._html !== dlh) {
    dl.innerHTML = dlh;
    dl._html = dlh;
  }
  renderAttention();
  tick();
}

/** The critical items, most salient first: what needs the supervisor now. */
function renderAttention() {
  const st = S.state;
  const now = missionNow();
  const items = [];
  if (!S.connected && !S.readOnly) items.push({ level: "error", text: "connection to the mission lost, reconnecting…", target: "#topbar" });
  const unacked = S.errorQueue.length;
  if (unacked) items.push({ level: "error", text: `${unacked} error${unacked > 1 ? "s" : ""} to acknowledge`, target: "#error-popup" });
  const unplanned = unplannedCount(st);
  // one item per problem, naming the robots that have it (a team-wide problem is one line)
  const byProblem = new Map();
  for (const r of st.robots) {
    for (const p of robotProblems(r, now, unplanned)) {
      if (p.level !== "error" && p.level !== "warning") continue;
      const key = `${p.level}|${p.text}`;
      if (!byProblem.has(key)) byProblem.set(key, { level: p.level, text: p.text, robots: [] });
      byProblem.get(key).robots.push(r.id);
    }
  }
  for (const g of byProblem.values()) {
    const who = g.robots.length > 4 ? `${g.robots.slice(0, 3).join(", ")} and ${g.robots.length - 3} more` : g.robots.join(", ");
    items.push({ level: g.level, text: `${who}: ${g.text}`, target: `[data-robot-card="${CSS.escape(g.robots[0])}"]` });
  }
  const q = openQueries();
  if (q.length) {
    const soon = q.filter((x) => x.mode === "AV" && x.deadline != null).sort((a, b) => a.deadline - b.deadline)[0];
    items.push({ level: "warning", text: `${q.length} quer${q.length > 1 ? "ies wait" : "y waits"} for you${soon ? `, the next decides itself in ${Math.max(0, soon.deadline - now).toFixed(0)} s` : ""}`, target: "#queries-panel" });
  }
  for (const t of st.tasks) {
    if (t.state === "late") items.push({ level: "error", text: `task ${t.id} is late`, target: `[data-task-row="${CSS.escape(t.id)}"]` });
    else if (t.at_risk && t.state !== "done" && t.state !== "deleted") {
      items.push({ level: "error", text: `task ${t.id} deadline at risk (${t.completion == null ? "not planned" : `est. ${fmtTime(t.completion)}`}, due ${fmtTime(t.t_max)})`, target: `[data-task-row="${CSS.escape(t.id)}"]` });
    }
  }
  for (const c of st.commands || []) {
    if ((c.status === "refused" || c.status === "rejected") && now - c.time < 30) {
      items.push({ level: "warning", text: `command refused: ${c.label}`, target: `[data-command-id="${c.id}"]` });
    }
  }
  if (["stalled", "time limit"].includes(st.mission.status)) items.push({ level: "error", text: `mission ${st.mission.status}`, target: "#mission-panel" });
  if (st.mission.status === "complete") items.push({ level: "ok", text: "mission complete", target: "#mission-panel" });
  items.sort((a, b) => rank(a.level) - rank(b.level));
  const html = items.length
    ? items.map((it) => `<button class="att att-${it.level}" data-action="goto" data-target="${esc(it.target)}">${esc(it.text)}</button>`).join("")
    : '<span class="att att-ok">nothing needs you now</span>';
  const el = $("#attention");
  if (el._html !== html) {
    el.innerHTML = html;
    el._html = html;
  }
}

function rank(level) {
  return { error: 0, warning: 1, info: 2, ok: 3 }[level] ?? 4;
}

/** Frequent, cheap updates: clock, countdowns, slider range. */
function tick() {
  if (!S.state) return;
  const now = missionNow();
  const clock = fmtTime(now);
  const ce = $("#clock");
  if (ce.textContent !== clock) ce.textContent = clock;
  updateCountdowns(document, now, S.readOnly ? 1 : S.state.mission.speed);
  const slider = $("#time-slider");
  const end = S.readOnly ? (S.replayEnd ?? S.state.mission.time) : now;
  slider.max = String(Math.max(0.1, end));
  slider.min = String(S.readOnly ? (S.replayStart ?? 0) : 0);
  if (S.viewTime == null && !S.readOnly && document.activeElement !== slider) slider.value = slider.max;
  if (S.readOnly) $("#view-time").textContent = `replay at ${fmtTime(S.state.mission.time)} of ${fmtTime(S.replayEnd)}`;
  else $("#view-time").textContent = S.viewTime == null ? `live ${clock}` : `viewing ${fmtTime(S.viewTime)} (${fmtTime(now - S.viewTime)} ago)`;
  $("#btn-live").classList.toggle("active", S.viewTime == null);
  $("#btn-live").hidden = S.readOnly;
}

let lastSlow = 0;
function slowTick() {
  if (!S.state) return;
  const t = performance.now();
  if (t - lastSlow < 1000) return;
  lastSlow = t;
  applyWindow();
  scheduleRender();
}

setInterval(() => {
  tick();
  slowTick();
}, 200);

// --- events and the timeline -----------------------------------------------------

function eventVisible(ev, tNow) {
  if (S.filterTags.size && !(ev.tags || []).some((t) => S.filterTags.has(t))) return false;
  if (ev.time > tNow + 1e-9) return false;
  if (Number.isFinite(S.maxAge) && ev.time < tNow - S.maxAge) return false;
  return true;
}

/** The events drawn on the map: warnings and errors first, then the newest information. */
function mapEvents() {
  const tNow = viewNow();
  const out = [];
  let info = 0;
  let crit = 0;
  const all = S.eventList;
  for (let i = all.length - 1; i >= 0 && crit < MAX_MAP_EVENTS && i > all.length - 5000; i--) {
    const ev = all[i];
    if (!ev.location || !eventVisible(ev, tNow)) continue;
    if (ev.criticality === "information") {
      if (info >= MAX_MAP_INFO) continue;
      info++;
    } else crit++;
    out.push(ev);
  }
  return out.reverse();
}

/** What an event says in the mission's terms (its text if it has one). */
function phrase(ev) {
  if (ev.text) return ev.text;
  const p = ev.params || {};
  const task = p.task != null ? `task ${p.task}` : "its task";
  const pct = (v) => (typeof v === "number" ? `${Math.round(v <= 1 ? 100 * v : v)} %` : String(v));
  switch (ev.type) {
    case "task.started": return `started ${task}`;
    case "task.done": return p.supplied === true ? `supplied the victim at ${task}` : `finished ${task}`;
    case "task.unreachable": return `cannot reach ${task}`;
    case "victim.found": return `found a victim (${task})`;
    case "victim.missed": return `missed the victim at ${task}`;
    case "robot.stuck": return "is stuck";
    case "robot.lost": return "is lost";
    case "sensor.failure": return "sensor failure";
    case "battery.level": return p.level != null ? `battery at ${pct(p.level)}` : "battery level";
    case "battery.empty": return "battery empty, stopped";
    case "signOfLife": return "is alive";
    default: {
      const kv = Object.entries(p).slice(0, 3).map(([k, v]) => `${k} ${typeof v === "object" ? JSON.stringify(v) : v}`);
      return kv.length ? `${ev.type}: ${kv.join(", ")}` : ev.type;
    }
  }
}

function rowHtml(ev) {
  const tags = (ev.tags || []).map((t) => `<span class="tag">${esc(t)}</span>`).join("");
  return `<span class="t">${fmtTime(ev.time)}</span><span class="crit">${ev.criticality === "error" ? "ERROR" : ev.criticality === "warning" ? "warning" : ""}</span>`
    + `<span class="who">${esc(ev.robot || "")}</span><span class="what">${esc(phrase(ev))}</span>`
    + `<span class="ty">${esc(ev.type)}</span><span class="tags">${tags}</span>${ev.image ? '<span class="img-mark" title="has an image">▣</span>' : ""}`;
}

function makeRow(ev) {
  const row = document.createElement("div");
  row.className = `ev-row ev-${ev.criticality}`;
  row.dataset.eventId = ev.id;
  row.dataset.criticality = ev.criticality;
  row.dataset.time = ev.time;
  row.innerHTML = rowHtml(ev);
  return row;
}

let pending = [];
let flushQueued = false;

function addEvent(ev, live) {
  if (S.events.has(ev.id)) return false;
  S.events.set(ev.id, ev);
  S.eventList.push(ev);
  if (S.eventList.length > MAX_EVENTS * 1.2) {
    for (const old of S.eventList.splice(0, S.eventList.length - MAX_EVENTS)) S.events.delete(old.id);
  }
  let newTag = false;
  for (const t of ev.tags || []) {
    if (!S.tags.has(t)) {
      S.tags.add(t);
      newTag = true;
    }
  }
  if (newTag) renderTagFilter();
  if (S.lastEventTime == null || ev.time > S.lastEventTime) S.lastEventTime = ev.time;
  if (live && ev.criticality === "error" && !S.readOnly && !S.acked.has(ev.id)) {
    S.errorQueue.push(ev);
    showErrorPopup();
  }
  return true;
}

function onStreamEvent(ev, sentAt) {
  const receivedAt = Date.now() / 1000;
  if (!addEvent(ev, true)) return;
  probe.events.set(ev.id, { received_at: receivedAt, sent_at: sentAt, time: ev.time, shown_at: null });
  pending.push(ev);
  if (!flushQueued) {
    flushQueued = true;
    requestAnimationFrame(flushEvents);
    setTimeout(flushEvents, 50);
  }
}

/** Put the newly streamed events into the timeline (newest on top), once per frame. */
function flushEvents() {
  if (!flushQueued) return;
  timed("flush", flushEventsNow);
}

function flushEventsNow() {
  flushQueued = false;
  const batch = pending;
  pending = [];
  if (!batch.length) return;
  const tl = $("#timeline");
  const frag = document.createDocumentFragment();
  const shown = [];
  const tNow = S.viewTime == null ? Infinity : S.viewTime;
  for (let i = batch.length - 1; i >= 0; i--) {
    const ev = batch[i];
    if (S.viewTime != null && ev.time > tNow) continue;
    if (S.filterTags.size && !(ev.tags || []).some((t) => S.filterTags.has(t))) continue;
    frag.appendChild(makeRow(ev));
    shown.push(ev.id);
  }
  tl.insertBefore(frag, tl.firstChild);
  const t = Date.now() / 1000;
  for (const id of shown) {
    const p = probe.events.get(id);
    if (p) p.shown_at = t;
  }
  while (tl.children.length > MAX_ROWS) tl.lastChild.remove();
  scheduleMapEvents();
}

let mapEventsTimer = null;
/** Event markers on the map: at most 4 redraws a second (the timeline shows each event at once). */
function scheduleMapEvents() {
  if (mapEventsTimer) return;
  mapEventsTimer = setTimeout(() => {
    mapEventsTimer = null;
    timed("map_events", () => map.renderEvents(mapEvents(), S.selectedEvent));
  }, 250);
}

/** Rebuild the timeline from memory: after a filter, window or time change. */
function rebuildTimeline() {
  const tl = $("#timeline");
  const tNow = viewNow();
  const all = S.eventList.filter((ev) => eventVisible(ev, tNow));
  all.sort((a, b) => b.time - a.time || b.id - a.id);
  const frag = document.createDocumentFragment();
  for (const ev of all.slice(0, MAX_ROWS)) frag.appendChild(makeRow(ev));
  tl.innerHTML = "";
  tl.appendChild(frag);
  if (!all.length) tl.innerHTML = '<p class="muted small empty">No event in this window.</p>';
}

/** Hide rows that left the maximum-age window as the clock runs. */
function applyWindow() {
  if (!Number.isFinite(S.maxAge)) return;
  const tNow = viewNow();
  for (const row of $("#timeline").children) {
    if (!row.dataset.time) continue;
    row.hidden = Number(row.dataset.time) < tNow - S.maxAge;
  }
}

function renderTagFilter() {
  const el = $("#tag-filter");
  const tags = Array.from(S.tags).sort();
  el.innerHTML = `<button data-action="tag-all" class="${S.filterTags.size ? "" : "on"}">all</button>`
    + tags.map((t) => `<button data-action="tag" data-tag="${esc(t)}" class="${S.filterTags.has(t) ? "on" : ""}">${esc(t)}</button>`).join("");
}

// --- error pop-up and event details -------------------------------------------------

function showErrorPopup() {
  const pop = $("#error-popup");
  const ev = S.errorQueue[0];
  if (!ev) {
    pop.hidden = true;
    return;
  }
  pop.hidden = false;
  pop.dataset.eventId = ev.id;
  $("#error-title").textContent = `Error${ev.robot ? ` from ${ev.robot}` : ""} at ${fmtTime(ev.time)}`;
  pop.querySelector(".error-body").innerHTML = eventDetailHtml(ev);
  const more = S.errorQueue.length - 1;
  pop.querySelector(".error-more").textContent = more > 0 ? `${more} more error${more > 1 ? "s" : ""} after this one` : "";
  renderAttention();
}

function eventDetailHtml(ev) {
  const params = Object.entries(ev.params || {});
  return `<div class="ev-title ev-${esc(ev.criticality)}"><b>${esc(ev.robot ? `${ev.robot} ` : "")}${esc(phrase(ev))}</b></div>`
    + `<div class="small muted">${esc(ev.type)} · ${esc(ev.criticality)}</div>`
    + `<div class="small muted">${fmtTime(ev.time)}${ev.robot ? ` · ${esc(ev.robot)}` : ""}`
    + `${ev.location ? ` · at (${ev.location.map((v) => v.toFixed(1)).join(", ")})` : ""} · tags ${(ev.tags || []).map(esc).join(", ") || "none"}</div>`
    + (params.length ? `<table class="params">${params.map(([k, v]) => `<tr><td>${esc(k)}</td><td>${esc(typeof v === "object" ? JSON.stringify(v) : v)}</td></tr>`).join("")}</table>` : "")
    + (ev.image ? `<img src="${esc(withToken(ev.image))}" alt="image sent with the event">` : "");
}

function showEventDetail(id) {
  const ev = S.events.get(Number(id)) || S.events.get(id);
  if (!ev) return;
  S.selectedEvent = ev.id;
  const d = $("#event-detail");
  d.querySelector(".detail-body").innerHTML = eventDetailHtml(ev);
  d.hidden = false;
  for (const r of document.querySelectorAll(".ev-row.selected")) r.classList.remove("selected");
  const row = document.querySelector(`[data-event-id="${ev.id}"]`);
  if (row) row.classList.add("selected");
  scheduleRender();
}

// --- API errors in words -----------------------------------------------------------

let apiErrTimer = null;
function showApiError(err, doing) {
  const box = $("#api-error");
  box.querySelector(".msg").textContent = explainError(err, doing);
  box.hidden = false;
  clearTimeout(apiErrTimer);
  apiErrTimer = setTimeout(() => {
    box.hidden = true;
  }, 15000);
}

async function act(doing, method, path, body) {
  try {
    return await api(method, path, body);
  } catch (err) {
    showApiError(err, doing);
    return null;
  }
}

function mergeOutcomes(outcomes) {
  if (!outcomes || !S.state) return;
  const cmds = S.state.commands || (S.state.commands = []);
  for (const o of outcomes) {
    const i = cmds.findIndex((c) => c.id === o.id);
    if (i >= 0) cmds[i] = o;
    else cmds.push(o);
  }
  scheduleRender();
}

async function sendCommand(cmd, doing) {
  const res = await act(doing, "POST", "/api/commands", cmd);
  if (res) mergeOutcomes(res.outcomes);
  return res;
}

// --- state from the server -----------------------------------------------------------

function setState(st) {
  S.state = st;
  S.stateWall = performance.now();
  probe.state = st;
  S.readOnly = !!st.mission.read_only;
  if (Array.isArray(st.queries)) S.queries.open = st.queries;
  scheduleRender();
}

function setArena(arena) {
  if (S.arena && S.arena.name === arena.name && S.arena.rows === arena.rows && S.arena.cols === arena.cols) return;
  S.arena = arena;
  map.setArena(arena);
}

async function loadEvents(params) {
  const qs = new URLSearchParams(params).toString();
  const res = await act("loading the events", "GET", `/api/events${qs ? `?${qs}` : ""}`);
  if (!res) return;
  for (const t of res.tags || []) S.tags.add(t);
  for (const ev of res.events || []) addEvent(ev, false);
  renderTagFilter();
  rebuildTimeline();
  scheduleRender();
}

let queriesTimer = null;
function refreshQueries() {
  clearTimeout(queriesTimer);
  queriesTimer = setTimeout(async () => {
    const res = await act("loading the queries", "GET", "/api/queries");
    if (res) {
      S.queries = res;
      scheduleRender();
    }
  }, 100);
}

async function refreshPolicies() {
  const res = await act("loading the policies", "GET", "/api/policies");
  if (res) {
    S.policies = res;
    scheduleRender();
  }
}

function onMessage(msg) {
  probe.messages++;
  switch (msg.kind) {
    case "hello":
      setArena(msg.data.arena);
      setState(msg.data.state);
      loadEvents(S.lastEventTime != null ? { since: S.lastEventTime, limit: 5000 } : { limit: 2000 });
      refreshQueries();
      refreshPolicies();
      break;
    case "state":
      setState(msg.data);
      break;
    case "event":
      onStreamEvent(msg.data, msg.sent_at);
      break;
    case "query": {
      const open = S.queries.open || (S.queries.open = []);
      const i = open.findIndex((q) => q.id === msg.data.id);
      if (i >= 0) open[i] = msg.data;
      else open.push(msg.data);
      scheduleRender();
      break;
    }
    case "query_closed":
      S.queries.open = (S.queries.open || []).filter((q) => q.id !== msg.data.id);
      if (msg.data.decision && !msg.data.decision.withdrawn) addDecision({ id: msg.data.id, ...msg.data.decision });
      refreshQueries();
      scheduleRender();
      break;
    case "command":
      mergeOutcomes([msg.data]);
      break;
    case "policies":
      S.policies = msg.data;
      scheduleRender();
      break;
    default:
      break;
  }
}

function addDecision(d) {
  if (!d || d.id == null) return;
  const list = S.queries.decisions || (S.queries.decisions = []);
  if (!list.some((x) => x.id === d.id)) list.push(d);
}

function setConnected(on) {
  S.connected = on;
  probe.connected = on;
  const c = $("#connection");
  c.textContent = S.readOnly ? "replay" : on ? "connected" : "reconnecting…";
  c.className = `connection ${on || S.readOnly ? "on" : "off"}`;
  if (S.state) renderAttention();
}

function connect() {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const ws = new WebSocket(`${proto}://${location.host}${withToken("/api/stream")}`);
  S.ws = ws;
  ws.onopen = () => {
    S.wsRetry = 500;
    setConnected(true);
  };
  ws.onmessage = (m) => {
    let msg;
    try {
      msg = timed("parse", () => JSON.parse(m.data));
    } catch (e) {
      return;
    }
    timed(`on_${msg.kind}`, () => onMessage(msg));
  };
  ws.onclose = (e) => {
    S.ws = null;
    setConnected(false);
    if (e.code === 1008) {
      showApiError(new ApiError(403, "refused"), "connecting to the mission");
      S.wsRetry = 5000;
    }
    if (S.readOnly) return;
    setTimeout(connect, S.wsRetry);
    S.wsRetry = Math.min(5000, S.wsRetry * 2);
  };
  ws.onerror = () => {
    try {
      ws.close();
    } catch (e) {
      // already closing
    }
  };
}

async function boot() {
  const [arena, state] = await Promise.all([
    api("GET", "/api/arena").catch((e) => {
      showApiError(e, "loading the arena");
      return null;
    }),
    api("GET", "/api/state").catch((e) => {
      showApiError(e, "loading the mission");
      return null;
    }),
  ]);
  if (arena) setArena(arena);
  if (state) setState(state);
  if (state && state.mission.read_only) {
    S.readOnly = true;
    const rep = state.mission.replay || {};
    S.replayStart = rep.start ?? 0;
    S.replayEnd = rep.end ?? state.mission.time;
    setConnected(false);
    await loadEvents({ limit: 20000 });
    refreshQueries();
    refreshPolicies();
    return;
  }
  connect();
}

// --- time slider (Fig. 6.1's bottom bar) ----------------------------------------------

let replayTimer = null;
function setViewTime(t) {
  const now = S.readOnly ? (S.replayEnd ?? 0) : missionNow();
  S.viewTime = t == null || (!S.readOnly && t >= now - 0.05) ? null : Math.max(0, t);
  rebuildTimeline();
  if (S.readOnly) {
    clearTimeout(replayTimer);
    replayTimer = setTimeout(async () => {
      const at = S.viewTime ?? S.replayEnd;
      const st = await act("loading the recorded state", "GET", `/api/state?at=${encodeURIComponent(at)}`);
      if (st) {
        setState(st);
        S.viewTime = null; // the recorded state is drawn as it was
        rebuildTimelineAt(at);
      }
    }, 80);
  }
  scheduleRender();
}

function rebuildTimelineAt(at) {
  const saved = S.viewTime;
  S.viewTime = at;
  rebuildTimeline();
  S.viewTime = saved;
}

$("#time-slider").addEventListener("input", (e) => setViewTime(Number(e.target.value)));
$("#max-age").addEventListener("change", (e) => {
  S.maxAge = Number(e.target.value);
  rebuildTimeline();
  scheduleRender();
});
$("#speed-select").addEventListener("change", (e) => {
  act("changing the speed", "PUT", "/api/mission/speed", { speed: Number(e.target.value) });
});

// --- map interaction: events, add, drag ---------------------------------------------------

const svg = $("#map");
let drag = null;

svg.addEventListener("pointerdown", (e) => {
  const tg = e.target.closest("[data-task]");
  if (!tg || S.readOnly || S.addMode) return;
  const id = tg.getAttribute("data-task");
  const tk = S.state.tasks.find((t) => t.id === id);
  if (!tk || tk.state === "done") return;
  e.preventDefault();
  drag = { id, start: map.toArena(e.clientX, e.clientY), ghost: null, moved: false };
  svg.setPointerCapture(e.pointerId);
});

svg.addEventListener("pointermove", (e) => {
  if (!drag) return;
  const p = map.toArena(e.clientX, e.clientY);
  if (!drag.moved && Math.hypot(p[0] - drag.start[0], p[1] - drag.start[1]) < 0.3) return;
  drag.moved = true;
  const overlay = svg.querySelector(".layer-overlay");
  if (!drag.ghost) {
    drag.ghost = document.createElementNS("http://www.w3.org/2000/svg", "circle");
    drag.ghost.setAttribute("r", "0.5");
    drag.ghost.setAttribute("class", "drag-ghost");
    overlay.appendChild(drag.ghost);
  }
  drag.ghost.setAttribute("cx", p[0]);
  drag.ghost.setAttribute("cy", -p[1]);
});

svg.addEventListener("pointerup", async (e) => {
  if (!drag) return;
  const d = drag;
  drag = null;
  if (d.ghost) d.ghost.remove();
  if (!d.moved) {
    selectTask(d.id, true);
    return;
  }
  const p = map.toArena(e.clientX, e.clientY).map((v) => Math.round(v * 10) / 10);
  await sendCommand({ kind: "modify_task", task: d.id, set: { location: p } }, `moving task ${d.id}`);
});

svg.addEventListener("click", (e) => {
  const evg = e.target.closest("[data-event]");
  if (evg) {
    showEventDetail(evg.getAttribute("data-event"));
    return;
  }
  if (S.addMode && !S.readOnly) {
    const [x, y] = map.toArena(e.clientX, e.clientY);
    openAddForm(x, y);
  }
});

function selectTask(id, scroll) {
  const row = document.querySelector(`[data-task-row="${CSS.escape(id)}"]`);
  for (const r of document.querySelectorAll(".task-row.focus")) r.classList.remove("focus");
  if (row) {
    row.classList.add("focus");
    if (scroll) row.scrollIntoView({ block: "nearest" });
  }
}

function nextTaskId() {
  const ids = new Set(S.state.tasks.map((t) => t.id));
  const nums = S.state.tasks.map((t) => Number(t.id)).filter(Number.isInteger);
  let n = nums.length ? Math.max(...nums) + 1 : S.state.tasks.length + 1;
  while (ids.has(String(n))) n++;
  return String(n);
}

function openAddForm(x, y) {
  const f = $("#add-task-form");
  const form = f.querySelector("form");
  form.id.value = nextTaskId();
  if (!form.type.value) form.type.value = S.state.tasks[0]?.type || "explore";
  form.x.value = x.toFixed(1);
  form.y.value = y.toFixed(1);
  f.hidden = false;
  setAddMode(false);
}

function setAddMode(on) {
  S.addMode = on;
  document.body.classList.toggle("add-mode", on);
  $("#btn-add-task").classList.toggle("on", on);
  $("#btn-add-task").textContent = on ? "click the map… (Esc cancels)" : "Add task on map";
}

$("#add-task-form form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const form = e.target;
  const task = { id: form.id.value.trim(), type: form.type.value.trim(), revenue: Number(form.revenue.value || 0),
    location: [Number(form.x.value), Number(form.y.value)] };
  if (form.t_max.value !== "") task.t_max = Number(form.t_max.value);
  const res = await sendCommand({ kind: "add_task", task }, `adding task ${task.id}`);
  if (res) $("#add-task-form").hidden = true;
});

document.addEventListener("keydown", (e) => {
  if (e.key === "Escape") {
    setAddMode(false);
    $("#add-task-form").hidden = true;
    $("#event-detail").hidden = true;
  }
});

// --- buttons (one delegated handler) ----------------------------------------------------

const deleteArmed = new Map();

document.addEventListener("change", (e) => {
  const cb = e.target.closest("[data-select-task]");
  if (!cb) return;
  const id = cb.getAttribute("data-select-task");
  S.selectedTasks = S.selectedTasks.filter((t) => t !== id);
  if (cb.checked) S.selectedTasks.push(id);
  $("#selection").textContent = S.selectedTasks.length ? `selected: ${S.selectedTasks.join(", ")}` : "";
  scheduleRender();
});

document.addEventListener("submit", async (e) => {
  const form = e.target.closest(".policy-form");
  if (!form) return;
  e.preventDefault();
  const body = readPolicyForm(form);
  document.activeElement?.blur();
  const res = await act("changing the event policies", "PUT", "/api/policies", body);
  if (res) {
    S.policies = res;
    $("#policies")._html = null;
    scheduleRender();
  }
});

document.addEventListener("click", async (e) => {
  const b = e.target.closest("[data-action]");
  if (!b || b.disabled) return;
  const a = b.dataset.action;
  const row = b.closest("[data-task-row]");
  const qel = b.closest("[data-query-id]");
  const robot = b.dataset.robot;
  if (qel && ["answer", "confirm", "veto"].includes(a)) {
    await answerQuery(qel, a, b);
    return;
  }
  switch (a) {
    case "assign":
      if (row) await sendCommand({ kind: "assign", task: row.dataset.taskRow, robot }, `assigning task ${row.dataset.taskRow} to ${robot}`);
      break;
    case "forbid":
      if (row) await sendCommand({ kind: "forbid", robots: [robot], tasks: [row.dataset.taskRow] }, `forbidding task ${row.dataset.taskRow} to ${robot}`);
      break;
    case "delete": {
      const id = row.dataset.taskRow;
      if (!deleteArmed.get(id)) {
        deleteArmed.set(id, true);
        b.textContent = "really?";
        b.classList.add("armed");
        setTimeout(() => {
          deleteArmed.delete(id);
          b.textContent = "delete";
          b.classList.remove("armed");
        }, 3000);
        break;
      }
      deleteArmed.delete(id);
      await sendCommand({ kind: "delete_task", task: id }, `deleting task ${id}`);
      break;
    }
    case "interrupt":
      await sendCommand({ kind: "interrupt", robot }, `interrupting ${robot}`);
      break;
    case "resume":
      if (b.closest("[data-robot-card]")) await sendCommand({ kind: "resume", robot }, `resuming ${robot}`);
      else await act("resuming the mission", "POST", "/api/mission/resume");
      break;
    case "pause":
      await act("pausing the mission", "POST", "/api/mission/pause");
      break;
    case "prefer":
    case "defer":
      await sendCommand({ kind: "prefer", robots: [robot], task_types: [b.dataset.type], factor: a === "prefer" ? 0.5 : 2.0 },
        `${a === "prefer" ? "preferring" : "deferring"} ${b.dataset.type} tasks for ${robot}`);
      break;
    case "group":
      if (S.selectedTasks.length < 2) showApiError(new Error("select at least two tasks in the list first"), "grouping");
      else await sendCommand({ kind: "group", tasks: S.selectedTasks.slice(), min_tasks: S.selectedTasks.length }, "grouping tasks");
      break;
    case "exclude": {
      const sel = S.selectedTasks;
      if (sel.length < 2) showApiError(new Error("select at least two tasks, in the order that must not happen"), "excluding a sequence");
      else await sendCommand({ kind: "exclude_sequence", pairs: sel.slice(1).map((t, i) => [sel[i], t]) }, "excluding a sequence");
      break;
    }
    case "add-mode":
      setAddMode(!S.addMode);
      break;
    case "cancel-add":
      $("#add-task-form").hidden = true;
      break;
    case "ack": {
      const ev = S.errorQueue.shift();
      if (ev) S.acked.add(ev.id);
      showErrorPopup();
      break;
    }
    case "close-detail":
      $("#event-detail").hidden = true;
      S.selectedEvent = null;
      scheduleRender();
      break;
    case "dismiss-api-error":
      $("#api-error").hidden = true;
      break;
    case "tag": {
      const t = b.dataset.tag;
      if (S.filterTags.has(t)) S.filterTags.delete(t);
      else S.filterTags.add(t);
      renderTagFilter();
      rebuildTimeline();
      scheduleRender();
      break;
    }
    case "tag-all":
      S.filterTags.clear();
      renderTagFilter();
      rebuildTimeline();
      scheduleRender();
      break;
    case "live":
      setViewTime(null);
      break;
    case "goto": {
      const tgt = document.querySelector(b.dataset.target);
      if (tgt) {
        tgt.scrollIntoView({ block: "nearest" });
        tgt.classList.add("flash");
        setTimeout(() => tgt.classList.remove("flash"), 1200);
      }
      break;
    }
    default:
      break;
  }
});

$("#timeline").addEventListener("click", (e) => {
  const row = e.target.closest("[data-event-id]");
  if (row) showEventDetail(row.dataset.eventId);
});

async function answerQuery(qel, action, btn) {
  const id = Number(qel.dataset.queryId);
  const q = openQueries().find((x) => x.id === id);
  let body;
  if (action === "confirm") body = { confirm: true };
  else if (action === "veto") body = { veto: null };
  else {
    let value = btn.dataset.option;
    if (value === "__input__") {
      value = Number(qel.querySelector("[data-answer-input]").value);
    } else if (q && Array.isArray(q.options)) {
      const found = q.options.find((o) => String(o) === value);
      if (found !== undefined) value = found;
    }
    body = { answer: value };
  }
  for (const b of qel.querySelectorAll("button")) b.disabled = true;
  const res = await act(`answering the query "${q ? q.description || q.type : id}"`, "POST", `/api/queries/${id}`, body);
  if (res && res.decision) {
    S.queries.open = openQueries().filter((x) => x.id !== id);
    addDecision(res.decision);
    refreshQueries();
  } else {
    for (const b of qel.querySelectorAll("button")) b.disabled = false;
    refreshQueries();
  }
  scheduleRender();
}

boot();
