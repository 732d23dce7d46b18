// Loaded first inside the viser 3D view (the server adds it to viser's index.html): a gate on
// the view's animation frames, driven by the dashboard page (same origin) as
// `viewer.contentWindow.walkerViewer`.
//
// viser (three.js) draws in requestAnimationFrame callbacks. Without a GPU (software WebGL) one
// draw blocks the page's main thread for tens of milliseconds (the browser reads the canvas
// back for its software compositor), and a slider's answer waits behind it. The page therefore
// holds the view's frames while the user moves a slider (`hold` / `release`, resumed at once).
// (Fewer frames are asked of the server instead of skipping display frames here: viser needs
// a second frame after each update to show its React-rendered parts, the springs and trail.)
(() => {
  "use strict";
  const realRequest = window.requestAnimationFrame.bind(window);
  let queue = new Map(); // id -> callback waiting for the next frame
  let nextId = 1;
  let scheduled = false;
  const holds = new Set();
  const stats = { frames: 0, held: 0 };

  function schedule() {
    if (scheduled || holds.size || !queue.size) return;
    scheduled = true;
    realRequest(run);
  }

  function run(ts) {
    scheduled = false;
    if (holds.size) { stats.held++; return; } // release() schedules again
    stats.frames++;
    const callbacks = queue;
    queue = new Map();
    for (const cb of callbacks.values()) {
      try { cb(ts); } catch (err) { setTimeout(() => { throw err; }); }
    }
  }

  window.requestAnimationFrame = (cb) => {
    const id = nextId++;
    queue.set(id, cb);
    schedule();
    return id;
  };
  window.cancelAnimationFrame = (id) => { queue.delete(id); };

  window.walkerViewer = {
    /** Stop drawing frames until every hold with this reason is released. */
    hold(reason = "page") { holds.add(reason); },
    release(reason = "page") {
      holds.delete(reason);
      schedule();
    },
    held: () => holds.size > 0,
    stats,
  };
})();
