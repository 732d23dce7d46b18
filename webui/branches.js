// The gait-branches panel: the bifurcation diagram of the walking gaits along one parameter
// (touchdown angle, stiffness or energy) at the other current parameters, drawn by the server
// (POST /api/figures/branches, the same figure as `walker branches` and `walker report`). The
// current value is a dotted line that follows the sliders without recomputing; when the other
// parameters move the status says the diagram is for the old ones. A click on a branch sets
// that parameter's slider.

import { requestJSON } from "./api.js";
import { asShown } from "./panels.js";

/** The parameters a diagram can follow: label, shown unit, SI / shown, default range (shown). */
export const AXES = {
  touchdown_angle: {
    label: "touchdown angle", symbol: "alpha", unit: "deg", scale: 1,
    range: (v) => (v >= 60 && v <= 80 ? [60, 80] : [Math.max(1, Math.round(v - 10)), Math.min(89, Math.round(v + 10))]),
  },
  stiffness: {
    // k/2 .. 2k on a 0.5 kN/m grid, inside it: high / low <= 4, the API's limit
    label: "stiffness", symbol: "k", unit: "kN/m", scale: 1000,
    range: (v) => [Math.max(0.5, Math.ceil(v)) / 2, Math.floor(4 * v) / 2],
  },
  energy: {
    // the energy slider's walking range (E below ~780 J leaves no room for a walking step)
    label: "energy", symbol: "E", unit: "J", scale: 1,
    range: (v) => (v >= 780 && v <= 900 ? [780, 900] : [Math.round(v - 60), Math.round(v + 60)]),
  },
};
const NAMES = { fold: "F", period_doubling: "PD", neimark_sacker: "NS", symmetry_breaking: "SB", branch_point: "BP" };
const MARKER = "current value"; // the name of the marker's shape in the figure
const shown = (name, si) => +(si / AXES[name].scale).toPrecision(6);
const others = (parameter, p) => Object.keys(AXES).filter((n) => n !== parameter)
  .map((n) => `${AXES[n].symbol} = ${shown(n, p[n])} ${AXES[n].unit}`).join(", ");

export class GaitBranches {
  /** onPick({name: SI value}) when a branch is clicked; onError(text). */
  constructor({ onPick, onError }) {
    this.onPick = onPick;
    this.onError = onError;
    const $ = (id) => document.getElementById(id);
    this.el = $("branches-plot");
    this.parameter = $("branches-parameter");
    this.range = $("branches-range");
    this.unit = $("branches-unit");
    this.quantity = $("branches-quantity");
    this.periodTwo = $("branches-period-two");
    this.progress = $("branches-progress");
    this.status = $("branches-status");
    this.params = null;
    this.shown = null; // {request, status} of the diagram on screen
    this.edited = false; // the range was typed by the user (else it follows the current value)
    this.inflight = null;
    this.parameter.addEventListener("change", () => { this.edited = false; this._defaultRange(); });
    this.range.addEventListener("input", () => { this.edited = true; });
    this.quantity.addEventListener("change", () => { if (this.shown) this._fetch(this.shown.request, this.shown.what); });
    $("branches-compute").addEventListener("click", () => this.compute());
  }

  /** Draw the last diagram again as the page shows figures now (projector mode or not). */
  redraw() {
    if (!this.fig) return undefined;
    const shown = asShown(this.fig);
    return Plotly.react(this.el, shown.data, shown.layout, { responsive: true, displaylogo: false,
      toImageButtonOptions: { format: "png", filename: this.filename, scale: 2 } });
  }

  /** The current slider values (SI): the marker moves; the status says when the diagram is old. */
  setParams(params) {
    this.params = params;
    if (!this.edited) this._defaultRange();
    if (!this.shown) return;
    const req = this.shown.request;
    const v = shown(req.parameter, params[req.parameter]);
    const shapes = (this.el.layout && this.el.layout.shapes) || [];
    const i = shapes.findIndex((s) => s.name === MARKER);
    if (i >= 0 && shapes[i].x0 !== v) Plotly.relayout(this.el, { [`shapes[${i}].x0`]: v, [`shapes[${i}].x1`]: v });
    if (this.inflight) return;
    const now = others(req.parameter, params), then = others(req.parameter, req);
    const outside = params[req.parameter] < req.low || params[req.parameter] > req.high;
    this.status.textContent = now !== then
      ? `diagram shown is for ${then}; press Compute for ${now}`
      : (outside ? `the current ${AXES[req.parameter].label} is outside the diagram; ` : "") + this.shown.status;
  }

