// The 3D view's frame gate, seen from the page: hold the viser view's frames while a slider
// moves (so the answer is drawn without waiting behind a software-WebGL frame), resume at once.
// See viser-embed.js (inside the view).

const MAX_HOLD_MS = 2000; // a hold never outlives this (a lost answer must not freeze the view)
const SOFTWARE_SCALE = 0.7; // canvas resolution without a GPU: 0.49 of the pixels to draw

/** True when this browser's WebGL runs in software (SwiftShader, llvmpipe: no usable GPU). */
export function softwareWebGL() {
  try {
    const gl = document.createElement("canvas").getContext("webgl");
    if (!gl) return true;
    const info = gl.getExtension("WEBGL_debug_renderer_info");
    const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER);
    gl.getExtension("WEBGL_lose_context")?.loseContext();
    return /swiftshader|llvmpipe|software|softpipe/i.test(String(name));
  } catch {
    return true;
  }
}

export class Viewer {
  /** The view draws at `scale` of its size (1 with a GPU, SOFTWARE_SCALE in software WebGL,
   *  `?render_scale=` in the URL overrides), shown stretched to its box. */
  constructor(iframe) {
    this.iframe = iframe;
    this.reasons = new Set();
    this.timer = 0;
    const asked = Number(new URLSearchParams(location.search).get("render_scale"));
    this.scale = asked >= 0.25 && asked <= 1 ? asked : softwareWebGL() ? SOFTWARE_SCALE : 1;
    iframe.parentElement.style.setProperty("--render-scale", String(this.scale));
    iframe.addEventListener("load", () => this._apply());
  }

  /** The gate inside the view (null until viser's page has loaded). */
  get gate() {
    try {
      return (this.iframe.contentWindow && this.iframe.contentWindow.walkerViewer) || null;
    } catch {
      return null;
    }
  }

  hold(reason) {
    this.reasons.add(reason);
    if (this.gate) this.gate.hold(reason);
    clearTimeout(this.timer);
    this.timer = setTimeout(() => { for (const r of [...this.reasons]) this.release(r); }, MAX_HOLD_MS);
  }

  release(reason) {
    this.reasons.delete(reason);
    if (this.gate) this.gate.release(reason);
    if (!this.reasons.size) clearTimeout(this.timer);
  }

  held() {
    return this.reasons.size > 0;
  }

  _apply() {
    const g = this.gate;
    if (!g) return;
    for (const r of this.reasons) g.hold(r);
  }
}
