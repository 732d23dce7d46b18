// The Plotly panels: draw the figures the server built (the panels on screen first, the others
// when the page is idle or scrolled into view), move a time cursor, seek on click.

export const FIGURES = ["fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9"];

const CONFIG = {
  responsive: false, // a ResizeObserver per panel resizes it (its card, not only the window)
  displaylogo: false,
  modeBarButtonsToRemove: ["lasso2d", "select2d"],
};
const PROJECTOR = { font: 17, line: 1.9, marker: 1.5 };
// The panels are always drawn interactive (hover, zoom, click to seek). Drawing them static
// while a slider moves (Plotly's staticPlot) saved about 4 ms a panel, but each switch of the
// config makes Plotly plot anew (about 75 ms a panel): the first step and the settle paid it.

/** The title of a figure, split into its name and the outcome note "(fell at t = ...)". */
export function splitTitle(text) {
  const m = /^(.*?)\s*(\((?:fell|reversed|event_limit|integration_failed|running)[^)]*\))\s*$/.exec(text || "");
  return m ? [m[1], m[2]] : [text || "", ""];
}

/** The figure as the dashboard draws it: its title moved to the card's heading (HTML, never
 *  cut off), its legend above the plot area, and in projector mode larger text and lines. */
export function dashboardFigure(fig, projector) {
  const layout = { ...fig.layout, title: { text: "" } };
  const margin = { ...(fig.layout.margin || {}) };
  const legend = layout.showlegend === false ? null : { ...(fig.layout.legend || {}) };
  margin.t = legend ? 24 : 10;
  if (legend) {
    Object.assign(legend, { orientation: "h", x: 0, xanchor: "left", y: 1.01, yanchor: "bottom",
                            bgcolor: "rgba(255,255,255,0)" });
  }
  layout.margin = margin;
  if (legend) layout.legend = legend;
  // Tick labels may overflow the plot's div (the card clips them): Plotly's default for linear
  // axes ("hide past div") measures every label on every redraw, a third of a panel's draw time.
  for (const key of Object.keys(layout)) {
    // and horizontal tick labels: "auto" angles measure every label to look for overlaps
    if (/^[xy]axis\d*$/.test(key)) layout[key] = { ticklabeloverflow: "allow", type: "linear", tickangle: 0, ...layout[key] };
  }
  if (!projector) return { data: fig.data, layout };
  const shown = projectorFigure({ data: fig.data, layout });
  shown.layout.margin.t = legend ? 30 : 12;
  return shown;
}

/** The figure in projector mode: larger text (its legend's too), margins grown to fit it,
 *  thicker lines and larger markers. Used by every plot of the page (panels, map, branches). */
export function projectorFigure(fig) {
  const layout = { ...fig.layout };
  const scale = PROJECTOR.font / ((layout.font && layout.font.size) || 12);
  layout.font = { ...(layout.font || {}), size: PROJECTOR.font };
  if (layout.legend) layout.legend = { ...layout.legend, font: { ...(layout.legend.font || {}), size: PROJECTOR.font - 2 } };
  const margin = { ...(layout.margin || {}) };
  margin.l = Math.round((margin.l || 60) * scale);
  margin.b = Math.round((margin.b || 44) * scale);
  layout.margin = margin;
  const data = fig.data.map((tr) => {
    const out = { ...tr };
    if (tr.line) out.line = { ...tr.line, width: (tr.line.width || 1.6) * PROJECTOR.line };
    if (tr.marker && tr.marker.size) out.marker = { ...tr.marker, size: tr.marker.size * PROJECTOR.marker };
    return out;
  });
  return { data, layout };
}

/** The figure as drawn on this page now: in projector mode (body.projector) `projectorFigure`. */
export function asShown(fig) {
  return document.body.classList.contains("projector") ? projectorFigure(fig) : fig;
}

