// The Plotly panels: draw the figures the server built, move a time cursor, seek on click.

export const FIGURES = ["fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9"];

const CONFIG = {
  responsive: true,
  displaylogo: false,
  modeBarButtonsToRemove: ["lasso2d", "select2d"],
};

const CURSOR_STYLE = { color: "rgba(31,119,180,0.85)", width: 1.5, dash: "dot" };

export class Panels {
  /** onSeek(t) is called with a time (s) when a panel is clicked. */
  constructor(onSeek) {
    this.onSeek = onSeek;
    this.figures = {};
    this.cursor = null; // {t, x, y, dy} arrays of the run
    this.lastIndex = -1;
    this.bound = new Set();
  }

  /** Draw every figure (Plotly.react keeps zoom thanks to uirevision). */
  async render(figures, cursor) {
    this.cursor = cursor;
    this.lastIndex = -1;
    const jobs = [];
    for (const key of FIGURES) {
      if (figures[key]) jobs.push(this.renderOne(key, figures[key]));
    }
    await Promise.all(jobs);
  }

  async renderOne(key, fig) {
    const el = document.getElementById(key);
    this.figures[key] = fig;
    const layout = { ...fig.layout, shapes: this._cursorShapes(fig, this._index()) };
    const config = { ...CONFIG, toImageButtonOptions: { format: "png", filename: `walker-${key}`, scale: 2 } };
    await Plotly.react(el, fig.data, layout, config);
    if (!this.bound.has(key)) {
      el.on("plotly_click", (ev) => this._click(key, ev));
      this.bound.add(key);
    }
  }

  _index(t) {
    const c = this.cursor;
    if (!c || !c.t.length) return 0;
    if (t === undefined) t = this.time || 0;
    const dt = c.t.length > 1 ? c.t[1] - c.t[0] : 1;
    return Math.min(c.t.length - 1, Math.max(0, Math.round(t / dt)));
  }

  _cursorShapes(fig, i) {
    const c = this.cursor;
    const spec = (fig.layout.meta && fig.layout.meta.cursor) || [];
    if (!c) return [];
    const t = this.time || 0;
    const shapes = [];
    for (const s of spec) {
      if (s.kind === "phase") {
        shapes.push({
          type: "circle", xref: "x", yref: "y", xsizemode: "pixel", ysizemode: "pixel",
          xanchor: c.y[i], yanchor: c.dy[i], x0: -6, x1: 6, y0: -6, y1: 6,
          line: { color: "#1f77b4", width: 2 }, fillcolor: "rgba(31,119,180,0.35)",
        });
        continue;
      }
      const x = s.kind === "position" ? c.x[i] : t;
      const yref = `y${s.axis.slice(1)} domain`;
      shapes.push({ type: "line", xref: s.axis, yref, x0: x, x1: x, y0: 0, y1: 1, line: CURSOR_STYLE });
    }
    return shapes;
  }

  /** Move every panel's cursor to animation time t (s). */
  setTime(t) {
    this.time = t;
    const i = this._index(t);
    if (i === this.lastIndex) return;
    this.lastIndex = i;
    for (const [key, fig] of Object.entries(this.figures)) {
      const el = document.getElementById(key);
      if (el && el.data) Plotly.relayout(el, { shapes: this._cursorShapes(fig, i) });
    }
  }

  _click(key, ev) {
    const pt = ev.points && ev.points[0];
    if (!pt) return;
    const spec = (this.figures[key].layout.meta || {}).cursor || [];
    const axis = pt.xaxis ? pt.xaxis._id : "x";
    const kind = (spec.find((s) => s.axis === axis) || spec[0] || {}).kind;
    let t = null;
    if (typeof pt.customdata === "number") t = pt.customdata;
    else if (kind === "time" && typeof pt.x === "number") t = pt.x;
    if (t !== null && Number.isFinite(t)) this.onSeek(t);
  }
}
