// Canvas drawings of the dashboard: archive heatmaps, maps with agents, and line charts.
"use strict";

// Large values keep two decimals: RSR objectives are C - RSR (about 150000.x), which
// differ only there; beyond 1e12 and below 1e-3 the exponent form.
function formatNumber(value, digits = 3) {
  if (value === null || value === undefined || Number.isNaN(value)) return "-";
  const size = Math.abs(value);
  if (size !== 0 && (size >= 1e12 || size < 1e-3)) return value.toExponential(2);
  if (size >= 10 ** digits) return Number(value.toFixed(2)).toString();
  return Number(value.toPrecision(digits)).toString();
}

function preparedContext(canvas, width, height) {
  const ratio = window.devicePixelRatio || 1;
  canvas.width = width * ratio;
  canvas.height = height * ratio;
  canvas.style.width = `${width}px`;
  canvas.style.height = `${height}px`;
  const context = canvas.getContext("2d");
  context.setTransform(ratio, 0, 0, ratio, 0, 0);
  context.font = "12px system-ui, sans-serif";
  return context;
}

// An archive heatmap: measure 1 to the right, measure 2 upwards, a colour bar at the right.
// Returns {cellAt(x, y), centreOf(index)} in canvas CSS pixels, for clicks and tests.
function drawHeatmap(canvas, data, selected) {
  const measures = data.measures.slice(0, 2);
  const cols = measures[0].bins;
  const rows = measures.length > 1 ? measures[1].bins : 1;
  const margin = { left: 58, right: 96, top: 12, bottom: 46 };
  const plotWidth = Math.min(560, Math.max(380, cols * 7));
  const plotHeight = rows > 1 ? Math.round(plotWidth * 0.85) : 50;
  const width = margin.left + plotWidth + margin.right;
  const height = margin.top + plotHeight + margin.bottom;
  const context = preparedContext(canvas, width, height);
  const colour = colourScale(data.scale);
  const cellWidth = plotWidth / cols;
  const cellHeight = plotHeight / rows;
  const drawn = new Map();   // "row,col" -> the cell shown there (highest objective)
  for (const cell of data.cells) {
    const key = `${cell.grid_index.length > 1 ? cell.grid_index[1] : 0},${cell.grid_index[0]}`;
    const old = drawn.get(key);
    if (!old || cell.objective > old.objective) drawn.set(key, cell);
  }
  const position = (row, col) => [margin.left + col * cellWidth, margin.top + (rows - 1 - row) * cellHeight];
  context.fillStyle = EMPTY_COLOUR;
  context.fillRect(margin.left, margin.top, plotWidth, plotHeight);
  const where = new Map();
  for (const [key, cell] of drawn) {
    const [row, col] = key.split(",").map(Number);
    const [x, y] = position(row, col);
    context.fillStyle = cell.no_solution.length ? NO_SOLUTION_COLOUR : colour(cell.value);
    context.fillRect(x, y, Math.ceil(cellWidth), Math.ceil(cellHeight));
    if (cellWidth >= 6) {   // outlines keep near-white cells of diverging scales apart from empty ones
      context.strokeStyle = "rgba(0,0,0,0.25)";
      context.lineWidth = 0.5;
      context.strokeRect(x, y, cellWidth, cellHeight);
    }
    where.set(cell.index, [x + cellWidth / 2, y + cellHeight / 2]);
  }
  if (selected !== undefined && where.has(selected)) {
    const [x, y] = where.get(selected);
    context.strokeStyle = "#e0115f";
    context.lineWidth = 2.5;
    const size = Math.max(cellWidth, 6);
    const tall = Math.max(cellHeight, 6);
    context.strokeRect(x - size / 2 - 1, y - tall / 2 - 1, size + 2, tall + 2);
  }
  context.strokeStyle = "#7a838c";
  context.lineWidth = 1;
  context.strokeRect(margin.left, margin.top, plotWidth, plotHeight);
  // Axes: five ticks per measure.
  context.fillStyle = "#1d232b";
  context.textAlign = "center";
  for (let i = 0; i <= 4; i++) {
    const share = i / 4;
    const x = margin.left + share * plotWidth;
    const value = measures[0].low + share * (measures[0].high - measures[0].low);
    context.fillText(formatNumber(value), x, margin.top + plotHeight + 15);
  }
  context.fillText(measures[0].name, margin.left + plotWidth / 2, margin.top + plotHeight + 34);
  if (measures.length > 1) {
    context.textAlign = "right";
    for (let i = 0; i <= 4; i++) {
      const share = i / 4;
      const y = margin.top + plotHeight - share * plotHeight;
      const value = measures[1].low + share * (measures[1].high - measures[1].low);
      context.fillText(formatNumber(value), margin.left - 6, y + 4);
    }
    context.save();
    context.translate(14, margin.top + plotHeight / 2);
    context.rotate(-Math.PI / 2);
    context.textAlign = "center";
    context.fillText(measures[1].name, 0, 0);
    context.restore();
  }
  drawColourBar(context, data.scale, colour, margin.left + plotWidth + 16, margin.top, plotHeight);
  return {
    cellAt(x, y) {
      const col = Math.floor((x - margin.left) / cellWidth);
      const row = rows - 1 - Math.floor((y - margin.top) / cellHeight);
      if (col < 0 || col >= cols || row < 0 || row >= rows) return null;
      return drawn.get(`${row},${col}`) || null;
    },
    centreOf(index) { return where.get(index) || null; },
  };
}

