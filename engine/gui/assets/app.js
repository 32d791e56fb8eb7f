// armsweep gui: reads the form, POSTs /api/simulate with the same
// parameter names as `armsweep simulate --set`, then animates the arm and
// plots the trace. Every figure shown carries its exact value in
// `data-value` (the JSON number, unrounded) for checking.
"use strict";

const $ = (id) => document.getElementById(id);
const COLOURS = ["#1f6feb", "#d1242f", "#1a7f37", "#9a6700", "#8250df", "#bf3989"];
let last = null;      // the latest answer
let plots = [];
let frame = null;

function joints() { return $("robot").value === "planar2r" ? 2 : 3; }
function mode() { return $("mode-tip").checked ? "tip" : "joint"; }

// Sliders and number inputs mirror each other.
for (const range of document.querySelectorAll("input[type=range]")) {
  const box = $(range.id.replace(/-range$/, ""));
  range.value = box.value;
  range.addEventListener("input", () => { box.value = range.value; });
  box.addEventListener("input", () => { range.value = box.value; });
}

const NO_MOTOR = "Ideal actuators are torque sources: no motor, so the gear ratio and Vmax play no part (choose DC motors to set them)";

function layout() {
  const n = joints();
  for (const el of document.querySelectorAll('.slider[data-joint="3"]')) el.hidden = n < 3;
  for (const el of document.querySelectorAll(".j3")) el.hidden = n < 3;
  $("joint-inputs").hidden = mode() !== "joint";
  $("tip-inputs").hidden = mode() !== "tip";
  // The tool's orientation is a 3-joint arm's; the elbow, any tip move's.
  $("tool-inputs").hidden = mode() !== "tip";
  $("tool-orientation-box").hidden = n < 3;
  const ideal = $("actuator").value === "ideal";
  for (const box of document.querySelectorAll(".motor-only")) {
    for (const input of box.querySelectorAll("input")) {
      input.disabled = ideal;
      input.title = ideal ? NO_MOTOR : "";
    }
    box.title = ideal ? NO_MOTOR : "";
    if (ideal) box.dataset.off = ""; else delete box.dataset.off;
  }
}
for (const id of ["robot", "mode-joint", "mode-tip", "actuator"]) $(id).addEventListener("change", layout);
layout();

function number(id) {
  const v = $(id).value.trim();
  const x = Number(v);
  // Sent as typed when it is not a number: the server names what is wrong.
  return v !== "" && Number.isFinite(x) ? x : v;
}

// Settings a link gave (`?set=KEY=VALUE&set=…`, as `armsweep best` prints)
// that no input on the page holds: sent with every run, as given.
let linked = Object.create(null);

/// Fills the form from the page's query string and says what it took.
/// Returns "none" (the link set nothing), "form" (only the page's own
/// inputs: the case runs at once) or "held" (it also sets what no input
/// shows, a catalogue, a duration, a URDF: nothing runs until Run is
/// pressed, so that a link cannot make the page read a file or run a case
/// the form does not show).
function from_link() {
  const sets = new URLSearchParams(location.search).getAll("set");
  if (!sets.length) return "none";
  const taken = [];
  for (const s of sets) {
    const at = s.indexOf("=");
    if (at < 1) continue;
    const key = s.slice(0, at), value = s.slice(at + 1);
    taken.push(key + "=" + value);
    if (key === "robot") {
      if ([...$("robot").options].some((o) => o.value === value)) $("robot").value = value;
      else linked[key] = value;
    } else if (key === "trajectory.kind" && (value === "joint" || value === "tip")) {
      $("mode-" + value).checked = true;
    } else if (key === "trajectory.target" || key === "trajectory.start") {
      const stem = key === "trajectory.target" ? "theta" : "start";
      value.replace(/[\[\]]/g, "").split(",").forEach((v, j) => { if ($(stem + (j + 1))) $(stem + (j + 1)).value = v.trim(); });
    } else {
      const el = document.querySelector('[data-key="' + CSS.escape(key) + '"]');
      if (el && el.tagName !== "SELECT") {
        el.value = value;
        const range = $(el.id + "-range");
        if (range) range.value = value;
      } else if (el && [...el.options].some((o) => o.value === value)) {
        el.value = value;
      } else {
        linked[key] = value;
      }
    }
  }
  for (const range of document.querySelectorAll("input[type=range]")) range.value = $(range.id.replace(/-range$/, "")).value;
  const held = Object.keys(linked);
  const note = $("from-link");
  note.textContent = "Settings from the link: " + taken.join(", ") +
    (held.length ? ". " + held.join(", ") + " have no input here and are sent as given: check them, then press Run." : "");
  note.dataset.linked = JSON.stringify(linked);
  note.dataset.held = held.length ? "yes" : "no";
  note.hidden = false;
  return held.length ? "held" : "form";
}

