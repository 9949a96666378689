// Rig-floor display. Plain JS, no build step. Fed by the live feed (Server-Sent Events at
// /api/feed): each message is the whole LiveState (latest value wins). All guidance numbers
// come from the server; this page only converts units for display (rad → °, m/s → cm/min).
"use strict";

const $ = (id) => document.getElementById(id);
const DEG = 180 / Math.PI;
const TOAST_OK_MS = 5000; // a reply stays this long on the page, a refusal longer
const TOAST_REFUSED_MS = 12000;
const PICK_KEEP_MS = 30000; // an unfitted bent-angle pick is kept this long after the last touch

// Supervisor modes by what the rig is doing (the colour of the mode box, the Jam button): the
// schema's mode groups replace these at start (see readModes).
let DRILLING = ["VERTICAL_DRILLING", "DIRECTIONAL_DRILLING"];
let END_MODES = ["FINISHED", "ABORTED"];

// Fields of the wire schema this page reads; checked against GET /api/schema at start.
const NEEDS = {
  live_state: ["seq", "t_s", "mode", "reason", "status", "alarms", "tool_face", "guidance",
    "recent_transitions", "frame"],
  frame: ["wob_n", "est_rop_m_s", "td_rpm", "td_torque_nm", "hm_pos_m", "est_bit_md_m",
    "est_md_m", "est_pos_i", "est_bit_pos_i", "on_bottom", "est_inc_rad", "est_az_rad", "slide_fraction",
    "hits"],
  guidance: ["index", "dls_required_deg_m", "bha_dls_rad_m", "distance_3d_m",
    "distance_across_m", "azimuth_to_target_rad", "tool_face_rad", "tool_face_mode",
    "reachable", "remaining", "dls_required_std_rad_m", "tool_face_std_rad"],
};

let schemaVersion = null;
let schemaProblems = [];
let last = null;
let lastMsgAt = 0;
let feed = null;
let toastTimer = null;
// The operator's bent-angle pick, kept while they are choosing (feed messages do not reset the
// select until it is fitted, refused, or left alone for PICK_KEEP_MS).
let bentPick = null; // {value, at}

function fmt(v, digits) {
  return v === null || v === undefined || !Number.isFinite(v) ? "—" : v.toFixed(digits);
}
function deg(rad, digits = 1) {
  return rad === null || rad === undefined ? "—" : fmt(rad * DEG, digits);
}
function deg360(rad) {
  if (rad === null || rad === undefined) return null;
  return ((rad * DEG) % 360 + 360) % 360;
}
function clock(s) {
  if (!Number.isFinite(s)) return "--:--";
  const m = Math.floor(s / 60), r = Math.floor(s % 60);
  return `${String(m).padStart(2, "0")}:${String(r).padStart(2, "0")}`;
}
function setText(id, text) {
  const el = $(id);
  if (el.textContent !== text) el.textContent = text;
}

// ------------------------------------------------------------------ schema
function schemaFields(schema, name) {
  const s = schema[name] || {};
  return s.properties || {};
}
// The supervisor's mode groups, served with the schema (defined once in the core).
function readModes(schema) {
  const groups = schema.modes || {};
  if (!Array.isArray(groups.drilling) || !Array.isArray(groups.end)) {
    schemaProblems.push("modes");
    return;
  }
  DRILLING = groups.drilling;
  END_MODES = groups.end;
}
async function loadSchema() {
  try {
    const r = await fetch("/api/schema");
    const schema = await r.json();
    schemaVersion = schema.version;
    const props = {
      live_state: schemaFields(schema, "live_state"),
      frame: schemaFields(schema, "frame"),
      guidance: schemaFields(schema, "guidance"),
    };
    schemaProblems = [];
    readModes(schema);
    for (const [part, names] of Object.entries(NEEDS)) {
      for (const n of names) if (!(n in props[part])) schemaProblems.push(`${part}.${n}`);
    }
    // tooltips from the schema's field descriptions
    document.querySelectorAll("[data-field]").forEach((el) => {
      const p = props.frame[el.dataset.field];
      if (p && p.description) el.closest(".tile").title = p.description;
    });
    if (schemaProblems.length) console.warn("schema mismatch:", schemaProblems);
  } catch (e) {
    schemaProblems = ["schema not loaded"];
  }
}