  _defaultRange() {
    const name = this.parameter.value, axis = AXES[name];
    this.unit.textContent = axis.unit;
    this.range.setAttribute("aria-label", `range of the ${axis.label}, low:high in ${axis.unit}`);
    if (this.params) this.range.value = axis.range(shown(name, this.params[name])).join(":");
  }

  /** The BranchesRequest for the current sliders and range (throws an Error naming the field). */
  request() {
    const name = this.parameter.value, axis = AXES[name];
    const parts = this.range.value.split(":").map((s) => Number(s.trim()));
    if (parts.length !== 2 || !parts.every(Number.isFinite) || !(parts[0] < parts[1]) || this.range.value.trim() === "") {
      throw new Error(`branches range: write low:high with low < high (${axis.unit}), got "${this.range.value}"`);
    }
    const p = this.params;
    return { touchdown_angle: p.touchdown_angle, stiffness: p.stiffness, energy: p.energy, parameter: name,
             low: parts[0] * axis.scale, high: parts[1] * axis.scale, period_two: this.periodTwo.checked };
  }

  compute() {
    let req;
    try { req = this.request(); } catch (err) { this.onError(err.message); return; }
    const axis = AXES[req.parameter];
    const what = `along ${axis.label} ${shown(req.parameter, req.low)}-${shown(req.parameter, req.high)} ${axis.unit} at ${others(req.parameter, req)}`;
    this._fetch(req, what);
  }

  async _fetch(req, what) {
    if (this.inflight) this.inflight.controller.abort(); // the newer press wins
    const run = (this.inflight = { controller: new AbortController() });
    const t0 = performance.now();
    const tick = () => { this.status.textContent = `computing the gait branches ${what}: ${((performance.now() - t0) / 1000).toFixed(0)} s`; };
    tick();
    const timer = setInterval(tick, 500);
    this.progress.hidden = false;
    this.el.dataset.state = "computing";
    try {
      const marker = this.params[req.parameter];
      const fig = await requestJSON(`/api/figures/branches?quantity=${this.quantity.value}&marker=${marker}`,
        { method: "POST", body: req, signal: run.controller.signal });
      if (this.inflight !== run) return;
      // a zoom is kept while the same diagram is redrawn, not onto another parameter or range
      fig.layout.uirevision = `${req.parameter} ${req.low} ${req.high} ${this.quantity.value}`;
      this.fig = fig;
      this.filename = `walker-branches-${req.parameter}`;
      await this.redraw();
      if (!this.el._walkerBound) {
        this.el.on("plotly_click", (ev) => this._click(ev));
        this.el._walkerBound = true;
      }
      const meta = fig.layout.meta || {};
      const bifs = (meta.bifurcations || []).slice().sort((a, b) => a.value - b.value).map((b) => `${NAMES[b.kind] || b.kind} ${+b.value.toFixed(4)}`);
      const n = meta.branches || 0;
      const seconds = ((performance.now() - t0) / 1000).toFixed(1);
      this.shown = {
        request: req, what,
        status: n === 0 ? `no walking gait branch ${what} (${seconds} s).`
          : `${n} branch${n === 1 ? "" : "es"} ${what}; bifurcations: ${bifs.join(", ") || "none"} (${seconds} s). Click a branch to set the ${AXES[req.parameter].label}.`,
      };
      this.el.dataset.state = "shown";
      this.inflight = null;
      this.setParams(this.params);
    } catch (err) {
      if (err.name === "AbortError") return;
      this.el.dataset.state = "failed";
      this.status.textContent = "";
      this.onError(err.message);
    } finally {
      clearInterval(timer);
      if (this.inflight === run) this.inflight = null;
      if (!this.inflight) this.progress.hidden = true;
    }
  }

  _click(ev) {
    const pt = ev.points && ev.points[0];
    if (!pt || typeof pt.x !== "number" || !this.shown) return;
    const name = this.shown.request.parameter;
    const slider = document.getElementById(`${name}-range`);
    const v = pt.x * AXES[name].scale;
    if (slider && (pt.x < Number(slider.min) || pt.x > Number(slider.max))) {
      this.onError(`${name}: ${pt.x} ${AXES[name].unit} is outside the slider's range ${slider.min}-${slider.max} ${AXES[name].unit}`);
      return;
    }
    this.onPick({ [name]: v });
  }
}
