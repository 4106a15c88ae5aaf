// Situation-overview panels: robots (robot SO), mission (mission SO), queries,
// task list with commands, command outcomes, policies, decisions.

import { esc, fmtNum, fmtTime, syncRows } from "./util.js";
import { robotColour } from "./map.js";

const NS = "http://www.w3.org/2000/svg";

// --- Robot SO --------------------------------------------------------------

/** The problems of a robot in the supervisor's words, most critical first. */
export function robotProblems(r, now, unplanned = 0) {
  const h = r.health || {};
  const out = [];
  const idle = !(r.route && r.route.length) && r.current_task == null && (r.phase === "idle" || r.phase == null);
  if (h.lost) out.push({ level: "error", text: "lost (no contact)" });
  if (h.stuck) out.push({ level: "error", text: "stuck" });
  if (h.sensor_ok === false) out.push({ level: "error", text: "sensor failure" });
  if (h.battery != null && h.battery < 0.2) out.push({ level: "error", text: `battery ${Math.round(h.battery * 100)} %` });
  else if (h.battery != null && h.battery < 0.4) out.push({ level: "warning", text: `battery ${Math.round(h.battery * 100)} %` });
  if (!h.lost && r.last_sign_of_life != null && now - r.last_sign_of_life > 10) {
    out.push({ level: "warning", text: `silent for ${fmtTime(now - r.last_sign_of_life)}` });
  }
  if (r.current_task != null && r.task_since != null && r.task_estimate) {
    const on = now - r.task_since;
    if (on > 2 * r.task_estimate) out.push({ level: "warning", text: `task ${r.current_task} takes ${fmtNum(on / r.task_estimate)}× its estimate` });
  }
  if (idle && unplanned > 0 && !h.lost && !r.interrupted) {
    out.push({ level: "warning", text: `idle while ${unplanned} task${unplanned > 1 ? "s wait" : " waits"} unplanned` });
  }
  if (r.interrupted) out.push({ level: "info", text: "interrupted by you" });
  return out;
}

/** Tasks nobody plans to do (open), the mission's remaining work without a robot. */
export function unplannedCount(state) {
  return state.tasks.filter((t) => t.state === "open").length;
}

export function renderRobots(container, state, now, readOnly, robotOrder) {
  syncRows(container, state.robots, (r) => ({
    key: r.id, html: '<div class="rc-body"></div><div class="rc-ctl"></div>', attrs: { "data-robot-card": r.id },
  }));
  const byId = new Map(state.robots.map((r) => [r.id, r]));
  const unplanned = unplannedCount(state);
  for (const card of container.children) {
    const r = byId.get(card.dataset.key);
    if (!r) continue;
    const probs = robotProblems(r, now, unplanned);
    const worst = probs.some((p) => p.level === "error") ? "error" : probs.some((p) => p.level === "warning") ? "warning" : "";
    const cls = `robot-card ${worst}`;
    if (card.className !== cls) card.className = cls;
    const body = card.querySelector(".rc-body");
    const html = robotCardBody(r, now, probs, robotOrder);
    if (body._html !== html) {
      body.innerHTML = html;
      body._html = html;
    }
    const ctl = card.querySelector(".rc-ctl");
    const chtml = readOnly ? "" : (r.interrupted
      ? `<button data-action="resume" data-robot="${esc(r.id)}" title="let ${esc(r.id)} work again">resume</button>`
      : `<button data-action="interrupt" data-robot="${esc(r.id)}" title="stop giving ${esc(r.id)} work">interrupt</button>`);
    if (ctl._html !== chtml) {
      ctl.innerHTML = chtml;
      ctl._html = chtml;
    }
  }
}

