// Draws the camera view in a worker (OffscreenCanvas), so that rendering — slow on a software
// renderer — never delays the joystick loop or the WebSocket on the page's main thread. The page
// posts the state to show; this worker draws the latest one at its display rate and answers
// {type: 'shown', k, t} (Unix ms) for each newly displayed frame, which the page acknowledges.
import { RovScene } from './scene.js';

let scene = null, latest = null, drawn = null, lastK = -1, lastT = null;
// workers have requestAnimationFrame where they have OffscreenCanvas (Chrome, Firefox 110+)
const requestAnimationFrame = self.requestAnimationFrame ? self.requestAnimationFrame.bind(self) : (f) => setTimeout(() => f(performance.now()), 16);

function loop(now) {
  requestAnimationFrame(loop);
  if (!scene || latest === drawn) return;
  const msg = latest;
  scene.render(msg.state);
  drawn = msg;
  if (lastT !== null) scene.adapt(now - lastT);
  lastT = now;
  if (msg.k !== undefined && msg.k > lastK) {
    lastK = msg.k;
    postMessage({ type: 'shown', k: msg.k, t: performance.timeOrigin + performance.now(), scale: scene.scale, reference: scene.shownReference });
  }
}

onmessage = (e) => {
  const m = e.data;
  if (m.type === 'init') {
    try {
      scene = new RovScene(m.canvas, m.scenario, m.size);
    } catch (err) {
      postMessage({ type: 'error', message: `The camera view could not be set up: ${err.message}` });
      throw err;
    }
    requestAnimationFrame(loop);
    postMessage({ type: 'ready' });
  } else if (!scene) {
    return;
  } else if (m.type === 'state') {
    latest = m;
  } else if (m.type === 'resize') {
    scene.resize(m.size);
    drawn = null;
  } else if (m.type === 'camera') {
    scene.setCamera(m.mode);
    drawn = null;
  } else if (m.type === 'seek') {
    lastK = -1;  // a replay moved back: frames become new again
  }
};
