// Replay of a stored run as the participant saw it: the teleop renderer (RovScene) and the same
// frame interpolation (FrameBuffer.at), fed with frames made from the recorded samples, shown
// one delay late — the effective delay measured in the session when the run has it, else the
// scenario's video delay. The HUD shows what the participant was pushing at that moment.
import { FrameBuffer } from './frames.js';
import { webglAvailable, EXTERNAL_MODEL_SCALE } from './scene.js';
import { CameraView } from './view.js';
import { $, fmt } from './ui.js';
import { hasMovingTarget } from './tracking.js';

const MAX_PATH_POINTS = 1000;

function scenarioView(doc, s) {
  const sc = doc.scenario || {};
  const m = sc.mission || {};
  const marks = Array.isArray(m.marks) ? m.marks.map((p) => (Array.isArray(p) ? { x: p[0], y: p[1] } : { x: p.x, y: p.y })) : [];
  const path = [];
  if (s.x_hr && s.y_hr) {
    const step = Math.max(1, Math.floor(s.t.length / MAX_PATH_POINTS));
    for (let i = 0; i < s.t.length; i += step) path.push([s.x_hr[i], s.y_hr[i]]);
  }
  return {
    name: sc.name, camera: doc.camera || sc.camera || 'inboard', mission: m.type || (marks.length ? 'marks' : 'random'),
    depth: Number.isFinite(m.depth) ? m.depth : s.z[0], reach_radius: m.reach_radius, marks, path,
    video_delay: Number.isFinite(sc.video_delay) ? sc.video_delay : 0.5,
  };
}

export function framesFromSamples(s, view) {
  const frames = [];
  for (let i = 0; i < s.t.length; i++) {
    const reached = s.marks_reached ? s.marks_reached[i] : 0;
    const marks = hasMovingTarget(view.mission) && s.x_hr
      ? [{ i: 0, x: s.x_hr[i], y: s.y_hr[i], reached: false }]
      : view.marks.map((m, j) => ({ i: j, x: m.x, y: m.y, reached: j < reached }));
    frames.push({
      k: i, t_sim: s.t[i],
      pose: { x: s.x[i], y: s.y[i], z: s.z[i], phi_deg: s.phi_deg[i], theta_deg: s.theta_deg[i], psi_deg: s.psi_deg[i] },
      marks,
      // the tracked reference eta_h,r as recorded (the pacer / target the live view drew)
      target: s.x_hr && s.y_hr ? { x: s.x_hr[i], y: s.y_hr[i], psi_deg: s.psi_hr_deg ? s.psi_hr_deg[i] : 0 } : null,
      hud: { t: s.t[i], marks_reached: view.mission === 'marks' ? reached : 0, marks_total: view.mission === 'marks' ? view.marks.length : 0, saturated: s.saturated ? s.saturated[i] !== 0 : false },
    });
  }
  return frames;
}

export class Replay {
  constructor({ canvas, doc, samples, inputs, measuredDelayMs }) {
    this.s = samples;
    this.inputs = inputs || [];
    this.view = scenarioView(doc, samples);
    this.delay = Number.isFinite(measuredDelayMs) ? measuredDelayMs / 1000 : this.view.video_delay;
    $('#replay-note').textContent = `Shown ${Math.round(this.delay * 1000)} ms late — ${Number.isFinite(measuredDelayMs) ? 'the mean effective delay measured in the session' : 'the scenario\u2019s video delay (this run has no measured delay)'} — and interpolated between recorded samples like the live view.`;
    this.fb = new FrameBuffer({ capacity: Infinity });
    for (const f of framesFromSamples(samples, this.view)) this.fb.push(f, 0);
    this.t0 = samples.t[0];
    this.t1 = samples.t[samples.t.length - 1] + this.delay;
    this.tau = this.t0;
    this.playing = false;
    this.speed = 1;
    this.seek = $('#r-seek');
    this.playBtn = $('#r-play');
    if (!webglAvailable()) {
      const n = $('#replay-empty');
      n.hidden = false;
      n.textContent = 'WebGL is not available in this browser, so the replay cannot be drawn.';
      this.playBtn.disabled = true;
      return;
    }
    this.scene = new CameraView(canvas, this.view);
    this.setCamera('');
    this.playBtn.addEventListener('click', () => this.toggle());
    this.seek.addEventListener('input', () => { this.tau = this.t0 + (Number(this.seek.value) / 1000) * (this.t1 - this.t0); this.draw(); });
    $('#r-speed').addEventListener('change', (e) => { this.speed = Number(e.target.value) || 1; });
    $('#r-cam').addEventListener('change', (e) => this.setCamera(e.target.value));
    new ResizeObserver(() => { this.scene.resize(); this.draw(); }).observe($('#replay-viewport'));
    this.draw();
  }

  setCamera(mode) {
    const m = mode || this.view.camera;
    this.scene.setCamera(m);
    $('#r-camera').textContent = m === 'external' ? `EXTERNAL CAM · model ×${EXTERNAL_MODEL_SCALE}` : 'INBOARD CAM';
    this.draw();
  }

  toggle() {
    if (this.playing) { this.playing = false; this.playBtn.textContent = '▶ Play'; this.playBtn.setAttribute('aria-label', 'Play the replay'); return; }
    if (this.tau >= this.t1) this.tau = this.t0;
    this.playing = true;
    this.playBtn.textContent = '❚❚ Pause';
    this.playBtn.setAttribute('aria-label', 'Pause the replay');
    let last = performance.now();
    const step = (now) => {
      if (!this.playing) return;
      this.tau = Math.min(this.t1, this.tau + ((now - last) / 1000) * this.speed);
      last = now;
      this.seek.value = String(Math.round(((this.tau - this.t0) / (this.t1 - this.t0)) * 1000));
      this.draw();
      if (this.tau >= this.t1) { this.toggle(); return; }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  inputAt(t) {
    const a = this.inputs;
    let lo = 0, hi = a.length - 1, best = null;
    while (lo <= hi) {
      const mid = (lo + hi) >> 1;
      if (a[mid].t_sim <= t) { best = a[mid]; lo = mid + 1; } else hi = mid - 1;
    }
    return best;
  }

  draw() {
    if (!this.scene) return;
    const shown = this.fb.at(Math.max(this.t0, this.tau - this.delay));
    if (!shown) return;
    this.scene.show(shown.state);
    const f = shown.older;
    $('#r-time').textContent = `${fmt(this.tau, 1)} s`;
    $('#r-marks').textContent = f.hud.marks_total ? `${f.hud.marks_reached} / ${f.hud.marks_total}` : '—';
    $('#r-delay').textContent = `${Math.round(this.delay * 1000)} ms`;
    $('#r-heading').textContent = `HDG ${String(Math.round(((shown.state.pose.psi_deg % 360) + 360) % 360)).padStart(3, '0')}°`;
    const inp = this.inputAt(this.tau);
    $('#r-input').textContent = inp ? `INPUT ${inp.axes.map((v) => (v >= 0 ? '+' : '') + v.toFixed(2)).join(' ')}` : 'INPUT —';
    $('#r-sat').dataset.on = String(!!f.hud.saturated);
  }
}
