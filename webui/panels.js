// The Plotly panels: draw the figures the server built, move a time cursor, seek on click.

export const FIGURES = ["fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9"];

const CONFIG = {
  responsive: true,
  displaylogo: false,
  modeBarButtonsToRemove: ["lasso2d", "select2d"],
};

export class Panels {
  /** onSeek(t) is called with a time (s) when a panel is clicked. */
  constructor(onSeek) {
    this.onSeek = onSeek;
    this.figures = {};
    this.cursor = null; // {t, x, y, dy} arrays of the run
    this.lastIndex = -1;
    this.bound = new Set();
    this.marks = {};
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
    const config = { ...CONFIG, toImageButtonOptions: { format: "png", filename: `walker-${key}`, scale: 2 } };
    await Plotly.react(el, fig.data, fig.layout, config);
    if (!this.bound.has(key)) {
      el.on("plotly_click", (ev) => this._click(key, ev));
      el.on("plotly_relayout", () => this._place(key, this._index()));
      el.on("plotly_afterplot", () => this._place(key, this._index()));
      this.bound.add(key);
    }
    this._place(key, this._index());
  }

  _index(t) {
    const c = this.cursor;
    if (!c || !c.t.length) return 0;
    if (t === undefined) t = this.time || 0;
    const dt = c.t.length > 1 ? c.t[1] - c.t[0] : 1;
    return Math.min(c.t.length - 1, Math.max(0, Math.round(t / dt)));
  }

  /** The cursor marks of a panel: DOM overlays (moving them costs no Plotly redraw). */
  _marks(key, n) {
    const el = document.getElementById(key);
    let marks = this.marks[key];
    if (!marks || marks.length !== n || !marks[0].isConnected) {
      for (const m of marks || []) m.remove();
      marks = [];
      for (let k = 0; k < n; k++) {
        const m = document.createElement("div");
        m.className = "cursor";
        el.appendChild(m);
        marks.push(m);
      }
      this.marks[key] = marks;
    }
    return marks;
  }

  _place(key, i) {
    const c = this.cursor;
    const el = document.getElementById(key);
    const fig = this.figures[key];
    const fl = el && el._fullLayout;
    if (!c || !fig || !fl) return;
    const spec = (fig.layout.meta && fig.layout.meta.cursor) || [];
    const t = this.time || 0;
    const marks = this._marks(key, spec.length);
    spec.forEach((s, k) => {
      const m = marks[k];
      if (s.kind === "phase") {
        const xa = fl.xaxis, ya = fl.yaxis;
        m.className = "cursor phase";
        m.style.left = `${xa._offset + xa.l2p(c.y[i])}px`;
        m.style.top = `${ya._offset + ya.l2p(c.dy[i])}px`;
      } else {
        const xa = fl[`xaxis${s.axis.slice(1)}`], ya = fl[`yaxis${s.axis.slice(1)}`];
        const x = s.kind === "position" ? c.x[i] : t;
        const px = xa.l2p(x);
        m.className = "cursor line";
        m.hidden = !(px >= 0 && px <= xa._length);
        m.style.left = `${xa._offset + px}px`;
        m.style.top = `${ya._offset}px`;
        m.style.height = `${ya._length}px`;
        m.dataset.x = String(x);
      }
      m.dataset.t = String(t);
    });
  }

  /** Move every panel's cursor to animation time t (s). */
  setTime(t) {
    this.time = t;
    const i = this._index(t);
    if (i === this.lastIndex) return;
    this.lastIndex = i;
    for (const key of Object.keys(this.figures)) this._place(key, i);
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
