// The dashboard page: sliders -> /api/figures (debounced, stale answers dropped) -> panels,
// readout and this tab's 3D scene; playback over the session websocket; gaits and the map.

import { StepAhead } from "./ahead.js";
import { ApiError, clearMessage, requestJSON, showMessage } from "./api.js";
import { GaitBranches } from "./branches.js";
import { Controls, paramsFromURL, writeURL } from "./controls.js";
import { Options } from "./options.js";
import { FIGURES, Panels } from "./panels.js";
import { PushControl, pushReadout } from "./push.js";
import { Session, newSessionId } from "./session.js";
import { StabilityMap } from "./stability.js";
import { Viewer } from "./viewer.js";

const SAMPLE_DT = 0.005; // s, the run behind the scene and the panels
const SLIDER_DEBOUNCE_MS = 15; // while a slider's thumb is dragged
const GAITS_DEBOUNCE_MS = 250;
const ROBUSTNESS_DEBOUNCE_MS = 300;
const SETTLE_MS = 1000; // a slider is "settled" this long after its last step
const ROBUSTNESS_EXPERIMENTS = ["step_down", "push_forward", "push_backward"];

// Exposed for the browser tests and for curious students (read-only use).
// rendered: the sequence number whose readout and on-screen panels are drawn; renderedAll:
// whose every panel is drawn (the ones off screen follow when the page is idle).
const state = (window.walkerDashboard = {
  sid: newSessionId(), seq: 0, applied: -1, rendered: 0, renderedAll: 0, result: null, gaits: null,
  t: 0, playing: true, settleMs: SETTLE_MS,
});
let inflight = null, gaitsInflight = null, timer = null, gaitsTimer = null;
let robustnessInflight = null, robustnessTimer = null;
let controls, panels, session, map, viewer, options, pushes, ahead;
let dragging = false; // a slider's thumb is held down
let settleTimer = 0, lastSlide = -Infinity; // the slider's live phase (see settle())
let pendingURL = null; // parameters a slider step puts into the URL once its panels are drawn
let branches; // the gait-branches panel
const SLIDER_KEYS = new Set(["ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown", "PageUp", "PageDown", "Home", "End"]);

const $ = (id) => document.getElementById(id);
const fmt = (v, digits = 3, unit = "") => (v === null || v === undefined || !Number.isFinite(v) ? "-" : `${v.toFixed(digits)}${unit ? " " + unit : ""}`);

function fail(err) {
  if (err && err.name === "AbortError") return;
  showMessage(err instanceof Error ? err.message : String(err));
}

/** The request for the current sliders and options (throws an Error naming a bad option). */
function simulateBody(p) {
  const body = { touchdown_angle: p.touchdown_angle, stiffness: p.stiffness, energy: p.energy,
                 duration: p.duration, sample_dt: SAMPLE_DT };
  const { start, ground } = options.request();
  if (start) body.start = start;
  if (ground) body.ground = ground;
  const pushed = pushes.request();
  if (pushed) body.pushes = pushed;
  return body;
}

// history.replaceState costs ~9 ms in Chromium: a slider step writes the URL after its panels
// are drawn, not before its request
function flushURL() {
  if (pendingURL) { writeURL(pendingURL); pendingURL = null; }
}

// While a slider moves, the panels off screen and the robustness readout (seconds of server
// CPU) wait; SETTLE_MS after the last step, or as soon as the pointer enters a panel, they follow.
function sliding() {
  lastSlide = performance.now();
  // the gaits and robustness of the previous step are obsolete: drawing Figure 7 with them
  // when the new step's answer arrives would only delay it
  clearTimeout(gaitsTimer);
  if (gaitsInflight) gaitsInflight.abort();
  clearTimeout(robustnessTimer);
  if (robustnessInflight) robustnessInflight.abort();
  panels.setLive(true);
  clearTimeout(settleTimer);
  settleTimer = setTimeout(settle, state.settleMs);
}

function settle() {
  clearTimeout(settleTimer);
  settleTimer = 0;
  lastSlide = -Infinity;
  panels.setLive(false);
}

function schedule(delay) {
  clearTimeout(timer);
  timer = setTimeout(() => { timer = null; runFigures(); }, delay);
}

// While a slider moves, the 3D view's frames are held; they resume as soon as the latest
// answer is on screen and the thumb is let go.
function holdViewer() {
  viewer.hold("slider");
}

