// Planner page: POST /api/plans, poll GET /api/plans/{id}, show the ranking as rows arrive,
// "Load into the twin" = GET /api/plans/{id}/scenario?option=KEY then POST /api/actions/scenario;
// the 3-D view shows the best options' paths through POST /api/scene/candidates.
"use strict";

const $ = (id) => document.getElementById(id);
const PATHS = ["spline", "circle", "nmpc"];
const CONTROLLERS = ["pid", "mpc", "nmpc"];
let planId = null;
let timer = null;

function checkboxes(box, values, checked) {
  for (const v of values) {
    const label = document.createElement("label");
    const input = document.createElement("input");
    input.type = "checkbox";
    input.value = String(v);
    input.checked = checked.includes(v);
    label.append(input, " " + v);
    box.append(label);
  }
}

function picked(box) {
  return [...box.querySelectorAll("input:checked")].map((i) => i.value);
}

function parseTargets(text) {
  const t = text.trim();
  if (t.startsWith("[")) return JSON.parse(t);
  return t.split(/\n+/).filter((l) => l.trim()).map((l) => l.split(/[\s,;]+/).filter(Boolean).map(Number));
}

function fmt(v, d = 4) {
  return v === null || v === undefined ? "—" : Number(v).toFixed(d);
}

// The control token, as on the rig-floor page: from ?token=… in the address or this tab's
// storage, else asked for once when the service refuses a change with 401.
function controlToken() {
  const fromUrl = new URLSearchParams(location.search).get("token");
  if (fromUrl) sessionStorage.setItem("drilltwin-token", fromUrl);
  return sessionStorage.getItem("drilltwin-token") || "";
}

async function send(method, url, body) {
  const opt = { method, headers: {} };
  const token = controlToken();
  if (token) opt.headers.Authorization = `Bearer ${token}`;
  if (body !== undefined || method === "POST") {
    opt.headers["content-type"] = "application/json";
    opt.body = JSON.stringify(body === undefined ? {} : body);
  }
  return fetch(url, opt);
}

async function api(method, url, body) {
  let r = await send(method, url, body);
  if (r.status === 401) {
    const given = window.prompt("Control token (printed when drilltwin serve started):");
    if (given) {
      sessionStorage.setItem("drilltwin-token", given.trim());
      r = await send(method, url, body);
    }
  }
  let data = null;
  try { data = await r.json(); } catch (e) { data = null; }
  if (!r.ok) throw new Error((data && data.detail) || `${method} ${url}: HTTP ${r.status}`);
  return data;
}

function strip(runs, lo, hi) {
  // the option's runs as dots on a shared summed-miss axis [lo, hi] (m)
  const w = 160, h = 18;
  const ns = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(ns, "svg");
  svg.setAttribute("class", "strip");
  svg.setAttribute("width", w);
  svg.setAttribute("height", h);
  for (const s of runs) {
    const c = document.createElementNS(ns, "circle");
    const x = hi > lo ? 4 + ((s - lo) / (hi - lo)) * (w - 8) : w / 2;
    c.setAttribute("cx", x.toFixed(1));
    c.setAttribute("cy", h / 2);
    c.setAttribute("r", 3);
    c.setAttribute("fill", "#4da3ff");
    svg.append(c);
  }
  return svg;
}

function render(job) {
  const plan = job.plan;
  $("status").textContent = job.status + (plan ? ` · ${plan.progress.done}/${plan.progress.total}` : "");
  $("status").dataset.status = job.status;
  if (!plan) return;
  $("progress").max = plan.progress.total;
  $("progress").value = plan.progress.done;
  const runsByOption = {};
  for (const r of plan.runs) {
    if (r.finished && r.score_m !== null) (runsByOption[r.option] ||= []).push(r);
  }
  const all = plan.runs.filter((r) => r.finished && r.score_m !== null).map((r) => r.score_m);
  const lo = Math.min(0, ...all), hi = Math.max(0.01, ...all);
  const body = $("ranking").querySelector("tbody");
  body.replaceChildren();
  for (const row of plan.ranking) {
    const tr = document.createElement("tr");
    tr.className = row.stage + (plan.recommended && plan.recommended.option.key === row.option.key ? " best" : "");
    tr.dataset.option = row.option.key;
    const seeds = row.seeds || [];
    const scores = (runsByOption[row.option.key] || []).filter((r) => seeds.includes(r.seed)).map((r) => r.score_m);
    const within = (row.target_within_tolerance || []).map((v) => Math.round(100 * v) + "%").join(" ");
    const cells = [row.rank, row.option.key, row.stage, row.runs, fmt(row.median_m), fmt(row.p90_m),
      fmt(row.worst_m), fmt(row.floor_m), within, fmt(row.time_to_finish_s, 0), row.fallbacks, row.safety_sequences];
    for (const c of cells) {
      const td = document.createElement("td");
      td.textContent = c === undefined ? "—" : c;
      tr.append(td);
    }
    const tdS = document.createElement("td");
    tdS.append(strip(scores, lo, hi));
    tr.append(tdS);
    const tdB = document.createElement("td");
    const b = document.createElement("button");
    b.className = "load";
    b.type = "button";
    b.textContent = "Load into the twin";
    b.addEventListener("click", () => load(row.option.key));
    tdB.append(b);
    tr.append(tdB);
    body.append(tr);
  }
  const rec = plan.recommended;
  $("recommended").textContent = rec ? `Recommended: ${rec.option.key} — median ${fmt(rec.median_m)} m` : "";
  if (job.status !== "running") {
    const t = Date.now();
    for (const [id, name] of [["fig-dist", "distributions.png"], ["fig-paths", "paths.png"]]) {
      if (plan.ranking.length) {
        $(id).src = `/api/plans/${planId}/files/${name}?t=${t}`;
        $(id).hidden = false;
      }
    }
  }
}

