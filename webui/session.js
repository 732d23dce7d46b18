// This tab's session: the control websocket (playback) and the viser 3D viewer iframe.
// The server creates the session when this socket opens and sends its secret token first
// ({type: "session", id, token}); the token goes with every request about this tab's session
// (api.js adds it to /api/figures?session=...), into the viewer's websocket path, and back on a
// reconnect (?token=) so a dropped connection resumes the same session within its grace time.

import { setSessionToken } from "./api.js";

export function newSessionId() {
  const bytes = new Uint8Array(12);
  crypto.getRandomValues(bytes);
  return Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
}

function wsBase() {
  return `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}`;
}

// close codes the server refuses a session with (no point retrying at once)
const REFUSED = { 4403: "wrong session token", 4409: "session open elsewhere", 4429: "server full" };

export class Session {
  /** onState({t, t_end, playing, speed, loop}) about 20 times a second; onError(text). */
  constructor(id, { onState, onError, onOpen }) {
    this.id = id;
    this.onState = onState;
    this.onError = onError;
    this.onOpen = onOpen;
    this.queue = [];
    this.closed = false;
    this.token = null;
    this.viewer = null;
    this.ready = new Promise((resolve) => { this._resolveReady = resolve; });
    setSessionToken(() => this.ready.then(() => this.token));
    this._connect(0);
  }

  _connect(attempt) {
    const query = this.token ? `?token=${encodeURIComponent(this.token)}` : "";
    const ws = new WebSocket(`${wsBase()}/api/dashboard/sessions/${this.id}${query}`);
    this.ws = ws;
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      if (msg.type === "session") {
        const changed = msg.token !== this.token;
        this.token = msg.token;
        for (const m of this.queue.splice(0)) ws.send(m);
        this._resolveReady();
        if (changed && this.viewer) this._pointViewer();
        if (this.onOpen) this.onOpen(attempt);
      } else if (msg.type === "state") this.onState(msg);
      else if (msg.type === "error") this.onError(`Playback: ${msg.detail}`);
    };
    ws.onclose = (ev) => {
      if (this.closed) return;
      if (ev.code === 4403 || ev.code === 4409) this.token = null; // start a new session
      const why = REFUSED[ev.code] ? `${REFUSED[ev.code]}: ${ev.reason}` : "lost the connection";
      this.onError(`3D playback: ${why}; retrying...`);
      const wait = ev.code === 4429 ? 5000 : Math.min(5000, 500 * (attempt + 1));
      setTimeout(() => this._connect(attempt + 1), wait);
    };
  }

  send(msg) {
    const text = JSON.stringify(msg);
    if (this.ws && this.ws.readyState === WebSocket.OPEN && this.token) this.ws.send(text);
    else this.queue.push(text);
  }

  /** Point the viewer iframe at this session's viser client (same origin, relayed). */
  attachViewer(iframe) {
    this.viewer = iframe;
    this.ready.then(() => this._pointViewer());
  }

  _pointViewer() {
    const ws = `${wsBase()}/viser/ws/${this.id}/${encodeURIComponent(this.token)}`;
    this.viewer.src = `/viser/?websocket=${encodeURIComponent(ws)}&hideViserLogo`;
  }

  close() {
    this.closed = true;
    if (this.ws) this.ws.close();
  }
}