function robotCardBody(r, now, probs, robotOrder) {
  const h = r.health || {};
  const bat = h.battery != null ? Math.round(h.battery * 100) : null;
  const batCls = bat == null ? "" : bat < 20 ? "bad" : bat < 40 ? "warn" : "ok";
  let task = `<span class="muted">${esc(r.phase || "idle")}, no task</span>`;
  if (r.current_task != null) {
    const on = r.task_since != null ? Math.max(0, now - r.task_since) : null;
    const est = r.task_estimate;
    const ratio = on != null && est ? on / est : 0;
    const cls = ratio > 2 ? "bad" : ratio > 1 ? "warn" : "ok";
    task = `<span class="task-ref">task ${esc(r.current_task)}</span> <span class="muted">${esc(r.phase || "")}</span>`
      + ` <span class="small">on it ${on == null ? "—" : `${on.toFixed(0)} s`} of est. ${est == null ? "—" : `${est.toFixed(0)} s`}</span>`
      + `<div class="bar" title="time on the task against its estimate (mark = estimate)"><div class="fill ${cls}" style="width:${Math.min(100, ratio * 50).toFixed(0)}%"></div><div class="mark" style="left:50%"></div></div>`;
  }
  const age = r.last_sign_of_life != null ? Math.max(0, now - r.last_sign_of_life) : null;
  const next = (r.route || []).filter((t) => t !== r.current_task).slice(0, 5);
  const col = robotColour(robotOrder.get(r.id) ?? 0);
  const shown = probs.filter((p) => p.level !== "info");
  return `<div class="card-head"><span class="dot" style="background:${col}"></span><b>${esc(r.id)}</b> <span class="muted">${esc(r.type)}</span>`
    + `${r.interrupted ? ' <span class="badge info">interrupted</span>' : ""}</div>`
    + `<div class="problems">${shown.map((p) => `<span class="badge ${p.level}">${esc(p.text)}</span>`).join(" ") || '<span class="badge ok">healthy</span>'}</div>`
    + `<div class="card-row">${task}</div>`
    + `<div class="card-row small">battery <span class="bat ${batCls}">${bat == null ? "?" : bat + " %"}</span>`
    + ` · sensors ${h.sensor_ok === false ? '<b class="bad">failed</b>' : "ok"}`
    + ` · heard ${age == null ? "never" : `<span class="${age > 10 ? "warn" : ""}">${age.toFixed(0)} s ago</span>`}</div>`
    + (next.length ? `<div class="card-row small muted">then ${next.map(esc).join(" → ")}</div>` : "");
}

// --- Mission SO --------------------------------------------------------------

/** Mission achievement: how much is done, in work, planned, and left without a robot. */
function achievement(state) {
  const n = { done: 0, late: 0, active: 0, planned: 0, open: 0 };
  for (const t of state.tasks) if (t.state in n) n[t.state]++;
  const vict = state.victims || [];
  const found = vict.filter((v) => v.state === "found").length;
  const supplied = vict.filter((v) => v.state === "supplied").length;
  return `<div class="achievement">`
    + `<span class="big">${n.done + n.late}</span> done${n.late ? ` (<b class="bad">${n.late} late</b>)` : ""} · `
    + `<span class="big">${n.active}</span> in work · <span class="big">${n.planned}</span> planned · `
    + `<span class="big ${n.open ? "warn" : ""}">${n.open}</span> ${n.open ? '<b class="warn">without a robot</b>' : "without a robot"}`
    + (vict.length ? ` · victims: ${vict.length} known, ${supplied} supplied${found ? `, <b class="bad">${found} waiting for supplies</b>` : ""}` : "")
    + `</div>`;
}

export function renderDeadlines(container, state) {
  const dl = state.tasks.filter((t) => t.t_max != null && Number.isFinite(t.t_max) && t.state !== "deleted");
  if (!dl.length) {
    const html = `${achievement(state)}<p class="muted small">No task has a deadline.</p>`;
    if (container._html !== html) {
      container.innerHTML = html;
      container._html = html;
    }
    return;
  }
  dl.sort((a, b) => (b.at_risk - a.at_risk) || a.t_max - b.t_max);
  const rows = dl.map((t) => {
    const done = t.state === "done";
    const cls = t.state === "late" ? "late" : t.at_risk && !done ? "at-risk" : done ? "done" : "";
    const verdict = t.state === "late" ? "LATE" : done ? "done in time" : t.at_risk ? (t.completion == null ? "AT RISK: not planned" : "AT RISK") : "on time";
    return `<tr class="${cls}" data-deadline-task="${esc(t.id)}"><td>task ${esc(t.id)}</td><td>${esc(t.robot || "—")}</td>`
      + `<td>${done ? "done " : "est. "}${fmtTime(t.completion)}</td><td>due ${fmtTime(t.t_max)}${t.hard_deadline ? " (hard)" : ""}</td><td><b>${verdict}</b></td></tr>`;
  });
  const html = `${achievement(state)}<table class="deadlines"><thead><tr><th>deadline task</th><th>robot</th><th>completion</th><th>deadline</th><th></th></tr></thead><tbody>${rows.join("")}</tbody></table>`;
  if (container._html !== html) {
    container.innerHTML = html;
    container._html = html;
  }
}

