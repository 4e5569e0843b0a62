// flyer's view: the connection (live) or the recorded timeline (replay), shared by both
// pages. Read-only: the page never sends anything to flyer.
//
// view.start({onScene, onFrame}) calls onScene(scene) once, then onFrame(frame) for each
// newest frame. window.flyerView holds what a test (or a curious person in the console)
// can read: connected, scene, last frame, frame count, and whatever the page adds.

export const flyerView = (window.flyerView = {
  connected: false, scene: null, last: null, frames: 0, errors: [],
});

export function fmt(x, digits = 1, unit = "") {
  return x === null || x === undefined || !Number.isFinite(x) ? "–" : x.toFixed(digits) + unit;
}

export function el(id) {
  return document.getElementById(id);
}

function setStatus(text, ok) {
  const s = el("conn");
  if (!s) return;
  s.textContent = text;
  s.className = ok ? "conn ok" : "conn bad";
}

// The recorded flight: frames in time order, a slider, play/pause at 1x.
function startReplay(scene, onFrame) {
  const bar = el("replay");
  if (!bar) return;
  bar.hidden = false;
  document.body.classList.add("replay");
  fetch("/timeline.json").then((r) => r.json()).then((tl) => {
    const frames = tl.frames || [];
    if (!frames.length) { setStatus("replay: no frames", false); return; }
    const slider = el("replay-slider");
    const label = el("replay-time");
    const play = el("replay-play");
    const t0 = frames[0].t_s, t1 = frames[frames.length - 1].t_s;
    slider.min = 0; slider.max = frames.length - 1; slider.value = 0;
    let playing = true, k = 0, last = performance.now();
    const show = (i, history) => {
      k = Math.max(0, Math.min(frames.length - 1, i));
      slider.value = k;
      label.textContent = `${fmt(frames[k].t_s - t0, 1)} / ${fmt(t1 - t0, 1)} s`;
      flyerView.last = frames[k];
      flyerView.frames += 1;
      onFrame(frames[k], { seek: Boolean(history), history: history ? frames.slice(0, k + 1) : null });
    };
    slider.addEventListener("input", () => { show(Number(slider.value), true); });
    play.addEventListener("click", () => { playing = !playing; play.textContent = playing ? "❚❚" : "▶"; });
    show(0, true);
    const step = (now) => {
      if (playing) {
        const want = frames[k].t_s + (now - last) / 1000;
        let moved = false;
        while (k + 1 < frames.length && frames[k + 1].t_s <= want) { show(k + 1, false); moved = true; }
        if (moved) last = now; else if (k === frames.length - 1) playing = false;
      } else {
        last = now;
      }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
    setStatus(`replay: ${frames.length} frames`, true);
  }).catch((e) => setStatus("replay: " + e, false));
}

export function start({ onScene, onFrame, onHistory = null }) {
  let retryMs = 500;
  const connect = () => {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    const ws = new WebSocket(`${proto}//${location.host}/ws`);
    ws.onopen = () => { flyerView.connected = true; retryMs = 500; setStatus("connected", true); };
    ws.onclose = () => {
      flyerView.connected = false;
      setStatus("no connection to flyer: retrying", false);
      setTimeout(connect, retryMs);
      retryMs = Math.min(5000, retryMs * 2);
    };
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch (e) { return; }
      if (msg.type === "scene") {
        flyerView.scene = msg;
        onScene(msg);
        if (msg.mode === "replay") { startReplay(msg, onFrame); }
      } else if (msg.type === "history" && onHistory) {
        onHistory(msg.track);
      } else if (msg.type === "frame" && flyerView.scene && flyerView.scene.mode !== "replay") {
        flyerView.last = msg;
        flyerView.frames += 1;
        onFrame(msg, { seek: false });
      }
    };
  };
  connect();
}

// Colour of a waypoint's score: red 0 % .. green 100 %.
export function scoreColour(pct) {
  const h = Math.max(0, Math.min(100, pct)) * 1.2;
  return `hsl(${h}, 80%, 50%)`;
}