function releaseViewer() {
  if (!dragging && timer === null && !inflight && state.rendered >= state.seq) viewer.release("slider");
}

function bindViewerHold() {
  const sliders = $("sliders");
  sliders.addEventListener("keydown", (e) => {
    if ((e.target.type === "range" && SLIDER_KEYS.has(e.key)) || e.key === "Enter") holdViewer();
    if (e.target.type === "range") ahead.keydown(e);
  }, true);
  sliders.addEventListener("pointerdown", (e) => {
    if (e.target.type === "range") { dragging = true; holdViewer(); ahead.forget(); }
  }, true);
  const up = () => { if (dragging) { dragging = false; releaseViewer(); } };
  addEventListener("pointerup", up, true);
  addEventListener("pointercancel", up, true);
}

async function runFigures() {
  const seq = ++state.seq;
  const pressed = state.pushPressed; // this run answers a press of the push button
  state.pushPressed = false;
  if (inflight) inflight.abort();
  const controller = (inflight = new AbortController());
  const params = controls.params();
  const t0 = performance.now();
  let early = null; // the answer drawn ahead (see ahead.js): on screen before the request
  try {
    const body = simulateBody(params);
    early = ahead.take(body);
    if (early) {
      showAnswer(seq, early.res, pressed);
      shown(seq, params, { request_ms: 0, render_ms: performance.now() - t0, ahead: true });
      allDrawn(seq, early.all);
    }
    // with the session: the run goes into this tab's 3D scene
    const res = await requestJSON(`/api/figures?session=${state.sid}&seq=${seq}&px=${panels.pixels()}`, {
      method: "POST", body, signal: controller.signal });
    const t1 = performance.now();
    if (seq < state.applied) return; // a newer answer is already shown
    if (early) {
      state.result = res;
      return;
    }
    showAnswer(seq, res, pressed);
    const drawing = panels.render(res.figures, res.cursor);
    await drawing.visible;
    shown(seq, params, { request_ms: t1 - t0, render_ms: performance.now() - t1 });
    allDrawn(seq, drawing.all);
  } catch (err) {
    fail(err);
    if (!(err && err.name === "AbortError")) { viewer.release("slider"); flushURL(); }
  } finally {
    if (inflight === controller) inflight = null;
    releaseViewer();
  }
}

/** The answer of step seq becomes the page's: the readout now, the panels by the caller. */
function showAnswer(seq, res, pressed) {
  state.applied = seq;
  state.result = res;
  clearMessage();
  if (state.notice) { showMessage(state.notice); state.notice = null; }
  showReadout(res);
  if (pressed) showPushHappen(res);
  $("scrubber").max = res.t_end;
}

function allDrawn(seq, all) {
  all.then(() => { if (seq > state.renderedAll && seq === state.applied) state.renderedAll = seq; });
}

/** Step seq's readout and panels on screen are drawn: `rendered` advances; then its gaits, and
 *  the next step drawn ahead. */
function shown(seq, params, timing) {
  state.timing = timing;
  state.rendered = seq;
  document.body.dataset.rendered = String(seq);
  flushURL();
  clearTimeout(gaitsTimer);
  gaitsTimer = setTimeout(() => runGaits(params, seq), GAITS_DEBOUNCE_MS);
  ahead.plan(params);
}

// The scene keeps its playback time when the pushed run is loaded; if the animation already
// passed the push's instant while the run was computed, go back to the press so it is seen.
function showPushHappen(res) {
  const last = (res.pushes || [])[(res.pushes || []).length - 1];
  if (last && last.applied && state.t > last.t && pushes.lastPress !== null) {
    session.send({ type: "seek", t: pushes.lastPress });
  }
}

function outcomeText(res) {
  const m = res.metrics;
  if (res.status === "completed") {
    return [`${res.gait === "none" ? "no step taken" : res.gait} for ${fmt(res.duration, 0, "s")} (${m.steps} steps)`, "ok"];
  }
  const what = { fell: "fell", reversed: "moved backwards", event_limit: "stopped (event limit)",
                 integration_failed: "integration failed" }[res.status] || res.status;
  return [`${what} after ${m.steps} steps at t = ${fmt(m.end_time, 2, "s")} (${res.gait})`, "fell"];
}