/** Each robot's planned sequence as a timeline (Gantt), from now to the end of its plan. */
export function renderGantt(svg, state, now, robotOrder) {
  const tasks = new Map(state.tasks.map((t) => [t.id, t]));
  const lanes = state.robots;
  let end = now + 10;
  for (const r of lanes) {
    for (const tid of r.route || []) {
      const c = tasks.get(tid)?.completion;
      if (c != null && Number.isFinite(c)) end = Math.max(end, c);
    }
  }
  for (const t of state.tasks) if (t.t_max != null && Number.isFinite(t.t_max) && t.state !== "done") end = Math.max(end, t.t_max);
  const start = Math.max(0, now - 5);
  const W = 400;
  const left = 70;
  const laneH = 20;
  const H = lanes.length * laneH + 18;
  const x = (t) => left + ((t - start) / (end - start)) * (W - left - 6);
  let out = "";
  lanes.forEach((r, i) => {
    const y = i * laneH + 2;
    const col = robotColour(robotOrder.get(r.id) ?? i);
    out += `<text x="2" y="${y + 13}" class="g-robot" fill="${col}">${esc(r.id)}</text>`;
    out += `<line x1="${left}" x2="${W - 6}" y1="${y + laneH - 2}" y2="${y + laneH - 2}" class="g-lane"/>`;
    let prev = r.current_task != null && r.task_since != null ? r.task_since : now;
    for (const tid of r.route || []) {
      const tk = tasks.get(tid);
      if (!tk || tk.state === "done") continue;
      const c = tk.completion != null && Number.isFinite(tk.completion) ? tk.completion : null;
      if (c == null) continue;
      const s = Math.max(start, Math.min(prev, c));
      const risk = tk.at_risk ? " risk" : "";
      out += `<rect x="${x(s)}" y="${y + 2}" width="${Math.max(2, x(c) - x(s))}" height="${laneH - 6}" class="g-bar g-${esc(tk.state)}${risk}"><title>task ${esc(tid)}: until ${fmtTime(c)}</title></rect>`;
      if (x(c) - x(s) > 14) out += `<text x="${(x(s) + x(c)) / 2}" y="${y + 13}" class="g-label">${esc(tid)}</text>`;
      if (tk.t_max != null && Number.isFinite(tk.t_max)) {
        out += `<line x1="${x(tk.t_max)}" x2="${x(tk.t_max)}" y1="${y}" y2="${y + laneH - 2}" class="g-deadline${risk}"><title>deadline of ${esc(tid)}: ${fmtTime(tk.t_max)}</title></line>`;
      }
      prev = c;
    }
  });
  out += `<line x1="${x(now)}" x2="${x(now)}" y1="0" y2="${H - 14}" class="g-now"/>`;
  out += `<text x="${x(now)}" y="${H - 3}" class="g-tick">now</text>`;
  out += `<text x="${W - 6}" y="${H - 3}" class="g-tick end">${fmtTime(end)}</text>`;
  svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
  svg.setAttribute("height", String(H));
  svg.innerHTML = out;
}

export function renderReplans(container, state) {
  const reps = (state.mission.replans || []).slice().reverse().slice(0, 30);
  const html = reps.map((p) => {
    const st = String(p.status).toLowerCase();
    const bad = (p.refused && p.refused.length) || (p.violations && p.violations.length)
      || ["infeasible", "error", "failed", "unbounded", "no plan", "stalled"].some((w) => st.includes(w));
    return `<div class="replan${bad ? " warn" : ""}"><span class="t">${fmtTime(p.time)}</span> <b>${esc(p.trigger)}</b> → ${esc(p.status)}`
      + `${p.objective != null ? `, objective ${fmtNum(p.objective)}` : ""}${p.calc_seconds != null ? `, ${fmtNum(p.calc_seconds, 2)} s to plan` : ""}`
      + `${p.refused && p.refused.length ? `<div class="bad small">refused: ${p.refused.map(esc).join("; ")}</div>` : ""}`
      + `${p.violations && p.violations.length ? `<div class="bad small">violated: ${p.violations.map(esc).join("; ")}</div>` : ""}</div>`;
  }).join("") || '<p class="muted small">No plan yet.</p>';
  if (container._html !== html) {
    container.innerHTML = html;
    container._html = html;
  }
}

