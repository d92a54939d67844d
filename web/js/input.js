// The joystick: Gamepad API with a keyboard fallback. One InputController turns whatever device
// is in use into axes [surge, sway, yaw], each in [-1, 1] (forward, starboard/right, clockwise
// positive, as api/PROTOCOL.md says). The gamepad is polled through navigator.getGamepads()
// only, so a test that stubs that function drives exactly this code.

export const INPUT_RATE_HZ = 50;     // input samples per second sent to the server (>= 30)
export const DEFAULT_DEADZONE = 0.08;
export const AXIS_NAMES = ['surge', 'sway', 'yaw'];
const STORAGE_KEY = 'rovlab.gamepad.v1';

// standard-mapping pads: left stick up/down = surge (up is negative on the pad), left stick
// left/right = sway, right stick left/right = yaw
export const DEFAULT_MAPPING = {
  surge: { axis: 1, invert: true },
  sway: { axis: 0, invert: false },
  yaw: { axis: 2, invert: false },
  deadzone: DEFAULT_DEADZONE,
};

const clamp1 = (v) => (v > 1 ? 1 : v < -1 ? -1 : v);

// dead zone with rescaling, so the output still reaches +-1 and starts from 0 at the edge
export function applyDeadzone(v, dz) {
  const a = Math.abs(v);
  if (a <= dz) return 0;
  return Math.sign(v) * Math.min(1, (a - dz) / (1 - dz));
}

// raw axis value -> [-1, 1] using the calibrated centre and range (defaults: centre 0, range +-1)
export function normaliseAxis(raw, i, cal) {
  const c = cal && Number.isFinite(cal.centre?.[i]) ? cal.centre[i] : 0;
  const hi = cal && Number.isFinite(cal.max?.[i]) ? cal.max[i] : 1;
  const lo = cal && Number.isFinite(cal.min?.[i]) ? cal.min[i] : -1;
  const d = raw - c;
  const span = d >= 0 ? hi - c : c - lo;
  if (!(span > 1e-3)) return clamp1(d);
  return clamp1(d / span);
}

// Calibrations and mappings per gamepad id, in localStorage (they belong to the lab's pad).
export class CalibrationStore {
  constructor(storage = globalThis.localStorage) { this.storage = storage; }
  all() {
    try { return JSON.parse(this.storage.getItem(STORAGE_KEY) || '{}') || {}; } catch { return {}; }
  }
  get(padId) {
    const rec = this.all()[padId] || {};
    return { mapping: { ...DEFAULT_MAPPING, ...(rec.mapping || {}) }, centre: rec.centre, min: rec.min, max: rec.max, calibrated_at: rec.calibrated_at || null };
  }
  put(padId, rec) {
    const all = this.all();
    all[padId] = rec;
    this.storage.setItem(STORAGE_KEY, JSON.stringify(all));
  }
  remove(padId) {
    const all = this.all();
    delete all[padId];
    this.storage.setItem(STORAGE_KEY, JSON.stringify(all));
  }
}

// a pad's raw axes -> [surge, sway, yaw] with calibration, mapping and dead zone
export function padAxes(rawAxes, cal) {
  const m = cal.mapping;
  const dz = Number.isFinite(m.deadzone) ? m.deadzone : DEFAULT_DEADZONE;
  return AXIS_NAMES.map((name) => {
    const { axis, invert } = m[name];
    const raw = rawAxes[axis];
    if (!Number.isFinite(raw)) return 0;
    const v = applyDeadzone(normaliseAxis(raw, axis, cal), dz);
    return invert ? -v : v;
  });
}

// Keyboard: W/S (or arrow up/down) surge, A/D sway, Q/E (or arrow left/right) yaw. Held keys ramp
// the axis towards +-1; released keys ramp it back to 0 faster, like a sprung stick.
const KEYMAP = {
  KeyW: [0, 1], ArrowUp: [0, 1], KeyS: [0, -1], ArrowDown: [0, -1],
  KeyD: [1, 1], KeyA: [1, -1],
  KeyE: [2, 1], ArrowRight: [2, 1], KeyQ: [2, -1], ArrowLeft: [2, -1],
};
export const KEY_RAMP_UP = 2.5;    // 1/s: full deflection after 0.4 s
export const KEY_RAMP_DOWN = 5.0;  // 1/s: back to centre after 0.2 s

export class KeyboardInput {
  constructor(target = window) {
    this.target = target;
    this.down = new Set();
    this.axes = [0, 0, 0];
    this.capture = false;  // while driving: arrow keys do not scroll the page
    this.lastUsed = 0;
    this.onKeyDown = (e) => {
      if (!(e.code in KEYMAP) || e.ctrlKey || e.metaKey || e.altKey) return;
      const t = e.target;
      if (t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.tagName === 'SELECT' || t.isContentEditable)) return;
      this.down.add(e.code);
      this.lastUsed = performance.now();
      if (this.capture) e.preventDefault();
    };
    this.onKeyUp = (e) => { this.down.delete(e.code); };
    this.releaseAll = () => this.down.clear();
    this.onVisibility = () => { if (document.hidden) this.releaseAll(); };
  }
  attach() {
    this.target.addEventListener('keydown', this.onKeyDown);
    this.target.addEventListener('keyup', this.onKeyUp);
    this.target.addEventListener('blur', this.releaseAll);
    document.addEventListener('visibilitychange', this.onVisibility);
  }
  detach() {
    this.target.removeEventListener('keydown', this.onKeyDown);
    this.target.removeEventListener('keyup', this.onKeyUp);
    this.target.removeEventListener('blur', this.releaseAll);
    document.removeEventListener('visibilitychange', this.onVisibility);
  }
  targets() {
    const t = [0, 0, 0];
    for (const code of this.down) { const [i, s] = KEYMAP[code]; t[i] += s; }
    return t.map(clamp1);
  }
  // advances the ramps by dt seconds and returns the axes
  update(dt) {
    const t = this.targets();
    for (let i = 0; i < 3; i++) {
      const a = this.axes[i];
      const towardsZero = t[i] === 0 || Math.sign(t[i]) !== Math.sign(a);
      const rate = (towardsZero && a !== 0 ? KEY_RAMP_DOWN : KEY_RAMP_UP) * dt;
      const d = t[i] - a;
      this.axes[i] = Math.abs(d) <= rate ? t[i] : a + Math.sign(d) * rate;
    }
    return this.axes.slice();
  }
}

