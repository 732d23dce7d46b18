// The stability-map panel: computed on demand by /api/stability-maps jobs (with progress), drawn
// by GET /api/figures/stability-map/{job id}. Progressive: a coarse grid over the same axes
// (about COARSE_CELLS cells, a small job of its own) is drawn first, then the full
// grid replaces it. Each POST answers this tab's own ticket as the job's id (an identical request
// of another tab shares the computation, never the ticket). Finished tickets are cached per
// request; a newer compute stops the older one and withdraws its tickets (DELETE: the server
// cancels a map only when no other tab holds a ticket of it); a click on a cell sets the
// touchdown angle and stiffness sliders.

import { requestJSON } from "./api.js";
import { asShown } from "./panels.js";

export const COARSE_FACTOR = 4; // the first picture: at most 1/4 of the cells along each axis,
const COARSE_CELLS = 150; // and fewer along both on a fine grid, to about this many cells
const COARSE_MIN_CELLS = 150; // a grid this small is computed at once (a coarse job of it would be a few cells)
const POLL_MS = 200;

function parseAxis(text, name, unitScale, unit) {
  const parts = String(text).split(":").map((p) => Number(p.trim()));
  if (parts.length !== 3 || parts.some((p) => !Number.isFinite(p)) || !Number.isInteger(parts[2])
      || parts[2] < 2 || parts[2] > 200 || parts[0] >= parts[1]) {
    throw new Error(`${name}: write start:stop:cells with start < stop and 2 <= cells <= 200 (${unit}), got "${text}"`);
  }
  return { start: parts[0] * unitScale, stop: parts[1] * unitScale, num: parts[2] };
}

const grid = (body) => `${body.touchdown_angles.num} x ${body.stiffnesses.num}`;
const cells = (body) => body.touchdown_angles.num * body.stiffnesses.num;

/** The coarse request over the same axes, or null when the grid is small enough as it is. */
export function coarseRequest(body) {
  if (cells(body) < COARSE_MIN_CELLS) return null;
  const factor = Math.max(COARSE_FACTOR, Math.ceil(Math.sqrt(cells(body) / COARSE_CELLS)));
  const thin = (axis) => ({ ...axis, num: Math.max(2, Math.ceil(axis.num / factor)) });
  return { ...body, touchdown_angles: thin(body.touchdown_angles), stiffnesses: thin(body.stiffnesses) };
}

const cancelJob = (id) => requestJSON(`/api/stability-maps/${encodeURIComponent(id)}`, { method: "DELETE" }).catch(() => {});

const sleep = (ms, signal) => new Promise((resolve, reject) => {
  const stop = () => { clearTimeout(t); reject(new DOMException("stopped", "AbortError")); };
  const t = setTimeout(() => { signal.removeEventListener("abort", stop); resolve(); }, ms);
  signal.addEventListener("abort", stop, { once: true });
});

export class StabilityMap {
  /** onPick({touchdown_angle, stiffness}) when a cell is clicked; onError(text). */
  constructor({ onPick, onError }) {
    this.onPick = onPick;
    this.onError = onError;
    this.cache = new Map(); // request JSON -> ticket (id) of its finished job
    this.el = document.getElementById("stability-map");
    this.progress = document.getElementById("map-progress");
    this.status = document.getElementById("map-status");
    this.button = document.getElementById("map-compute");
    this.marker = null;
    this.shown = null;
    this.run = null; // the compute in progress: {key, controller, owned: Set of its unfinished tickets}
    this.button.addEventListener("click", () => this.compute(this.params));
  }

  /** Draw the last map again as the page shows figures now (projector mode or not). */
  redraw() {
    if (this.fig) this._react(this.fig);
  }

  _react(fig) {
    const shown = asShown(fig);
    return Plotly.react(this.el, shown.data, shown.layout, { responsive: true, displaylogo: false,
      toImageButtonOptions: { format: "png", filename: "walker-stability-map", scale: 2 } });
  }

  /** Remember the current parameters and move the marker there. */
  setParams(params) {
    this.params = params;
    this.marker = [params.touchdown_angle, params.stiffness / 1000];
    if (this.el.data) {
      const i = this.el.data.findIndex((tr) => tr.name === "current parameters");
      if (i >= 0) Plotly.restyle(this.el, { x: [[this.marker[0]]], y: [[this.marker[1]]] }, [i]);
    }
    if (!this.shown || this.run) return;
    const stale = this.shown.energy !== params.energy;
    this.status.textContent = stale ? `map shown is for E = ${this.shown.energy} J; press compute for E = ${params.energy} J` : this.shown.status;
  }

  request(params) {
    return {
      kind: "angle_stiffness",
      energy: params.energy,
      gaits: document.getElementById("map-gaits").value,
      touchdown_angles: parseAxis(document.getElementById("map-angles").value, "map angles", 1, "deg"),
      stiffnesses: parseAxis(document.getElementById("map-stiffness").value, "map stiffness", 1000, "kN/m"),
    };
  }