// ------------------------------------------------------------------ rendering
function render(st) {
  last = st;
  const f = st.frame;
  const mode = st.mode || "—";
  setText("mode", mode.replaceAll("_", " "));
  setText("reason", st.reason || "");
  const box = $("mode-box");
  const safety = (st.alarms || []).some((a) => a.code === "safety");
  box.className = "mode-box " + (safety ? "safety" : DRILLING.includes(mode) ? "drilling"
    : END_MODES.includes(mode) || mode === "—" ? "done" : "moving");
  setText("elapsed", clock(st.t_s));
  const s = st.status;
  setText("run-state", s.state);
  setText("run-speed", `×${s.speed} (achieved ×${fmt(s.achieved_speed, 0)})`);
  setText("scenario", `${s.scenario} · seed ${s.seed} · ${s.controller} + ${s.path_method}`);
  if (s.mirror) {  // mirroring a connected rig: which one, and its link's health
    const m = s.mirror;
    setText("run-state", `MIRROR ${m.url}`);
    setText("run-speed", `${m.connected ? "connected" : "not connected"} · last sample `
      + `${m.age_s === null ? "—" : fmt(m.age_s, 1) + " s ago"} · ${fmt(m.rate_hz, 1)}/s · `
      + `${m.rejected} rejected · ${m.dropped} dropped`);
  }
  if (f) {
    setText("wob", fmt(f.wob_n, 1));
    setText("rop", fmt(f.est_rop_m_s * 6000, 2));
    setText("td-rpm", fmt(f.td_rpm, 0));
    setText("torque", fmt(f.td_torque_nm, 2));
    setText("hm", fmt(f.hm_pos_m * 100, 1));
    setText("md", fmt(f.est_bit_md_m, 3));
    // the bit's TVD now: off bottom the twin places it up the hole from the hole bottom
    setText("tvd", fmt(f.est_bit_pos_i ? f.est_bit_pos_i[2] : null, 3));
    setText("hole-md", fmt(f.est_md_m, 3));
    setText("inc", deg(f.est_inc_rad));
    setText("azi", f.est_inc_rad > 0.002 ? fmt(deg360(f.est_az_rad), 1) : "—");
    setText("slide", fmt(f.slide_fraction * 100, 0));
  }
  renderToolFace(st.tool_face);
  renderTargets(st.guidance || [], (f && f.hits) || []);
  renderHitRadii(s);
  renderPassedHits((f && f.hits) || []);
  renderToolFacePlusMinus(st.tool_face, st.guidance || []);
  renderAlarms(st.alarms || []);
  renderTransitions(st.recent_transitions || []);
  renderControls(s);
}

function renderToolFace(tf) {
  const now = tf ? deg360(tf.current_rad) : null;
  const req = tf ? deg360(tf.required_rad) : null;
  setText("tf", fmt(now, 0));
  setText("tf-now", fmt(now, 0));
  setText("tf-req", fmt(req, 0));
  const gravity = tf && tf.mode === "gravity";
  setText("tf-label", gravity ? "Tool face (GTF)" : "Tool face (MTF)");
  setText("tf-mode", tf ? (gravity ? "gravity, from high side" : "magnetic, from north") : "—");
  setText("dial-top", gravity ? "HS" : "N");
  $("dial-needle").setAttribute("transform", `rotate(${now ?? 0})`);
  $("dial-needle").style.visibility = now === null ? "hidden" : "visible";
  $("dial-required").setAttribute("transform", `rotate(${req ?? 0})`);
  $("dial-required").style.visibility = req === null ? "hidden" : "visible";
}

