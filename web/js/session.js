// One WebSocket connection to a live session (/ws/sessions/{id}?token=…, api/PROTOCOL.md).
// Thin on purpose: it opens, parses, sends, and reports how it closed; the page decides whether
// and how to reconnect (it needs the REST API to tell a restarted server from a refused token).

export const CLOSE_CODES = {
  1000: 'normal end',
  1001: 'going away',
  1006: 'connection lost (no close frame)',
  1008: 'policy violation',
  1009: 'message too big',
  1011: 'server error',
  1012: 'service restart',
  4000: 'idle timeout',
};

export function wsUrlFor(wsUrl) {
  const u = new URL(wsUrl, location.href);
  if (u.protocol === 'http:') u.protocol = 'ws:';
  else if (u.protocol === 'https:') u.protocol = 'wss:';
  return u.toString();
}

// wall clock in Unix epoch ms (monotonic within the page)
export const nowMs = () => performance.timeOrigin + performance.now();

// Events: 'open', 'message' (e.msg: the parsed JSON), 'close' (e.code, e.reason, e.wasOpen,
// e.helloReceived, e.lastError: the last error message the server sent before closing).
export class LiveSession extends EventTarget {
  constructor({ id, wsUrl }) {
    super();
    this.id = id;
    this.url = wsUrlFor(wsUrl);
    this.ws = null;
    this.sent = 0;
    this.received = 0;
    // clock offset server - client from ping/pong (the sample with the smallest round trip)
    this.pongs = [];
    this.clockOffset = null;
    this.rtt = null;
  }

  get open() { return !!this.ws && this.ws.readyState === WebSocket.OPEN; }

  connect() {
    this.close();
    const ws = new WebSocket(this.url);
    this.ws = ws;
    let wasOpen = false, helloReceived = false, lastError = null;
    ws.onopen = () => { wasOpen = true; this.dispatchEvent(new Event('open')); };
    ws.onmessage = (ev) => {
      if (ws !== this.ws) return;
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      if (!msg || typeof msg.type !== 'string') return;
      this.received++;
      if (msg.type === 'hello') helloReceived = true;
      if (msg.type === 'error') lastError = msg;
      if (msg.type === 'pong') this.onPong(msg);
      this.dispatchEvent(Object.assign(new Event('message'), { msg }));
    };
    ws.onclose = (ev) => {
      if (ws !== this.ws) return;
      this.ws = null;
      this.dispatchEvent(Object.assign(new Event('close'), { code: ev.code, reason: ev.reason, wasOpen, helloReceived, lastError }));
    };
  }

  // false when the socket is not open: the caller must not count the message as sent
  send(msg) {
    if (!this.open) return false;
    this.ws.send(JSON.stringify(msg));
    this.sent++;
    return true;
  }

  // t_pong: when the pong of the previous ping arrived, so that the server completes the NTP
  // exchange and reads frame_ack.t_client on its own clock (api/PROTOCOL.md, "The measured delay")
  ping() {
    const msg = { type: 'ping', t_client: Math.round(nowMs()) };
    if (this.pongArrived !== null && this.pongArrived !== undefined) msg.t_pong = Math.round(this.pongArrived);
    this.pongArrived = null;
    const ok = this.send(msg);
    if (ok) this.lastPing = msg.t_client;
    return ok;
  }

  onPong(msg) {
    const t1 = nowMs();
    if (!Number.isFinite(msg.t_client) || !Number.isFinite(msg.t_server)) return;
    if (msg.t_client === this.lastPing) this.pongArrived = t1;  // the answer to the last ping
    const rtt = t1 - msg.t_client;
    this.pongs.push({ rtt, offset: msg.t_server - (msg.t_client + t1) / 2 });
    if (this.pongs.length > 20) this.pongs.shift();
    const best = this.pongs.reduce((a, b) => (b.rtt < a.rtt ? b : a));
    this.rtt = rtt;
    this.clockOffset = best.offset;
  }

  close(code = 1000) {
    const ws = this.ws;
    this.ws = null;
    if (ws && (ws.readyState === WebSocket.OPEN || ws.readyState === WebSocket.CONNECTING)) {
      try { ws.close(code); } catch { /* already closing */ }
    }
  }
}