  /** Stop the compute in progress: its polling ends, and its tickets of unfinished jobs are withdrawn. */
  stop() {
    const run = this.run;
    if (!run) return;
    this.run = null;
    run.controller.abort();
    for (const id of run.owned) cancelJob(id);
  }

  /** Throws AbortError when `run` is no longer the compute in progress. */
  _alive(run) {
    if (this.run !== run) throw new DOMException("stopped", "AbortError");
  }

  async compute(params) {
    let fine;
    try { fine = this.request(params); } catch (err) { this.onError(err.message); return; }
    const key = JSON.stringify(fine);
    if (this.run && this.run.key === key) return; // this very map is being computed
    this.stop();
    const run = (this.run = { key, controller: new AbortController(), owned: new Set() });
    this.el.dataset.grids = "";
    try {
      const coarse = this.cache.has(key) ? null : coarseRequest(fine);
      let prefix = "";
      if (coarse) {
        const id = await this._job(run, coarse, `computing a first coarse ${grid(coarse)} picture`);
        await this._draw(run, id, coarse, "coarse");
        prefix = `coarse ${grid(coarse)} shown; `;
        this.status.textContent = `${prefix}computing ${grid(fine)}: 0 %`;
      }
      const id = await this._job(run, fine, `${prefix}computing ${grid(fine)}`);
      const fig = await this._draw(run, id, fine, "fine");
      const meta = fig.layout.meta || {};
      this.shown.status = `E = ${fine.energy} J: ${meta.stable_cells} of ${meta.cells} cells stable (${grid(fine)}). Click a cell to walk there.`;
      this.status.textContent = this.shown.status;
    } catch (err) {
      if (err.name === "AbortError") return; // a newer compute took over
      this.status.textContent = "";
      this.onError(err.message);
    } finally {
      if (this.run === run) {
        this.run = null;
        this.progress.hidden = true;
      }
    }
  }

  /** The ticket (id) of the finished job of `body` (cached, or posted and polled to the end). */
  async _job(run, body, what) {
    const key = JSON.stringify(body);
    const cached = this.cache.get(key);
    if (cached) return cached;
    const signal = run.controller.signal;
    this.progress.hidden = false;
    this.progress.value = 0;
    this.status.textContent = `${what}: starting...`;
    // not aborted half-way (the ticket would be lost): a ticket posted for a stopped run is withdrawn
    let job = await requestJSON("/api/stability-maps", { method: "POST", body });
    run.owned.add(job.id); // this tab's own ticket (200 or 202): withdrawing it stops no other tab's map
    if (this.run !== run) {
      cancelJob(job.id);
      this._alive(run);
    }
    for (let lost = 0; job.status === "queued" || job.status === "running";) {
      this._alive(run);
      this.progress.value = job.total ? job.done / job.total : 0;
      this.status.textContent = `${what}: ${Math.floor((100 * job.done) / Math.max(1, job.total))} %`;
      await sleep(POLL_MS, signal);
      let code = 0;
      try {
        job = await requestJSON(`/api/stability-maps/${encodeURIComponent(job.id)}`, { signal, onStatus: (s) => { code = s; } });
      } catch (err) {
        if (code !== 404 || lost++) throw err;
        // expired on the server (dropped from its cache, or the server restarted): post it again
        job = await requestJSON("/api/stability-maps", { method: "POST", body, signal });
        run.owned.add(job.id);
      }
    }
    run.owned.delete(job.id);
    if (job.status !== "finished") throw new Error(`stability map ${job.status}: ${job.error || "no result"}`);
    this.cache.set(key, job.id);
    this.progress.value = 1;
    return job.id;
  }

  /** Draw the figure of finished job `id` (the map itself is never posted back). */
  async _draw(run, id, body, stage) {
    const key = JSON.stringify(body);
    const m = this.marker || [body.touchdown_angles.start, body.stiffnesses.start / 1000];
    let fig;
    try {
      fig = await requestJSON(`/api/figures/stability-map/${encodeURIComponent(id)}?marker_x=${m[0]}&marker_y=${m[1]}`,
        { signal: run.controller.signal });
    } catch (err) {
      if (err.name !== "AbortError") this.cache.delete(key); // expired on the server: computed again next time
      throw err;
    }
    this._alive(run);
    this.fig = fig;
    await this._react(fig);
    if (!this.el._walkerBound) {
      this.el.on("plotly_click", (ev) => this._click(ev));
      this.el._walkerBound = true;
    }
    this.shown = { energy: body.energy, status: this.status.textContent };
    // observable for tests and curious readers: the grids drawn by the latest compute, in order
    const size = `${body.touchdown_angles.num}x${body.stiffnesses.num}`;
    this.el.dataset.grids = `${this.el.dataset.grids || ""} ${size}`.trim();
    this.el.dataset.stage = stage;
    return fig;
  }

  _click(ev) {
    const pt = ev.points && ev.points[0];
    if (!pt || typeof pt.x !== "number" || typeof pt.y !== "number") return;
    this.onPick({ touchdown_angle: pt.x, stiffness: pt.y * 1000 });
  }
}