export class Panels {
  /** onSeek(t) is called with a time (s) when a panel is clicked. */
  constructor(onSeek) {
    this.onSeek = onSeek;
    this.figures = {}; // key -> figure as the server sent it (drawn or waiting)
    this.drawn = {}; // key -> the figure object last drawn
    this.cursor = null; // {t, x, y, dy} arrays of the run
    this.lastIndex = -1;
    this.bound = new WeakSet(); // plot divs with our Plotly event handlers
    this.marks = new WeakMap(); // plot div -> its cursor marks
    this.configured = new WeakSet(); // plot divs Plotly has its config for
    // The next step drawn ahead (see prepare): key -> a hidden plot div over the panel's, drawn
    // with the figure a predicted step will show; swapIn() shows them at once.
    this.spares = {};
    this.ready = null; // {token, figures, cursor, keys}: what the spare divs hold
    this.projector = false;
    this.live = false; // a slider is moving: the panels off screen wait until it settles
    this.visible = new Set();
    this.waiting = new Set(); // keys whose latest figure is not drawn yet
    this.idleHandle = 0;
    this.allDone = null; // resolves when nothing waits
    // on screen = some of the plot inside the viewport (no margin: a panel just below the fold,
    // Figures 5, 6 and 8 at 1440 x 900, is drawn when idle, not before `rendered` advances)
    this.observer = new IntersectionObserver((entries) => this._seen(entries));
    this.resizer = new ResizeObserver((entries) => this._resized(entries));
    for (const key of FIGURES) {
      const el = document.getElementById(key);
      if (!el) continue;
      this.observer.observe(el);
      this.resizer.observe(el);
    }
  }

  /** Largest plot side on this page in device pixels (the server decimates to it). */
  pixels() {
    let px = 0;
    for (const key of FIGURES) {
      const el = document.getElementById(key);
      if (el) px = Math.max(px, el.clientWidth, el.clientHeight);
    }
    return Math.max(200, Math.min(4000, Math.ceil(px * (window.devicePixelRatio || 1))));
  }

  /** Draw every figure: resolves {visible, all}: two promises, the panels on screen drawn
   *  and every panel drawn. (Plotly.react keeps zoom thanks to uirevision.) */
  render(figures, cursor) {
    this.ready = null;
    this.cursor = cursor;
    this.lastIndex = -1;
    for (const key of FIGURES) {
      if (!figures[key]) continue;
      this.figures[key] = figures[key];
      this.waiting.add(key);
    }
    const now = FIGURES.filter((k) => this.waiting.has(k) && this.visible.has(k));
    const visible = Promise.all(now.map((k) => this._draw(k)));
    return { visible, all: visible.then(() => this._drainWhenIdle()) };
  }

  /** Draw one figure now (e.g. Figure 7 with the gaits). */
  async renderOne(key, fig) {
    this.figures[key] = fig;
    this.waiting.add(key);
    await this._draw(key);
  }

  /** Live (a slider moves): the panels off screen wait. Leaving it draws them, when idle. */
  setLive(on) {
    if (this.live === on) return;
    this.live = on;
    if (on) return;
    if (this.allDone && !this.idleHandle) this.idleHandle = requestIdleCallback(this._step, { timeout: 500 });
    this._drainWhenIdle();
  }

  setProjector(on) {
    if (this.projector === on) return;
    this.projector = on;
    this.ready = null;
    for (const key of Object.keys(this.figures)) this.waiting.add(key);
    for (const key of FIGURES) if (this.visible.has(key) && this.waiting.has(key)) this._draw(key);
    this._drainWhenIdle();
  }

  async _draw(key) {
    if (!this.waiting.has(key)) return;
    this.waiting.delete(key);
    const el = document.getElementById(key);
    const fig = this.figures[key];
    this._title(key, fig);
    await this._plot(el, key, fig);
    this.drawn[key] = fig;
    this._bind(el, key);
    this._place(key, this._index());
  }

  /** The card's heading: the figure's name, and its outcome note in red. */
  _title(key, fig) {
    const [name, note] = splitTitle(fig.layout.title && fig.layout.title.text);
    const title = document.getElementById(`${key}-title`);
    if (!title) return;
    title.textContent = name;
    if (note) {
      const span = document.createElement("span");
      span.className = "note";
      span.textContent = ` ${note}`;
      title.appendChild(span);
    }
  }

  /** Plotly.react into a plot div; the config goes along with the first draw only: comparing
   *  it again costs about 3 ms a panel. */
  _plot(el, key, fig) {
    const shown = dashboardFigure(fig, this.projector);
    if (this.configured.has(el)) return Plotly.react(el, shown.data, shown.layout);
    this.configured.add(el);
    const config = { ...CONFIG, toImageButtonOptions: { format: "png", filename: `walker-${key}`, scale: 2 } };
    return Plotly.react(el, shown.data, shown.layout, config);
  }