// --- Queries -----------------------------------------------------------------

export function isIncumbent(q) {
  return String(q.type).includes("incumbent") || !!(q.payload && q.payload.routes);
}

function optionButtons(q, readOnly) {
  if (readOnly) return "";
  const opts = q.options;
  if (Array.isArray(opts)) {
    return opts.map((o) => {
      const sug = q.suggestion != null && String(q.suggestion) === String(o);
      return `<button data-action="answer" data-option="${esc(o)}" class="${sug ? "suggested" : ""}" title="${sug ? "the robots' suggestion" : ""}">${esc(o)}${sug ? " ★" : ""}</button>`;
    }).join(" ");
  }
  if (opts && typeof opts === "object") {
    const step = opts.integer ? 1 : "any";
    return `<input type="number" data-answer-input min="${opts.low ?? ""}" max="${opts.high ?? ""}" step="${step}" value="${esc(q.suggestion ?? "")}">`
      + ` <button data-action="answer" data-option="__input__">answer</button>`;
  }
  return "";
}

export function renderQueries(container, queries, readOnly, now) {
  const list = queries.slice().sort((a, b) => (a.deadline ?? Infinity) - (b.deadline ?? Infinity));
  syncRows(container, list, (q) => {
    const av = q.mode === "AV";
    const payload = q.payload && Object.keys(q.payload).length && !isIncumbent(q)
      ? `<div class="small muted">${Object.entries(q.payload).map(([k, v]) => `${esc(k)}: ${esc(typeof v === "object" ? JSON.stringify(v) : v)}`).join(" · ")}</div>` : "";
    let inc = "";
    if (isIncumbent(q)) {
      const p = q.payload || {};
      inc = `<div class="small">objective ${fmtNum(p.objective)}${p.bound != null ? `, bound ${fmtNum(p.bound)}` : ""}${p.gap != null ? `, gap ${fmtNum(100 * p.gap)} %` : ""}</div>`
        + `<div class="small inc-routes">${Object.entries(p.routes || {}).map(([r, s]) => `${esc(r)}: ${s.map(esc).join(" → ") || "—"}`).join("<br>")}</div>`;
    }
    const actions = readOnly ? "" : `<div class="actions">${optionButtons(q, readOnly)}`
      + (av ? ` <span class="sep"></span><button data-action="confirm" title="accept the suggestion now">confirm</button> <button data-action="veto" title="reject the suggestion">veto</button>` : "")
      + `</div>`;
    const html = `<div class="q-head"><span class="badge mode">${esc(q.mode)}</span> <b>${esc(q.description || q.type)}</b></div>`
      + `<div class="small muted">${esc(q.type)}${q.robot ? ` · ${esc(q.robot)}` : ""} · asked at ${fmtTime(q.time)}`
      + `${q.suggestion != null ? ` · suggestion: <b class="suggestion">${esc(q.suggestion)}</b>` : ""}${q.vetoed ? ' · <b class="bad">vetoed</b>' : ""}</div>`
      + inc + payload
      + (q.image ? `<img class="q-image" src="${esc(q.image)}" alt="image of the query">` : "")
      + (av && q.deadline != null
        ? `<div class="countdown" data-countdown data-deadline="${q.deadline}" data-start="${q.time}"><div class="bar"><div class="fill"></div></div><span class="left"></span></div>` : "")
      + actions;
    return { key: String(q.id), html, cls: `query ${av ? "query-av" : ""} ${isIncumbent(q) ? "incumbent" : ""}`, attrs: { "data-query-id": q.id } };
  });
  updateCountdowns(container, now, 1);
}

