// The joystick: Gamepad API, an on-screen pointer/touch stick, and a keyboard fallback. One
// InputController turns whatever device is in use into axes [surge, sway, yaw], each in [-1, 1] (forward, starboard/right, clockwise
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

// Keyboard: W/S (or arrow up/down) surge, A/D sway, Q/E (or arrow left/right) yaw. The keys give
// a proportional deflection, not an on/off one (a model cannot be fitted to full-stick steps):
// while a key is held its axis approaches KEY_LEVEL (a fraction of full stick) as a first-order
// lag with time constant KEY_TAU_HOLD, so the deflection grows with the length of the hold,
//   a(t) = a0 + (s KEY_LEVEL - a0) (1 - exp(-t / KEY_TAU_HOLD))     (s = +-1, the key's sign),
// and once released it returns to centre as a first-order decay with KEY_TAU_RELEASE,
//   a(t) = a0 exp(-t / KEY_TAU_RELEASE).
// Both keys of an axis held cancel (target 0). A tap of 0.2 s gives 0.13, a hold of 1 s 0.43, and
// the deflection never exceeds KEY_LEVEL: no instant full stick (web/README.md, "Input devices").
const KEYMAP = {
  KeyW: [0, 1], ArrowUp: [0, 1], KeyS: [0, -1], ArrowDown: [0, -1],
  KeyD: [1, 1], KeyA: [1, -1],
  KeyE: [2, 1], ArrowRight: [2, 1], KeyQ: [2, -1], ArrowLeft: [2, -1],
};
export const KEY_LEVEL = 0.6;         // the deflection a held key approaches (fraction of full stick)
export const KEY_TAU_HOLD = 0.8;      // s: time constant of the approach while held
export const KEY_TAU_RELEASE = 0.25;  // s: time constant of the return to centre once released

// one step of the keyboard law for one axis: deflection a, key target t in {-1, 0, 1}, dt [s]
export function keyStep(a, t, dt) {
  const goal = t * KEY_LEVEL;
  const tau = t === 0 ? KEY_TAU_RELEASE : KEY_TAU_HOLD;
  const next = goal + (a - goal) * Math.exp(-dt / tau);
  return Math.abs(next - goal) < 1e-4 ? goal : next;
}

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
  // advances the keyboard law by dt seconds and returns the axes
  update(dt) {
    const t = this.targets();
    for (let i = 0; i < 3; i++) this.axes[i] = keyStep(this.axes[i], t[i], dt);
    return this.axes.slice();
  }
}

