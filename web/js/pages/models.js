// The models page: the list; create (from a profile TOML file, or from another model's
// profile), edit (a new version), clone; validation messages beside their fields, worded as
// `tankpilot check` words them (POST /api/models/check); download as TOML; push to the boat
// with the read-back diff.

import * as api from "../api.js";
import { banner, clearMessages, el, field, setMessage, showProblems, showRefusal, utc } from "../ui.js";

export function render(main, id) {
  if (id) return editor(main, id);
  const list = el("tbody");
  const upload = el("input", { type: "file", accept: ".toml,text/plain,application/toml", id: "upload-toml", name: "upload" });
  const fromModel = el("select", { id: "new-from", name: "new_from" });
  main.append(
    el("h1", {}, "Models"),
    el("table", { id: "models" }, el("thead", {}, el("tr", {},
      ...["Name", "Version", "Description", "Key", "Created", ""].map((h) => el("th", {}, h)))), list),
    el("h2", {}, "New model"),
    el("div", { class: "row" },
      el("div", { class: "field" }, el("label", { for: "upload-toml" }, "Upload a profile TOML"), upload),
      el("div", { class: "field" }, el("label", { for: "new-from" }, "Or start from"), fromModel,
        el("button", { type: "button", id: "new-model", onclick: () => { location.hash = `#/models/new-${fromModel.value}`; } }, "New model from this profile"))),
    el("div", { id: "upload-problems", class: "msg" }));

  upload.addEventListener("change", async () => {
    const file = upload.files[0];
    if (!file) return;
    const box = document.getElementById("upload-problems");
    box.textContent = "";
    try {
      const m = await api.request("POST", "/api/models", { body: await file.text(), type: "application/toml" });
      banner(`Model ${m.name} created from ${file.name} (version 1)`, "info");
      load();
    } catch (err) {
      box.replaceChildren(`${file.name}: ${err.detail}`,
        el("ul", {}, ...(err.problems || []).map((p) => el("li", {}, `${p.field}: ${p.message}${p.allowed ? ` (allowed: ${p.allowed})` : ""}`))));
    }
    upload.value = "";
  });

  async function load() {
    try {
      const models = await api.get("/api/models");
      list.replaceChildren(...models.map((m) => el("tr", { "data-model": m.name },
        el("td", {}, el("a", { href: `#/models/${m.id}` }, m.name)),
        el("td", {}, `v${m.latest_version}`), el("td", {}, m.description + (m.illustrative ? " (illustrative)" : "")),
        el("td", {}, el("code", {}, m.key_fingerprint)), el("td", {}, utc(m.created_utc)),
        el("td", {}, el("a", { class: "button", href: `/api/models/${m.id}/profile.toml`, download: `${m.name}.toml` }, "Download TOML")))));
      fromModel.replaceChildren(...models.map((m) => el("option", { value: m.id }, m.name)));
      document.getElementById("new-model").disabled = !models.length;
    } catch (err) { showRefusal("Models", err); }
  }
  load();
  return null;
}

/** Leaves of a profile as [dotted name, value]; arrays of numbers stay one field. */
function leaves(obj, prefix = "") {
  const out = [];
  for (const [k, v] of Object.entries(obj)) {
    const name = prefix ? `${prefix}.${k}` : k;
    if (v !== null && typeof v === "object" && !Array.isArray(v)) out.push(...leaves(v, name));
    else out.push([name, v]);
  }
  return out;
}

function setPath(obj, name, value) {
  const parts = name.split(".");
  let o = obj;
  for (const p of parts.slice(0, -1)) { if (typeof o[p] !== "object" || o[p] === null) o[p] = {}; o = o[p]; }
  o[parts[parts.length - 1]] = value;
}

function editor(main, id) {
  const text = String(id);
  if (text.startsWith("new-")) form(main, null, Number(text.slice(4)));
  else form(main, Number(text), Number(text));
  return null;
}