/// The request's settings, keyed as `--set` keys them.
function settings() {
  // A linked value no input holds (a URDF path, another kind) is sent as given.
  const set = Object.assign({ "robot": $("robot").value, "trajectory.kind": mode() }, linked);
  if (mode() === "joint") {
    set["trajectory.target"] = [1, 2, 3].slice(0, joints()).map((j) => number("theta" + j));
  }
  set["trajectory.start"] = [1, 2, 3].slice(0, joints()).map((j) => number("start" + j));
  for (const el of document.querySelectorAll("[data-key]")) {
    if (el.id === "robot" || el.dataset.key in linked || el.disabled || el.closest("[hidden]")) continue;
    // An empty optional input (tool orientation, elbow) keeps its default.
    if (el.value.trim() === "" && !el.hasAttribute("value") && el.tagName !== "SELECT") continue;
    if (el.tagName === "SELECT" && el.value === "") continue;
    set[el.dataset.key] = el.tagName === "SELECT" ? el.value : number(el.id);
  }
  return set;
}

function show(id, value, digits) {
  const el = $(id);
  if (value === null || value === undefined) {
    el.textContent = "–";
    el.dataset.value = "null";
    return;
  }
  el.dataset.value = String(value);
  el.textContent = typeof value === "number" ? (digits === 0 ? String(value) : value.toPrecision(digits || 5)) : String(value);
}

async function run(event) {
  if (event) event.preventDefault();
  const button = $("run");
  button.disabled = true;
  $("error").hidden = true;
  document.body.dataset.state = "running";
  try {
    const response = await fetch("api/simulate", {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ set: settings() }),
    });
    const answer = await response.json();
    if (!response.ok) throw new Error(answer.error || response.statusText);
    last = answer;
    stale(null);
    figures(answer);
    draw_plots(answer);
    animate(answer);
    document.body.dataset.state = "done";
  } catch (e) {
    $("error").textContent = "error: " + e.message;
    $("error").hidden = false;
    stale(e.message);
    document.body.dataset.state = "error";
  } finally {
    button.disabled = false;
  }
}
$("controls").addEventListener("submit", run);

/// After a refused run the figures shown are the last accepted run's: grey
/// them and say so (`why` null: they are current again).
function stale(why) {
  const old = why !== null && last !== null;
  for (const id of ["figures", "plots", "arm-box", "warnings", "notes", "message"]) $(id).classList.toggle("stale", old);
  $("stale").hidden = !old;
  $("stale").textContent = old ? "The figures and plots below belong to the last accepted run; the new settings were refused (see the error)." : "";
  document.body.dataset.stale = old ? "yes" : "no";
}

function figures(a) {
  const warnings = $("warnings");
  warnings.replaceChildren(...(a.warnings || []).map((w) => {
    const p = document.createElement("p");
    p.textContent = "warning: " + w;
    return p;
  }));
  warnings.hidden = !(a.warnings || []).length;
  // What the case assumed (each motor's source, a URDF arm's tool point),
  // as `armsweep simulate` prints it under "note:".
  $("notes-list").replaceChildren(...(a.notes || []).map((n) => {
    const li = document.createElement("li");
    li.textContent = n;
    return li;
  }));
  // Each joint's motor: constants in SI, the catalogue's units beside them.
  $("motors-list").replaceChildren(...(a.motors || []).map((m) => {
    const li = document.createElement("li");
    li.textContent = m;
    return li;
  }));
  $("notes").hidden = !(a.notes || []).length && !(a.motors || []).length;
  show("status", a.status);
  show("msqerr1", a.msqerr1);
  show("msqerr2", a.msqerr2);
  show("max-position-error", a.max_position_error);
  show("amplification", a.prediction_amplification);
  const tip = a.parameters["trajectory.kind"] === "tip";
  $("final-error-label").textContent = tip ? "final tip error" : "final position error";
  $("final-error-unit").textContent = tip ? "m" : "rad";
  show("final-error", tip ? a.final_tip_error : a.final_position_error);
  show("saturated", a.saturated_periods + " of " + a.periods, 0);
  $("saturated").dataset.value = String(a.saturated_periods);
  const c = a.trace.columns, k = c.t.length - 1;
  show("final-tip", c.x_tip[k].toFixed(6) + ", " + c.y_tip[k].toFixed(6), 0);
  $("final-tip").dataset.value = JSON.stringify([c.x_tip[k], c.y_tip[k]]);
  $("message").textContent = a.message || "";
}

