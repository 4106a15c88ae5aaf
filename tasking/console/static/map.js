// The arena map (thesis Fig. 6.1): terrain, rooms, robots and their paths,
// planned routes, tasks by state, victims, events at their place.
// Arena coordinates are metres with y up; SVG y is -y.

import { esc, fmtTime } from "./util.js";

const NS = "http://www.w3.org/2000/svg";

export const TERRAIN_COLOURS = {
  flat: "#f3f1ec",
  ramp: "#e8d9a8",
  steep_ramp: "#dcae62",
  stairs: "#c5b0dc",
  light_stepfield: "#cdb89a",
  heavy_stepfield: "#9c7f62",
  wall: "#3f4448",
};
const TERRAIN_NAMES = {
  flat: "flat",
  ramp: "ramp",
  steep_ramp: "steep ramp",
  stairs: "stairs",
  light_stepfield: "light stepfield",
  heavy_stepfield: "heavy stepfield",
  wall: "wall",
};
export const TASK_STATES = ["open", "planned", "active", "done", "late"];
const ROBOT_PALETTE = ["#1565c0", "#6a1b9a", "#00838f", "#2e7d32", "#4e342e", "#283593", "#00695c",
  "#455a64", "#0277bd", "#4527a0", "#558b2f", "#37474f"];

export function robotColour(index) {
  return ROBOT_PALETTE[index % ROBOT_PALETTE.length];
}

function node(tag, attrs = {}, parent = null) {
  const n = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) n.setAttribute(k, v);
  if (parent) parent.appendChild(n);
  return n;
}

function pts(list) {
  return list.map(([x, y]) => `${x.toFixed(2)},${(-y).toFixed(2)}`).join(" ");
}

/** Position on a driven trace [[t, x, y], ...] at time t (linear between samples). */
export function positionAt(path, t) {
  if (!path || path.length === 0) return null;
  if (t <= path[0][0]) return [path[0][1], path[0][2]];
  let lo = 0;
  let hi = path.length - 1;
  if (t >= path[hi][0]) return [path[hi][1], path[hi][2]];
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (path[mid][0] <= t) lo = mid;
    else hi = mid;
  }
  const [t0, x0, y0] = path[lo];
  const [t1, x1, y1] = path[hi];
  const f = t1 > t0 ? (t - t0) / (t1 - t0) : 0;
  return [x0 + f * (x1 - x0), y0 + f * (y1 - y0)];
}

export class MapView {
  constructor(svg, legend) {
    this.svg = svg;
    this.legend = legend;
    this.arena = null;
    this.layers = {};
    this.robotIndex = new Map();
  }

  setArena(arena) {
    this.arena = arena;
    const svg = this.svg;
    svg.innerHTML = "";
    this._markers = new Map();
    const [ox, oy] = arena.origin;
    const W = arena.width ?? arena.cols * arena.cell_size;
    const H = arena.height ?? arena.rows * arena.cell_size;
    const m = 0.6;
    svg.setAttribute("viewBox", `${ox - m} ${-(oy + H) - m} ${W + 2 * m} ${H + 2 * m}`);
    svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
    for (const name of ["terrain", "levels", "rooms", "paths", "routes", "incumbents", "tasks", "victims",
      "events", "robots", "overlay"]) {
      this.layers[name] = node("g", { class: `layer-${name}` }, svg);
    }
    this._drawTerrain();
    this._drawRooms();
    this._drawLegend();
  }

  _drawTerrain() {
    const a = this.arena;
    const cs = a.cell_size;
    const [ox, oy] = a.origin;
    const names = a.terrain || {};
    const g = this.layers.terrain;
    node("rect", { x: ox, y: -(oy + a.rows * cs), width: a.cols * cs, height: a.rows * cs,
      fill: TERRAIN_COLOURS.flat }, g);
    for (let r = 0; r < a.rows; r++) {
      const row = a.grid[r];
      let c = 0;
      while (c < a.cols) {
        const code = row[c];
        let c1 = c + 1;
        while (c1 < a.cols && row[c1] === code) c1++;
        const name = names[String(code)] || "flat";
        if (name !== "flat") {
          node("rect", {
            x: ox + c * cs, y: -(oy + (r + 1) * cs), width: (c1 - c) * cs + 0.01, height: cs + 0.01,
            fill: TERRAIN_COLOURS[name] || "#bbb", "data-terrain": name,
          }, g);
        }
        c = c1;
      }
    }
    if (a.levels) {
      const lg = this.layers.levels;
      for (let r = 0; r < a.rows; r++) {
        const row = a.levels[r];
        let c = 0;
        while (c < a.cols) {
          const lv = row[c];
          let c1 = c + 1;
          while (c1 < a.cols && row[c1] === lv) c1++;
          if (lv > 0) {
            node("rect", { x: ox + c * cs, y: -(oy + (r + 1) * cs), width: (c1 - c) * cs + 0.01,
              height: cs + 0.01, class: "upper-level" }, lg);
          }
          c = c1;
        }
      }
    }
  }

