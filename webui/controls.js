// The parameter sliders (with numeric boxes) and the URL that holds the parameters.

/** The sliders, in page order: field name, label, display scale (SI value / scale = shown). */
/** `spoken`: the unit as a screen reader says it. */
export const SLIDERS = [
  { name: "touchdown_angle", label: "Touchdown angle", scale: 1, unit: "deg", spoken: "degrees", digits: 1 },
  { name: "stiffness", label: "Stiffness", scale: 1000, unit: "kN/m", spoken: "kilonewtons per metre", digits: 2 },
  { name: "energy", label: "System energy", scale: 1, unit: "J", spoken: "joules", digits: 1 },
  { name: "duration", label: "Duration", scale: 1, unit: "s", spoken: "seconds", digits: 0 },
];

export class Controls {
  /** fields: /api/defaults `fields`; onChange(params, source) is called on every user change. */
  constructor(container, fields, onChange) {
    this.fields = fields;
    this.onChange = onChange;
    this.values = {};
    this.inputs = {};
    for (const s of SLIDERS) {
      const f = fields[s.name];
      const wrap = document.createElement("div");
      wrap.className = "slider";
      wrap.innerHTML = `
        <label for="${s.name}-number"><span id="${s.name}-label">${s.label}</span>
          <span><input type="number" id="${s.name}-number" name="${s.name}"
            aria-label="${s.label} in ${s.spoken}" aria-describedby="${s.name}-error"><span class="unit" aria-hidden="true">${s.unit}</span></span>
        </label>
        <input type="range" id="${s.name}-range" aria-label="${s.label} in ${s.spoken}">
        <div class="error" id="${s.name}-error" role="alert" hidden></div>`;
      container.appendChild(wrap);
      const range = wrap.querySelector("input[type=range]");
      const number = wrap.querySelector("input[type=number]");
      const error = wrap.querySelector(".error");
      for (const el of [range, number]) {
        el.min = f.min / s.scale;
        el.max = f.max / s.scale;
        el.step = f.step / s.scale;
      }
      this.inputs[s.name] = { range, number, error, spec: s, field: f };
      range.addEventListener("input", () => this._fromUser(s.name, Number(range.value), "slider"));
      number.addEventListener("change", () => this._fromUser(s.name, number.value, "number"));
      this._show(s.name, f.value);
    }
  }

  /** Check a shown value; returns the SI value or throws an Error naming the field and range. */
  check(name, shown) {
    const { spec, field } = this.inputs[name];
    const lo = field.min / spec.scale, hi = field.max / spec.scale;
    const v = typeof shown === "number" ? shown : Number(String(shown).trim());
    if (String(shown).trim() === "" || !Number.isFinite(v) || v < lo || v > hi) {
      throw new Error(`${name}: ${JSON.stringify(String(shown))} is not allowed; ${spec.label.toLowerCase()} must be a number from ${lo} to ${hi} ${spec.unit}`);
    }
    return v * spec.scale;
  }

  _fromUser(name, shown, source) {
    const { error, number } = this.inputs[name];
    try {
      const si = this.check(name, shown);
      error.hidden = true;
      number.classList.remove("invalid");
      this._show(name, si, source);
      this.onChange(this.params(), source);
    } catch (err) {
      error.textContent = err.message;
      error.hidden = false;
      number.classList.add("invalid");
    }
  }

  _show(name, si, source) {
    const { range, number, spec } = this.inputs[name];
    this.values[name] = si;
    if (source !== "slider") range.value = si / spec.scale;
    range.setAttribute("aria-valuetext", `${+(si / spec.scale).toFixed(spec.digits + 2)} ${spec.spoken}`);
    if (source !== "number") number.value = +(si / spec.scale).toFixed(spec.digits + 2);
    if (source === "slider") number.value = +(si / spec.scale).toFixed(spec.digits + 2);
  }

  params() {
    return { ...this.values };
  }

  /** A slider's range in SI units (null: the defaults' range); the value is kept inside it. */
  setRange(name, range) {
    const { range: el, number, spec, field } = this.inputs[name];
    const [lo, hi] = range || [field.defaultMin ?? field.min, field.defaultMax ?? field.max];
    field.defaultMin ??= field.min;
    field.defaultMax ??= field.max;
    field.min = lo;
    field.max = hi;
    for (const e of [el, number]) { e.min = lo / spec.scale; e.max = hi / spec.scale; }
    this._show(name, Math.min(hi, Math.max(lo, this.values[name])));
  }

  /** Set some values programmatically (URL, reset, map click) and report one change. */
  set(values, source = "set") {
    for (const [name, si] of Object.entries(values)) {
      if (!(name in this.inputs)) continue;
      this._show(name, si);
      this.inputs[name].error.hidden = true;
      this.inputs[name].number.classList.remove("invalid");
    }
    this.onChange(this.params(), source);
  }

  defaults() {
    return Object.fromEntries(SLIDERS.map((s) => [s.name, this.fields[s.name].value]));
  }
}

/** Parameters from the page URL (?touchdown_angle=68&stiffness=10000&energy=810&duration=10). */
export function paramsFromURL(controls) {
  const q = new URLSearchParams(location.search);
  const out = {};
  const problems = [];
  for (const s of SLIDERS) {
    if (!q.has(s.name)) continue;
    try {
      out[s.name] = controls.check(s.name, Number(q.get(s.name)) / s.scale);
    } catch (err) {
      problems.push(`URL ${err.message}`);
    }
  }
  return { values: out, problems };
}

export function writeURL(params) {
  const q = new URLSearchParams(location.search);
  for (const s of SLIDERS) q.set(s.name, String(+params[s.name].toPrecision(8)));
  history.replaceState(null, "", `${location.pathname}?${q}`);
}
