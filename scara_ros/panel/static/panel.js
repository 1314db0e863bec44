// The panel page: draws what the server streams (the arm from the core's FK) and sends
// commands; the server checks every value. window.panel holds the page's state for tests.
"use strict";

const COLORS = ["#d33", "#393", "#33c", "#c80"];
const HISTORY_SEC = 10.0;
const AT_REST = 1e-3;  // rad/s or m/s: below it on every joint the arm counts as at rest
const DESCRIBE_SEC = 0.5;  // s between updates of the plots' text alternatives
const panel = (window.panel = {
  model: null, state: null, history: [], trail: [], frames: 0, draws: 0, messages: [],
  socket: null, plots: null,
  latencies: [],  // s from a joint state's stamp to the frame that drew it (same clock)
});
let drawnState = null, describedAt = 0;

function connect() {
  const socket = new WebSocket(`ws://${location.host}/ws`);
  panel.socket = socket;
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => {
    text("status", "panel server lost: reconnecting...");
    text("rtf", "");
    setTimeout(connect, 1000);
  };
}

function receive(data) {
  panel.messages.push(data.type);
  if (data.type === "model") onModel(data);
  else if (data.type === "state") onState(data);
  else if (data.type === "ik") showIK(data);
  else if (data.type === "fk") text("fk", `x ${f(data.position[0])} y ${f(data.position[1])}` +
    ` z ${f(data.position[2])} m, yaw ${f(data.yaw)} rad`);
  else if (data.type === "refused") refused(data.op, data.message);
}

function onModel(model) {
  panel.model = model;
  if (!panel.plots) panel.plots = makePlots(model);
  drawTop();
}

// A refusal goes under what was asked: IK and FK under their boxes, a move or jog under the
// move buttons, stamped with the time so that a repeated one reads as new.
function refused(op, message) {
  if (op === "ik" || op === "fk") {
    show(op, [message], [true]);
    return;
  }
  const time = new Date().toLocaleTimeString("en-GB");
  text("message", `${time} ${op || "command"} refused: ${message}`);
}

function onState(state) {
  panel.state = state;
  const now = performance.now() / 1000;
  if (state.q) {
    panel.history.push({
      t: now, q: state.q, qd: state.qd, w: state.manipulability ?? null,
      singular: state.singular,
    });
    panel.trail.push(state.tool);
    if (panel.trail.length > 600) panel.trail.shift();
  }
  while (panel.history.length && panel.history[0].t < now - HISTORY_SEC) panel.history.shift();
  const status = state.status;
  text("status", status ? `simulator: ${status.message}` : "simulator: no status yet");
  text("rtf", status ? `, real-time factor ${status.real_time_factor}` : "");
  text("missing", state.missing.length ? `missing: ${state.missing.join(", ")}` : "");
  text("progress", state.goal ? goalText(state.goal, state) : "");
  readout(state);
}

// The move line, from the goal's state as the server has it now and the arm's last state.
function goalText(goal, state) {
  const done = `${Math.floor(100 * goal.progress)} %`;
  const move = `${goal.mode} move`;
  let where = goal.mode === "sequential" && goal.active_joint > 0
    ? `, joint ${goal.active_joint}` : "";
  if (goal.distance_to_go !== null) where = `, ${mm(goal.distance_to_go)} mm to go`;
  const offLine = goal.path_deviation === null ? ""
    : `, at most ${mm(goal.path_deviation)} mm off the line`;
  switch (goal.state) {
    case "accepted": return `${move} accepted, starting`;
    case "executing": return `${move}: moving, ${done}${where}`;
    case "canceling": return `${move}: stopping at ${done}`;
    case "succeeded": return `${move}: 100 %, ${goal.message}${offLine}`;
    case "canceled": return `${move} canceled at ${done}` + (atRest(state) ? ": the arm is at rest" : "");
    default: return `${move} aborted at ${done}: ${goal.message}`;
  }
}

function atRest(state) { return !!state.qd && state.qd.every((v) => Math.abs(v) < AT_REST); }