  _drawRooms() {
    const g = this.layers.rooms;
    for (const room of this.arena.rooms || []) {
      const [x0, y0, x1, y1] = room.bbox;
      node("rect", { x: x0, y: -y1, width: x1 - x0, height: y1 - y0, class: "room" }, g);
      const t = node("text", { x: x0 + 0.25, y: -y1 + 0.75, class: "room-name" }, g);
      t.textContent = room.name.replace(/_/g, " ");
    }
    for (const [label, [x, y]] of Object.entries(this.arena.starts || {})) {
      const t = node("text", { x: x + 0.45, y: -y + 0.25, class: "start-label" }, g);
      t.textContent = label;
    }
  }

  _drawLegend() {
    const names = Object.values(this.arena.terrain || {});
    const hasLevels = this.arena.levels && this.arena.levels.some((row) => row.some((v) => v > 0));
    const terr = names.map((n) => `<span class="sw" style="background:${TERRAIN_COLOURS[n] || "#bbb"}"></span>${esc(TERRAIN_NAMES[n] || n)}`);
    if (hasLevels) terr.push(`<span class="sw upper-level-sw"></span>upper level`);
    const tasks = TASK_STATES.map((s) => `<span class="sw-task task-${s}"></span>${s}`);
    tasks.push(`<span class="sw-task at-risk-sw"></span>deadline at risk`);
    const other = [
      `<span class="sw-line"></span>driven path`,
      `<span class="sw-line dashed"></span>planned route`,
      `<span class="sw-victim">✚</span>victim`,
      `<span class="sw-ev ev-warning"></span>warning`,
      `<span class="sw-ev ev-error"></span>error`,
    ];
    this.legend.innerHTML = `<div>${terr.join(" ")}</div><div>${tasks.join(" ")}</div><div>${other.join(" ")}</div>`;
  }

  /** Screen point -> arena metres. */
  toArena(clientX, clientY) {
    const p = this.svg.createSVGPoint();
    p.x = clientX;
    p.y = clientY;
    const q = p.matrixTransform(this.svg.getScreenCTM().inverse());
    return [q.x, -q.y];
  }