/** Refresh the AV countdowns from the extrapolated mission clock. */
export function updateCountdowns(root, now, speed) {
  for (const cd of root.querySelectorAll("[data-countdown]")) {
    const dl = Number(cd.dataset.deadline);
    const st = Number(cd.dataset.start);
    const left = Math.max(0, dl - now);
    const frac = dl > st ? left / (dl - st) : 0;
    const fill = cd.querySelector(".fill");
    if (fill) fill.style.width = `${(100 * frac).toFixed(1)}%`;
    cd.classList.toggle("urgent", frac < 0.3);
    const wall = speed > 0 && speed !== 1 ? ` (≈ ${(left / speed).toFixed(1)} s real time)` : "";
    const txt = left > 0 ? `the suggestion applies in ${left.toFixed(1)} s${wall}` : "time is up, the suggestion applies";
    const span = cd.querySelector(".left");
    if (span && span.textContent !== txt) span.textContent = txt;
    cd.dataset.left = left.toFixed(2);
  }
}

export function renderDecisions(container, qinfo, upTo = Infinity) {
  const dec = (qinfo.decisions || []).filter((d) => (d.answered_at ?? d.time ?? 0) <= upTo + 1e-9).reverse().slice(0, 40);
  const rates = qinfo.veto_rates || {};
  const promos = qinfo.promotions || {};
  const types = Array.from(new Set([...Object.keys(rates), ...Object.keys(promos)]));
  let html = "";
  if (types.length) {
    html += `<table class="rates"><thead><tr><th>query type</th><th>veto rate</th><th>suggested mode change</th></tr></thead><tbody>`
      + types.map((t) => `<tr><td>${esc(t)}</td><td>${rates[t] != null ? Math.round(100 * rates[t]) + " %" : "—"}</td>`
        + `<td>${promos[t] ? `<b class="promo">${esc(promos[t])}</b>` : "—"}</td></tr>`).join("") + `</tbody></table>`;
  }
  html += dec.map((d) => {
    const overridden = d.suggestion != null && String(d.answer) !== String(d.suggestion);
    return `<div class="decision${overridden ? " overridden" : ""}" data-decision-id="${esc(d.id)}"><span class="t">${fmtTime(d.answered_at ?? d.time)}</span> `
      + `${esc(d.type)}: <b>${esc(typeof d.answer === "object" ? JSON.stringify(d.answer) : d.answer)}</b> by ${esc(d.by)}`
      + `${d.suggestion != null ? ` <span class="muted">(suggested ${esc(d.suggestion)})</span>` : ""}</div>`;
  }).join("") || '<p class="muted small">No decision yet.</p>';
  if (container._html !== html) {
    container.innerHTML = html;
    container._html = html;
  }
}

// --- Tasks and commands --------------------------------------------------------

/** Which robot-task pairs a command in force assigns or forbids (to mark the buttons). */
function pairsInForce(commands) {
  const assign = new Set();
  const forbid = new Set();
  for (const c of commands || []) {
    if (c.status !== "in_force" && c.status !== "pending") continue;
    const k = c.command || {};
    if (k.kind === "assign" && k.task != null) assign.add(`${k.robot ?? "*"}|${k.task}`);
    if (k.kind === "forbid") {
      for (const r of k.robots || ["*"]) for (const t of k.tasks || ["*"]) forbid.add(`${r}|${t}`);
    }
  }
  return { assign, forbid };
}

const STATE_ORDER = { late: 0, active: 1, planned: 2, open: 3, done: 4, deleted: 5 };