// Four decimals, never "-0.0000".
function f(value) {
  const shown = Number(value).toFixed(4);
  return Number(shown) === 0 ? shown.replace("-", "") : shown;
}
// Metres as millimetres, three decimals, never "-0.000".
function mm(value) {
  const shown = (1000 * value).toFixed(3);
  return Number(shown) === 0 ? shown.replace("-", "") : shown;
}
// Changes the text only when it differs: a live region speaks each change.
function text(id, value) {
  const element = document.getElementById(id);
  if (element.textContent !== value) element.textContent = value;
}
function show(id, lines, refusals) {
  const box = document.getElementById(id);
  box.replaceChildren(...lines.map((line, i) => {
    const div = document.createElement("div");
    div.textContent = line;
    if (refusals[i]) div.className = "refused";
    return div;
  }));
}

function readout(state) {
  if (!state.q || !panel.model) return;
  const rows = panel.model.joints.map((name, j) =>
    `<tr><td>${name}</td><td>${f(state.q[j])} ${panel.model.units[j]}</td>` +
    `<td>${f(state.qd[j])} ${panel.model.units[j]}/s</td></tr>`);
  rows.push(`<tr><td>tool</td><td colspan=2>${state.tool.map(f).join(" ")} m, yaw ` +
    `${f(state.yaw)}</td></tr>`);
  if (state.manipulability !== undefined) rows.push(`<tr><td>manipulability</td><td>` +
    `${f(state.manipulability)}</td><td>${state.singular ? "SINGULAR" : "regular"}</td></tr>`);
  document.getElementById("readout").innerHTML = rows.join("");
}

function showIK(data) {
  show("ik", data.solutions.map((s) => `${s.elbow}: ` +
    (s.success ? s.q.map(f).join(", ") : s.message)), data.solutions.map((s) => !s.success));
}

// --- drawing -----------------------------------------------------------------------------

const GRID_M = 0.5;  // m between the views' grid lines

function view(canvas, range, xmin, ymin) {
  const scale = canvas.width / range;
  return ([x, y]) => [(x - xmin) * scale, canvas.height - (y - ymin) * scale];
}

function line(context, to, points, color, width) {
  context.strokeStyle = color;
  context.lineWidth = width;
  context.beginPath();
  points.forEach((p, i) => { const [u, v] = to(p); i ? context.lineTo(u, v) : context.moveTo(u, v); });
  context.stroke();
}

// A grid every GRID_M over [xmin, xmin + range] x [ymin, ymin + range], labelled in metres.
function grid(canvas, context, to, range, xmin, ymin) {
  context.font = "11px sans-serif";
  context.fillStyle = "#778";
  const ticks = (low) => {
    const values = [];
    for (let v = Math.ceil(low / GRID_M) * GRID_M; v <= low + range; v += GRID_M) values.push(v);
    return values;
  };
  ticks(xmin).forEach((x) => {
    line(context, to, [[x, ymin], [x, ymin + range]], "#eef", 1);
    context.fillText(`${x.toFixed(1)}`, to([x, ymin])[0] + 2, canvas.height - 3);
  });
  ticks(ymin).forEach((y) => {
    line(context, to, [[xmin, y], [xmin + range, y]], "#eef", 1);
    context.fillText(`${y.toFixed(1)}`, 2, to([xmin, y])[1] - 2);
  });
}

function drawTop() {
  const canvas = document.getElementById("top"), context = canvas.getContext("2d");
  context.clearRect(0, 0, canvas.width, canvas.height);
  const model = panel.model, state = panel.state;
  if (!model) return;
  const reach = model.reach[1] * 1.1, to = view(canvas, 2 * reach, -reach, -reach);
  grid(canvas, context, to, 2 * reach, -reach, -reach);
  const [center] = [to([0, 0])], scale = canvas.width / (2 * reach);
  context.fillStyle = "rgba(80, 140, 220, 0.08)";
  context.beginPath();
  context.arc(center[0], center[1], model.reach[1] * scale, 0, 2 * Math.PI);
  context.arc(center[0], center[1], model.reach[0] * scale, 0, 2 * Math.PI, true);
  context.fill();
  line(context, to, panel.trail.map((p) => [p[0], p[1]]), "#9ac", 1);
  if (!state || !state.points) return;
  const p = state.points.map((point) => [point[0], point[1]]);
  line(context, to, [p[1], p[2], p[3]], "#e07010", 10);
  const tool = p[4], yaw = state.yaw, arrow = 0.12;
  line(context, to, [tool, [tool[0] + arrow * Math.cos(yaw), tool[1] + arrow * Math.sin(yaw)]],
    "#222", 3);
  [p[1], p[2], p[3]].forEach((q) => {
    const [u, v] = to(q);
    context.fillStyle = "#555";
    context.beginPath(); context.arc(u, v, 6, 0, 2 * Math.PI); context.fill();
  });
}

