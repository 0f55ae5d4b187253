// Landing page: presets and recent runs, through the REST API only.
"use strict";

const fmt = (value, digits) => (value === null || value === undefined ? "" : value.toFixed(digits));

function cell(row, text, className) {
  const td = row.insertCell();
  td.textContent = text;
  if (className) td.className = className;
  return td;
}

function button(parent, label, onClick) {
  const b = document.createElement("button");
  b.textContent = label;
  b.addEventListener("click", onClick);
  parent.appendChild(b);
}

function link(parent, label, href) {
  const a = document.createElement("a");
  a.textContent = label;
  a.href = href;
  parent.appendChild(a);
  parent.appendChild(document.createTextNode(" "));
}

async function api(method, url, body) {
  const response = await fetch(url, {
    method,
    headers: body ? { "Content-Type": "application/json" } : {},
    body: body ? JSON.stringify(body) : undefined,
  });
  const data = response.status === 204 ? null : await response.json();
  if (!response.ok) throw new Error(data && data.detail ? data.detail : response.statusText);
  return data;
}

async function act(method, url, body) {
  document.getElementById("message").textContent = "";
  try {
    await api(method, url, body);
  } catch (error) {
    document.getElementById("message").textContent = error.message;
  }
  refreshRuns();
}

async function loadPresets() {
  const tbody = document.querySelector("#presets tbody");
  for (const preset of await api("GET", "/api/presets")) {
    const row = tbody.insertRow();
    cell(row, preset.name);
    cell(row, String(preset.n_waypoints), "num");
    cell(row, preset.description);
    const actions = row.insertCell();
    button(actions, "Run", () => act("POST", "/api/runs", { preset: preset.name }));
    button(actions, "Run live ×10", () =>
      act("POST", "/api/runs", { preset: preset.name, realtime: true, speed: 10 }));
  }
}

let timer = null;

async function refreshRuns() {
  clearTimeout(timer);
  let active = false;
  try {
    const page = await api("GET", "/api/runs?limit=25");
    document.getElementById("runs-total").textContent = `(${page.total} stored)`;
    const tbody = document.querySelector("#runs tbody");
    tbody.replaceChildren();
    for (const run of page.runs) {
      const m = run.metrics || {};
      const row = tbody.insertRow();
      cell(row, run.created_at.replace("T", " ").slice(0, 19));
      cell(row, run.preset || "waypoints");
      cell(row, run.realtime ? `live ×${run.speed}` : "batch");
      const progress = ["running", "paused"].includes(run.status) && run.progress !== null
        ? ` ${Math.round(100 * run.progress)}%` : "";
      const status = cell(row, run.status + progress, `status-${run.status}`);
      if (run.error) status.title = run.error;
      cell(row, fmt(m.avg_cross_track_error_mm, 2), "num");
      cell(row, fmt(m.max_cross_track_error_mm, 2), "num");
      cell(row, fmt(m.avg_linear_velocity_error_mm_s, 2), "num");
      cell(row, fmt(m.duration_s, 3), "num");
      cell(row, run.metrics ? (m.reached_goal ? "yes" : "no") : "");
      const logs = row.insertCell();
      if (run.logs) {
        link(logs, "CSV", run.logs.csv);
        link(logs, "JSON", run.logs.json);
        link(logs, "MCAP", run.logs.mcap);
        link(logs, "Scenario", `${run.url}/scenario`);
        link(logs, "Replay", `/?run=${encodeURIComponent(run.id)}`);
      }
      const actions = row.insertCell();
      if (run.status === "running" && run.realtime) {
        button(actions, "Pause", () => act("POST", `${run.url}/pause`));
      }
      if (run.status === "paused") button(actions, "Resume", () => act("POST", `${run.url}/resume`));
      if (["queued", "paused"].includes(run.status) || (run.status === "running" && run.realtime)) {
        button(actions, "Cancel", () => act("POST", `${run.url}/cancel`));
      }
      if (!["queued", "running", "paused"].includes(run.status)) {
        const what = `the ${run.status} run ${run.id.slice(0, 6)} of ${run.created_at.slice(0, 19)}`;
        button(actions, "Delete", () => {
          if (window.confirm(`Delete ${what} and its logs? This cannot be undone.`)) {
            act("DELETE", run.url);
          }
        });
      } else {
        active = true;
      }
    }
  } catch (error) {
    document.getElementById("message").textContent = `Cannot load runs: ${error.message}`;
  }
  timer = setTimeout(refreshRuns, active ? 500 : 5000);
}

async function main() {
  const health = await api("GET", "/api/health");
  document.getElementById("version").textContent = `version ${health.version}`;
  await loadPresets();
  refreshRuns();
}

main().catch((error) => {
  document.getElementById("message").textContent = error.message;
});
