// The panel page: draws what the server streams (the arm from the core's FK) and sends
// commands; the server checks every value. window.panel holds the page's state for tests.
"use strict";

const COLORS = ["#d33", "#393", "#33c", "#c80"];
const HISTORY_SEC = 10.0;
const panel = (window.panel = {
  model: null, state: null, history: [], trail: [], frames: 0, messages: [], socket: null,
  latencies: [],  // s from a joint state's stamp to the frame that drew it (same clock)
});
let drawnStamp = null;

function connect() {
  const socket = new WebSocket(`ws://${location.host}/ws`);
  panel.socket = socket;
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => {
    document.getElementById("status").textContent = "panel server lost: reconnecting...";
    setTimeout(connect, 1000);
  };
}

function receive(data) {
  panel.messages.push(data.type);
  if (data.type === "model") panel.model = data;
  else if (data.type === "state") onState(data);
  else if (data.type === "ik") showIK(data);
  else if (data.type === "fk") text("fk", `x ${f(data.position[0])} y ${f(data.position[1])}` +
    ` z ${f(data.position[2])} m, yaw ${f(data.yaw)} rad`);
  else if (data.type === "refused") say(data.message, true);
  else if (data.type === "move") say("moving", false);
}

function onState(state) {
  panel.state = state;
  const now = performance.now() / 1000;
  if (state.q) {
    panel.history.push({
      t: now, q: state.q, qd: state.qd, w: [state.manipulability || 0], singular: state.singular,
    });
    panel.trail.push(state.tool);
    if (panel.trail.length > 600) panel.trail.shift();
  }
  while (panel.history.length && panel.history[0].t < now - HISTORY_SEC) panel.history.shift();
  const status = state.status;
  text("status", status ? `simulator: ${status.message}, real-time factor ` +
    `${status.real_time_factor}` : "simulator: no status yet");
  text("missing", state.missing.length ? `missing: ${state.missing.join(", ")}` : "");
  const goal = state.goal;
  text("progress", goal ? `${goal.mode} ${Math.round(100 * goal.progress)} %` +
    (goal.mode === "sequential" && goal.active_joint > 0 ? `, joint ${goal.active_joint}` : "") +
    (goal.done ? `: ${goal.message}` : "") : "");
  readout(state);
}

function f(value) { return Number(value).toFixed(4); }
function text(id, value) { document.getElementById(id).textContent = value; }
function say(message, refused) {
  const box = document.getElementById("message");
  box.textContent = message;
  box.className = refused ? "refused" : "";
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
  const lines = data.solutions.map((s) => s.success
    ? `${s.elbow}: ${s.q.map(f).join(", ")}` : `${s.elbow}: ${s.message}`);
  document.getElementById("ik").innerHTML = lines.map((l) => `<div>${l}</div>`).join("");
  if (!data.solutions.some((s) => s.success)) say(data.solutions[0].message, true);
}

// --- drawing -----------------------------------------------------------------------------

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

function drawTop() {
  const canvas = document.getElementById("top"), context = canvas.getContext("2d");
  context.clearRect(0, 0, canvas.width, canvas.height);
  const model = panel.model, state = panel.state;
  if (!model) return;
  const reach = model.reach[1] * 1.1, to = view(canvas, 2 * reach, -reach, -reach);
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
  const reach = model.reach[1] * 1.1, to = view(canvas, reach * 1.2, -0.1, -0.05);
  const radial = (p) => [Math.hypot(p[0], p[1]), p[2]];
  const p = state.points.map(radial);
  const travel = [[p[3][0], model.d1], [p[3][0], model.d1 - (model.upper[2] + 0.1)]];
  line(context, to, travel, "#ccd", 8);  // the quill's travel and the tool below it
  line(context, to, [p[0], p[1]], "#888", 10);
  line(context, to, [p[1], p[2], p[3]], "#e07010", 8);
  line(context, to, [p[3], p[4]], "#333", 4);
}

function plot(id, key) {
  const canvas = document.getElementById(id), context = canvas.getContext("2d");
  context.clearRect(0, 0, canvas.width, canvas.height);
  const history = panel.history;
  if (history.length < 2) return;
  const now = history[history.length - 1].t;
  const values = history.flatMap((h) => h[key]);
  const top = Math.max(1e-3, ...values.map(Math.abs));
  for (let j = 0; j < 4; j++) {
    context.strokeStyle = COLORS[j];
    context.beginPath();
    history.forEach((h, i) => {
      const u = canvas.width * (1 - (now - h.t) / HISTORY_SEC);
      const v = canvas.height / 2 * (1 - h[key][j] / top);
      i ? context.lineTo(u, v) : context.moveTo(u, v);
    });
    context.stroke();
  }
}

function plotManipulability() {
  const canvas = document.getElementById("manipulability"), context = canvas.getContext("2d");
  context.clearRect(0, 0, canvas.width, canvas.height);
  const history = panel.history;
  if (history.length < 2) return;
  const now = history[history.length - 1].t;
  const top = Math.max(1e-3, ...history.map((h) => h.w[0]));
  history.slice(1).forEach((h, i) => {
    const before = history[i];
    context.strokeStyle = h.singular ? "#d00" : "#333";
    context.beginPath();
    context.moveTo(canvas.width * (1 - (now - before.t) / HISTORY_SEC),
      canvas.height * (1 - before.w[0] / top));
    context.lineTo(canvas.width * (1 - (now - h.t) / HISTORY_SEC), canvas.height * (1 - h.w[0] / top));
    context.stroke();
  });
}

function frame() {
  const state = panel.state;
  if (state && state.stamp && state.stamp !== drawnStamp) {
    drawnStamp = state.stamp;
    panel.latencies.push(Date.now() / 1000 - state.stamp);
    if (panel.latencies.length > 5000) panel.latencies.shift();
  }
  drawTop();
  drawSide();
  plot("positions", "q");
  plot("velocities", "qd");
  plotManipulability();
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
  say("", false);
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
document.getElementById("stop").onclick = () => send({ op: "stop" });
jogButtons("jog-cartesian", "cartesian", ["x", "y", "z", "yaw"], [0.05, 0.05, 0.02, 0.2]);
jogButtons("jog-joint", "joint", ["q1", "q2", "q3", "q4"], [0.2, 0.2, 0.02, 0.5]);
connect();
requestAnimationFrame(frame);
