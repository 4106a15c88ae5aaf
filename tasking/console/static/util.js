// Small DOM and HTTP helpers shared by the console's modules.

export const $ = (sel, root = document) => root.querySelector(sel);

const ESC = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" };
export function esc(s) {
  return String(s ?? "").replace(/[&<>"']/g, (c) => ESC[c]);
}

/** Mission seconds as the supervisor reads them: "42.3 s" or "2:05.1". */
export function fmtTime(t) {
  if (t == null || !Number.isFinite(t)) return "—";
  if (Math.abs(t) < 60) return `${t.toFixed(1)} s`;
  const tenths = Math.round(t * 10);
  const m = Math.floor(tenths / 600);
  const s = (tenths - 600 * m) / 10;
  return `${m}:${s < 10 ? "0" : ""}${s.toFixed(1)}`;
}

export function fmtNum(x, digits = 1) {
  if (x == null || !Number.isFinite(x)) return "—";
  return x.toFixed(digits);
}

/**
 * Keyed update of a container's children: rows whose markup did not change are
 * left alone (a button under the mouse stays the same element), new rows are
 * created, missing rows removed, order follows `items`.
 */
export function syncRows(container, items, render) {
  const existing = new Map();
  for (const ch of Array.from(container.children)) {
    if (ch.dataset.key != null) existing.set(ch.dataset.key, ch);
    else ch.remove();
  }
  let prev = null;
  for (const it of items) {
    const r = render(it);
    let node = existing.get(r.key);
    if (!node) {
      node = document.createElement(r.tag || "div");
      node.dataset.key = r.key;
    }
    existing.delete(r.key);
    if (node._html !== r.html) {
      node.innerHTML = r.html;
      node._html = r.html;
    }
    const cls = r.cls || "";
    if (node.className !== cls) node.className = cls;
    for (const [k, v] of Object.entries(r.attrs || {})) {
      if (node.getAttribute(k) !== String(v)) node.setAttribute(k, String(v));
    }
    const want = prev ? prev.nextSibling : container.firstChild;
    if (want !== node) container.insertBefore(node, want);
    prev = node;
  }
  for (const n of existing.values()) n.remove();
}

export class ApiError extends Error {
  constructor(status, detail) {
    super(detail);
    this.status = status;
    this.detail = detail;
  }
}

const TOKEN = new URLSearchParams(location.search).get("token");

export function withToken(path) {
  if (!TOKEN) return path;
  return `${path}${path.includes("?") ? "&" : "?"}token=${encodeURIComponent(TOKEN)}`;
}

/** JSON request to the console's API; a non-2xx answer throws ApiError with the server's detail. */
export async function api(method, path, body) {
  const headers = {};
  if (body !== undefined) headers["Content-Type"] = "application/json";
  if (TOKEN) headers["Authorization"] = `Bearer ${TOKEN}`;
  let res;
  try {
    res = await fetch(withToken(path), {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (e) {
    throw new ApiError(0, "the console server does not answer");
  }
  let data = null;
  try {
    data = await res.json();
  } catch (e) {
    data = null;
  }
  if (!res.ok) {
    let detail = data && data.detail != null ? data.detail : res.statusText;
    if (typeof detail !== "string") {
      detail = Array.isArray(detail)
        ? detail.map((d) => `${(d.loc || []).join(".")}: ${d.msg}`).join("; ")
        : JSON.stringify(detail);
    }
    throw new ApiError(res.status, detail);
  }
  return data;
}

/** An API failure in the supervisor's words. */
export function explainError(err, doing) {
  const what = doing ? `${doing}: ` : "";
  if (!(err instanceof ApiError)) return `${what}${err && err.message ? err.message : err}`;
  switch (err.status) {
    case 0:
      return `${what}the console server does not answer (is it still running?)`;
    case 400:
    case 422:
      return `${what}not accepted, ${err.detail}. Nothing was changed.`;
    case 403:
      return `${what}not allowed: this console needs its access token (open the URL that \`tasking console\` printed).`;
    case 404:
      return `${what}it no longer exists (${err.detail}).`;
    case 405:
      return `${what}this is a read-only replay, nothing can be changed.`;
    case 409:
      return `${what}too late, ${err.detail}.`;
    case 413:
      return `${what}the request is too large.`;
    default:
      return `${what}the server failed (${err.status}: ${err.detail}).`;
  }
}