function showReadout(res) {
  const [text, cls] = outcomeText(res);
  const out = $("outcome");
  out.textContent = text;
  out.className = `outcome ${cls}`;
  out.dataset.status = res.status;
  const pushLine = $("push-readout");
  pushLine.textContent = pushReadout(res);
  pushLine.hidden = pushLine.textContent === "";
  const m = res.metrics;
  const kinds = { walking: "walking", running: "running", mixed: "mixed (walking and running)", none: "no step" };
  const rows = [
    ["gait", kinds[res.gait] || res.gait],
    ["mean speed", fmt(m.mean_speed, 4, "m/s")], ["max speed", fmt(m.max_speed, 4, "m/s")],
    ["step duration", fmt(m.mean_step_duration, 4, "s")], ["step length", fmt(m.mean_step_length, 4, "m")],
    ["double support", m.double_support_fraction === null ? "-" : `${(100 * m.double_support_fraction).toFixed(1)} %`],
    ["energy drift", m.energy_drift === null ? "-" : `${m.energy_drift.toExponential(2)} J`],
  ];
  $("metrics").innerHTML = rows.map(([k, v]) => `<dt>${k}</dt><dd data-metric="${k}">${v}</dd>`).join("");
  const base = `/api/dashboard/sessions/${state.sid}`;
  $("download-csv").href = `${base}/trajectory.csv?seq=${state.applied}`;
  $("download-json").href = `${base}/trajectory.json?seq=${state.applied}`;
  $("download-html").href = `${base}/animation.html?seq=${state.applied}`;
}

async function runGaits(params, seq) {
  if (gaitsInflight) gaitsInflight.abort();
  const controller = (gaitsInflight = new AbortController());
  $("stability").textContent = "searching for periodic gaits...";
  clearTimeout(robustnessTimer);
  if (robustnessInflight) robustnessInflight.abort();
  $("robustness").textContent = "robustness: -";
  try {
    // the periodic gaits (walking and running), the one this run (from its own start)
    // converges to, and Figure 7 around it
    const fig = await requestJSON(`/api/figures/gaits?px=${panels.pixels()}`, {
      method: "POST", body: simulateBody(params), signal: controller.signal });
    if (seq !== state.applied) return;
    state.gaits = fig;
    showStability(fig);
    scheduleRobustness(params, seq, fig);
    if (fig.fig7) await panels.renderOne("fig7", fig.fig7);
  } catch (err) {
    if (err.name === "AbortError") return;
    $("stability").textContent = err instanceof ApiError ? err.message : String(err);
  }
}

function showStability(res) {
  const gaits = res.gaits || [];
  const el = $("stability");
  if (!gaits.length) {
    el.innerHTML = "<p>No periodic walking gait at these parameters.</p>";
    return;
  }
  const conv = res.convergence;
  const rows = gaits.map((g, i) => `<tr class="${g.stable ? "stable" : ""}"><td>${i + 1}</td>
    <td>${g.kind || "walking"}, ${g.symmetric ? "sym." : "asym."}</td><td>${fmt(g.spectral_radius, 4)}</td>
    <td>${g.stable ? "stable" : "unstable"}</td></tr>`).join("");
  let verdict = "This run does not settle on any of them.";
  if (conv && conv.gait_index !== null && conv.gait_index !== undefined) {
    const g = gaits[conv.gait_index];
    const after = conv.converged_after_steps;
    verdict = `The run converges to gait ${conv.gait_index + 1} (${g.kind || "walking"}, ${g.stable ? "stable" : "unstable"}, ${g.symmetric ? "symmetric" : "asymmetric"})${after !== null && after !== undefined ? ` after ${after} steps` : ""}.`;
  }
  el.innerHTML = `<table><caption class="sr-only">periodic gaits at these parameters</caption><tr><th scope="col">gait</th><th scope="col">kind</th><th scope="col" title="spectral radius of the step map: below 1 is stable">rho</th><th scope="col">verdict</th></tr>${rows}</table><p id="verdict">${verdict}</p>`;
}