function series(c, stem, n) { return [1, 2, 3].slice(0, n).map((j) => c[stem + "_j" + j]); }

// Tick labels that stay readable for tiny errors (1e-6 m) and volts alike.
function tick_labels(u, ticks) {
  const big = Math.max(...ticks.map(Math.abs));
  return ticks.map((v) => (big !== 0 && (big < 1e-2 || big >= 1e4) ? v.toExponential(1) : String(+v.toPrecision(6))));
}

function draw_plots(a) {
  for (const p of plots) p.destroy();
  plots = [];
  const c = a.trace.columns, n = a.trace.links.length;
  const t = c.t;
  const width = Math.max(260, document.querySelector(".plot").clientWidth - 12);
  const opts = (label, ser) => ({
    width, height: 220,
    scales: { x: { time: false } },
    axes: [{ label: "t [s]" }, { label, size: 70, values: tick_labels }],
    // A legend of every line (joint colours, limits), not only on hover.
    legend: { show: true, live: false },
    series: [{ label: "t" }].concat(ser),
  });
  const q = series(c, "q", n), qd = series(c, "q_d", n), u = series(c, "u", n);
  const errs = q.map((col, j) => col.map((v, i) => v - qd[j][i]));
  plots.push(new uPlot(opts("rad", errs.map((_, j) => ({ label: "joint " + (j + 1), stroke: COLOURS[j] }))), [t].concat(errs), $("plot-joint")));
  const tipErr = t.map((_, i) => Math.hypot(c.x_tip[i] - c.x_tip_d[i], c.y_tip[i] - c.y_tip_d[i]));
  plots.push(new uPlot(opts("m", [{ label: "tip error", stroke: COLOURS[0] }]), [t, tipErr], $("plot-tip")));
  const dc = a.parameters.actuator === "dc_motor";
  const ser = u.map((_, j) => ({ label: "joint " + (j + 1), stroke: COLOURS[j] }));
  const data = [t].concat(u);
  $("plot-u-title").textContent = dc ? "Voltages u [V] with ±Vmax" : "Torques u [N m]";
  if (dc) {
    const vmax = a.parameters["motor.vmax"];
    for (const sign of [1, -1]) {
      data.push(t.map(() => sign * vmax[0]));
      ser.push({ label: sign > 0 ? "+Vmax" : "−Vmax", stroke: "#888", dash: [6, 4], width: 1 });
    }
  }
  plots.push(new uPlot(opts(dc ? "V" : "N m", ser), data, $("plot-u")));
  // Armature currents, against the continuous rating when the motor has one.
  const cur = series(c, "current", n);
  $("plot-i-box").hidden = !dc || !cur[0];
  if (dc && cur[0]) {
    const iser = cur.map((_, j) => ({ label: "joint " + (j + 1), stroke: COLOURS[j] }));
    const idata = [t].concat(cur);
    const rating = a.parameters["motor.i_cont"];
    if (Array.isArray(rating)) {
      rating.forEach((r, j) => {
        if (r === null || !Number.isFinite(r)) return;
        for (const sign of [1, -1]) {
          idata.push(t.map(() => sign * r));
          iser.push({ label: (sign > 0 ? "+" : "−") + "i_cont" + (j + 1), stroke: COLOURS[j], dash: [6, 4], width: 1 });
        }
      });
    }
    plots.push(new uPlot(opts("A", iser), idata, $("plot-i")));
    $("rms-current").textContent = a.rms_current.map((x) => x.toPrecision(4)).join(", ");
    $("rms-current").dataset.value = JSON.stringify(a.rms_current);
    // Over the duty cycle (trajectory.cycle_time): the simulated rms when unset.
    const cycle = a.parameters["trajectory.cycle_time"];
    $("rms-current-cycle-label").textContent = "RMS current over the cycle of " + cycle.toPrecision(4) + " s";
    $("rms-current-cycle").textContent = a.rms_current_cycle.map((x) => x.toPrecision(4)).join(", ");
    $("rms-current-cycle").dataset.value = JSON.stringify(a.rms_current_cycle);
  } else {
    show("rms-current", null);
    show("rms-current-cycle", null);
  }
}