/** The profile as a form of its fields; kinds kept so that what is typed goes back typed. */
async function form(main, modelId, sourceId) {
  const title = el("h1", {}, modelId ? "Model" : "New model");
  const f = el("form", { id: "profile-form", novalidate: true });
  const actions = el("div", { class: "controls" });
  const diff = el("div", { id: "push-diff" });
  const versions = el("div", { id: "versions" });
  main.append(title, el("p", {}, el("a", { href: "#/models" }, "← all models")), actions, f, versions, diff);
  let model;
  try { model = await api.get(`/api/models/${sourceId}`); } catch (err) { showRefusal("Model", err); return null; }
  const kinds = new Map();
  const profile = structuredClone(model.profile);
  if (!modelId) { profile.name = `${model.name}-copy`; profile.illustrative = model.illustrative; }
  title.textContent = modelId ? `Model ${model.name} (v${model.latest_version})` : "New model";
  const groups = new Map();
  for (const [name, value] of leaves(profile)) {
    const kind = Array.isArray(value) ? "list" : value === null ? "null" : typeof value;
    kinds.set(name, kind);
    const attrs = { name, "data-kind": kind };
    let input;
    if (kind === "boolean") input = el("input", { ...attrs, type: "checkbox", checked: value });
    else if (kind === "number") input = el("input", { ...attrs, type: "text", inputmode: "decimal", value: String(value), size: 10 });
    else if (kind === "list") input = el("input", { ...attrs, type: "text", value: value.join(", "), size: 24 });
    else input = el("input", { ...attrs, type: "text", value: value === null ? "" : String(value), size: 24, placeholder: value === null ? "(not set)" : "" });
    const group = name.includes(".") ? name.split(".").slice(0, -1).join(".") : "(top)";
    if (!groups.has(group)) { const fs = el("fieldset", { class: "card" }, el("legend", {}, group)); groups.set(group, fs); f.append(fs); }
    groups.get(group).append(field(name.split(".").pop(), input));
  }
  const comment = el("input", { name: "comment", type: "text", size: 40, placeholder: "what changed, for the version list" });
  f.append(field("Comment", comment));
  f.append(el("button", { type: "submit", class: "primary", id: "save-model" }, modelId ? "Save as a new version" : "Create model"));

  /** The form as a profile; messages beside the fields that do not parse. */
  function collect() {
    clearMessages(f);
    const out = {};
    let ok = true;
    for (const [name, kind] of kinds) {
      const input = f.elements[name];
      let v;
      if (kind === "boolean") v = input.checked;
      else if (kind === "number") {
        const t = input.value.trim();
        v = Number(t);
        if (t === "" || !Number.isFinite(v)) { setMessage(f, name, `${name} = "${input.value}" is not a number`); ok = false; continue; }
      } else if (kind === "list") {
        const items = input.value.split(",").map((s) => s.trim()).filter((s) => s !== "");
        v = items.map(Number);
        if (v.some((x) => !Number.isFinite(x))) { setMessage(f, name, `${name} = "${input.value}" is not a list of numbers (write them separated by commas)`); ok = false; continue; }
      } else {
        v = input.value;
        if (kind === "null" && v === "") continue;
      }
      setPath(out, name, v);
    }
    return ok ? out : null;
  }

  async function check() {
    const p = collect();
    if (!p) return null;
    try {
      const res = await api.request("POST", "/api/models/check", { json: { profile: p } });
      if (res.ok) return p;
      showProblems(f, { status: 422, detail: "the profile is not valid", problems: res.problems }, "Profile");
    } catch (err) { showRefusal("Check", err); }
    return null;
  }
  // each change is checked at once, so that a message sits beside its field before saving
  f.addEventListener("change", (ev) => { if (ev.target.name !== "comment") check(); });
  f.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const p = await check();
    if (!p) { banner("Not saved: fix the fields marked in red"); return; }
    try {
      const saved = modelId
        ? await api.put(`/api/models/${modelId}`, { profile: p, comment: comment.value })
        : await api.post("/api/models", { profile: p, comment: comment.value });
      banner(`Model ${saved.name} saved as version ${saved.latest_version}`, "info");
      location.hash = `#/models/${saved.id}`;
      if (modelId) { main.replaceChildren(); form(main, modelId, modelId); }
    } catch (err) {
      if (err.status === 422) showProblems(f, err, "Not saved", "profile.");
      else showRefusal("Not saved", err);
    }
  });

  if (modelId) {
    const cloneName = el("input", { name: "clone_name", id: "clone-name", size: 16, placeholder: "new name" });
    actions.append(
      el("a", { class: "button", href: `/api/models/${modelId}/profile.toml`, download: `${model.name}.toml` }, "Download TOML"),
      el("button", { type: "button", id: "push", onclick: push }, "Push to boat"),
      cloneName, el("button", { type: "button", id: "clone", onclick: clone }, "Clone"));
    versions.append(el("h2", {}, "Versions"), el("ul", {}, ...model.versions.map((v) =>
      el("li", {}, `v${v.version} — ${utc(v.created_utc)}${v.comment ? ` — ${v.comment}` : ""}`))));
  }

  async function clone() {
    const name = document.getElementById("clone-name").value.trim();
    if (!/^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$/.test(name)) {
      banner("Clone: give a new name: letters, digits, '_', '.', '-', starting with a letter or digit, at most 64");
      return;
    }
    try {
      const m = await api.post(`/api/models/${modelId}/clone`, { name });
      banner(`Cloned as ${m.name} (with its own signing key)`, "info");
      location.hash = `#/models/${m.id}`;
    } catch (err) { showRefusal("Clone refused", err); }
  }

  async function push() {
    diff.replaceChildren(el("p", {}, "pushing…"));
    try {
      const r = await api.post(`/api/models/${modelId}/push`);
      const rows = (r.differ.length ? r.differ : []).map((l) => el("tr", {},
        el("td", {}, l.name), el("td", {}, String(l.sent)), el("td", {}, l.read_back === null ? "—" : String(l.read_back)),
        el("td", { class: l.accepted ? "" : "bad" }, l.accepted ? "accepted" : `refused: ${l.reason}`)));
      diff.replaceChildren(el("h2", {}, `Pushed ${r.model} v${r.version}: ${r.parameters} parameters, ${r.refused} refused`),
        r.differ.length
          ? el("table", { class: "diff" }, el("thead", {}, el("tr", {}, ...["Parameter", "Sent", "Read back", "Boat"].map((h) => el("th", {}, h)))), el("tbody", {}, ...rows))
          : el("p", {}, "Every parameter read back as sent."));
    } catch (err) {
      diff.replaceChildren();
      showRefusal("Push to boat refused", err);
    }
  }
  return null;
}