  _bind(el, key) {
    if (this.bound.has(el)) return;
    el.on("plotly_click", (ev) => this._click(key, ev));
    el.on("plotly_relayout", () => this._place(key, this._index()));
    el.on("plotly_afterplot", () => { if (el.id === key) this._place(key, this._index()); });
    this.bound.add(el);
  }

  /** Draw, ahead of a step the user is likely to take next, what it will show: the panels on
   *  screen into hidden plot divs of the same size.
   *  Resolves true when they are ready for swapIn(token); false if superseded (a render, a
   *  newer prepare, the projector) or nothing is on screen. */
  async prepare(token, figures, cursor) {
    const keys = FIGURES.filter((k) => this.visible.has(k) && figures[k] && document.getElementById(k));
    const job = (this.ready = { token, figures, cursor, keys, done: false });
    if (!keys.length) return false;
    for (const key of keys) {
      // when idle, or soon: a playing 3D view leaves the page hardly an idle moment
      await new Promise((resolve) => requestIdleCallback(resolve, { timeout: 50 }));
      if (this.ready !== job) return false;
      const front = document.getElementById(key);
      const spare = this._spare(key, front, figures[key]);
      if (!spare) { this.ready = null; return false; }
      await this._plot(spare, key, figures[key]);
      if (this.ready !== job) return false;
    }
    job.done = true;
    return true;
  }

  /** Forget what was drawn ahead (the prediction changed): a prepare under way stops. */
  discardAhead() {
    this.ready = null;
  }

  /** A panel changed size (a card heading wrapping onto a second line, a window resize): what
   *  was drawn ahead is drawn again at the new size. */
  _prepareAgain() {
    const job = this.ready;
    if (!job) return;
    this.ready = null;
    this.prepare(job.token, job.figures, job.cursor);
  }

  /** The place and size a panel's plot will have with fig's heading (a longer note can wrap
   *  the heading onto another line): the heading is set and put back within this task, so
   *  nothing of it is painted. */
  _placeWith(key, front, fig) {
    const title = document.getElementById(`${key}-title`);
    const shown = title ? Array.from(title.childNodes) : [];
    if (title) this._title(key, fig);
    const { width, height } = front.getBoundingClientRect();
    const place = { left: front.offsetLeft, top: front.offsetTop, width, height };
    if (title) title.replaceChildren(...shown);
    return place;
  }

  /** The hidden plot div over a panel's, sized as the panel's will be when it shows fig (null
   *  if the panel is hidden). */
  _spare(key, front, fig) {
    let spare = this.spares[key];
    if (!spare || !spare.isConnected) {
      spare = this.spares[key] = document.createElement("div");
      spare.className = "plot spare";
      spare.id = `${key}-ahead`;
      spare.setAttribute("aria-hidden", "true");
      front.parentNode.appendChild(spare);
    }
    const { left, top, width: w, height: h } = this._placeWith(key, front, fig);
    if (!w || !h) return null;
    Object.assign(spare.style, { left: `${left}px`, top: `${top}px`, width: `${w}px`, height: `${h}px` });
    if (spare._fullLayout && (Math.abs(spare._fullLayout.width - w) >= 1 || Math.abs(spare._fullLayout.height - h) >= 1)) {
      Plotly.purge(spare); // drawn at another size: plot it anew at this one
      this.configured.delete(spare);
    }
    return spare;
  }