function drawColourBar(context, scale, colour, x, top, height) {
  const barHeight = Math.max(height, 50);
  for (let i = 0; i < barHeight; i++) {
    const value = scale.vmax - (i / (barHeight - 1)) * (scale.vmax - scale.vmin);
    context.fillStyle = colour(value);
    context.fillRect(x, top + i, 14, 1);
  }
  context.strokeStyle = "#7a838c";
  context.strokeRect(x, top, 14, barHeight);
  context.fillStyle = "#1d232b";
  context.textAlign = "left";
  context.fillText(formatNumber(scale.vmax), x + 18, top + 9);
  if (scale.vmin < 0 && scale.vmax > 0) context.fillText("0", x + 18, top + barHeight / 2 + 4);
  context.fillText(formatNumber(scale.vmin), x + 18, top + barHeight);
}

// Parse a MovingAI .map text into {height, width, blocked(row, col)}.
function parseMap(text) {
  const lines = text.split(/\r?\n/);
  const start = lines.findIndex((line) => line.trim() === "map") + 1;
  const grid = lines.slice(start).filter((line) => line.length > 0);
  const free = new Set([".", "G"]);
  return { height: grid.length, width: grid[0].length, blocked: (r, c) => !free.has(grid[r][c]) };
}

// Parse a .scen text into [{start: [row, col], goal: [row, col]}].
function parseScen(text) {
  return text.split(/\r?\n/).filter((line) => line && !line.toLowerCase().startsWith("version")).map((line) => {
    const f = line.split(/\t|\s+/);
    return { start: [Number(f[5]), Number(f[4])], goal: [Number(f[7]), Number(f[6])] };
  });
}

const AGENT_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                       "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"];

// A map: obstacles dark, free white; agent i's start a disc and its goal a ring, same colour.
function drawMap(canvas, mapText, agents, size = 380) {
  const grid = parseMap(mapText);
  const tile = Math.max(2, Math.floor(size / Math.max(grid.height, grid.width)));
  const context = preparedContext(canvas, tile * grid.width, tile * grid.height);
  context.fillStyle = "#ffffff";
  context.fillRect(0, 0, tile * grid.width, tile * grid.height);
  context.fillStyle = "#2b3036";
  for (let r = 0; r < grid.height; r++) {
    for (let c = 0; c < grid.width; c++) {
      if (grid.blocked(r, c)) context.fillRect(c * tile, r * tile, tile, tile);
    }
  }
  agents.forEach((agent, i) => {
    const colour = AGENT_COLOURS[i % AGENT_COLOURS.length];
    const [sr, sc] = agent.start;
    const [gr, gc] = agent.goal;
    context.fillStyle = colour;
    context.beginPath();
    context.arc((sc + 0.5) * tile, (sr + 0.5) * tile, tile * 0.42, 0, 2 * Math.PI);
    context.fill();
    context.strokeStyle = colour;
    context.lineWidth = Math.max(1.5, tile * 0.18);
    context.beginPath();
    context.arc((gc + 0.5) * tile, (gr + 0.5) * tile, tile * 0.34, 0, 2 * Math.PI);
    context.stroke();
  });
}

// QD score (left axis) and coverage (right axis) over evaluations.
function drawHistory(canvas, history, width = 560, height = 220) {
  const context = preparedContext(canvas, width, height);
  const margin = { left: 62, right: 56, top: 12, bottom: 36 };
  const plotWidth = width - margin.left - margin.right;
  const plotHeight = height - margin.top - margin.bottom;
  const count = history.qd_score.length;
  context.strokeStyle = "#d9dee4";
  context.strokeRect(margin.left, margin.top, plotWidth, plotHeight);
  context.fillStyle = "#1d232b";
  if (count === 0) {
    context.fillText("no evaluations yet", margin.left + 10, margin.top + 20);
    return;
  }
  const topScore = Math.max(...history.qd_score, 1e-9);
  const topCoverage = Math.max(...history.coverage, 1e-9);
  const x = (i) => margin.left + (count > 1 ? (i / (count - 1)) * plotWidth : plotWidth / 2);
  const line = (values, top, colour) => {
    context.strokeStyle = colour;
    context.lineWidth = 1.8;
    context.beginPath();
    values.forEach((value, i) => {
      const y = margin.top + plotHeight - (value / top) * plotHeight;
      if (i === 0) context.moveTo(x(i), y); else context.lineTo(x(i), y);
    });
    context.stroke();
  };
  line(history.qd_score, topScore, "#1f77b4");
  line(history.coverage, topCoverage, "#ff7f0e");
  context.textAlign = "right";
  context.fillStyle = "#1f77b4";
  context.fillText(formatNumber(topScore), margin.left - 6, margin.top + 10);
  context.fillText("0", margin.left - 6, margin.top + plotHeight);
  context.fillText("QD score", margin.left - 6, margin.top + plotHeight / 2);
  context.textAlign = "left";
  context.fillStyle = "#ff7f0e";
  context.fillText(`${formatNumber(100 * topCoverage)}%`, margin.left + plotWidth + 6, margin.top + 10);
  context.fillText("0%", margin.left + plotWidth + 6, margin.top + plotHeight);
  context.fillText("coverage", margin.left + plotWidth + 6, margin.top + plotHeight / 2);
  context.fillStyle = "#1d232b";
  context.textAlign = "center";
  context.fillText(`evaluations (1 to ${count})`, margin.left + plotWidth / 2, height - 10);
}
