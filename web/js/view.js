// The camera view for a page: a RovScene drawn in a worker through an OffscreenCanvas when the
// browser can (the main thread stays free for the joystick loop and the WebSocket), else on the
// page itself. show(state, k) asks for a state to be drawn; onShown(k, t) is called when frame k
// first reaches the screen (t: Unix ms), which is when the teleop page sends frame_ack.
import { RovScene, rendererInfo } from './scene.js';

export class CameraView {
  constructor(canvas, scenario, { onShown, onError } = {}) {
    this.canvas = canvas;
    this.onShown = onShown || (() => {});
    this.onError = onError || (() => {});
    this.info = rendererInfo();
    this.scale = null;
    this.mode = scenario.camera === 'external' ? 'external' : 'inboard';
    const size = this.size();
    const canWorker = typeof canvas.transferControlToOffscreen === 'function' && typeof Worker === 'function' && typeof OffscreenCanvas === 'function';
    if (canWorker) {
      const off = canvas.transferControlToOffscreen();
      this.worker = new Worker(new URL('./view-worker.js', import.meta.url), { type: 'module' });
      this.worker.onmessage = (e) => {
        if (e.data.type === 'shown') { this.scale = e.data.scale; this.noteReference(e.data.k, e.data.reference); this.onShown(e.data.k, e.data.t); }
        else if (e.data.type === 'error') this.onError(e.data.message);
      };
      this.worker.onerror = (e) => { this.onError(e.message || 'the drawing worker failed'); };
      this.worker.postMessage({ type: 'init', canvas: off, scenario, size }, [off]);
    } else {
      this.scene = new RovScene(canvas, scenario, size);
      this.lastK = -1;
      this.lastT = null;
    }
  }

  size() {
    return { width: this.canvas.clientWidth || 640, height: this.canvas.clientHeight || 360, dpr: globalThis.devicePixelRatio || 1, software: this.info.software };
  }

  resize() {
    if (this.worker) this.worker.postMessage({ type: 'resize', size: this.size() });
    else this.scene.resize(this.size());
  }

  setCamera(mode) {
    this.mode = mode === 'external' ? 'external' : 'inboard';
    if (this.worker) this.worker.postMessage({ type: 'camera', mode: this.mode });
    else this.scene.setCamera(this.mode);
  }

  // k: the frame number this state shows (the older frame of an interpolation), optional
  show(state, k) {
    if (this.worker) { this.worker.postMessage({ type: 'state', state, k }); return; }
    this.scene.render(state);
    const now = performance.now();
    if (this.lastT !== null) this.scene.adapt(now - this.lastT);
    this.lastT = now;
    this.scale = this.scene.scale;
    if (k !== undefined && k > this.lastK) { this.lastK = k; this.noteReference(k, this.scene.shownReference); this.onShown(k, performance.timeOrigin + now); }
  }

  // the tracked reference as the scene drew it with frame k ({x, y, psi_deg} NED, or null): kept
  // on the view and on the canvas (data-reference) for the page and its tests
  noteReference(k, reference) {
    this.shownReference = reference ? { k, ...reference } : null;
    this.canvas.dataset.reference = JSON.stringify(this.shownReference);
  }

  rewind() {
    if (this.worker) this.worker.postMessage({ type: 'seek' });
    else this.lastK = -1;
  }

  dispose() {
    if (this.worker) this.worker.terminate();
    else this.scene.dispose();
  }
}
