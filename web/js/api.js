// The shore station's HTTP API (docs/SHORE.md, "The API"): JSON in and out, the operator
// token as a Bearer header on every state-changing request. A refusal becomes an ApiError
// with the station's words (`detail`) and, for a 422, each problem by its field.

const TOKEN_KEY = "tankpilot.token";

export function token() {
  return sessionStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(value) {
  if (value) sessionStorage.setItem(TOKEN_KEY, value);
  else sessionStorage.removeItem(TOKEN_KEY);
}

export class ApiError extends Error {
  constructor(status, detail, problems) {
    super(detail);
    this.status = status;
    this.detail = detail;
    this.problems = problems || [];
  }
}

/** What a status means to the operator, before the station's own words. */
export function statusWords(status) {
  return {
    0: "the station cannot be reached",
    401: "operator token needed",
    404: "not found",
    409: "refused",
    422: "invalid",
    503: "link down",
  }[status] || `error ${status}`;
}

export async function request(method, path, { json, body, type, query } = {}) {
  const headers = { Accept: "application/json" };
  if (method !== "GET" && token()) headers.Authorization = `Bearer ${token()}`;
  let payload = body;
  if (json !== undefined) {
    headers["Content-Type"] = "application/json";
    payload = JSON.stringify(json);
  } else if (type) {
    headers["Content-Type"] = type;
  }
  let url = path;
  if (query) {
    const q = new URLSearchParams();
    for (const [k, v] of Object.entries(query)) if (v !== undefined && v !== null && v !== "") q.set(k, v);
    if ([...q].length) url += `?${q}`;
  }
  let res;
  try {
    res = await fetch(url, { method, headers, body: payload });
  } catch (err) {
    throw new ApiError(0, `the station cannot be reached (${err.message})`);
  }
  if (res.status === 204) return null;
  const text = await res.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch { data = text; }
  if (!res.ok) {
    const detail = data && typeof data === "object" && data.detail ? data.detail : String(text || res.statusText);
    throw new ApiError(res.status, typeof detail === "string" ? detail : JSON.stringify(detail), data && data.problems);
  }
  return data;
}

export const get = (path, query) => request("GET", path, { query });
export const post = (path, json) => request("POST", path, { json: json ?? {} });
export const put = (path, json) => request("PUT", path, { json });
