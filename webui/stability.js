// The stability-map panel: computed on demand by /api/stability-maps (with progress), drawn by
// GET /api/figures/stability-map/{job id}, the job id cached per request;
// a click on a cell sets the touchdown angle and stiffness sliders.

import { requestJSON } from "./api.js";

function parseAxis(text, name, unitScale, unit) {
  const parts = String(text).split(":").map((p) => Number(p.trim()));
  if (parts.length !== 3 || parts.some((p) => !Number.isFinite(p)) || !Number.isInteger(parts[2])
      || parts[2] < 2 || parts[2] > 200 || parts[0] >= parts[1]) {
    throw new Error(`${name}: write start:stop:cells with start < stop and 2 <= cells <= 200 (${unit}), got "${text}"`);
  }
  return { start: parts[0] * unitScale, stop: parts[1] * unitScale, num: parts[2] };
}

export class StabilityMap {
  /** onPick({touchdown_angle, stiffness}) when a cell is clicked; onError(text). */
  constructor({ onPick, onError }) {
    this.onPick = onPick;
    this.onError = onError;
    this.cache = new Map(); // request JSON -> finished job id
    this.el = document.getElementById("stability-map");
    this.progress = document.getElementById("map-progress");
    this.status = document.getElementById("map-status");
    this.button = document.getElementById("map-compute");
    this.marker = null;
    this.shown = null;
    this.running = null;
    this.button.addEventListener("click", () => this.compute(this.params));
  }

  /** Remember the current parameters and move the marker there. */
  setParams(params) {
    this.params = params;
    this.marker = [params.touchdown_angle, params.stiffness / 1000];
    if (this.el.data) {
      const i = this.el.data.findIndex((tr) => tr.name === "current parameters");
      if (i >= 0) Plotly.restyle(this.el, { x: [[this.marker[0]]], y: [[this.marker[1]]] }, [i]);
    }
    const stale = this.shown && this.shown.energy !== params.energy;
    this.status.textContent = stale ? `map shown is for E = ${this.shown.energy} J; press compute for E = ${params.energy} J` : this.status.textContent;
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

  async compute(params) {
    let body;
    try { body = this.request(params); } catch (err) { this.onError(err.message); return; }
    const key = JSON.stringify(body);
    this.running = key;
    try {
      let jobId = this.cache.get(key);
      if (!jobId) {
        this.progress.hidden = false;
        this.progress.value = 0;
        this.status.textContent = "starting...";
        let job = await requestJSON("/api/stability-maps", { method: "POST", body });
        while (job.status === "queued" || job.status === "running") {
          if (this.running !== key) return;
          this.progress.value = job.total ? job.done / job.total : 0;
          this.status.textContent = `${job.done} of ${job.total} cells`;
          await new Promise((r) => setTimeout(r, 250));
          job = await requestJSON(`/api/stability-maps/${job.id}`);
        }
        if (job.status !== "finished") throw new Error(`stability map ${job.status}: ${job.error || "no result"}`);
        jobId = job.id;
        this.cache.set(key, jobId);
      }
      const m = this.marker || [params.touchdown_angle, params.stiffness / 1000];
      // the figure of the finished job, by its id (the map itself is never posted back)
      let fig;
      try {
        fig = await requestJSON(`/api/figures/stability-map/${encodeURIComponent(jobId)}?marker_x=${m[0]}&marker_y=${m[1]}`);
      } catch (err) {
        this.cache.delete(key); // expired on the server: computed again on the next press
        throw err;
      }
      await Plotly.react(this.el, fig.data, fig.layout, { responsive: true, displaylogo: false,
        toImageButtonOptions: { format: "png", filename: "walker-stability-map", scale: 2 } });
      if (!this.el._walkerBound) {
        this.el.on("plotly_click", (ev) => this._click(ev));
        this.el._walkerBound = true;
      }
      this.shown = { energy: body.energy };
      const meta = fig.layout.meta || {};
      this.status.textContent = `E = ${body.energy} J: ${meta.stable_cells} of ${meta.cells} cells stable. Click a cell to walk there.`;
    } catch (err) {
      this.status.textContent = "";
      this.onError(err.message);
    } finally {
      this.progress.hidden = true;
    }
  }

  _click(ev) {
    const pt = ev.points && ev.points[0];
    if (!pt || typeof pt.x !== "number" || typeof pt.y !== "number") return;
    this.onPick({ touchdown_angle: pt.x, stiffness: pt.y * 1000 });
  }
}