// The robustness of the gait the run converges to if it is a stable walking gait, else of the
// most stable walking gait (POST /api/robustness: its largest step down and pushes), fetched
// after the gaits answer (debounced, aborted when superseded, cached by the server).
function scheduleRobustness(params, seq, res) {
  clearTimeout(robustnessTimer);
  if (robustnessInflight) robustnessInflight.abort();
  const el = $("robustness");
  const gaits = res.gaits || [];
  const walking = gaits.filter((g) => (g.kind || "walking") === "walking");
  if (!walking.length) {
    el.textContent = "robustness: no periodic walking gait";
    return;
  }
  // walking gaits come first, most stable first: an index into them is one into /api/robustness's
  const conv = res.convergence;
  const at = conv && conv.gait_index !== null && conv.gait_index !== undefined ? gaits[conv.gait_index] : null;
  const index = at && (at.kind || "walking") === "walking" && at.stable ? conv.gait_index : 0;
  el.textContent = "robustness: -";
  el.setAttribute("aria-busy", "true");
  // not while the slider moves: its server CPU would slow the next step's answer
  const wait = Math.max(ROBUSTNESS_DEBOUNCE_MS, lastSlide + state.settleMs - performance.now());
  robustnessTimer = setTimeout(() => runRobustness(params, seq, index), wait);
}

async function runRobustness(params, seq, index) {
  const controller = (robustnessInflight = new AbortController());
  const el = $("robustness");
  const body = { touchdown_angle: params.touchdown_angle, stiffness: params.stiffness, energy: params.energy,
                 gait_index: index, experiments: ROBUSTNESS_EXPERIMENTS };
  try {
    const res = await requestJSON("/api/robustness", { method: "POST", body, signal: controller.signal });
    if (seq !== state.applied) return;
    state.robustness = res;
    el.textContent = robustnessText(res, index);
  } catch (err) {
    if (err.name === "AbortError") return;
    el.textContent = `robustness: ${err instanceof ApiError ? err.message : String(err)}`;
  } finally {
    if (robustnessInflight === controller) {
      robustnessInflight = null;
      el.removeAttribute("aria-busy");
    }
  }
}

function robustnessText(res, index) {
  if (!res.gait) return `robustness: ${res.reason || "no such gait"}`;
  const r = res.results;
  const limit = (name, scale, digits, sign = "") => {
    const x = r[name];
    if (!x || x.limit === null || x.limit === undefined) return "none";
    return `${x.limit_censored ? ">= " : ""}${sign}${(x.limit * scale).toFixed(digits)}`;
  };
  const el = $("robustness");
  el.title = `Robustness of gait ${index + 1} (${el.dataset.title})`;
  el.dataset.gait = String(index + 1);
  return `max step down ${limit("step_down", 1000, 1)} mm, push ${limit("push_forward", 1, 2, "+")}/${limit("push_backward", 1, 2, "-")} m/s`;
}

function onState(msg) {
  state.t = msg.t;
  state.playing = msg.playing;
  $("clock").textContent = `${msg.t.toFixed(2)} / ${msg.t_end.toFixed(2)} s`;
  if (!state.scrubbing) $("scrubber").value = msg.t;
  $("play").textContent = msg.playing ? "Pause" : "Play";
  panels.setTime(msg.t);
}

// Frame pacing: when this page's main thread lags (a software-rendered 3D canvas that cannot
// draw 60 frames/s keeps it busy), ask the server for fewer 3D frames; when it is idle again,
// for more. A GPU browser stays at the full rate.
const FPS_MAX = 60, FPS_MIN = 5, LAG_PROBE_MS = 200;
let fps = FPS_MAX, quiet = 0;
function paceFrames() {
  const start = performance.now();
  setTimeout(() => {
    const lag = performance.now() - start - LAG_PROBE_MS;
    let next = fps;
    if (lag > 40) { next = Math.max(FPS_MIN, Math.round(fps / 2)); quiet = 0; }
    else if (lag < 8 && ++quiet >= 10) { next = Math.min(FPS_MAX, Math.round(fps * 1.5)); quiet = 0; }
    if (next !== fps) { fps = next; state.fps = fps; session.send({ type: "fps", value: fps }); }
    paceFrames();
  }, LAG_PROBE_MS);
}

function bindPlayback() {
  $("play").addEventListener("click", () => session.send({ type: state.playing ? "pause" : "play" }));
  $("speed").addEventListener("change", (e) => session.send({ type: "speed", value: Number(e.target.value) }));
  $("loop").addEventListener("change", (e) => session.send({ type: "loop", value: e.target.checked }));
  const scrub = $("scrubber");
  scrub.addEventListener("input", () => { state.scrubbing = true; session.send({ type: "seek", t: Number(scrub.value) }); });
  scrub.addEventListener("change", () => { state.scrubbing = false; });
}