  /**
   * Draw the dynamic layers.
   * view: {state, viewTime (null = live), robotOrder, incumbents: [OpenQuery], events: [Event], selectedTasks, selectedEvent}
   */
  render(view) {
    if (!this.arena) return;
    const { state } = view;
    const past = view.viewTime != null;
    const t = past ? view.viewTime : state.mission.time;
    const tasksById = new Map(state.tasks.map((k) => [k.id, k]));
    const robotPos = new Map();
    let paths = "";
    let routes = "";
    let robots = "";
    state.robots.forEach((r, i) => {
      const col = robotColour(view.robotOrder.get(r.id) ?? i);
      const trace = past ? (r.path || []).filter((p) => p[0] <= t) : r.path || [];
      const pos = past ? positionAt(r.path, t) || r.position : r.position;
      robotPos.set(r.id, pos);
      const line = trace.map((p) => [p[1], p[2]]);
      if (!past) line.push(pos);
      if (line.length > 1) paths += `<polyline points="${pts(line)}" stroke="${col}" class="path"/>`;
      if (!past && r.route && r.route.length) {
        const seq = [pos];
        for (const tid of r.route) {
          const tk = tasksById.get(tid);
          if (tk && tk.location) seq.push(tk.location);
        }
        if (seq.length > 1) routes += `<polyline points="${pts(seq)}" stroke="${col}" class="route"/>`;
      }
      const h = r.health || {};
      const problem = h.stuck || h.lost || h.sensor_ok === false || (h.battery != null && h.battery < 0.2);
      const [x, y] = pos;
      const shape = r.type === "uav"
        ? `<polygon points="${x},${-y - 0.7} ${x + 0.7},${-y} ${x},${-y + 0.7} ${x - 0.7},${-y}" fill="${col}" class="robot-body"/>`
        : `<circle cx="${x}" cy="${-y}" r="0.6" fill="${col}" class="robot-body"/>`;
      robots += `<g data-robot="${esc(r.id)}" class="robot${problem ? " robot-problem" : ""}${h.lost ? " robot-lost" : ""}">`
        + (problem ? `<circle cx="${x}" cy="${-y}" r="1.05" class="problem-ring"/>` : "")
        + shape
        + `<text x="${x + 0.85}" y="${-y - 0.55}" class="robot-label">${esc(r.id)}${problem ? " ⚠" : ""}</text></g>`;
    });
    this._set("paths", paths);
    this._set("routes", routes);
    this._set("robots", robots);

    let tasks = "";
    const sel = new Set(view.selectedTasks || []);
    for (const tk of state.tasks) {
      if (!tk.location || tk.state === "deleted") continue;
      const [x, y] = tk.location;
      // Back in time, a task done later is drawn as still to do.
      const stt = past && (tk.state === "done" || tk.state === "late") && tk.completion != null && tk.completion > t ? "planned" : tk.state;
      const risk = tk.at_risk && stt !== "done";
      tasks += `<g data-task="${esc(tk.id)}" data-state="${esc(stt)}" class="task task-${esc(stt)}${risk ? " at-risk" : ""}${sel.has(tk.id) ? " selected" : ""}">`
        + (risk ? `<circle cx="${x}" cy="${-y}" r="0.85" class="risk-ring"/>` : "")
        + `<circle cx="${x}" cy="${-y}" r="0.45" class="task-dot"/>`
        + `<text x="${x}" y="${-y + 0.2}" class="task-label">${esc(tk.id)}</text>`
        + `<title>task ${esc(tk.id)} (${esc(tk.type)}): ${esc(tk.state)}${tk.robot ? ` by ${esc(tk.robot)}` : ""}${tk.t_max != null ? `, deadline ${fmtTime(tk.t_max)}` : ""}</title></g>`;
    }
    this._set("tasks", tasks);

    let victims = "";
    for (const v of state.victims || []) {
      if (!v.location) continue;
      const [x, y] = v.location;
      victims += `<g class="victim victim-${esc(v.state)}" data-victim="${esc(v.task)}"><text x="${x}" y="${-y + 0.35}" class="victim-mark">✚</text>`
        + `<title>victim ${esc(v.task)}: ${esc(v.state)}</title></g>`;
    }
    this._set("victims", victims);

    let inc = "";
    for (const q of view.incumbents || []) {
      const routesQ = (q.payload && q.payload.routes) || {};
      for (const [rid, seqIds] of Object.entries(routesQ)) {
        const seq = [robotPos.get(rid) || [0, 0]];
        for (const tid of seqIds) {
          const tk = tasksById.get(tid);
          if (tk && tk.location) seq.push(tk.location);
        }
        if (seq.length > 1) inc += `<polyline points="${pts(seq)}" class="incumbent-route" data-incumbent="${q.id}"/>`;
      }
    }
    this._set("incumbents", inc);
    if (view.events) this.renderEvents(view.events, view.selectedEvent);
  }

  /** Replace a layer's content only when it changed (no style, layout or paint otherwise). */
  _set(layer, html) {
    const g = this.layers[layer];
    if (g._html === html) return;
    g.innerHTML = html;
    g._html = html;
  }

  /**
   * Event markers, updated in place: markers that stay are not touched, so a
   * stream of events costs a few node insertions, not a redraw.
   */
  renderEvents(events, selected) {
    const g = this.layers.events;
    if (!this._markers) this._markers = new Map();
    const want = new Set();
    for (const ev of events) if (ev.location) want.add(ev.id);
    for (const [id, el] of this._markers) {
      if (!want.has(id)) {
        el.remove();
        this._markers.delete(id);
      }
    }
    for (const ev of events) {
      if (!ev.location) continue;
      let el = this._markers.get(ev.id);
      if (!el) {
        const [x, y] = ev.location;
        const s = ev.criticality === "error" ? 0.6 : ev.criticality === "warning" ? 0.48 : 0.22;
        el = node("g", { "data-event": ev.id, class: `map-event ev-${ev.criticality}` });
        node("polygon", { points: `${x},${-y - s - 0.5} ${x + s},${-y - 0.5 + s * 0.7} ${x - s},${-y - 0.5 + s * 0.7}` }, el);
        const title = node("title", {}, el);
        title.textContent = `${ev.type} ${fmtTime(ev.time)}${ev.robot ? ` (${ev.robot})` : ""}`;
        // warnings and errors stay on top of information
        if (ev.criticality === "information") g.insertBefore(el, g.firstChild);
        else g.appendChild(el);
        this._markers.set(ev.id, el);
      }
      el.classList.toggle("selected", selected === ev.id);
    }
  }

}