function padList() {
  const nav = globalThis.navigator;
  if (!nav || typeof nav.getGamepads !== 'function') return [];
  try { return Array.from(nav.getGamepads() || []); } catch { return []; }
}

// Describes the pads the browser reports now.
export function connectedPads() {
  return padList().filter((p) => p && p.connected !== false).map((p) => ({ index: p.index, id: p.id, mapping: p.mapping, axes: p.axes.length, buttons: p.buttons.length }));
}

// Chooses the device and produces samples. Events (EventTarget): 'padconnected' {pad},
// 'paddisconnected' {pad, wasActive}, 'change' (anything the input panel shows changed).
export class InputController extends EventTarget {
  constructor({ store = new CalibrationStore(), keyboardTarget = window } = {}) {
    super();
    this.store = store;
    this.keyboard = new KeyboardInput(keyboardTarget);
    this.preference = 'auto';   // auto | gamepad | keyboard
    this.pad = null;            // {index, id} of the pad in use
    this.cal = null;
    this.lostPad = null;        // the pad that was unplugged while in use (until a pad is back)
    this.lostAt = 0;            // when (performance.now())
    this.lastT = null;
    this.last = { axes: [0, 0, 0], source: 'keyboard', raw: null };
    this.onConnected = () => this.poll();
    this.onDisconnected = () => this.poll();
  }
  attach() {
    this.keyboard.attach();
    window.addEventListener('gamepadconnected', this.onConnected);
    window.addEventListener('gamepaddisconnected', this.onDisconnected);
    this.poll();
  }
  detach() {
    this.keyboard.detach();
    window.removeEventListener('gamepadconnected', this.onConnected);
    window.removeEventListener('gamepaddisconnected', this.onDisconnected);
  }
  setPreference(p) { this.preference = p; if (p === 'keyboard') this.lostPad = null; this.poll(); this.dispatchEvent(new Event('change')); }
  setCapture(on) { this.keyboard.capture = on; }
  reloadCalibration() { if (this.pad) this.cal = this.store.get(this.pad.id); this.dispatchEvent(new Event('change')); }

  // finds the pad to use; returns the live Gamepad object or null
  poll() {
    const pads = padList().filter((p) => p && p.connected !== false);
    let live = this.pad ? pads.find((p) => p.index === this.pad.index && p.id === this.pad.id) : null;
    if (this.pad && !live) {
      const gone = this.pad;
      this.pad = null;
      this.cal = null;
      this.lostPad = gone;
      this.lostAt = performance.now();
      this.dispatchEvent(Object.assign(new Event('paddisconnected'), { pad: gone, wasActive: true }));
      this.dispatchEvent(new Event('change'));
    }
    if (!this.pad && pads.length && this.preference !== 'keyboard') {
      live = pads[0];
      this.pad = { index: live.index, id: live.id };
      this.cal = this.store.get(live.id);
      this.lostPad = null;
      this.dispatchEvent(Object.assign(new Event('padconnected'), { pad: this.pad }));
      this.dispatchEvent(new Event('change'));
    }
    return live || null;
  }

  // the source the next sample comes from: 'gamepad', 'keyboard', or 'none' (a pad was unplugged
  // mid-trial and the participant has not chosen the keyboard: the axes are held at zero)
  source() {
    if (this.preference === 'keyboard') return 'keyboard';
    if (this.pad) return 'gamepad';
    if (this.lostPad) return 'none';
    return this.preference === 'gamepad' ? 'none' : 'keyboard';
  }

  // one sample at time nowMs (performance.now()): {axes, source, raw}
  sample(nowMs) {
    const dt = this.lastT === null ? 0 : Math.min(0.25, Math.max(0, (nowMs - this.lastT) / 1000));
    this.lastT = nowMs;
    const live = this.poll();
    const kb = this.keyboard.update(dt);
    // a pad unplugged mid-trial holds exactly zero until the participant decides; pressing a
    // driving key after the unplug is that decision (in auto mode): the keyboard takes over
    if (this.lostPad && !this.pad && this.preference === 'auto' && this.keyboard.lastUsed > this.lostAt) {
      this.lostPad = null;
      this.dispatchEvent(new Event('change'));
    }
    const source = this.source();
    let axes = [0, 0, 0];
    let raw = null;
    if (source === 'gamepad' && live) {
      raw = Array.from(live.axes);
      axes = padAxes(raw, this.cal);
    } else if (source === 'keyboard') {
      axes = kb;
    }
    this.last = { axes, source, raw };
    return this.last;
  }
}
