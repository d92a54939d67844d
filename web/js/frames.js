// Playout of delayed frames. The server sends each frame video_delay after it simulated it; the
// display shows, at wall time `now`, the state interpolated at sim time
//   t_play = (now - offset - playout) / 1000
// where offset maps sim time to this client's clock (the earliest arrival seen over the last
// few seconds, so network jitter does not shift it) and playout is a fixed jitter margin. The
// state is interpolated between the two frames around t_play and held at the newest frame when
// t_play is past it: never extrapolated. The replay drives the same interpolation by sim time.

const OFFSET_WINDOW_MS = 3000;

function lerp(a, b, f) { return a + (b - a) * f; }
// shortest way round, degrees
function lerpDeg(a, b, f) {
  let d = ((b - a) % 360 + 540) % 360 - 180;
  return a + d * f;
}

// state between frames a and b (b newer), f in [0, 1]
export function interpolate(a, b, f) {
  if (!b || f <= 0) return a;
  if (f >= 1) return b;
  const pa = a.pose, pb = b.pose;
  const pose = {
    x: lerp(pa.x, pb.x, f), y: lerp(pa.y, pb.y, f), z: lerp(pa.z, pb.z, f),
    phi_deg: lerpDeg(pa.phi_deg, pb.phi_deg, f), theta_deg: lerpDeg(pa.theta_deg, pb.theta_deg, f),
    psi_deg: lerpDeg(pa.psi_deg, pb.psi_deg, f),
  };
  // the tracked reference (pacer / target) moves smoothly between frames, like the pose
  const ta = a.target, tb = b.target;
  const target = ta && tb ? {
    ...ta, x: lerp(ta.x, tb.x, f), y: lerp(ta.y, tb.y, f), psi_deg: lerpDeg(ta.psi_deg, tb.psi_deg, f),
  } : ta;
  // marks: positions are fixed; reached flips at a frame, never in between
  return { ...a, t_sim: lerp(a.t_sim, b.t_sim, f), pose, target, interpolated: true };
}

export class FrameBuffer {
  constructor({ playoutMs = 50, capacity = 600 } = {}) {
    this.playoutMs = playoutMs;
    this.capacity = capacity;
    this.frames = [];       // ordered by t_sim
    this.arrivals = [];     // [arrival ms, arrival - t_sim*1000] for the offset estimate
    this.offset = null;
    this.received = 0;
    this.outOfOrder = 0;
    this.lastArrival = null;
  }
  reset() {
    this.frames = [];
    this.arrivals = [];
    this.offset = null;
    this.lastArrival = null;
  }
  // nowMs: this client's wall clock when the frame arrived (performance.timeOrigin based)
  push(frame, nowMs) {
    const last = this.frames[this.frames.length - 1];
    if (last && frame.t_sim <= last.t_sim) { this.outOfOrder++; return; }
    this.frames.push(frame);
    if (this.frames.length > this.capacity) this.frames.splice(0, this.frames.length - this.capacity);
    this.received++;
    this.lastArrival = nowMs;
    const o = nowMs - frame.t_sim * 1000;
    this.arrivals.push([nowMs, o]);
    while (this.arrivals.length && this.arrivals[0][0] < nowMs - OFFSET_WINDOW_MS) this.arrivals.shift();
    let min = Infinity;
    for (const [, v] of this.arrivals) if (v < min) min = v;
    this.offset = min;
  }
  newest() { return this.frames[this.frames.length - 1] || null; }
  // the frame numbered k, if still held (searched from the newest: acks are for recent frames)
  byK(k) {
    for (let i = this.frames.length - 1; i >= 0; i--) if (this.frames[i].k === k) return this.frames[i];
    return null;
  }

  // the sim time to show at wall time nowMs
  playTime(nowMs) {
    if (this.offset === null) return null;
    return (nowMs - this.offset - this.playoutMs) / 1000;
  }

  // {state, older, newer, f, held} at sim time t: state interpolated between the frames around t;
  // held = true when t is past the newest frame (the newest frame is shown, not extrapolated)
  at(t) {
    const fr = this.frames;
    if (!fr.length || t === null) return null;
    const n = fr.length;
    if (t >= fr[n - 1].t_sim) return { state: fr[n - 1], older: fr[n - 1], newer: null, f: 0, held: t > fr[n - 1].t_sim };
    if (t <= fr[0].t_sim) return { state: fr[0], older: fr[0], newer: null, f: 0, held: false };
    // binary search: fr[lo].t_sim <= t < fr[lo + 1].t_sim
    let lo = 0, hi = n - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (fr[mid].t_sim <= t) lo = mid; else hi = mid;
    }
    const a = fr[lo], b = fr[hi];
    const f = (t - a.t_sim) / (b.t_sim - a.t_sim);
    return { state: interpolate(a, b, f), older: a, newer: b, f, held: false };
  }
}