// --- the arm -------------------------------------------------------------

function fk(links, q) {
  const pts = [[0, 0]];
  let th = 0, x = 0, y = 0;
  for (let j = 0; j < links.length; j++) {
    th += q[j];
    x += links[j] * Math.cos(th);
    y += links[j] * Math.sin(th);
    pts.push([x, y]);
  }
  return pts;
}

function draw_arm(a, i) {
  const cv = $("arm"), g = cv.getContext("2d");
  const c = a.trace.columns, links = a.trace.links, n = links.length;
  const reach = links.reduce((s, l) => s + l, 0) * 1.08;
  const scale = Math.min(cv.width, cv.height) / (2 * reach);
  const X = (x) => cv.width / 2 + x * scale, Y = (y) => cv.height / 2 - y * scale;
  g.clearRect(0, 0, cv.width, cv.height);
  // Workspace circle and axes.
  g.strokeStyle = "#e3e7ee"; g.lineWidth = 1;
  g.beginPath(); g.arc(X(0), Y(0), (reach / 1.08) * scale, 0, 2 * Math.PI); g.stroke();
  g.beginPath(); g.moveTo(X(-reach), Y(0)); g.lineTo(X(reach), Y(0)); g.moveTo(X(0), Y(-reach)); g.lineTo(X(0), Y(reach)); g.stroke();
  // Desired tip path (dashed) and the path so far.
  const path = (xs, ys, upto, style, dash) => {
    g.strokeStyle = style; g.setLineDash(dash); g.beginPath();
    for (let k = 0; k <= upto; k++) (k ? g.lineTo : g.moveTo).call(g, X(xs[k]), Y(ys[k]));
    g.stroke(); g.setLineDash([]);
  };
  path(c.x_tip_d, c.y_tip_d, c.t.length - 1, "#9aa4b5", [5, 4]);
  path(c.x_tip, c.y_tip, i, COLOURS[1], []);
  const arm = (q, style, width) => {
    const p = fk(links, q);
    g.strokeStyle = style; g.lineWidth = width; g.lineCap = "round";
    g.beginPath(); p.forEach(([x, y], k) => (k ? g.lineTo(X(x), Y(y)) : g.moveTo(X(x), Y(y)))); g.stroke();
    g.fillStyle = style;
    for (const [x, y] of p) { g.beginPath(); g.arc(X(x), Y(y), width * 0.7, 0, 2 * Math.PI); g.fill(); }
  };
  const at = (stem) => [1, 2, 3].slice(0, n).map((j) => c[stem + "_j" + j][i]);
  arm(at("q_d"), "rgba(31,111,235,0.25)", 9);
  arm(at("q"), "#1d2330", 6);
  const k = c.t.length - 1;
  g.strokeStyle = COLOURS[2]; g.lineWidth = 2;
  g.beginPath(); g.arc(X(c.x_tip_d[k]), Y(c.y_tip_d[k]), 6, 0, 2 * Math.PI); g.stroke();
  g.lineWidth = 1;
  // Live readouts.
  show("live-t", c.t[i], 4);
  show("live-x", c.x_tip[i], 5);
  show("live-y", c.y_tip[i], 5);
  for (let j = 1; j <= n; j++) show("live-q" + j, c["q_j" + j][i], 5);
}

function animate(a) {
  if (frame) cancelAnimationFrame(frame);
  const c = a.trace.columns, k = c.t.length - 1, tEnd = c.t[k];
  const start = performance.now();
  document.body.dataset.animation = "running";
  $("replay").disabled = false;
  const step = (now) => {
    const t = (now - start) / 1000;
    let i = 0;
    while (i < k && c.t[i + 1] <= t) i++;
    draw_arm(a, t >= tEnd ? k : i);
    if (t < tEnd) frame = requestAnimationFrame(step);
    else { frame = null; document.body.dataset.animation = "done"; }
  };
  frame = requestAnimationFrame(step);
}
$("replay").addEventListener("click", () => last && animate(last));
const link = from_link();
if (link !== "none") layout();
if (link === "form") run();
else if (link === "held") document.body.dataset.state = "waiting";