  /** Show the panels prepare(token) drew, at once: each spare div takes its panel's place (and
   *  id), the panel's div becomes the spare. Returns {all}: a promise that resolves when the
   *  panels off screen are drawn too; null (nothing changed) unless all are ready. */
  swapIn(token) {
    const job = this.ready;
    if (!job || !job.done || job.token !== token) return null;
    this.ready = null;
    for (const key of job.keys) this._title(key, job.figures[key]); // before sizes are compared
    for (const key of job.keys) {
      const front = document.getElementById(key), spare = this.spares[key];
      const size = front && front.getBoundingClientRect();
      if (!front || !spare || !spare._fullLayout || Math.abs(size.width - spare._fullLayout.width) >= 1
          || Math.abs(size.height - spare._fullLayout.height) >= 1) {
        for (const k of job.keys) if (this.drawn[k]) this._title(k, this.drawn[k]);
        return null;
      }
    }
    this.cursor = job.cursor;
    this.lastIndex = -1;
    for (const key of FIGURES) {
      if (!job.figures[key]) continue;
      this.figures[key] = job.figures[key];
      this.waiting.add(key);
    }
    for (const key of job.keys) {
      const front = document.getElementById(key), spare = this.spares[key];
      for (const prop of ["left", "top", "width", "height"]) spare.style.removeProperty(prop);
      spare.className = front.className;
      spare.removeAttribute("aria-hidden");
      front.id = `${key}-ahead`;
      spare.id = key;
      front.replaceWith(spare);
      front.className = "plot spare";
      front.setAttribute("aria-hidden", "true");
      spare.parentNode.appendChild(front);
      this.spares[key] = front;
      for (const obs of [this.observer, this.resizer]) { obs.unobserve(front); obs.observe(spare); }
      this.waiting.delete(key);
      this.drawn[key] = job.figures[key];
      this._bind(spare, key);
      this._place(key, this._index());
    }
    return { all: this._drainWhenIdle() };
  }

  /** Draw the waiting panels one per idle period; resolves when none waits. While live (a
   *  slider moves) the panels off screen wait until it settles: drawing one (15-30 ms) when
   *  the next step's answer arrives would delay the panels on screen. */
  _drainWhenIdle() {
    if (!this.waiting.size) return Promise.resolve();
    if (!this.allDone) {
      this.allDone = new Promise((resolve) => { this._resolveAll = resolve; });
      this._step = async () => {
        this.idleHandle = 0;
        if (this.live) return; // setLive(false) calls _step again
        const key = FIGURES.find((k) => this.waiting.has(k));
        if (key) await this._draw(key);
        if (this.waiting.size) {
          this.idleHandle = requestIdleCallback(this._step, { timeout: 500 });
        } else {
          const done = this._resolveAll;
          this.allDone = null;
          done();
        }
      };
      this.idleHandle = requestIdleCallback(this._step, { timeout: 500 });
    }
    return this.allDone;
  }

  _seen(entries) {
    for (const e of entries) {
      const key = e.target.id;
      if (e.isIntersecting) {
        this.visible.add(key);
        if (this.waiting.has(key)) this._draw(key);
        else this._place(key, this._index());
      } else {
        this.visible.delete(key);
      }
    }
  }

  _resized(entries) {
    for (const e of entries) {
      const el = e.target;
      if (!this.drawn[el.id] || !el._fullLayout) continue;
      const { width, height } = e.contentRect;
      if (Math.abs(width - el._fullLayout.width) < 1 && Math.abs(height - el._fullLayout.height) < 1) continue;
      this._prepareAgain(); // drawn ahead at the old size
      Plotly.Plots.resize(el);
    }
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
    let marks = this.marks.get(el);
    if (!marks || marks.length !== n || !marks.every((m) => m.parentNode === el)) {
      for (const m of marks || []) m.remove();
      marks = [];
      for (let k = 0; k < n; k++) {
        const m = document.createElement("div");
        m.className = "cursor";
        el.appendChild(m);
        marks.push(m);
      }
      this.marks.set(el, marks);
    }
    return marks;
  }

  _place(key, i) {
    const c = this.cursor;
    const el = document.getElementById(key);
    const fig = this.drawn[key];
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
    for (const key of Object.keys(this.drawn)) this._place(key, i);
  }

  _click(key, ev) {
    const pt = ev.points && ev.points[0];
    if (!pt) return;
    const spec = (this.drawn[key].layout.meta || {}).cursor || [];
    const axis = pt.xaxis ? pt.xaxis._id : "x";
    const kind = (spec.find((s) => s.axis === axis) || spec[0] || {}).kind;
    let t = null;
    if (typeof pt.customdata === "number") t = pt.customdata;
    else if (kind === "time" && typeof pt.x === "number") t = pt.x;
    if (t !== null && Number.isFinite(t)) this.onSeek(t);
  }
}