async function showIn3d() {
  if (!planId) return;
  const body = { show: $("show-3d").checked, plan_id: planId, top: Number($("show-3d-top").value) };
  try {
    await api("POST", "/api/scene/candidates", body);
    setTimeout(shownIn3d, 1200); // the 3-D view draws at its next refresh (twice a second)
  } catch (e) {
    $("error").textContent = e.message;
    $("show-3d").checked = !body.show;
  }
}

async function shownIn3d() {
  try {
    const st = await api("GET", "/api/scene/candidates");
    const el = $("shown-3d");
    el.dataset.drawn = st.drawn.map((d) => d.option).join(" ");
    el.textContent = st.drawn.length
      ? "shown: " + st.drawn.map((d) => `#${d.rank} ${d.option}`).join(", ")
      : (st.show ? st.note : "");
  } catch (e) {
    /* no 3-D view on this server: the control is hidden at start */
  }
}

async function poll() {
  if (!planId) return;
  try {
    const job = await api("GET", `/api/plans/${planId}`);
    render(job);
    if ($("show-3d").checked) shownIn3d();
    if (job.status !== "running") {
      clearInterval(timer);
      timer = null;
      $("start").disabled = false;
      $("cancel").disabled = true;
    }
  } catch (e) {
    $("error").textContent = e.message;
  }
}

async function start(ev) {
  ev.preventDefault();
  $("error").textContent = "";
  let targets;
  try {
    targets = parseTargets($("targets").value);
  } catch (e) {
    $("error").textContent = "targets: not a list of [x, y, z]";
    return;
  }
  const body = {
    targets,
    bent_angles: picked($("bent-angles")).map(Number),
    paths: picked($("paths")),
    controllers: picked($("controllers")),
    seeds: Number($("seeds").value),
    screen_seeds: Number($("screen-seeds").value),
    top_k: Number($("top-k").value),
    noise: $("noise").value,
  };
  try {
    const job = await api("POST", "/api/plans", body);
    planId = job.id;
    $("plan-id").textContent = planId;
    $("start").disabled = true;
    $("cancel").disabled = false;
    $("ranking").querySelector("tbody").replaceChildren();
    $("recommended").textContent = "";
    $("fig-dist").hidden = $("fig-paths").hidden = true;
    $("show-3d").disabled = false; // the 3-D view follows the new plan (cleared until it has runs)
    timer = setInterval(poll, 1000);
    poll();
  } catch (e) {
    $("error").textContent = e.message;
  }
}

async function cancel() {
  if (!planId) return;
  try {
    await api("DELETE", `/api/plans/${planId}`);
    poll();
  } catch (e) {
    $("error").textContent = e.message;
  }
}

async function load(option) {
  $("error").textContent = "";
  try {
    const got = await api("GET", `/api/plans/${planId}/scenario?option=${encodeURIComponent(option)}`);
    const r = await api("POST", "/api/actions/scenario", { scenario: got.scenario });
    let said = r.message || "ok";
    if (r.status && r.status.state === "idle") { // the twin was idle: start the plan's run now
      const s = await api("POST", "/api/actions/start", {});
      said = `${said}; ${s.message || "started"}`;
    }
    $("loaded").textContent = `Loaded ${option} into the twin: ${said} — see the rig floor.`;
    $("loaded").dataset.option = option;
  } catch (e) {
    $("error").textContent = e.message;
  }
}

async function init() {
  const info = await api("GET", "/api/scenario");
  const sc = info.scenario;
  $("targets").value = sc.targets.map((t) => t.join(", ")).join("\n");
  const angles = info.available.bent_angles_deg;
  checkboxes($("bent-angles"), angles, angles.filter((a) => a >= 5));
  checkboxes($("paths"), PATHS, ["spline", "nmpc"]);
  checkboxes($("controllers"), CONTROLLERS.filter((c) => info.available.controllers.includes(c)), ["pid"]);
  $("plan-form").addEventListener("submit", start);
  $("show-3d").addEventListener("change", showIn3d);
  $("show-3d-top").addEventListener("change", () => { if ($("show-3d").checked) showIn3d(); });
  const h = await api("GET", "/api/health");
  if (h.viser_port) {
    $("link-3d").href = `${location.protocol}//${location.hostname}:${h.viser_port}/`;
  } else {
    $("show-3d").closest(".row").hidden = true; // this server has no 3-D view
  }
  $("cancel").addEventListener("click", cancel);
}

init().catch((e) => { $("error").textContent = e.message; });
