// The next step, ahead: after an arrow key moves a slider, the page asks for the answer of the
// next step in the same direction and draws it, while idle, into hidden panels of the same
// size (Panels.prepare). When that key is pressed again, the panels are swapped in at once
// (Panels.swapIn) and the request that follows only loads the 3D scene. An answer is the same
// whichever way it is drawn; a step that was not predicted (another key, a drag, a typed
// value, another option) takes the ordinary path. Off with ?ahead=0 in the page URL.

import { requestJSON } from "./api.js";

const ARROWS = { ArrowLeft: -1, ArrowDown: -1, ArrowRight: 1, ArrowUp: 1 };

export class StepAhead {
  /** panels: the Panels; controls: the Controls; body(params): the request body of a run;
   *  path(): the /api/figures path for it (without a session: nothing but the answer). */
  constructor({ panels, controls, body, path }) {
    this.panels = panels;
    this.controls = controls;
    this.body = body;
    this.path = path;
    this.enabled = new URLSearchParams(location.search).get("ahead") !== "0";
    this.last = null; // {name, direction} of the last arrow-key step
    this.answer = null; // {token, res} fetched for the predicted step
    this.inflight = null;
    this.hits = 0;
  }

  /** A key went down on a slider: remember an arrow key's slider and direction. */
  keydown(event) {
    const direction = ARROWS[event.key];
    const input = event.target;
    const slider = direction && input.type === "range" ? input.id.replace(/-range$/, "") : null;
    this.last = slider && slider in this.controls.inputs ? { name: slider, direction } : null;
    if (!this.last) this.cancel();
  }

  /** The slider was moved some other way (a drag, a typed value, a preset): predict nothing. */
  forget() {
    this.last = null;
    this.cancel();
  }

  /** The parameters the same arrow key gives next (the browser's own stepUp / stepDown), or
   *  null at the end of the slider's range. */
  predict(params) {
    if (!this.last) return null;
    const { range, spec } = this.controls.inputs[this.last.name];
    const probe = range.cloneNode();
    probe.value = range.value;
    const before = probe.value;
    if (this.last.direction > 0) probe.stepUp(); else probe.stepDown();
    if (probe.value === before) return null;
    return { ...params, [this.last.name]: Number(probe.value) * spec.scale };
  }

  /** After a step's panels are on screen: fetch and draw the predicted next step. */
  async plan(params) {
    this.cancel();
    if (!this.enabled) return;
    const next = this.predict(params);
    if (!next) return;
    let body;
    try { body = this.body(next); } catch { return; }
    const token = JSON.stringify(body);
    const controller = (this.inflight = new AbortController());
    try {
      const res = await requestJSON(this.path(), { method: "POST", body, signal: controller.signal });
      if (this.inflight !== controller) return;
      this.answer = { token, res };
      await this.panels.prepare(token, res.figures, res.cursor);
    } catch {
      // a failed or aborted guess only means the ordinary path for that step
    } finally {
      if (this.inflight === controller) this.inflight = null;
    }
  }

  /** {res, all} if the answer for this request body was drawn ahead: its panels are now on
   *  screen (swapped in), `all` resolves when the panels off screen are drawn too. null
   *  otherwise. */
  take(body) {
    const answer = this.answer;
    if (!answer || answer.token !== JSON.stringify(body)) return null;
    this.answer = null;
    const swapped = this.panels.swapIn(answer.token);
    if (!swapped) return null;
    this.hits += 1;
    return { res: answer.res, all: swapped.all };
  }

  cancel() {
    if (this.inflight) this.inflight.abort();
    this.inflight = null;
    this.answer = null;
    this.panels.discardAhead();
  }
}
