// QD-MAPPER dashboard: experiments with live progress, archives, elites, validations, comparisons.
"use strict";

const POLL_MS = 2500;
const AGENTS_SHOWN = 10;   // agents drawn on a map by default, as in the paper's figures
let pollTimer = null;

// -- small helpers ----------------------------------------------------------------------
function el(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (key === "class") node.className = value;
    else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else if (value !== undefined && value !== null) node.setAttribute(key, value);
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

async function getJson(url) {
  const response = await fetch(url);
  if (!response.ok) {
    let detail = response.statusText;
    try { detail = (await response.json()).detail; } catch (_) { /* not JSON */ }
    throw new Error(`${url}: ${typeof detail === "string" ? detail : JSON.stringify(detail)}`);
  }
  return response.json();
}

function badge(status) { return el("span", { class: `badge ${status}` }, status.replace("_", " ")); }
function bar(share) { return el("span", { class: "bar" }, el("span", { style: `width:${(100 * share).toFixed(1)}%` })); }
function duration(seconds) {
  if (seconds === null || seconds === undefined) return "-";
  if (seconds < 90) return `${Math.round(seconds)} s`;
  if (seconds < 5400) return `${Math.round(seconds / 60)} min`;
  return `${(seconds / 3600).toFixed(1)} h`;
}
function stat(label, value) {
  return el("div", { class: "stat" }, el("div", { class: "label" }, label), el("div", { class: "value" }, value));
}
function table(headers, rows, numeric = new Set()) {
  return el("table", {},
    el("thead", {}, el("tr", {}, headers.map((h, i) => el("th", { class: numeric.has(i) ? "num" : "" }, h)))),
    el("tbody", {}, rows));
}
function showError(container, error) {
  container.replaceChildren(el("p", { class: "error" }, String(error.message || error)));
}
function setNav(name) {
  document.querySelectorAll("header nav a").forEach((a) => a.classList.toggle("active", a.dataset.nav === name));
}
function schedule(task) {
  clearTimeout(pollTimer);
  pollTimer = setTimeout(task, POLL_MS);
}

// -- experiments list -------------------------------------------------------------------
function experimentRow(view) {
  return el("tr", { class: "clickable", "data-experiment": view.id, onclick: () => { location.hash = `#/experiments/${view.id}`; } },
    el("td", { class: "num" }, view.id),
    el("td", {}, view.name),
    el("td", {}, badge(view.status)),
    el("td", {}, bar(view.progress), ` ${view.evaluations_done} / ${view.evaluations_total}`),
    el("td", { class: "num" }, view.evaluations_per_second ? view.evaluations_per_second.toFixed(2) : "-"),
    el("td", { class: "num" }, duration(view.eta_seconds)),
    el("td", { class: "num" }, formatNumber(view.qd_score, 4)),
    el("td", { class: "num" }, `${(100 * view.coverage).toFixed(1)}%`),
    el("td", { class: "num" }, formatNumber(view.best_objective, 4)));
}

async function showExperiments(container) {
  setNav("experiments");
  const list = el("div", { class: "panel", id: "experiments" });
  container.replaceChildren(el("h1", {}, "Experiments"), list);
  const refresh = async () => {
    try {
      const views = await getJson("/experiments");
      list.replaceChildren(views.length
        ? table(["id", "name", "status", "maps done", "maps/s", "ETA", "QD score", "coverage", "best objective"],
                views.map(experimentRow), new Set([0, 4, 5, 6, 7, 8]))
        : el("div", { class: "empty" }, "No experiment yet: submit one with `qdmapper submit CONFIG.yaml` or POST /experiments."));
      document.getElementById("status-line").textContent = `updated ${new Date().toLocaleTimeString()}`;
    } catch (error) { showError(list, error); }
    if (container.contains(list)) schedule(refresh);
  };
  await refresh();
}

// -- one experiment ---------------------------------------------------------------------
function progressStats(view) {
  return el("div", { class: "stats" },
    stat("status", badge(view.status)),
    stat("maps done", `${view.evaluations_done} / ${view.evaluations_total}`),
    stat("rate", view.evaluations_per_second ? `${view.evaluations_per_second.toFixed(2)} maps/s` : "-"),
    stat("ETA", duration(view.eta_seconds)),
    stat("QD score", formatNumber(view.qd_score, 4)),
    stat("coverage", `${(100 * view.coverage).toFixed(1)}%`),
    stat("best objective", formatNumber(view.best_objective, 4)),
    view.clipping ? stat("in edge cells from beyond the ranges",
      `${view.clipping.elites.clipped} of ${view.clipping.elites.maps} elites; ` +
      `${(100 * view.clipping.evaluated.share).toFixed(1)}% of all maps`) : null,
    view.repairs && view.repairs.elites && view.repairs.evaluated ? stat("repairs proved fewest changes",
      `${view.repairs.elites.proved} of ${view.repairs.elites.maps} elites; ` +
      `${(100 * view.repairs.evaluated.proved_share).toFixed(1)}% of all maps, at most ` +
      `${view.repairs.evaluated.max_gap} cells above the bound`) : null,
    view.error ? stat("error", el("span", { class: "error" }, view.error)) : null);
}

// What made the results (`url`: its environments): the source, the first worker set-up's
// solver files, and a warning when the runs come from more than one worker set-up (they
// were not made alike); `unit` is what each set-up counts ("maps", "instances").
function setupNote(url, environments, unit) {
  const workers = environments.filter((entry) => entry.role === "worker");
  const source = environments.length ? environments[0].record.qdmapper || {} : {};
  const made = source.git_commit
    ? `QD-MAPPER ${source.git_commit.slice(0, 10)}${source.git_dirty ? " (modified)" : ""}`
    : `QD-MAPPER source ${String(source.source_sha256 || "?").slice(0, 10)}`;
  const programs = workers.length
    ? Object.entries(workers[0].record.programs || {}).map(([name, digest]) => `${name} ${digest.slice(0, 10)}`)
    : [];
  const cpu = workers.length ? [workers[0].record.cpu] : [];
  const count = `${workers.length} worker set-up${workers.length === 1 ? "" : "s"}`;
  const mixed = workers.length > 1
    ? `: not all made alike (${workers.map((entry) => entry[unit]).join(" + ")} ${unit}; another solver build, library or CPU)`
    : "";
  return el("p", { class: mixed ? "error setup" : "muted setup" },
    `Made with ${[made, ...programs, ...cpu].join(", ")}; ${count}${mixed}. `,
    el("a", { href: url, target: "_blank" }, "environments"));
}

// A heatmap panel: canvas, hover tooltip and legend; onPick(cell) on click.
function heatmapPanel(experimentId, data, selected, onPick) {
  const canvas = el("canvas", { class: "heatmap", "data-experiment": experimentId });
  const tooltip = el("div", { class: "tooltip" });
  const wrap = el("div", { class: "heatmap-wrap" }, canvas, tooltip);
  let layout = drawHeatmap(canvas, data, selected);
  canvas.qdm = { centreOf: (index) => layout.centreOf(index) };   // cell positions, for tests and links
  const point = (event) => {
    const box = canvas.getBoundingClientRect();
    return [event.clientX - box.left, event.clientY - box.top];
  };
  canvas.addEventListener("mousemove", (event) => {
    const [x, y] = point(event);
    const cell = layout.cellAt(x, y);
    if (!cell) { tooltip.style.display = "none"; canvas.style.cursor = "default"; return; }
    canvas.style.cursor = "pointer";
    const names = data.measures.map((m, i) => `${m.name} ${formatNumber(cell.measures[i])}`).join(", ");
    tooltip.textContent = `cell ${cell.index}: ${formatNumber(cell.value)} (${names})${cell.no_solution.length ? ", no solution" : ""}`;
    tooltip.style.left = `${x + 14}px`;
    tooltip.style.top = `${y + 10}px`;
    tooltip.style.display = "block";
  });
  canvas.addEventListener("mouseleave", () => { tooltip.style.display = "none"; });
  canvas.addEventListener("click", (event) => {
    const cell = layout.cellAt(...point(event));
    if (!cell) return;
    layout = drawHeatmap(canvas, data, cell.index);
    onPick(cell);
  });
  const legend = el("div", { class: "legend" },
    el("span", {}, `${data.cells.length} filled cells; colour: ${data.scale.label}`),
    el("span", {}, el("span", { class: "swatch", style: `background:${EMPTY_COLOUR}` }), "empty"),
    data.cells.some((c) => c.no_solution.length)
      ? el("span", {}, el("span", { class: "swatch", style: `background:${NO_SOLUTION_COLOUR}` }), "no solution on an instance")
      : null);
  return el("div", {}, wrap, legend);
}

function keyValues(entries) {
  return el("dl", { class: "kv" }, entries.flatMap(([key, value]) => [el("dt", {}, key), el("dd", {}, value)]));
}

function describe(value) {
  if (typeof value === "number") return formatNumber(value, 4);
  if (typeof value === "object" && value !== null) return JSON.stringify(value);
  return String(value);
}

// Everything about one elite: its map with an instance's agents, measures, runs, repair, files.
async function showElite(container, experimentId, cellIndex, measureNames) {
  container.replaceChildren(el("p", { class: "muted" }, `loading cell ${cellIndex}...`));
  let elite;
  try { elite = await getJson(`/experiments/${experimentId}/archive/${cellIndex}`); }
  catch (error) { showError(container, error); return; }
  const canvas = el("canvas", { id: `map-${experimentId}-${cellIndex}`, class: "elite-map" });
  const instanceChoice = el("select", { "aria-label": "instance" },
    Array.from({ length: elite.instances }, (_, i) => el("option", { value: i }, `instance ${i + 1}`)));
  const countChoice = el("select", { "aria-label": "agents shown" },
    [AGENTS_SHOWN, 50, 1e9].map((n) => el("option", { value: n }, n === 1e9 ? "all agents" : `${n} agents`)));
  const scenCache = new Map();
  const redraw = async () => {
    const instance = Number(instanceChoice.value);
    if (!scenCache.has(instance) && elite.scen_urls.length) {
      scenCache.set(instance, parseScen(await (await fetch(elite.scen_urls[instance])).text()));
    }
    const agents = (scenCache.get(instance) || []).slice(0, Math.min(Number(countChoice.value), elite.runs.length ? elite.runs[0].num_agents : Infinity));
    drawMap(canvas, elite.map, agents);
    canvas.dataset.agents = agents.length;
    canvas.dataset.drawn = "yes";
  };
  instanceChoice.addEventListener("change", redraw);
  countChoice.addEventListener("change", redraw);

  const algorithms = Object.entries(elite.per_algorithm);
  const summary = table(["algorithm", "metric", "success rate", "solved", "mean runtime (unsolved = T; no_solution: its own CPU)"],
    algorithms.map(([name, v]) => el("tr", {}, el("td", {}, name), el("td", { class: "num" }, formatNumber(v.metric, 4)),
      el("td", { class: "num" }, formatNumber(v.success_rate)), el("td", { class: "num" }, formatNumber(v.solved_fraction)),
      el("td", { class: "num" }, formatNumber(v.runtime)))), new Set([1, 2, 3, 4]));
  const runs = table(["algorithm", "instance", "status", "CPU s", "SoC", "success rate"],
    elite.runs.map((run) => el("tr", {}, el("td", {}, run.algorithm), el("td", { class: "num" }, run.instance + 1),
      el("td", { title: run.reason }, badge(run.status)), el("td", { class: "num" }, run.cpu_seconds.toFixed(3)),
      el("td", { class: "num" }, run.soc ?? "-"),
      el("td", { class: "num" }, formatNumber(run.num_agents ? run.agents_at_goal / run.num_agents : 0)))),
    new Set([1, 3, 4, 5]));
  const base = `/experiments/${experimentId}`;
  const downloads = el("div", { class: "downloads" },
    el("a", { href: elite.map_url, download: "" }, ".map"),
    elite.scen_urls.map((url, i) => el("a", { href: url, download: "" }, `.scen ${i + 1}`)),
    el("a", { href: elite.png_url, target: "_blank" }, "PNG"),
    el("a", { href: `${elite.png_url}?instance=0`, target: "_blank" }, "PNG with agents"),
    el("a", { href: `${base}/figures/growth.png?cell=${cellIndex}`, target: "_blank" }, "NCA growth"));
  container.replaceChildren(
    el("h2", { id: "elite-title" }, `Cell ${elite.index} (grid ${elite.grid_index.join(", ")}), evaluation ${elite.evaluation_id}`),
    el("div", { class: "row" },
      el("div", {}, canvas, el("div", { class: "legend" }, instanceChoice, countChoice,
        el("span", {}, "disc = start, ring = goal, one colour per agent"))),
      el("div", { class: "grow" },
        el("h3", {}, "measures"),
        keyValues([...elite.measures.map((value, i) => [measureNames[i] || `measure ${i + 1}`, formatNumber(value, 4)]),
                   ["objective", formatNumber(elite.objective, 5)]]),
        el("h3", {}, "per algorithm"), summary,
        el("h3", {}, "downloads"), downloads)),
    el("h3", {}, `runs (${elite.runs.length})`), el("div", { class: "scroll" }, runs),
    el("h3", {}, "repair record"), keyValues(Object.entries(elite.repair).map(([k, v]) => [k, describe(v)])));
  await redraw();
}

async function showExperiment(container, experimentId, cellIndex) {
  setNav("experiments");
  const stats = el("div", { class: "panel" });
  const setup = el("div", { id: "environments" });
  const heat = el("div", { class: "panel" }, el("p", { class: "muted" }, "loading archive..."));
  const elite = el("div", { class: "panel grow", id: "elite" }, el("div", { class: "empty" }, "Click a cell of the archive to see its map."));
  const historyCanvas = el("canvas", { id: "history" });
  const base = `/experiments/${experimentId}`;
  const figures = el("div", { class: "figures" },
    el("a", { href: `${base}/figures/archive.png`, target: "_blank" }, "archive"),
    el("a", { href: `${base}/figures/maps.png`, target: "_blank" }, "archive with four maps"),
    el("a", { href: `${base}/figures/growth.png`, target: "_blank" }, "NCA growth of the best elite"),
    el("a", { href: `${base}/figures/history.png`, target: "_blank" }, "QD score and coverage"),
    el("a", { href: `${base}/archive`, target: "_blank" }, "archive JSON"),
    el("a", { href: `${base}/config`, target: "_blank" }, "config"),
    el("a", { href: `${base}/environments`, target: "_blank" }, "environments"));
  const title = el("h1", {}, `Experiment ${experimentId}`);
  container.replaceChildren(title, stats, setup,
    el("div", { class: "row", style: "margin-top:16px" }, heat, elite),
    el("div", { class: "row", style: "margin-top:16px" },
      el("div", { class: "panel" }, el("h2", {}, "QD score and coverage over evaluations"), historyCanvas),
      el("div", { class: "panel grow" }, el("h2", {}, "Figures (PNG, as in the paper)"), figures)));
  let selected = cellIndex;
  let lastDone = -1;
  let measureNames = [];
  const pick = (cell) => {
    selected = cell.index;
    window.history.replaceState(null, "", `#/experiments/${experimentId}/cells/${cell.index}`);
    showElite(elite, experimentId, cell.index, measureNames);
  };
  const refresh = async () => {
    try {
      const view = await getJson(base);
      title.textContent = `Experiment ${view.id}: ${view.name}`;
      stats.replaceChildren(progressStats(view));
      if (view.evaluations_done !== lastDone) {   // the archive changes only with new evaluations
        lastDone = view.evaluations_done;
        const [data, past, environments] = await Promise.all([getJson(`${base}/figures/cells.json`),
          getJson(`${base}/figures/history.json`), getJson(`${base}/environments`)]);
        setup.replaceChildren(setupNote(`${base}/environments`, environments, "maps"));
        measureNames = data.measures.map((m) => m.name);
        heat.replaceChildren(el("h2", {}, "Archive"), data.cells.length
          ? heatmapPanel(experimentId, data, selected, pick)
          : el("div", { class: "empty" }, "No elite yet."));
        drawHistory(historyCanvas, past);
        if (selected !== undefined && !elite.querySelector("canvas")) showElite(elite, experimentId, selected, measureNames);
      }
      if (["queued", "running"].includes(view.status) && container.contains(stats)) schedule(refresh);
    } catch (error) { showError(stats, error); }
  };
  await refresh();
}

// -- validations ------------------------------------------------------------------------
async function showValidations(container, jobId) {
  setNav("validations");
  const list = el("div", { class: "panel" });
  const report = el("div", { class: "panel", style: "margin-top:16px" });
  container.replaceChildren(el("h1", {}, "Validation jobs"), list, report);
  const refresh = async () => {
    try {
      const jobs = await getJson("/dashboard/validations");
      list.replaceChildren(jobs.length
        ? table(["id", "status", "runs", "maps", "algorithms", "instances x agents", "created"], jobs.map((job) =>
            el("tr", { class: "clickable", "data-validation": job.id, onclick: () => { location.hash = `#/validations/${job.id}`; } },
              el("td", { class: "num" }, job.id), el("td", {}, badge(job.status)),
              el("td", {}, bar(job.progress), ` ${job.runs_done} / ${job.runs_total}`),
              el("td", {}, job.maps.join(", ")), el("td", {}, job.algorithms.join(", ")),
              el("td", {}, `${job.instances} x ${job.agents}`), el("td", {}, new Date(job.created_at).toLocaleString()))),
          new Set([0]))
        : el("div", { class: "empty" }, "No validation job yet: POST /validations, or `qdmapper validate` for files."));
      const selected = jobId ?? (jobs[0] && jobs[0].id);
      if (selected !== undefined) {
        const job = await getJson(`/validations/${selected}`);
        const environments = job.status === "done" ? await getJson(`/validations/${job.id}/environments`) : [];
        report.replaceChildren(
          el("h2", {}, `Validation ${job.id}: report`),
          el("p", {}, badge(job.status), ` ${job.runs_done} / ${job.runs_total} runs `,
            el("a", { href: job.csv_url }, "CSV"), " ", el("a", { href: `/validations/${job.id}/report.txt` }, "text")),
          job.error ? el("p", { class: "error" }, job.error) : null,
          job.report.length ? table(Object.keys(job.report[0]), job.report.map((line) =>
            el("tr", {}, Object.values(line).map((v) => el("td", { class: typeof v === "number" ? "num" : "" }, describe(v))))))
            : el("p", { class: "muted" }, "The report appears when the job is done."),
          environments.length ? setupNote(`/validations/${job.id}/environments`, environments, "instances") : null);
      }
      if (jobs.some((job) => ["queued", "running"].includes(job.status)) && container.contains(list)) schedule(refresh);
    } catch (error) { showError(list, error); }
  };
  await refresh();
}

// -- two experiments side by side -------------------------------------------------------
async function showCompare(container, first, second) {
  setNav("compare");
  let views;
  try { views = await getJson("/experiments"); } catch (error) { showError(container, error); return; }
  const chooser = (value, side) => el("select", { "data-side": side, onchange: (event) => {
    const ids = [...container.querySelectorAll("select[data-side]")].map((s) => s.value);
    location.hash = `#/compare/${ids[0]}/${ids[1]}`;
    void event;
  } }, views.map((v) => el("option", { value: v.id, selected: String(v.id) === String(value) ? "" : null }, `${v.id}: ${v.name}`)));
  first = first ?? (views[1] && views[1].id);
  second = second ?? (views[0] && views[0].id);
  const columns = [first, second].map((id) => el("div", { class: "panel grow", "data-compare": id }));
  container.replaceChildren(el("h1", {}, "Compare two experiments"),
    el("p", {}, chooser(first, "left"), " vs ", chooser(second, "right")),
    el("div", { class: "row" }, columns));
  await Promise.all([first, second].map(async (id, side) => {
    if (id === undefined) { columns[side].replaceChildren(el("div", { class: "empty" }, "No experiment.")); return; }
    try {
      const [view, data, environments] = await Promise.all([getJson(`/experiments/${id}`),
        getJson(`/experiments/${id}/figures/cells.json`), getJson(`/experiments/${id}/environments`)]);
      const elite = el("div", {});
      columns[side].replaceChildren(el("h2", {}, el("a", { href: `#/experiments/${id}` }, `${view.id}: ${view.name}`)),
        progressStats(view), setupNote(`/experiments/${id}/environments`, environments, "maps"), heatmapPanel(id, data, undefined, (cell) => showElite(elite, id, cell.index, data.measures.map((m) => m.name))),
        elite);
    } catch (error) { showError(columns[side], error); }
  }));
}

// -- routing ----------------------------------------------------------------------------
async function route() {
  clearTimeout(pollTimer);
  const container = document.getElementById("view");
  const parts = location.hash.replace(/^#\/?/, "").split("/").filter(Boolean);
  const number = (text) => (text === undefined ? undefined : Number(text));
  if (parts[0] === "experiments" && parts[1]) return showExperiment(container, number(parts[1]), parts[2] === "cells" ? number(parts[3]) : undefined);
  if (parts[0] === "validations") return showValidations(container, number(parts[1]));
  if (parts[0] === "compare") return showCompare(container, number(parts[1]), number(parts[2]));
  return showExperiments(container);
}

window.addEventListener("hashchange", route);
window.addEventListener("DOMContentLoaded", route);
