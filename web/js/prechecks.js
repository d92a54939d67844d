// The browser/device pre-checks of an online study (issue 15), before consent: WebGL, the frame
// rate measured over ~1 s of requestAnimationFrame, the size of the browser window (the viewport
// the trials are drawn in), an input device shown to be present (a key press, a pointer press or
// move, or a gamepad's button — the gamepad test of calibrate.js: browsers list a pad only after
// a button press), and the round trip to the server (the median of 5 GET /api/participant/ping).
// The study's thresholds (experiment.study.prechecks) say what must pass; the server judges the
// values again (POST /api/participant/prechecks).
import { h } from './ui.js';
import { webglAvailable } from './scene.js';
import { connectedPads } from './input.js';

export const FPS_WINDOW_MS = 1000;
export const RTT_PINGS = 5;

export function measureFps(ms = FPS_WINDOW_MS) {
  return new Promise((ok) => {
    let first = null, n = 0;
    const tick = (t) => {
      if (first === null) first = t;
      else n++;
      if (t - first >= ms) ok(Math.round((n * 1000 / (t - first)) * 10) / 10);
      else requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  });
}

export async function measureRtt(ping, n = RTT_PINGS) {
  const ts = [];
  for (let i = 0; i < n; i++) {
    const t0 = performance.now();
    await ping();
    ts.push(performance.now() - t0);
  }
  ts.sort((a, b) => a - b);
  return Math.round(ts[Math.floor(ts.length / 2)] * 10) / 10;
}

// "at least 800 px wide", "at least 600 px high", "at least 800 × 600 px"
export function sizeNeeded(t) {
  if (t.min_width && t.min_height) return `at least ${t.min_width} × ${t.min_height} px`;
  if (t.min_width) return `at least ${t.min_width} px wide`;
  if (t.min_height) return `at least ${t.min_height} px high`;
  return '';
}

const INPUT_NAMES = { gamepad: 'a gamepad', keyboard: 'a keyboard', pointer: 'a mouse, touchpad or touch screen' };

// whether the devices seen satisfy the study's `input` ("any" | "gamepad" | "keyboard" | "pointer")
export function inputOk(required, seen) {
  return required === 'any' || !required ? seen.length > 0 : seen.includes(required);
}

// Runs the checks into `list` (an element) and resolves with the POST body once every check has a
// result: the automatic ones at once; the input check when the participant shows the device (or
// gives up with the button). A failed automatic check ends it at once (no need to wait for input).
// t: the thresholds; ping: () => Promise (one GET /api/participant/ping)
export function runPrechecks(t, { list, ping, inputArea, giveUp }) {
  const rows = {};
  const row = (key, label) => {
    const status = h('span', { class: 'check-status', dataset: { state: 'running' } }, 'checking…');
    const detail = h('span', { class: 'hint' }, '');
    rows[key] = { status, detail };
    list.append(h('li', { dataset: { check: key } }, h('span', { class: 'check-label' }, label), ' ', status, ' ', detail));
  };
  const set = (key, ok, text, need) => {
    const r = rows[key];
    r.status.dataset.state = ok ? 'ok' : 'bad';
    r.status.textContent = ok ? 'passed' : 'failed';
    r.detail.textContent = need ? `${text} (needed: ${need})` : text;
  };
  list.replaceChildren();
  row('webgl', '3-D graphics (WebGL)');
  row('fps', 'Frame rate');
  row('screen', 'Window size');
  row('rtt_ms', 'Connection to the server');
  row('input', 'Input device');
  const checks = {};
  const failures = [];

  return new Promise((resolve) => {
    let done = false;
    const finish = () => {
      if (done) return;
      done = true;
      cleanup();
      resolve({ passed: failures.length === 0, checks, failures, user_agent: navigator.userAgent });
    };

    const webgl = webglAvailable();
    checks.webgl = { ok: webgl || t.webgl === false, value: webgl };
    set('webgl', checks.webgl.ok, webgl ? 'available' : 'not available in this browser');
    if (!checks.webgl.ok) failures.push('webgl');

    const w = window.innerWidth, hgt = window.innerHeight;
    const screenOk = (!t.min_width || w >= t.min_width) && (!t.min_height || hgt >= t.min_height);
    checks.screen = { ok: screenOk, value: { w, h: hgt } };
    set('screen', screenOk, `${w} × ${hgt} px`, sizeNeeded(t));
    if (!screenOk) failures.push('screen');

    // the input device: whatever the participant uses now
    const seen = new Set();
    const need = t.input || 'any';
    const showInput = () => {
      const list2 = [...seen];
      checks.input = { ok: inputOk(need, list2), value: list2 };
      if (checks.input.ok) {
        set('input', true, `${list2.map((d) => INPUT_NAMES[d].replace(/^a /, '')).join(', ')} found`);
        if (inputArea) inputArea.hidden = true;
      }
    };
    const onKey = () => { seen.add('keyboard'); showInput(); maybeDone(); };
    const onPointer = (e) => { if (e.pointerType) { seen.add('pointer'); showInput(); maybeDone(); } };
    const padTimer = setInterval(() => { if (connectedPads().length) { seen.add('gamepad'); showInput(); maybeDone(); } }, 100);
    window.addEventListener('keydown', onKey);
    window.addEventListener('pointerdown', onPointer);
    const cleanup = () => {
      window.removeEventListener('keydown', onKey);
      window.removeEventListener('pointerdown', onPointer);
      clearInterval(padTimer);
    };
    rows.input.detail.textContent = need === 'any' ? 'press a key, click or tap, or press a gamepad button'
      : need === 'gamepad' ? 'plug in the gamepad and press one of its buttons' : need === 'keyboard' ? 'press any key' : 'click or tap';
    if (inputArea) inputArea.hidden = false;
    if (giveUp) {
      giveUp.onclick = () => {
        checks.input = { ok: false, value: [...seen] };
        set('input', false, 'not shown', INPUT_NAMES[need] || 'any input device');
        failures.push('input');
        finish();
      };
    }

    // the two measurements that end by themselves (frame rate, round trip); the input check
    // ends when the participant shows a device
    let measured = 0;
    const maybeDone = () => {
      if (failures.length) return finish();
      if (measured === 2 && checks.input?.ok) finish();
      return undefined;
    };
    if (failures.length) { maybeDone(); return; }

    measureFps().then((fps) => {
      const ok = !t.min_fps || fps >= t.min_fps;
      checks.fps = { ok, value: fps };
      set('fps', ok, `${fps} frames per second`, t.min_fps ? `${t.min_fps}` : '');
      if (!ok) failures.push('fps');
      measured++;
      maybeDone();
    });
    measureRtt(ping).then((rtt) => {
      const ok = !t.max_rtt_ms || rtt <= t.max_rtt_ms;
      checks.rtt_ms = { ok, value: rtt };
      set('rtt_ms', ok, `${rtt} ms round trip`, t.max_rtt_ms ? `at most ${t.max_rtt_ms} ms` : '');
      if (!ok) failures.push('rtt');
      measured++;
      maybeDone();
    }, () => {
      checks.rtt_ms = { ok: false, value: null };
      set('rtt_ms', false, 'the server did not answer');
      failures.push('rtt');
      maybeDone();
    });
  });
}

// what to tell a participant who failed, per check
export function failureText(code, checks, t) {
  switch (code) {
    case 'webgl': return 'This browser cannot draw 3-D graphics (WebGL is off or not supported). Another browser or computer may work.';
    case 'fps': return `The screen is redrawn ${checks.fps?.value ?? '?'} times per second; the study needs at least ${t.min_fps}.`;
    case 'screen': return `The browser window is ${checks.screen?.value?.w} × ${checks.screen?.value?.h} px; the study needs it ${sizeNeeded(t)}.`;
    case 'input': return `The study needs ${INPUT_NAMES[t.input] || 'an input device'}, and none was shown.`;
    case 'rtt': return `The connection to the server is too slow (${checks.rtt_ms?.value ?? '—'} ms round trip; the study allows ${t.max_rtt_ms} ms).`;
    default: return code;
  }
}