export function renderTasks(container, state, readOnly, selected) {
  const robots = state.robots.map((r) => r.id);
  const { assign, forbid } = pairsInForce(state.commands);
  const tasks = state.tasks.filter((t) => t.state !== "deleted").slice()
    .sort((a, b) => (STATE_ORDER[a.state] ?? 9) - (STATE_ORDER[b.state] ?? 9) || String(a.id).localeCompare(String(b.id), undefined, { numeric: true }));
  if (!container.querySelector("table")) {
    container.innerHTML = `<table class="task-table"><thead></thead><tbody></tbody></table>`;
  }
  const head = `<tr><th></th><th>task</th><th>state</th><th>robot</th><th>done / est.</th>${readOnly ? "" : "<th>per robot</th><th></th>"}</tr>`;
  const thead = container.querySelector("thead");
  if (thead._html !== head) {
    thead.innerHTML = head;
    thead._html = head;
  }
  const sel = selected || [];
  syncRows(container.querySelector("tbody"), tasks, (t) => {
    const closed = t.state === "done" || t.state === "late";
    const dis = closed ? " disabled" : "";
    const cells = readOnly ? "" : closed ? '<td class="acts"></td><td></td>' : `<td class="acts">${robots.map((r) => {
      const a = assign.has(`${r}|${t.id}`);
      const f = forbid.has(`${r}|${t.id}`) || forbid.has(`${r}|*`) || forbid.has(`*|${t.id}`);
      return `<span class="rb${t.robot === r ? " current" : ""}"><span class="rn">${esc(r)}</span>`
        + `<button data-action="assign" data-robot="${esc(r)}" class="${a ? "on" : ""}"${dis} title="assign task ${esc(t.id)} to ${esc(r)}">assign</button>`
        + `<button data-action="forbid" data-robot="${esc(r)}" class="${f ? "on forbid" : ""}"${dis} title="forbid task ${esc(t.id)} to ${esc(r)}">forbid</button></span>`;
    }).join("")}</td><td><button data-action="delete" title="delete task ${esc(t.id)}"${dis}>delete</button></td>`;
    const order = sel.indexOf(t.id);
    const html = `<td>${readOnly ? "" : `<input type="checkbox" data-select-task="${esc(t.id)}"${order >= 0 ? " checked" : ""} title="select for group / exclude sequence">`}${order >= 0 ? `<sup>${order + 1}</sup>` : ""}</td>`
      + `<td><b>${esc(t.id)}</b><div class="muted small">${esc(t.type)}</div></td>`
      + `<td><span class="st st-${esc(t.state)}">${esc(t.state)}</span>${t.at_risk && !closed ? '<div><span class="badge error">at risk</span></div>' : ""}</td>`
      + `<td>${esc(t.robot || "—")}</td>`
      + `<td class="small">${fmtTime(t.completion)}${t.t_max != null && Number.isFinite(t.t_max) ? `<div class="${t.at_risk && !closed ? "bad" : "muted"}">due ${fmtTime(t.t_max)}</div>` : ""}</td>` + cells;
    return { key: String(t.id), tag: "tr", html, cls: `task-row row-${t.state}${t.at_risk && !closed ? " at-risk" : ""}`, attrs: { "data-task-row": t.id } };
  });
}

export function renderPrefer(container, state) {
  const robots = state.robots.map((r) => r.id);
  const types = Array.from(new Set(state.tasks.map((t) => t.type))).sort();
  const html = `<table class="prefer-table"><thead><tr><th>robot</th>${types.map((ty) => `<th>${esc(ty)} tasks</th>`).join("")}</tr></thead><tbody>`
    + robots.map((r) => `<tr><td>${esc(r)}</td>${types.map((ty) => `<td><button data-action="prefer" data-robot="${esc(r)}" data-type="${esc(ty)}" title="${esc(r)} should prefer ${esc(ty)} tasks">prefer</button>`
      + `<button data-action="defer" data-robot="${esc(r)}" data-type="${esc(ty)}" title="${esc(r)} should defer ${esc(ty)} tasks">defer</button></td>`).join("")}</tr>`).join("")
    + `</tbody></table>`;
  if (container._html !== html) {
    container.innerHTML = html;
    container._html = html;
  }
}

const STATUS_WORDS = {
  pending: "waiting for the next plan",
  in_force: "in force",
  refused: "refused",
  replaced: "replaced",
  lapsed: "lapsed",
  applied: "applied",
  rejected: "rejected",
};

export function renderCommands(container, commands) {
  const list = (commands || []).slice().reverse();
  if (!list.length) {
    container.innerHTML = '<p class="muted small">No command given yet.</p>';
    return;
  }
  if (container.querySelector("p")) container.innerHTML = "";
  syncRows(container, list, (c) => {
    const html = `<span class="t">${fmtTime(c.time)}</span> <span class="label">${esc(c.label)}</span> `
      + `<span class="cmd-status s-${esc(c.status)}">${esc(STATUS_WORDS[c.status] || c.status)}</span>`
      + (c.reason ? `<div class="reason">${esc(c.reason)}</div>` : "");
    return { key: String(c.id), html, cls: `command s-${c.status}`, attrs: { "data-command-id": c.id, "data-status": c.status } };
  });
}