// The on-screen analog stick, for a mouse or a touch screen: a square pad whose knob is dragged
// (surge up/down, sway left/right) and a horizontal strip for yaw. The deflection is the knob's
// offset from the centre over the pad's half-width, clamped to the unit circle (the strip: to
// [-1, 1]); it is proportional, and returns to centre the moment the pointer is released (like
// a sprung stick). Pointer events with pointer capture: each pad follows its own finger, so both
// can be held at once on a touch screen.
export class PointerStick {
  // pad: the element for surge/sway, strip: the element for yaw (either may be missing)
  constructor(pad, strip) {
    this.pad = pad;
    this.strip = strip;
    this.axes = [0, 0, 0];
    this.lastUsed = 0;
    this.active = new Map();  // pointerId -> 'pad' | 'strip'
    this.handlers = [];
  }
  attach() {
    for (const [el, kind] of [[this.pad, 'pad'], [this.strip, 'strip']]) {
      if (!el) continue;
      const down = (e) => {
        e.preventDefault();
        try { el.setPointerCapture(e.pointerId); } catch { /* a synthetic pointer */ }
        this.active.set(e.pointerId, kind);
        this.move(el, kind, e);
      };
      const move = (e) => { if (this.active.get(e.pointerId) === kind) this.move(el, kind, e); };
      const up = (e) => {
        if (this.active.get(e.pointerId) !== kind) return;
        this.active.delete(e.pointerId);
        this.release(kind);
      };
      const list = [['pointerdown', down], ['pointermove', move], ['pointerup', up], ['pointercancel', up], ['lostpointercapture', up]];
      for (const [ev, f] of list) el.addEventListener(ev, f);
      this.handlers.push([el, list]);
    }
  }
  detach() {
    for (const [el, list] of this.handlers) for (const [ev, f] of list) el.removeEventListener(ev, f);
    this.handlers = [];
  }
  move(el, kind, e) {
    const r = el.getBoundingClientRect();
    const dx = (e.clientX - (r.left + r.width / 2)) / (r.width / 2);
    const dy = (e.clientY - (r.top + r.height / 2)) / (r.height / 2);
    if (kind === 'pad') {
      let sway = dx, surge = -dy;  // up is forward
      const n = Math.hypot(sway, surge);
      if (n > 1) { sway /= n; surge /= n; }
      this.axes[0] = surge;
      this.axes[1] = sway;
    } else {
      this.axes[2] = clamp1(dx);
    }
    this.lastUsed = performance.now();
    this.draw();
  }
  release(kind) {
    if (kind === 'pad') { this.axes[0] = 0; this.axes[1] = 0; } else this.axes[2] = 0;
    this.draw();
  }
  // the knobs where the deflection is (their CSS centres them with translate(-50%, -50%))
  draw() {
    const place = (el, x, y) => {
      const k = el?.querySelector('.knob');
      if (k) { k.style.left = `${50 + 50 * x}%`; k.style.top = `${50 - 50 * y}%`; }
    };
    place(this.pad, this.axes[1], this.axes[0]);
    place(this.strip, this.axes[2], 0);
  }
  sample() { return this.axes.slice(); }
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
  constructor({ store = new CalibrationStore(), keyboardTarget = window, stickPad = null, stickStrip = null } = {}) {
    super();
    this.store = store;
    this.keyboard = new KeyboardInput(keyboardTarget);
    this.stick = stickPad || stickStrip ? new PointerStick(stickPad, stickStrip) : null;
    this.preference = 'auto';   // auto | gamepad | keyboard | stick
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
    if (this.stick) this.stick.attach();
    window.addEventListener('gamepadconnected', this.onConnected);
    window.addEventListener('gamepaddisconnected', this.onDisconnected);
    this.poll();
  }
  detach() {
    this.keyboard.detach();
    if (this.stick) this.stick.detach();
    window.removeEventListener('gamepadconnected', this.onConnected);
    window.removeEventListener('gamepaddisconnected', this.onDisconnected);
  }
  setPreference(p) { this.preference = p; if (p === 'keyboard' || p === 'stick') this.lostPad = null; this.poll(); this.dispatchEvent(new Event('change')); }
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
    if (!this.pad && pads.length && this.preference !== 'keyboard' && this.preference !== 'stick') {
      live = pads[0];
      this.pad = { index: live.index, id: live.id };
      this.cal = this.store.get(live.id);
      this.lostPad = null;
      this.dispatchEvent(Object.assign(new Event('padconnected'), { pad: this.pad }));
      this.dispatchEvent(new Event('change'));
    }
    return live || null;
  }

  // the source the next sample comes from: 'gamepad', 'keyboard', 'stick' (the on-screen stick),
  // or 'none' (a pad was unplugged mid-trial and the participant has not chosen another device:
  // the axes are held at zero). Without a pad, 'auto' takes whichever of the keyboard and the
  // on-screen stick was used last.
  source() {
    if (this.preference === 'keyboard') return 'keyboard';
    if (this.preference === 'stick') return this.stick ? 'stick' : 'none';
    if (this.pad) return 'gamepad';
    if (this.lostPad) return 'none';
    if (this.preference === 'gamepad') return 'none';
    return this.stick && this.stick.lastUsed > this.keyboard.lastUsed ? 'stick' : 'keyboard';
  }

  // one sample at time nowMs (performance.now()): {axes, source, raw}
  sample(nowMs) {
    const dt = this.lastT === null ? 0 : Math.min(0.25, Math.max(0, (nowMs - this.lastT) / 1000));
    this.lastT = nowMs;
    const live = this.poll();
    const kb = this.keyboard.update(dt);
    // a pad unplugged mid-trial holds exactly zero until the participant decides; pressing a
    // driving key after the unplug is that decision (in auto mode): the keyboard takes over
    if (this.lostPad && !this.pad && this.preference === 'auto' && Math.max(this.keyboard.lastUsed, this.stick?.lastUsed || 0) > this.lostAt) {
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
    } else if (source === 'stick') {
      axes = this.stick.sample();
    }
    const changed = source !== this.last.source;
    this.last = { axes, source, raw };
    if (changed) this.dispatchEvent(new Event('change'));
    return this.last;
  }
}