function renderTargets(gs, hits) {
  const rows = gs.filter((g) => g.remaining);
  const body = $("targets-body");
  if (!rows.length) {
    body.innerHTML = `<tr><td colspan="9">no target ahead</td></tr>`;
    return;
  }
  body.innerHTML = rows.map((g, i) => {
    const bha = g.bha_dls_rad_m * DEG;
    const ok = g.reachable;
    return `<tr class="${i === 0 ? "next" : "later"}" data-target="${g.index + 1}">
      <td>T${g.index + 1}</td>
      <td class="${ok ? "good" : "bad"}">${fmt(g.dls_required_deg_m, 1)}${plusMinus(g.dls_required_std_rad_m, 1)}<span class="unit">°/m</span></td>
      <td>${fmt(bha, 1)}<span class="unit">°/m</span></td>
      <td>${fmt(g.distance_3d_m * 100, 1)}<span class="unit">cm</span></td>
      <td>${fmt(g.distance_across_m * 100, 1)}<span class="unit">cm</span></td>
      <td>${fmt(deg360(g.azimuth_to_target_rad), 0)}°</td>
      <td>${fmt(deg360(g.tool_face_rad), 0)}°${plusMinus(g.tool_face_std_rad, 0)}<span class="unit">${g.tool_face_mode === "gravity" ? "GTF" : "MTF"}</span></td>
      <td class="${ok ? "good" : "bad"}">${ok ? "yes" : "NO"}</td>
      ${hitCells(hits.find((h) => h.index === g.index))}</tr>`;
  }).join("");
}

// ------------------------------------------------------------------ uncertainty
// The guidance's ± (1σ, from the estimate's covariance) and the probability of passing within
// the scoring radius and the user's radius of each target (the estimate's covariance carried
// along the arc to the target; final once the bit passed the target's depth).
let hitRadii = null; // {runId, scoring_m, user_m} from GET /api/scenario
function plusMinus(stdRad, digits) {
  if (stdRad === null || stdRad === undefined || !Number.isFinite(stdRad)) return "";
  return `<span class="pm">±${fmt(stdRad * DEG, digits)}</span>`;
}
function pct(p) {
  return p === null || p === undefined || !Number.isFinite(p) ? "—" : `${fmt(p * 100, 0)} %`;
}
function hitCells(h) {
  if (!h) return `<td class="hit">—</td>`;
  const title = `forecast miss ${fmt(h.miss_m * 1000, 1)} mm, σ ${fmt(h.sigma_m * 1000, 1)} mm`;
  return `<td class="hit" title="${title}">${pct(h.probability)}`
    + `<span class="pm">(${pct(h.probability_user)})</span></td>`;
}
function renderPassedHits(hits) {
  const done = hits.filter((h) => h.at_depth);
  const text = done.length
    ? "at target depth: " + done.map((h) => `T${h.index + 1} ${pct(h.probability)} / ${pct(h.probability_user)}`).join(" · ")
    : "";
  setText("hits-passed", text);
}
// ±1σ of the tool face to set, next to it under the dial (the target the dial points for)
function renderToolFacePlusMinus(tf, gs) {
  const g = tf && tf.required_rad !== null ? gs.find((x) => x.index === tf.target_index) : null;
  const std = g ? g.tool_face_std_rad : null;
  setText("tf-req-pm", std === null || std === undefined || !Number.isFinite(std) ? "" : ` ±${fmt(std * DEG, 0)}°`);
}
async function renderHitRadii(status) {
  if (hitRadii && hitRadii.runId === status.run_id) return;
  hitRadii = { runId: status.run_id, scoring_m: null, user_m: null };
  try {
    const hit = (await (await fetch("/api/scenario")).json()).scenario.hit;
    hitRadii = { runId: status.run_id, scoring_m: hit.scoring_radius_m, user_m: hit.user_radius_m };
  } catch (e) {
    console.warn("hit radii", e);
  }
  setText("hit-r", fmt(hitRadii.scoring_m === null ? null : hitRadii.scoring_m * 1000, 1));
  setText("hit-r-user", fmt(hitRadii.user_m === null ? null : hitRadii.user_m * 1000, 1));
}