function drawSide() {
  const canvas = document.getElementById("side"), context = canvas.getContext("2d");
  context.clearRect(0, 0, canvas.width, canvas.height);
  const model = panel.model, state = panel.state;
  if (!model || !state || !state.points) return;
  const range = model.reach[1] * 1.1 * 1.2, to = view(canvas, range, -0.1, -0.05);
  grid(canvas, context, to, range, -0.1, -0.05);
  const radial = (p) => [Math.hypot(p[0], p[1]), p[2]];
  const p = state.points.map(radial);
  const travel = [[p[3][0], model.d1], [p[3][0], model.d1 - (model.upper[2] + 0.1)]];
  line(context, to, travel, "#ccd", 8);  // the quill's travel and the tool below it
  line(context, to, [p[0], p[1]], "#888", 10);
  line(context, to, [p[1], p[2], p[3]], "#e07010", 8);
  line(context, to, [p[3], p[4]], "#333", 4);
}

// --- plots (uPlot, vendored) ---------------------------------------------------------------

const PLOT_SIZE = { width: 420, height: 170 };

// A y range with room above and below the data (peaks never on the frame), at least +-floor.
function padded(floor, symmetric) {
  return (u, min, max) => {
    if (min === null || max === null) return [-floor, floor];
    if (symmetric) {
      const top = 1.15 * Math.max(Math.abs(min), Math.abs(max), floor);
      return [-top, top];
    }
    const pad = Math.max(0.12 * (max - min), floor);
    return [min - pad, max + pad];
  };
}

// A time plot of the joints: angular joints on the left axis, the prismatic one on the right.
function jointPlot(id, model, units, symmetric) {
  const angular = units[0], linear = units[2];
  const series = model.joints.map((name, j) => ({
    label: `${name} (${units[j]})`, stroke: COLORS[j], width: 1.5,
    scale: model.units[j] === "m" ? linear : angular, value: (u, v) => v === null ? "" : f(v),
  }));
  return timePlot(id, series, {
    [angular]: { range: padded(0.1, symmetric) }, [linear]: { range: padded(0.02, symmetric) },
  }, [
    { scale: angular, label: angular, size: 50 },
    { scale: linear, label: linear, side: 1, grid: { show: false }, size: 50 },
  ]);
}

function timePlot(id, series, scales, axes) {
  const element = document.getElementById(id);
  const plot = new uPlot({
    ...PLOT_SIZE,
    legend: { live: false },
    cursor: { show: false },
    scales: { x: { time: false, range: [-HISTORY_SEC, 0] }, ...scales },
    series: [{ label: "t (s)" }, ...series],
    axes: [{ label: "time (s, 0 = now)", size: 40 }, ...axes],
  }, [[], ...series.map(() => [])], element);
  plot.ctx.canvas.setAttribute("role", "img");
  plot.ctx.canvas.setAttribute("aria-label", `${element.parentElement.firstChild.textContent}` +
    `: ${series.map((s) => s.label).join(", ")}`);
  plot.ctx.canvas.setAttribute("aria-describedby", `${id}-text`);
  return plot;
}

function makePlots(model) {
  const rates = model.units.map((unit) => `${unit}/s`);
  const threshold = model.singular_below;
  return {
    positions: jointPlot("positions", model, model.units, false),
    velocities: jointPlot("velocities", model, rates, true),
    manipulability: timePlot("manipulability", [
      { label: "manipulability (m²)", stroke: "#333", width: 1.5, scale: "w" },
      { label: "singular", stroke: "#d00", width: 3, scale: "w" },
      { label: `threshold ${threshold} m²`, stroke: "#999", dash: [4, 4], scale: "w" },
    ], {
      w: { range: (u, min, max) => [0, 1.2 * Math.max(max || 0, 2 * threshold)] },
    }, [{ scale: "w", label: "m²", size: 50 }]),
  };
}

function updatePlots() {
  const plots = panel.plots, history = panel.history;
  if (!plots || history.length < 2) return;
  const now = history[history.length - 1].t, t = history.map((h) => h.t - now);
  const joints = (key) => [t, ...[0, 1, 2, 3].map((j) => history.map((h) => h[key][j]))];
  plots.positions.setData(joints("q"));
  plots.velocities.setData(joints("qd"));
  // the singular trace holds the samples that are singular or next to one (so it joins up)
  const singular = history.map((h, i) => h.singular || (history[i - 1] || {}).singular ||
    (history[i + 1] || {}).singular ? h.w : null);
  plots.manipulability.setData([t, history.map((h) => h.w), singular,
    history.map(() => panel.model.singular_below)]);
}

