// The run's options beside the sliders: the start (the assignment's walking start or the
// classic running start, from /api/defaults `presets`) and the ground (flat, one step, rough),
// both kept in the URL (?start=running&ground=step&step_height=-2&step_x=2).

const GROUND_FIELDS = {
  step_height: { label: "step height", unit: "cm", min: -10, max: 10 },
  step_x: { label: "step position", unit: "m", min: 0.1, max: 50 },
  roughness: { label: "roughness", unit: "cm", min: 0, max: 5 },
  rough_seed: { label: "rough ground seed", unit: "", min: 0, max: 1e9 },
};
const ROUGH_BLOCK_WIDTH = 0.1; // m, the width of each block of rough ground (0.1 l0)
const RUNNING_ENERGY = [1200, 2500]; // J, the energy slider's range for a running start (stable running needs E >= ~1,200 J)

export class Options {
  /** presets: /api/defaults `presets`; onChange(source) after a user change. */
  constructor(presets, onChange) {
    this.presets = presets;
    this.onChange = onChange;
    this.startEl = document.getElementById("start-kind");
    this.groundEl = document.getElementById("ground-kind");
    this.inputs = Object.fromEntries(Object.keys(GROUND_FIELDS).map((k) => [k, document.getElementById(k)]));
    this.startEl.addEventListener("change", () => this.onChange("start"));
    this.groundEl.addEventListener("change", () => { this._showGround(); this.onChange("ground"); });
    for (const el of Object.values(this.inputs)) el.addEventListener("change", () => this.onChange("ground"));
    this._showGround();
  }

  start() {
    return this.startEl.value === "running" ? "running" : "walking";
  }

  /** The preset of the chosen start: {params, start}. */
  preset() {
    return this.presets[this.start()];
  }

  /** The energy slider's range for the chosen start, or null for the defaults. */
  energyRange() {
    return this.start() === "running" ? RUNNING_ENERGY : null;
  }

  _showGround() {
    const kind = this.groundEl.value;
    document.getElementById("ground-step").hidden = kind !== "step";
    document.getElementById("ground-rough").hidden = kind !== "rough";
  }

  _value(name) {
    const f = GROUND_FIELDS[name];
    const el = this.inputs[name];
    const v = Number(el.value);
    if (el.value.trim() === "" || !Number.isFinite(v) || v < f.min || v > f.max) {
      el.classList.add("invalid");
      throw new Error(`${name}: "${el.value}" is not allowed; the ${f.label} must be a number from ${f.min} to ${f.max}${f.unit ? " " + f.unit : ""}`);
    }
    el.classList.remove("invalid");
    return v;
  }

  /** The request's `start` (null: the assignment's) and `ground` (null: flat); throws an Error
   *  naming the field and its range for a bad value. */
  request() {
    const start = this.start() === "running" ? this.preset().start : null;
    const kind = this.groundEl.value;
    let ground = null;
    if (kind === "step") {
      ground = { kind: "steps", start_height: 0, steps: [{ x_edge: this._value("step_x"), height: this._value("step_height") / 100 }] };
    } else if (kind === "rough") {
      ground = { kind: "rough", roughness: this._value("roughness") / 100, block_width: ROUGH_BLOCK_WIDTH,
                 seed: Math.round(this._value("rough_seed")) };
    }
    return { start, ground };
  }

  /** Read ?start= and ?ground=... (unknown values are reported, the defaults kept). */
  fromURL() {
    const q = new URLSearchParams(location.search);
    const problems = [];
    if (q.has("start")) {
      if (["walking", "running"].includes(q.get("start"))) this.startEl.value = q.get("start");
      else problems.push(`URL start: "${q.get("start")}" is not allowed; use walking or running`);
    }
    if (q.has("ground")) {
      if (["flat", "step", "rough"].includes(q.get("ground"))) this.groundEl.value = q.get("ground");
      else problems.push(`URL ground: "${q.get("ground")}" is not allowed; use flat, step or rough`);
    }
    for (const name of Object.keys(GROUND_FIELDS)) if (q.has(name)) this.inputs[name].value = q.get(name);
    this._showGround();
    return problems;
  }

  writeURL() {
    const q = new URLSearchParams(location.search);
    const set = (k, v, dflt) => { if (v === dflt) q.delete(k); else q.set(k, v); };
    set("start", this.start(), "walking");
    const kind = this.groundEl.value;
    set("ground", kind, "flat");
    for (const name of Object.keys(GROUND_FIELDS)) {
      const used = (kind === "step" && name.startsWith("step")) || (kind === "rough" && name.startsWith("rough"));
      if (used) q.set(name, this.inputs[name].value); else q.delete(name);
    }
    history.replaceState(null, "", `${location.pathname}?${q}`);
  }
}