function renderAlarms(alarms) {
  const list = [...alarms];
  if (schemaProblems.length) {
    list.unshift({ level: "alarm", code: "schema", message: `display out of date: ${schemaProblems.join(", ")}` });
  }
  if (last && schemaVersion !== null && last.schema_version !== schemaVersion) {
    list.unshift({ level: "alarm", code: "schema", message: "feed and display schema differ: reload" });
  }
  if (!feedUp()) list.unshift({ level: "alarm", code: "feed", message: "live feed lost: reconnecting" });
  const el = $("alarms");
  const html = list.length
    ? list.map((a) => `<div class="alarm alarm-${a.level}" data-code="${a.code}">${escapeHtml(a.message)}</div>`).join("")
    : `<div class="alarm ok">no alarms</div>`;
  if (el.innerHTML !== html) el.innerHTML = html;
}

function renderTransitions(ts) {
  const html = ts.map((t) => `<li class="${t.reason.startsWith("safety") ? "safety" : ""}" data-mode="${t.to_mode}">`
    + `${fmt(t.t_s, 1)} s  ${t.to_mode.replaceAll("_", " ")} — ${escapeHtml(t.reason)}</li>`).join("");
  const el = $("transitions");
  if (el.innerHTML !== html) el.innerHTML = html;
}

function renderControls(s) {
  const run = $("btn-run");
  const label = s.state === "running" ? "Pause" : s.state === "paused" ? "Resume" : "Start";
  setText("btn-run", label);
  run.dataset.action = label.toLowerCase();
  const speed = $("speed");
  if (document.activeElement !== speed) {
    const v = String(s.speed);
    if (![...speed.options].some((o) => o.value === v)) speed.add(new Option(v, v));
    speed.value = v;
  }
  renderBent(s);
  renderSeek(s);
  $("btn-jam").disabled = !(s.state === "running" && last && DRILLING.includes(last.mode));
}

// replay only: the position on the recording's clock, and the control to seek
function renderSeek(s) {
  const box = $("seek-box");
  box.hidden = !s.replay;
  if (!s.replay) return;
  const seek = $("seek");
  seek.min = String(s.replay.start_s);
  seek.max = String(s.replay.end_s);
  const t = last ? last.t_s : s.replay.start_s;
  if (document.activeElement !== seek) seek.value = String(t);
  setText("seek-pos", `${clock(t)} / ${clock(s.replay.end_s)}`);
}

function seekTo(t) {
  if (Number.isFinite(t)) post("seek", { t_s: t });
  else showToast("seek to t: enter a time in seconds", false);
}

function renderBent(s) {
  const bent = $("bent");
  const opts = s.bent_angles_available_deg.map(String);
  if ([...bent.options].map((o) => o.value).join() !== opts.join()) {
    bent.innerHTML = opts.map((a) => `<option value="${a}">${a}°</option>`).join("");
    bentPick = null; // another BHA set: an old pick means nothing
  }
  const fitted = String(s.bent_angle_deg);
  if (bentPick && (bentPick.value === fitted || Date.now() - bentPick.at > PICK_KEEP_MS)) {
    bentPick = null;
  }
  if (!bentPick && document.activeElement !== bent) bent.value = fitted;
  const fit = $("btn-bent");
  fit.disabled = !s.bent_angle_change_allowed;
  fit.title = s.bent_angle_reason;
  fit.classList.toggle("pending", Boolean(bentPick));
  let note = "";
  if (!s.bent_angle_change_allowed) note = `bent sub locked: ${s.bent_angle_reason}`;
  else if (bentPick) note = `picked ${bentPick.value}°, fitted ${fitted}°: press Fit bent sub`;
  setText("bent-reason", note);
}

function escapeHtml(s) {
  return String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
}

// ------------------------------------------------------------------ feed
function feedUp() {
  return Date.now() - lastMsgAt < 3000;
}
function connect() {
  if (feed) feed.close();
  feed = new EventSource("/api/feed");
  feed.onmessage = (ev) => {
    lastMsgAt = Date.now();
    $("feed-status").className = "feed on";
    try {
      render(JSON.parse(ev.data));
    } catch (e) {
      console.error("bad feed message", e);
    }
  };
  feed.onerror = () => {
    $("feed-status").className = "feed off";
  };
}
setInterval(() => {
  if (!feedUp()) {
    $("feed-status").className = "feed off";
    if (last) renderAlarms(last.alarms || []);
  }
}, 1000);