// --- Policies ----------------------------------------------------------------

export function renderPolicies(container, pol, tags, readOnly) {
  if (!pol) {
    container.innerHTML = '<p class="muted small">loading…</p>';
    return;
  }
  const dis = readOnly ? " disabled" : "";
  const opt = (v, cur) => ["S+", "S-", "D"].map((p) => `<option value="${p}"${p === v ? " selected" : ""}>${p === "S+" ? "S+ send" : p === "S-" ? "S- suppress" : "D default"}</option>`).join("");
  const known = new Set((pol.policies || []).map((p) => p.tag));
  const others = Array.from(tags).filter((t) => !known.has(t)).sort();
  const conflicts = (pol.table || []).filter((r) => r.conflict);
  const html = `<form class="policy-form">`
    + `<div class="row">central default <select name="default"${dis}>${["S+", "S-"].map((p) => `<option value="${p}"${p === pol.default ? " selected" : ""}>${p === "S+" ? "S+ communicative" : "S- silent"}</option>`).join("")}</select>`
    + ` conflicts <select name="mode"${dis}>${["last_wins", "default", "ask"].map((m) => `<option value="${m}"${m === pol.mode ? " selected" : ""}>${m === "last_wins" ? "newest wins" : m === "ask" ? "ask me" : "central default"}</option>`).join("")}</select></div>`
    + `<table class="pol-table"><thead><tr><th>tag</th><th>policy</th></tr></thead><tbody>`
    + (pol.policies || []).map((p) => `<tr data-policy-tag="${esc(p.tag)}"><td>${esc(p.tag)}</td><td><select name="tag:${esc(p.tag)}"${dis}>${opt(p.policy)}</select></td></tr>`).join("")
    + (readOnly ? "" : `<tr><td><select name="newtag"><option value="">add a tag…</option>${others.map((t) => `<option>${esc(t)}</option>`).join("")}</select></td><td><select name="newpolicy">${opt("S-")}</select></td></tr>`)
    + `</tbody></table>`
    + (readOnly ? "" : `<button type="submit" data-action="apply-policies">apply</button>`)
    + `</form>`
    + `<h3>Event types (Table 4.1)</h3><table class="pol-types"><thead><tr><th>event type</th><th>Table 4.1</th><th>goes to you</th></tr></thead><tbody>`
    + (pol.table || []).map((r) => {
      const eff = r.policy === "D" ? pol.default : r.policy;
      return `<tr class="${r.conflict ? "conflict" : ""}" data-event-type="${esc(r.event_type)}"><td>${esc(r.event_type)}</td><td>${esc(r.marked || r.policy)}${r.conflict ? ' <b class="warn">conflict</b>' : ""}</td>`
        + `<td>${eff === "S+" ? "yes" : '<span class="muted">no (suppressed)</span>'}${r.policy === "D" ? ' <span class="muted small">by default</span>' : ""}</td></tr>`;
    }).join("")
    + `</tbody></table>`
    + (conflicts.length ? `<p class="small warn">${conflicts.length} event type(s) with conflicting tag policies${pol.mode === "ask" ? ": you will be asked" : ""}.</p>` : "")
    + (pol.robots ? `<p class="small muted">robots run policy version ${Object.entries(pol.robots).map(([r, v]) => `${esc(r)} ${esc(v)}${v !== pol.version ? " (outdated)" : ""}`).join(", ")}</p>` : "");
  // Keep the form while the supervisor is editing it.
  if (container.contains(document.activeElement) && container._html) return;
  if (container._html !== html) {
    container.innerHTML = html;
    container._html = html;
  }
}

export function readPolicyForm(form) {
  const fd = new FormData(form);
  const policies = [];
  for (const [k, v] of fd.entries()) {
    if (k.startsWith("tag:")) policies.push({ tag: k.slice(4), policy: v });
  }
  const nt = fd.get("newtag");
  if (nt) policies.push({ tag: nt, policy: fd.get("newpolicy") });
  return { default: fd.get("default"), mode: fd.get("mode"), policies };
}