// The text alternatives of the views and plots: the values drawn last.
function describe(state) {
  if (!state.q || !panel.model) return;
  const units = panel.model.units;
  const values = (v, suffix) => panel.model.joints.map((name, j) =>
    `${name} ${f(v[j])} ${units[j]}${suffix}`).join(", ");
  const tool = `tool at x ${f(state.tool[0])}, y ${f(state.tool[1])}, z ${f(state.tool[2])} m`;
  text("top-text", `${tool}, yaw ${f(state.yaw)} rad`);
  text("side-text", `${tool}; ${values(state.q, "")}`);
  text("positions-text", `now: ${values(state.q, "")}`);
  text("velocities-text", `now: ${values(state.qd, "/s")}`);
  text("manipulability-text", state.manipulability === undefined ? "no Jacobian yet" :
    `now: ${f(state.manipulability)} m², ${state.singular ? "singular" : "regular"}`);
}

// Every animation frame; draws when a new state came (the server streams them at 30 Hz).
function frame() {
  const state = panel.state;
  if (state && state !== drawnState) {
    drawnState = state;
    if (state.stamp) {
      panel.latencies.push(Date.now() / 1000 - state.stamp);
      if (panel.latencies.length > 5000) panel.latencies.shift();
    }
    drawTop();
    drawSide();
    updatePlots();
    const now = performance.now() / 1000;
    if (now - describedAt > DESCRIBE_SEC) { describe(state); describedAt = now; }
    panel.draws += 1;
  }
  panel.frames += 1;
  requestAnimationFrame(frame);
}

// --- commands ----------------------------------------------------------------------------

function value(id) { return document.getElementById(id).value; }
function send(command) {
  if (panel.socket && panel.socket.readyState === WebSocket.OPEN) {
    panel.socket.send(JSON.stringify(command));
  }
}
function pose() {
  return { x: value("x"), y: value("y"), z: value("z"), yaw: value("yaw") };
}
function jointsEntered() {
  return { q1: value("q1"), q2: value("q2"), q3: value("q3"), q4: value("q4") };
}
function moveCommand(mode) {
  text("message", "");
  send({ op: "move", mode, target: value("target"), scaling: value("scaling"),
    elbow: value("elbow"), ...pose(), ...jointsEntered() });
}

function jogButtons(id, kind, labels, speeds) {
  const box = document.getElementById(id);
  labels.forEach((label, axis) => [1, -1].forEach((sign) => {
    const button = document.createElement("button");
    button.textContent = `${label}${sign > 0 ? "+" : "-"}`;
    let timer = null;
    const jog = () => send({ op: "jog", kind, axis, speed: sign * speeds[axis] });
    const start = () => { jog(); timer = setInterval(jog, 100); };
    const stop = () => { clearInterval(timer); timer = null; };
    button.addEventListener("mousedown", start);
    button.addEventListener("mouseup", stop);
    button.addEventListener("mouseleave", stop);
    box.appendChild(button);
  }));
}

document.getElementById("solve-ik").onclick = () =>
  send({ op: "ik", method: value("method"), ...pose() });
document.getElementById("solve-fk").onclick = () => send({ op: "fk", ...jointsEntered() });
document.getElementById("simultaneous").onclick = () => moveCommand("simultaneous");
document.getElementById("sequential").onclick = () => moveCommand("sequential");
document.getElementById("linear").onclick = () => {
  text("message", "");
  send({ op: "linear", scaling: value("scaling"), ...pose() });
};
document.getElementById("stop").onclick = () => send({ op: "stop" });
// what was solved for other boxes no longer holds once they change
["x", "y", "z", "yaw", "method"].forEach((id) =>
  document.getElementById(id).addEventListener("input", () => text("ik", "")));
["q1", "q2", "q3", "q4"].forEach((id) =>
  document.getElementById(id).addEventListener("input", () => text("fk", "")));
jogButtons("jog-cartesian", "cartesian", ["x", "y", "z", "yaw"], [0.05, 0.05, 0.02, 0.2]);
jogButtons("jog-joint", "joint", ["q1", "q2", "q3", "q4"], [0.2, 0.2, 0.02, 0.5]);
connect();
requestAnimationFrame(frame);