// ------------------------------------------------------------------ actions
// The control token (needed when the service listens beyond loopback): from ?token=… in the
// address, else asked for once when an action is refused with 401; kept for this tab only.
function controlToken() {
  const fromUrl = new URLSearchParams(location.search).get("token");
  if (fromUrl) sessionStorage.setItem("drilltwin-token", fromUrl);
  return sessionStorage.getItem("drilltwin-token") || "";
}

async function sendAction(path, body) {
  const headers = { "Content-Type": "application/json" };
  const token = controlToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  return fetch(`/api/actions/${path}`, {
    method: "POST",
    headers,
    body: JSON.stringify(body === undefined ? {} : body),
  });
}

function showToast(text, good) {
  const toast = $("toast");
  toast.textContent = text;
  toast.className = "toast " + (good ? "good" : "bad");
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => {
    toast.textContent = "";
    toast.className = "toast";
  }, good ? TOAST_OK_MS : TOAST_REFUSED_MS);
}

// POST an action; the reply (or the reason it was refused) is shown on the page. Returns the
// reply's JSON, or null when there was no answer.
async function post(path, body) {
  try {
    let r = await sendAction(path, body);
    if (r.status === 401) {
      const given = window.prompt("Control token (printed when drilltwin serve started):");
      if (given) {
        sessionStorage.setItem("drilltwin-token", given.trim());
        r = await sendAction(path, body);
      }
    }
    const j = await r.json();
    showToast(r.ok ? j.message : `refused: ${j.detail || j.message}`, r.ok);
    if (j.status) renderControls(j.status);
    return j;
  } catch (e) {
    showToast(`no answer: ${e}`, false);
    return null;
  }
}

async function fitBent() {
  const value = $("bent").value;
  bentPick = { value, at: Date.now() };
  await post("bent-angle", { bent_angle_deg: Number(value) });
  bentPick = null; // fitted or refused: the select shows what is fitted from now on
  if (last) renderControls(last.status);
}

function wire() {
  $("btn-jam").onclick = () => post("jam");
  $("btn-run").onclick = () => post($("btn-run").dataset.action || "pause");
  $("btn-reset").onclick = () => post("reset", {});
  $("speed").onchange = (e) => post("speed", { speed: Number(e.target.value) });
  $("bent").oninput = $("bent").onchange = (e) => {
    bentPick = { value: e.target.value, at: Date.now() };
    if (last) renderBent(last.status);
  };
  $("btn-bent").onclick = fitBent;
  $("seek").onchange = (e) => seekTo(Number(e.target.value));
  $("btn-seek").onclick = () => seekTo($("seek-t").value === "" ? NaN : Number($("seek-t").value));
  // ticks of the dial
  const g = $("dial-ticks");
  for (let a = 0; a < 360; a += 15) {
    const major = a % 90 === 0;
    const r0 = major ? 84 : 90;
    const t = document.createElementNS("http://www.w3.org/2000/svg", "line");
    t.setAttribute("x1", 0); t.setAttribute("y1", -r0); t.setAttribute("x2", 0); t.setAttribute("y2", -99);
    t.setAttribute("transform", `rotate(${a})`);
    t.setAttribute("class", "dial-tick" + (major ? " major" : ""));
    g.appendChild(t);
  }
}

async function start() {
  wire();
  await loadSchema();
  try {
    const h = await (await fetch("/api/health")).json();
    if (h.viser_port) {
      $("link-3d").href = `${location.protocol}//${location.hostname}:${h.viser_port}/`;
    } else {
      $("link-3d").style.display = "none";
    }
    render(await (await fetch("/api/state")).json()); // the full current state at once
  } catch (e) {
    console.warn("initial state", e);
  }
  connect();
}
start();
