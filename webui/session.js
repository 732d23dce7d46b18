// This tab's session: the control websocket (playback) and the viser 3D viewer iframe.

export function newSessionId() {
  const bytes = new Uint8Array(12);
  crypto.getRandomValues(bytes);
  return Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
}

function wsBase() {
  return `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}`;
}

export class Session {
  /** onState({t, t_end, playing, speed, loop}) about 20 times a second; onError(text). */
  constructor(id, { onState, onError, onOpen }) {
    this.id = id;
    this.onState = onState;
    this.onError = onError;
    this.onOpen = onOpen;
    this.queue = [];
    this.closed = false;
    this._connect(0);
  }

  _connect(attempt) {
    const ws = new WebSocket(`${wsBase()}/api/dashboard/sessions/${this.id}`);
    this.ws = ws;
    ws.onopen = () => {
      for (const m of this.queue.splice(0)) ws.send(m);
      if (this.onOpen) this.onOpen(attempt);
    };
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      if (msg.type === "state") this.onState(msg);
      else if (msg.type === "error") this.onError(`Playback: ${msg.detail}`);
    };
    ws.onclose = () => {
      if (this.closed) return;
      this.onError("Lost the connection to the server (3D playback); retrying...");
      setTimeout(() => this._connect(attempt + 1), Math.min(5000, 500 * (attempt + 1)));
    };
  }

  send(msg) {
    const text = JSON.stringify(msg);
    if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(text);
    else this.queue.push(text);
  }

  /** Point the viewer iframe at this session's viser client (same origin, relayed). */
  attachViewer(iframe) {
    const ws = `${wsBase()}/viser/ws/${this.id}`;
    iframe.src = `/viser/?websocket=${encodeURIComponent(ws)}&hideViserLogo`;
  }

  close() {
    this.closed = true;
    if (this.ws) this.ws.close();
  }
}
