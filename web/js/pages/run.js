// A run's own page: its settings and the profile version it ran with, the twin (a preview
// before arming, the comparison after), its archive's stage, its figures (/report), its
// notes, a download for every format.

import * as api from "../api.js";
import { twinCard } from "../twin.js";
import { banner, el, num, showRefusal, utc } from "../ui.js";

const FORMATS = [
  ["data.csv", "CSV"], ["data.mat", "MAT (MATLAB)"], ["data.parquet", "Parquet"],
  ["data.simman", "SIMMAN ASCII"], ["log.bin", "Onboard log (raw)"], ["report?format=pdf", "Report PDF"],
];

/** How often a run's page reads the run again while its record is still changing (ms). */
const REFRESH_MS = 3000;

const STAGE_WORDS = {
  none: "no data yet (the run was never armed)",
  live: "live-only: the telemetry as it arrived; the complete onboard log is not merged in yet",
  log: "the complete onboard log is in; merging it with the live record…",
  merged: "complete: the onboard log merged with the live record",
};

export function render(main, id) {
  const box = el("div", { id: "run" });
  main.append(el("p", {}, el("a", { href: "#/runs" }, "← all runs")), box);
  let timer = null;
  let left = false; // the operator went to another page: a read still under way is dropped
  const twin = twinCard(showRefusal); // kept across re-reads: a preview is not lost
  load();

  async function load() {
    let run;
    try { run = await api.get(`/api/runs/${id}`); } catch (err) { if (!left) showRefusal(`Run ${id}`, err); return; }
    if (left) return;
    // while the run is open or its log is still coming, read it again every few seconds
    clearTimeout(timer);
    const ended = run.status === "completed" || run.status === "aborted";
    const unmergeable = run.events.some((e) => e.text.startsWith("the onboard log cannot be merged"));
    // stage "log": the log is in, the merge with the live record is under way
    const settled = ended && !run.log_pending && (run.stage !== "log" || unmergeable);
    if (!settled && run.stage !== "none") timer = setTimeout(refreshUnlessTyping, REFRESH_MS);
    const s = run.settings;
    twin.update(run);
    const notes = el("ul", { id: "notes" }, ...run.notes.map((n) => el("li", {}, `${utc(n.utc)}: ${n.text}`)));
    const noteText = el("textarea", { id: "note-text", name: "note", rows: 2, cols: 50 });
    const noteMsg = el("span", { class: "msg", id: "note-msg" });
    const hasData = run.stage !== "none" && (run.live_samples > 0 || run.log);
    const figure = hasData
      ? el("img", { class: "report", id: "report", alt: `figures of run ${run.id}`, src: `/api/runs/${run.id}/report?format=png` })
      : el("p", { id: "report" }, "No figures: the run holds no data.");
    box.replaceChildren(
      el("h1", {}, `Run ${run.id}: ${run.model} v${run.model_version} in ${run.tank}`),
      el("p", { class: "big", id: "run-status" }, run.status + (run.end_reason ? ` — ${run.end_reason}` : "")),
      el("section", { class: "card" }, el("h2", {}, "Settings"),
        el("table", { id: "settings" }, el("tbody", {},
          row("Model profile", el("a", { href: `#/models/${run.model_id}` }, `${run.model}, version ${run.model_version}`)),
          row("Signing key", el("code", {}, run.key_fingerprint)),
          row("Speed", `${num(s.speed_mps, 3)} m/s`), row("Track offset", `${num(s.track_offset_m, 3)} m (+ starboard)`),
          row("From x to x", `${num(s.start_x_m, 1)} – ${num(s.end_x_m, 1)} m`),
          row("Waves", s.waves ? `${s.waves.kind}${s.waves.kind !== "calm" ? `, H ${s.waves.height_m} m, λ ${s.waves.length_m} m` : ""}` : "—"),
          row("Created", utc(run.created_utc)), row("Armed", utc(run.armed_utc)), row("Started", utc(run.started_utc)),
          row("Ended", utc(run.ended_utc))))),
      twin.card,
      el("section", { class: "card" }, el("h2", {}, "Archive"),
        el("p", { id: "stage", "data-stage": run.stage }, STAGE_WORDS[run.stage] || run.stage),
        el("p", {}, `${run.live_samples} live samples`, run.log ? `; onboard log ${run.log.log_id}, ${run.log.size_bytes} bytes` : "",
          run.log_pending ? "; log download pending" : "", run.log_error ? `; log: ${run.log_error}` : ""),
        el("div", { class: "controls", id: "downloads" }, ...FORMATS.map(([path, label]) => {
          const available = path === "log.bin" ? Boolean(run.log) : hasData;
          return available
            ? el("a", { class: "button", href: `/api/runs/${run.id}/${path}`, download: "" }, label)
            : el("button", { type: "button", disabled: true, title: "nothing to download yet" }, label);
        }))),
      el("section", { class: "card" }, el("h2", {}, "Figures"), figure,
        hasData ? el("p", {}, el("a", { href: `/api/runs/${run.id}/report?format=pdf` }, "one-page PDF")) : null),
      el("section", { class: "card" }, el("h2", {}, "Notes"), notes,
        el("form", { id: "note-form", onsubmit: addNote },
          el("label", { for: "note-text" }, "Add a note"), noteText, noteMsg, el("button", { type: "submit" }, "Add note"))),
      el("section", { class: "card" }, el("h2", {}, "Events"),
        el("ul", {}, ...run.events.map((e) => el("li", {}, `${utc(e.utc)} ${e.kind}: ${e.text}`)))));

    async function addNote(ev) {
      ev.preventDefault();
      const text = noteText.value.trim();
      noteMsg.textContent = "";
      if (!text) { noteMsg.textContent = "a note needs some text"; return; }
      if (text.length > 10000) { noteMsg.textContent = `a note is at most 10 000 characters (this one has ${text.length})`; return; }
      try {
        await api.post(`/api/runs/${run.id}/notes`, { text });
        banner("Note added", "info");
        load();
      } catch (err) { showRefusal("Note refused", err); }
    }
  }
  function refreshUnlessTyping() {
    const typing = document.activeElement && document.activeElement.id === "note-text" && document.activeElement.value;
    if (typing) timer = setTimeout(refreshUnlessTyping, REFRESH_MS);
    else load();
  }
  const row = (k, v) => el("tr", {}, el("th", {}, k), el("td", {}, v));
  return () => { left = true; clearTimeout(timer); };
}