// "Projector": larger text and thicker lines for a room, kept in the URL (?projector=1).
function bindProjector() {
  const box = $("projector");
  const apply = (on) => {
    document.body.classList.toggle("projector", on);
    panels.setProjector(on);
    if (map) map.redraw();
    if (branches) branches.redraw();
  };
  box.checked = new URLSearchParams(location.search).get("projector") === "1";
  apply(box.checked);
  box.addEventListener("change", () => {
    const q = new URLSearchParams(location.search);
    if (box.checked) q.set("projector", "1"); else q.delete("projector");
    history.replaceState(null, "", `${location.pathname}?${q}`);
    apply(box.checked);
  });
}

async function main() {
  let defaults;
  try {
    defaults = await requestJSON("/api/defaults");
  } catch (err) {
    fail(err);
    return;
  }
  panels = new Panels((t) => session.send({ type: "seek", t }));
  session = new Session(state.sid, {
    onState,
    onError: showMessage,
    onOpen: (attempt) => { if (attempt > 0) { clearMessage(); schedule(0); } },
  });
  viewer = new Viewer($("viewer"));
  state.renderScale = viewer.scale;
  session.attachViewer($("viewer"));
  map = new StabilityMap({ onPick: (p) => controls.set(p, "map"), onError: showMessage });
  pushes = new PushControl(() => { state.pushPressed = true; schedule(0); });
  pushes.now = () => state.t;
  pushes.onError = fail;
  state.pushes = pushes;
  branches = new GaitBranches({ onPick: (p) => controls.set(p, "branches"), onError: showMessage });
  controls = new Controls($("sliders"), defaults.fields, (params, source) => {
    pushes.clear(); // a new run: its pushes start again
    if (source === "slider") { pendingURL = params; sliding(); }
    else { ahead.forget(); pendingURL = null; writeURL(params); }
    map.setParams(params);
    branches.setParams(params);
    // the debounce gathers a drag's burst of input events; a key press is one step: at once,
    // in its own event (a step drawn ahead is then on screen before the page does anything else)
    if (source === "slider" && !dragging) {
      clearTimeout(timer);
      timer = null;
      runFigures();
    } else {
      schedule(source === "slider" ? SLIDER_DEBOUNCE_MS : 0);
    }
  });
  ahead = new StepAhead({ panels, controls, body: simulateBody, path: () => `/api/figures?px=${panels.pixels()}` });
  state.ahead = ahead;
  options = new Options(defaults.presets || {}, (source) => {
    pushes.clear();
    options.writeURL();
    if (source === "start") {
      // the preset's parameters; the energy slider gets a range that holds them
      controls.setRange("energy", options.energyRange());
      const p = options.preset().params;
      controls.set({ touchdown_angle: p.touchdown_angle, stiffness: p.stiffness, energy: p.energy }, "preset");
    } else {
      schedule(0);
    }
  });
  $("reset").addEventListener("click", () => {
    pushes.clear();
    $("start-kind").value = "walking";
    $("ground-kind").value = "flat";
    $("ground-kind").dispatchEvent(new Event("change"));
    controls.setRange("energy", null);
    controls.set(controls.defaults(), "reset");
  });
  bindProjector();
  bindPlayback();
  bindViewerHold();
  // on the card: its plot div is swapped for the one drawn ahead (ahead.js)
  for (const key of FIGURES) $(key)?.closest(".panel").addEventListener("pointerenter", () => { if (settleTimer) settle(); });
  paceFrames();
  const optionProblems = options.fromURL();
  controls.setRange("energy", options.energyRange());
  const { values, problems } = paramsFromURL(controls);
  problems.push(...optionProblems);
  if (problems.length) state.notice = problems.join("; ");
  if (options.start() === "running") {  // the preset's parameters unless the URL names them
    const p = options.preset().params;
    const preset = { touchdown_angle: p.touchdown_angle, stiffness: p.stiffness, energy: p.energy };
    controls.set({ ...preset, ...values }, "url");
  } else {
    controls.set(values, "url");
  }
  addEventListener("pagehide", () => session.close());
}

main();
