// The live push: dx and dy inputs (m/s) and the "Push at next VLO" button under the playback
// bar. Each press adds {time: the animation's current time, dx, dy} to the run's pushes (the
// server applies each at the first vertical leg orientation at or after its time); a slider,
// option or reset clears them. Also the readout's sentence about the pushes.

const MAX_PUSHES = 20; // as the server's limit (POST /api/simulate `pushes`)
const MAX_PUSH_SPEED = 10; // m/s, |dx| and |dy| of one push

const fmt = (v, digits) => (v === null || v === undefined || !Number.isFinite(v) ? "-" : v.toFixed(digits));
const signed = (v) => `${v >= 0 ? "+" : "-"}${Math.abs(v).toFixed(2)}`;

/** "+0.30 m/s forward" (and ", +0.10 m/s up") for a push {dx, dy}. */
export function pushWords(p) {
  const parts = [];
  if (p.dx) parts.push(`${signed(p.dx)} m/s ${p.dx > 0 ? "forward" : "backward"}`);
  if (p.dy) parts.push(`${signed(p.dy)} m/s ${p.dy > 0 ? "up" : "down"}`);
  return parts.length ? parts.join(", ") : "0 m/s";
}

export class PushControl {
  /** onPush(): called after a press added a push (the page re-runs the figures). */
  constructor(onPush) {
    this.onPush = onPush;
    this.pushes = [];
    this.lastPress = null; // animation time of the latest press, s
    this.dx = document.getElementById("push-dx");
    this.dy = document.getElementById("push-dy");
    this.button = document.getElementById("push");
    this.button.addEventListener("click", () => this.press());
  }

  _value(el, name) {
    const v = Number(el.value);
    if (el.value.trim() === "" || !Number.isFinite(v) || Math.abs(v) > MAX_PUSH_SPEED) {
      el.classList.add("invalid");
      throw new Error(`push ${name}: "${el.value}" is not allowed; it must be a number from -${MAX_PUSH_SPEED} to ${MAX_PUSH_SPEED} m/s`);
    }
    el.classList.remove("invalid");
    return v;
  }

  /** Add a push at the animation time `this.now()` (set by the page). Throws a message naming
   *  the field for a bad value or too many pushes. */
  press() {
    try {
      const dx = this._value(this.dx, "dx"), dy = this._value(this.dy, "dy");
      if (this.pushes.length >= MAX_PUSHES) {
        throw new Error(`push: at most ${MAX_PUSHES} pushes per run; change a slider or reset to start again`);
      }
      const time = Math.max(0, this.now());
      this.pushes.push({ time, dx, dy });
      this.lastPress = time;
    } catch (err) {
      this.onError(err);
      return;
    }
    this.onPush();
  }

  now() { return 0; }
  onError() {}

  /** The request's `pushes` (a copy), or null when there are none. */
  request() {
    return this.pushes.length ? this.pushes.map((p) => ({ ...p })) : null;
  }

  clear() {
    this.pushes = [];
    this.lastPress = null;
  }
}

/** The readout's sentence about the run's pushes (`res.pushes` of /api/figures), or "" when
 *  there were none: "pushed +0.30 m/s forward at t = 3.41 s; then walked on to the end". */
export function pushReadout(res) {
  const pushes = res.pushes || [];
  if (!pushes.length) return "";
  const done = pushes.filter((p) => p.applied);
  const parts = done.map((p) => `pushed ${pushWords(p)} at t = ${fmt(p.t, 2)} s`);
  const missed = pushes.length - done.length;
  if (missed) {
    const first = pushes.find((p) => !p.applied);
    parts.push(`${missed > 1 ? `${missed} pushes` : "a push"} not applied (at t = ${fmt(first.time, 2)} s: ${first.reason})`);
  }
  const m = res.metrics;
  let then;
  if (res.status === "completed") then = `then walked on to the end (${m.steps} steps)`;
  else {
    const what = { fell: "fell", reversed: "moved backwards", tripped: "tripped" }[res.status] || res.status;
    then = `then ${what} at t = ${fmt(m.end_time, 2)} s`;
  }
  return `${parts.join("; ")}; ${done.length ? then : "the run is unchanged"}`;
}
