// The teleoperation page: choose (or be given) a scenario and camera, create a live session,
// stream the joystick at INPUT_RATE_HZ, draw the delayed frames at the display rate, acknowledge
// displayed frames, and keep the participant informed about the connection.
//
// URL parameters: scenario, camera, participant (set by an experimenter's link; they lock the
// form), session + token (join an existing session, e.g. after a page reload).
//
// The experiment runner (experiment.js) drives the same code: startTeleop({embedded: true,
// onEnd, newSessionActions}) on a page with the same view, HUD, run and joystick panels but no
// session form, then joinSession() for each trial's session and resetTeleop() between trials.
import './teleop-view.js';  // first: it fills the page's view before the lookups below
import { api, ApiError, describeError } from './api.js';
import { LiveSession, nowMs, CLOSE_CODES } from './session.js';
import { InputController, INPUT_RATE_HZ, connectedPads } from './input.js';
import { FrameBuffer } from './frames.js';
import { webglAvailable, EXTERNAL_MODEL_SCALE } from './scene.js';
import { CameraView } from './view.js';
import { Messages, $, h, fmt, fmtDuration, serverBadge, params } from './ui.js';
import { openCalibration } from './calibrate.js';
import { summaryTable } from './summary.js';
import { trackingInstruction, trialWarnings, referenceText } from './tracking.js';

const RECONNECT_MAX_ATTEMPTS = 12;
const PING_EVERY_MS = 2000;
const STALE_VIDEO_MS = 600;

const msgs = new Messages($('#messages'));
// startTeleop's options: embedded (no session form, no address rewriting), onEnd(endMessage),
// newSessionActions() -> the actions offered when a session is gone (default: start a new one)
let OPTS = {};
const input = new InputController({ stickPad: $('#stick'), stickStrip: $('#stick-yaw') });
const el = {
  scenario: $('#scenario'), camera: $('#camera'), participant: $('#participant'), create: $('#create'),
  form: $('#setup-form'), desc: $('#scenario-desc'), linkNote: $('#link-note'),
  start: $('#start'), stop: $('#stop'), conn: $('#conn'), info: $('#session-info'),
  canvas: $('#view'), note: $('#view-note'), hud: $('#hud'),
  source: $('#source'), padName: $('#pad-name'),
  summaryPanel: $('#summary-panel'), summary: $('#summary'), runLink: $('#run-link'), again: $('#again'),
};

// everything about the current session; replaced by reset()
let S = null;
function freshState() {
  return {
    id: null, token: null, wsUrl: null, scenario: null, camera: null,
    live: null, hello: null, state: 'none', // none | connecting | ready | running | stopping | ended | lost | gone
    frames: new FrameBuffer(), view: null,
    seq: 0, inputsSent: 0, rateWindow: [],
    lastAcked: -1, ended: false, endMsg: null,
    reconnectAttempt: 0, reconnectTimer: null, pingTimer: null,
    delayOwn: null,
  };
}
S = freshState();

// ---- connection state pill ----
function setConn(text, tone) {
  el.conn.textContent = text;
  el.conn.dataset.tone = tone || '';
}

// the session this tab was driving when it was left (reload, close, navigation): the server ends
// a running session whose client leaves, so the page that comes back says that, not that the
// server may have restarted
const LEFT_KEY = 'rovlab.teleop.leftRunning';
function leftWhileRunning(id) {
  try { return sessionStorage.getItem(LEFT_KEY) === id; } catch { return false; }
}
function forgetLeft() {
  try { sessionStorage.removeItem(LEFT_KEY); } catch { /* storage unavailable */ }
}

function setState(state) {
  S.state = state;
  const live = S.live && S.live.open;
  el.start.disabled = !(live && state === 'ready');
  el.stop.disabled = !(live && state === 'running');
  input.setCapture(state === 'running');
  const locked = state !== 'none';
  for (const c of [el.scenario, el.camera, el.participant, el.create]) if (c) c.disabled = locked || c.dataset.fromLink === 'true';
  if (el.create) el.create.disabled = locked;
  const labels = {
    none: ['not connected', ''], connecting: ['connecting…', 'busy'], ready: ['connected · ready to start', 'ok'],
    running: ['connected · running', 'ok'], stopping: ['stopping…', 'busy'], ended: ['run ended', ''],
    lost: ['connection lost · reconnecting', 'warn'], gone: ['session closed', 'bad'],
  };
  const [t, tone] = labels[state] || [state, ''];
  setConn(t, tone);
  showIdentWarnings();
}

function showSessionInfo() {
  el.info.replaceChildren(
    h('dt', {}, 'session'), h('dd', {}, S.id || '—'),
    h('dt', {}, 'scenario'), h('dd', {}, S.hello?.scenario?.name || S.scenario || '—'),
    h('dt', {}, 'camera'), h('dd', {}, S.hello?.scenario?.camera || S.camera || '—'),
    h('dt', {}, 'duration'), h('dd', {}, fmtDuration(S.hello?.scenario?.duration)),
    h('dt', {}, 'video delay'), h('dd', {}, S.hello ? `${fmt(S.hello.scenario.video_delay * 1000, 0)} ms` : '—'));
}

// ---- setup: scenarios, URL parameters ----
async function loadScenarios() {
  const p = params();
  const wanted = p.get('scenario');
  try {
    const { scenarios } = await api.scenarios();
    el.scenario.replaceChildren(...scenarios.map((s) => h('option', { value: s.name }, `${s.name} (${s.camera}, ${fmtDuration(s.duration)})`)));
    el.scenario.dataset.list = JSON.stringify(scenarios);
    if (wanted) {
      if (!scenarios.some((s) => s.name === wanted)) {
        msgs.show('link', { tone: 'bad', title: 'Unknown scenario in the link',
          text: `This server has no scenario called “${wanted}”. Ask the experimenter for a new link, or choose a scenario below.` });
      } else {
        el.scenario.value = wanted;
        el.scenario.dataset.fromLink = 'true';
      }
    }
    describeScenario();
    showJoinedScenario();
  } catch (e) {
    el.scenario.replaceChildren(h('option', { value: '' }, 'could not load scenarios'));
    msgs.show('scenarios', { tone: 'bad', title: 'Scenarios could not be loaded', text: describeError(e),
      actions: [{ label: 'Try again', onClick: () => { msgs.clear('scenarios'); loadScenarios(); } }] });
  }
  const cam = p.get('camera');
  if (cam === 'inboard' || cam === 'external') { el.camera.value = cam; el.camera.dataset.fromLink = 'true'; }
  if (p.get('participant')) { el.participant.value = p.get('participant'); el.participant.dataset.fromLink = 'true'; }
  el.linkNote.hidden = !(el.scenario.dataset.fromLink || el.camera.dataset.fromLink);
  setState(S.state);
}

// a joined session: the form shows what it runs (an inline scenario is not in the list)
function showJoinedScenario() {
  if (!S.hello || !el.scenario) return;
  const sc = S.hello.scenario;
  if (![...el.scenario.options].some((o) => o.value === sc.name)) el.scenario.append(h('option', { value: sc.name }, `${sc.name} (this session)`));
  el.scenario.value = sc.name;
  el.camera.value = sc.camera;
  describeScenario();
}

function describeScenario() {
  if (!el.scenario) return;
  const list = JSON.parse(el.scenario.dataset.list || '[]');
  const s = list.find((x) => x.name === el.scenario.value);
  el.desc.textContent = s ? s.description : '';
}

// ---- create or join ----
async function createSession() {
  msgs.clear('create');
  const body = { scenario: el.scenario.value };
  if (el.camera.value) body.camera = el.camera.value;
  if (el.participant.value.trim()) body.participant = el.participant.value.trim();
  if (!body.scenario) { msgs.show('create', { tone: 'bad', title: 'Choose a scenario first', text: 'The scenario list is empty or did not load.' }); return; }
  setState('connecting');
  setConn('creating session…', 'busy');
  try {
    const r = await api.createSession(body);
    S.id = r.id; S.token = r.token; S.wsUrl = r.ws_url; S.scenario = body.scenario; S.camera = r.scenario?.camera || body.camera;
    // a reload of this address rejoins the same session
    const u = new URL(location.href);
    u.searchParams.set('session', r.id);
    u.searchParams.set('token', r.token);
    history.replaceState(null, '', u);
    connect();
  } catch (e) {
    setState('none');
    const retry = { label: 'Try again', primary: true, onClick: () => createSession() };
    if (e instanceof ApiError && e.code === 'server_full') {
      msgs.show('create', { tone: 'bad', title: 'The server is full',
        text: 'It is hosting as many live sessions as it allows. Wait until another participant finishes, then try again.', actions: [retry] });
    } else if (e instanceof ApiError && e.code === 'shutting_down') {
      msgs.show('create', { tone: 'bad', title: 'The server is shutting down', text: 'Wait until it is back, then try again.', actions: [retry] });
    } else if (e instanceof ApiError && e.code === 'network') {
      msgs.show('create', { tone: 'bad', title: 'Server not reachable', text: describeError(e), actions: [retry] });
    } else {
      msgs.show('create', { tone: 'bad', title: 'The session could not be created', text: describeError(e), actions: [retry] });
    }
  }
}

function joinFromUrl(id, token) {
  S.id = id; S.token = token;
  S.wsUrl = `/ws/sessions/${encodeURIComponent(id)}?token=${encodeURIComponent(token)}`;
  connect();
}

// ---- WebSocket life cycle ----
function connect() {
  clearTimeout(S.reconnectTimer);
  if (S.live) S.live.close();
  const live = new LiveSession({ id: S.id, wsUrl: S.wsUrl });
  S.live = live;
  live.addEventListener('message', (e) => onMessage(e.msg));
  live.addEventListener('open', () => setConn('connected · waiting for the session', 'busy'));
  live.addEventListener('close', (e) => { if (S.live === live) onClose(e); });
  if (S.state !== 'lost') setState('connecting');
  showSessionInfo();
  live.connect();
}

function onMessage(m) {
  switch (m.type) {
    case 'hello': return onHello(m);
    case 'frame': return onFrame(m);
    case 'status':
      if (m.state === 'running' && S.state !== 'stopping') setState('running');
      else if (m.state === 'ready') setState('ready');
      else if (m.state === 'ended') setState('ended');
      return;
    case 'end': return onEnd(m);
    case 'error': return onServerError(m);
    default: return undefined;
  }
}

function onHello(m) {
  const first = !S.hello;
  S.hello = m;
  showJoinedScenario();
  S.reconnectAttempt = 0;
  // a page that joins a running session (after a reload within the server's reconnect grace)
  // goes on above the inputs the server already has
  if (Number.isInteger(m.last_seq) && m.last_seq > S.seq) S.seq = m.last_seq;
  const backAfterLeaving = first && !OPTS.embedded && m.state === 'running' && leftWhileRunning(S.id);
  forgetLeft();  // the session outlived the page that was left
  msgs.clear('conn');
  showSessionInfo();
  if (first) buildScene(m.scenario);
  else S.frames.reset();  // frames restart after a reconnect; the clock mapping is re-learnt
  $('#track-text').textContent = trackingInstruction(m.scenario.mission);
  showIdentWarnings();
  setState(m.state === 'running' ? 'running' : m.state === 'ended' ? 'ended' : 'ready');
  clearInterval(S.pingTimer);
  S.live.ping();
  S.pingTimer = setInterval(() => S.live && S.live.ping(), PING_EVERY_MS);
  if (m.state === 'ready') msgs.show('conn', { tone: 'ok', title: 'Connected', text: 'Press Start when you are ready. The clock starts then.' });
  if (backAfterLeaving) {
    msgs.show('conn', { tone: 'warn', title: 'Back in the run: it went on while the page was reloading',
      text: 'This page was reloaded (or left) while the run was running. The server kept the run for a few seconds, so it continues; while the page was away the vehicle received zero input. Leaving for longer ends the run.' });
    el.canvas.closest('.viewport').focus({ preventScroll: true });
  }
  // in the experiment runner the page moved on to this trial: Start is what comes next
  if (OPTS.embedded && m.state === 'ready') el.start.focus();
}

function buildScene(scn) {
  if (!webglAvailable()) {
    msgs.show('webgl', { tone: 'bad', title: 'This browser cannot draw the camera view',
      text: 'WebGL is not available. Enable hardware acceleration in the browser settings, or use another computer of the lab.' });
    return;
  }
  S.frames = new FrameBuffer({ playoutMs: Math.round(1500 / (scn.frame_rate || 30)) });
  $('#d-playout').textContent = `${S.frames.playoutMs} ms`;
  S.view = new CameraView(el.canvas, scn, { onShown: acknowledge, onError: (m) => msgs.show('view', { tone: 'bad', title: 'The camera view failed', text: `${m} Reload the page; if this happens again, use another browser or computer.`, actions: [{ label: 'Reload', onClick: () => location.reload() }] }) });
  $('#d-renderer').textContent = `${S.view.info.name}${S.view.info.software ? ' (software: reduced resolution)' : ''}`;
  if (S.view.info.software) {
    msgs.show('software', { tone: 'warn', title: 'No graphics acceleration',
      text: 'This browser draws the view in software, so it is shown at a reduced resolution. Enable hardware acceleration in the browser settings for a sharper view.' });
  }
  el.note.textContent = `Press Start when you are ready. The camera view appears with the first frame, one video delay (${Math.round(scn.video_delay * 1000)} ms) after the start.`;
  el.hud.hidden = false;
  $('#hud-camera').textContent = scn.camera === 'external' ? `EXTERNAL CAM · model ×${EXTERNAL_MODEL_SCALE}` : 'INBOARD CAM';
}

// before a trial: what would keep this run from being identified (the device, the duration)
function showIdentWarnings() {
  const scn = S.hello?.scenario;
  const ws = scn && S.state === 'ready' ? trialWarnings({ device: input.source(), duration: scn.duration, mission: scn.mission }) : [];
  if (!ws.length) { msgs.clear('ident'); return; }
  msgs.show('ident', { tone: 'warn', title: ws.map((w) => w.title).join(' · '), text: ws.map((w) => w.text).join(' ') });
}

function onFrame(f) {
  S.frames.push(f, nowMs());
  el.note.hidden = true;
  $('#d-frames').textContent = String(S.frames.received);
  if (S.state === 'ready' && f.t_sim > 0) setState('running');
}

function onEnd(m) {
  S.ended = true;
  S.endMsg = m;
  stopTimers();
  setState('ended');
  msgs.clear('conn'); msgs.clear('pad');
  const ok = m.status === 'completed';
  if (OPTS.onEnd) { OPTS.onEnd(m); return; }
  // the session token (in the fragment: never sent in a request line) lets the run page read
  // this one run on a server with an admin key
  const runHref = `run.html?id=${encodeURIComponent(m.run_id)}${S.token ? `#token=${encodeURIComponent(S.token)}` : ''}`;
  msgs.show('end', { tone: ok ? 'ok' : 'warn', title: `Run ${m.status}`, text: `The run is stored as ${m.run_id}.`, actions: [{ label: 'Open the run page', href: runHref }] });
  el.summaryPanel.hidden = false;
  el.summary.replaceChildren(summaryTable(m.summary || {}));
  el.runLink.href = runHref;
  const u = new URL(location.href);
  u.searchParams.delete('session'); u.searchParams.delete('token');
  history.replaceState(null, '', u);
}

function onServerError(m) {
  // our own Stop (or the run's end) crossing a last message in flight: nothing went wrong
  if (m.code === 'session_ended' && (S.ended || S.state === 'stopping' || S.state === 'ended')) return;
  const texts = {
    input_rate_exceeded: 'The browser sent joystick samples faster than the server accepts. Close other tabs of this page.',
    session_ended: 'This session has already ended.',
    numerical_failure: 'The simulation failed numerically and was stopped; the record up to that point is stored.',
    idle_timeout: 'The session was closed because nothing happened for too long.',
    shutting_down: 'The server is shutting down for a restart.',
  };
  msgs.show('server-error', { tone: 'bad', title: `Server: ${m.code}`, text: texts[m.code] ? `${texts[m.code]} (${m.message})` : m.message });
}

function stopTimers() {
  clearInterval(S.pingTimer);
  clearTimeout(S.reconnectTimer);
  S.pingTimer = null;
}

function onClose(e) {
  clearInterval(S.pingTimer);
  if (S.ended) return;
  const why = CLOSE_CODES[e.code] || `code ${e.code}`;
  if (e.code === 4000) return gone('The session was closed after being idle too long', 'Its run is stored. Start a new session to continue.');
  if (e.code === 1008 && e.helloReceived) {
    return gone('The server closed the session', `${e.lastError ? e.lastError.message : 'policy violation'} (${why}). Start a new session.`);
  }
  if (!e.helloReceived && S.state !== 'lost') return checkRefused(e);
  // the connection dropped: keep trying while the session exists
  setState('lost');
  const restart = e.code === 1012 || e.lastError?.code === 'shutting_down';
  scheduleReconnect(restart ? 'The server is restarting.' : `The connection to the server was lost (${why}).`);
}

// the socket never got a hello: the session is gone, or the token (or origin) was refused
async function checkRefused(e) {
  try {
    const s = await api.session(S.id);
    if (s.state === 'ended') return gone('This session has ended', 'Its run is in the runs list. Start a new session to drive again.');
    setState('gone');
    msgs.show('conn', { tone: 'bad', title: 'The session link was refused',
      text: `The server did not accept this link's token for session ${S.id} (wrong or expired token, or this page is not an allowed origin; ${CLOSE_CODES[e.code] || e.code}). Ask the experimenter for a new link, or start a new session.`,
      actions: newSessionActions() });
  } catch (err) {
    if (err instanceof ApiError && err.code === 'not_found') return gone('This session does not exist', `There is no live session ${S.id} on the server: it ended, or the server was restarted. Start a new session.`);
    if (err instanceof ApiError && err.code === 'network') { setState('lost'); return scheduleReconnect('The server is not reachable.'); }
    gone('The session could not be checked', describeError(err));
  }
}

function gone(title, text) {
  if (!OPTS.embedded && S.id && leftWhileRunning(S.id)) {
    title = 'The run was ended when this page was left';
    text = `Session ${S.id} was running when the page was reloaded or closed; the server ends a run whose page stays away for more than a few seconds (its reconnect grace) and stores what was driven as an aborted run. Start a new session to drive again.`;
    forgetLeft();
  }
  stopTimers();
  setState('gone');
  msgs.show('conn', { tone: 'bad', title, text, actions: newSessionActions({ runsLink: true }) });
}

function newSessionActions({ runsLink = false } = {}) {
  if (OPTS.newSessionActions) return OPTS.newSessionActions();
  return [{ label: 'Start a new session', primary: true, onClick: reset }, ...(runsLink ? [{ label: 'See the runs', href: 'runs.html' }] : [])];
}

function scheduleReconnect(reason) {
  clearTimeout(S.reconnectTimer);
  if (S.reconnectAttempt >= RECONNECT_MAX_ATTEMPTS) {
    setConn('disconnected', 'bad');
    msgs.show('conn', { tone: 'bad', title: 'Could not reconnect', text: `${reason} Gave up after ${RECONNECT_MAX_ATTEMPTS} attempts. Joystick input is not being sent.`,
      actions: [{ label: 'Try again', primary: true, onClick: () => { S.reconnectAttempt = 0; attemptReconnect(reason); } }, ...newSessionActions().map((a) => ({ ...a, primary: false }))] });
    return;
  }
  const delay = Math.min(8000, 500 * 2 ** S.reconnectAttempt);
  const due = Date.now() + delay;
  // one message, whose countdown line is updated in place (buttons keep their focus)
  const box = msgs.show('conn', { tone: 'warn', title: 'Connection lost — joystick input is paused', text: reason,
    actions: [{ label: 'Reconnect now', primary: true, onClick: () => attemptReconnect(reason) }] });
  const countdown = h('div', { class: 'hint' });
  box.querySelector('.buttons').before(countdown);
  const tick = () => {
    const left = Math.max(0, Math.ceil((due - Date.now()) / 1000));
    countdown.textContent = `Reconnecting in ${left} s (attempt ${S.reconnectAttempt + 1} of ${RECONNECT_MAX_ATTEMPTS}).`;
    if (Date.now() >= due) return attemptReconnect(reason);
    S.reconnectTimer = setTimeout(tick, Math.min(1000, Math.max(0, due - Date.now())));
    return undefined;
  };
  tick();
}

async function attemptReconnect(reason) {
  clearTimeout(S.reconnectTimer);
  S.reconnectAttempt++;
  setConn('reconnecting…', 'busy');
  try {
    const s = await api.session(S.id);
    if (s.state === 'ended') return gone('The session ended while the connection was down', 'Its run is stored. Start a new session to continue.');
    connect();
  } catch (err) {
    if (err instanceof ApiError && err.code === 'not_found') {
      return gone('The session no longer exists on the server',
        'The server was restarted (or the session ended) while the connection was down. What was driven until then is stored as an interrupted run.');
    }
    setState('lost');
    scheduleReconnect(err instanceof ApiError && err.code === 'network' ? 'The server is not reachable.' : reason);
  }
}

function reset() {
  stopTimers();
  if (S.live) S.live.close();
  if (S.view) S.view.dispose();
  S = freshState();
  msgs.clearAll();
  if (el.summaryPanel) el.summaryPanel.hidden = true;
  el.hud.hidden = true;
  el.note.hidden = false;
  el.note.textContent = OPTS.embedded ? 'The camera view appears when the trial\'s session is ready.' : 'Choose a scenario and create a session to see the camera.';
  // a fresh canvas: the old WebGL context belongs to the disposed renderer
  const c = el.canvas.cloneNode(false);
  el.canvas.replaceWith(c);
  el.canvas = c;
  if (!OPTS.embedded) {
    const u = new URL(location.href);
    u.searchParams.delete('session'); u.searchParams.delete('token');
    history.replaceState(null, '', u);
  }
  showSessionInfo();
  setState('none');
  for (const k of ['d-frames', 'd-inputs']) $(`#${k}`).textContent = '0';
  updatePadMessage();
}

// ---- input loop: INPUT_RATE_HZ, independent of the display ----
function inputTick() {
  const now = performance.now();
  const sample = input.sample(now);
  drawAxes(sample);
  drawInputLabel(sample.source);
  if (S.state !== 'running' || !S.live || !S.live.open) return;
  const msg = { type: 'input', seq: S.seq + 1, t_client: Math.round(nowMs()), axes: sample.axes.map((v) => Math.round(v * 1e4) / 1e4) };
  if (S.live.send(msg)) {
    S.seq = msg.seq;
    S.inputsSent++;
    S.rateWindow.push(now);
    while (S.rateWindow.length && S.rateWindow[0] < now - 2000) S.rateWindow.shift();
    $('#d-inputs').textContent = String(S.inputsSent);
    $('#d-rate').textContent = `${(S.rateWindow.length / 2).toFixed(0)} Hz`;
  }
}

// the HUD names the input device from the input loop, not the display loop: it is right from the
// first sample, before the first (delayed) frame reaches the screen
function drawInputLabel(src) {
  const paused = S.state !== 'running' || !S.live?.open;
  const text = `INPUT ${src === 'none' ? 'NONE (pad unplugged)' : String(src).toUpperCase()}${paused && S.state !== 'ready' && S.state !== 'ended' ? ' · PAUSED' : ''}`;
  const el = $('#hud-input');
  if (el.textContent !== text) el.textContent = text;
}

function drawAxes(sample) {
  for (let i = 0; i < 3; i++) {
    const v = sample.axes[i];
    const bar = $(`#bar-${i}`);
    bar.style.left = `${50 + Math.min(0, v) * 50}%`;
    bar.style.width = `${Math.abs(v) * 50}%`;
    $(`#val-${i}`).textContent = v.toFixed(2);
  }
}

// ---- display loop ----
function renderFrame() {
  requestAnimationFrame(renderFrame);
  if (!S.view) return;
  const now = nowMs();
  const view = S.frames.at(S.frames.playTime(now));
  if (!view) return;
  S.view.show(view.state, view.older.k);
  drawHud(view.older, view, now);
}

// frame k reached the screen at t (Unix ms): acknowledge it once, in order
function acknowledge(k, t) {
  // after the end the buffer's last frames are still shown: the ended session takes no acks
  // (it would answer each with a session_ended error)
  if (S.ended || k <= S.lastAcked || !S.live || !S.live.open) return;
  if (S.live.send({ type: 'frame_ack', k, t_client: Math.round(t) })) S.lastAcked = k;
  const f = S.frames.byK(k);
  if (f) ownDelay(f, t);
  if (S.view?.scale) $('#d-scale').textContent = `${Math.round(S.view.scale * 100)} %`;
}

// own estimate of the effective delay: display time (on the server's clock, via ping/pong) minus
// the time the frame was simulated, taken as t_server - video_delay (t_server: when it was sent)
function ownDelay(frame, now) {
  const off = S.live?.clockOffset;
  if (off === null || off === undefined || !Number.isFinite(frame.t_server) || !S.hello) return;
  const simulatedAt = frame.t_server - S.hello.scenario.video_delay * 1000;
  S.delayOwn = now + off - simulatedAt;
}

function drawHud(f, view, now) {
  if (!f) return;
  const hud = f.hud || {};
  const scn = S.hello?.scenario || {};
  $('#hud-time').textContent = `${fmt(hud.t ?? f.t_sim, 1)} / ${fmt(scn.duration, 0)} s`;
  $('#hud-marks').textContent = hud.marks_total ? `${hud.marks_reached} / ${hud.marks_total}` : '—';
  const next = (f.marks || []).find((m) => !m.reached);
  $('#hud-next').textContent = next ? `next #${next.i + 1}: ${fmt(next.range, 1)} m, ${next.bearing_deg >= 0 ? '+' : ''}${fmt(next.bearing_deg, 0)}°` : '';
  $('#hud-ref').textContent = referenceText(view.state, scn.mission);
  $('#hud-delay').textContent = Number.isFinite(hud.delay_ms) ? `${Math.round(hud.delay_ms)} ms` : 'measuring…';
  $('#hud-delay-own').textContent = Number.isFinite(S.delayOwn) ? `this screen: ${Math.round(S.delayOwn)} ms` : '';
  const p = view.state.pose;
  $('#hud-heading').textContent = `HDG ${String(Math.round(((p.psi_deg % 360) + 360) % 360)).padStart(3, '0')}°`;
  $('#hud-depth').textContent = `DEPTH ${fmt(p.z, 2)} m`;
  const src = input.last.source;
  $('#hud-sat').dataset.on = String(!!hud.saturated);
  // the problems that matter while driving also show inside the view (it may be full screen)
  const alert = $('#hud-alert');
  const problem = S.state === 'lost' ? 'CONNECTION LOST — joystick input paused, reconnecting…'
    : S.state === 'gone' ? 'SESSION CLOSED — see the message above the view'
      : src === 'none' && S.state === 'running' ? 'GAMEPAD UNPLUGGED — zero input is sent; plug it back in, use the on-screen stick, or press W/A/S/D/Q/E to drive with the keyboard' : '';
  alert.hidden = !problem;
  alert.textContent = problem;
  const age = S.frames.lastArrival ? now - S.frames.lastArrival : 0;
  const v = $('#hud-video');
  if (S.state === 'running' && age > STALE_VIDEO_MS) { v.textContent = `NO VIDEO FOR ${(age / 1000).toFixed(1)} s`; v.className = 'stale'; }
  else if (view.held && S.state === 'running') { v.textContent = 'holding newest frame'; v.className = 'stale'; }
  else { v.textContent = ''; v.className = ''; }
  if (S.live?.rtt !== null && S.live?.rtt !== undefined) $('#d-rtt').textContent = `${Math.round(S.live.rtt)} ms`;
}

// ---- gamepad messages ----
function updatePadMessage() {
  const pads = connectedPads();
  const src = input.source();
  if (input.pad) {
    const cal = input.cal;
    el.padName.textContent = `Gamepad: ${input.pad.id}${cal?.calibrated_at ? ' (calibrated)' : ' (not calibrated: defaults)'}`;
  } else {
    el.padName.textContent = pads.length ? `${pads.length} gamepad(s) connected, not in use.` : 'No gamepad detected.';
  }
  if (input.lostPad && src === 'none') {
    msgs.show('pad', { tone: S.state === 'running' ? 'bad' : 'warn', title: 'The gamepad was unplugged',
      text: `“${input.lostPad.id}” is gone. The vehicle now receives zero input (it holds its course references) until you plug the gamepad back in — or press a driving key (W/A/S/D/Q/E): the keyboard then takes over.`,
      actions: [{ label: 'Use the keyboard', primary: true, onClick: () => { el.source.value = 'keyboard'; input.setPreference('keyboard'); } }] });
  } else if (!input.pad && src !== 'keyboard') {
    msgs.show('pad', { tone: 'warn', title: 'No gamepad', text: 'Plug in the gamepad and press any of its buttons (browsers show a gamepad only after a button press), or choose the keyboard.',
      actions: [{ label: 'Use the keyboard', onClick: () => { el.source.value = 'keyboard'; input.setPreference('keyboard'); } }] });
  } else if (!input.pad && el.source.value === 'auto' && !msgs.has('pad-info')) {
    msgs.clear('pad');
    msgs.show('pad-info', { tone: 'info', title: 'No gamepad detected — the keyboard drives',
      text: 'To use a gamepad, plug it in and press one of its buttons. Or drag the on-screen stick (mouse or touch). Keyboard: W/S surge, A/D sway, Q/E yaw.' });
  } else {
    msgs.clear('pad');
  }
  if (input.pad || el.source.value === 'keyboard' || el.source.value === 'stick') msgs.clear('pad-info');
  showIdentWarnings();
}

// ---- the host's handles (experiment runner) ----
// join a session created elsewhere ({id, token, ws_url}: the POST .../session answer)
export function joinSession(r) {
  S.id = r.id; S.token = r.token; S.wsUrl = r.ws_url || `/ws/sessions/${encodeURIComponent(r.id)}?token=${encodeURIComponent(r.token)}`;
  S.scenario = r.scenario?.name || null; S.camera = r.scenario?.camera || null;
  connect();
}
export function resetTeleop() { reset(); }
export function teleopState() { return S.state; }

// ---- wiring ----
let started = false;
export function startTeleop(opts = {}) {
  if (started) throw new Error('startTeleop runs once per page');
  started = true;
  OPTS = opts;
  if (el.form) el.form.addEventListener('submit', (e) => { e.preventDefault(); createSession(); });
  if (el.scenario) el.scenario.addEventListener('change', describeScenario);
  // after Start the focus goes to the view: Start becomes disabled (its focus would be lost to the
  // page) and a key meant for driving must not press Stop
  el.start.addEventListener('click', () => { if (S.live?.send({ type: 'start' })) { msgs.clear('conn'); $('#viewport').focus({ preventScroll: true }); } });
  el.stop.addEventListener('click', () => { if (S.live?.send({ type: 'stop' })) setState('stopping'); });
  if (el.again) el.again.addEventListener('click', reset);
  el.source.addEventListener('change', () => input.setPreference(el.source.value));
  $('#calibrate').addEventListener('click', () => openCalibration(input));
  $('#fullscreen').addEventListener('click', toggleFullscreen);
  window.addEventListener('keydown', (e) => {
    if (e.code === 'KeyF' && !e.ctrlKey && !e.metaKey && !e.altKey && !(e.target instanceof HTMLInputElement)) toggleFullscreen();
  });
  function toggleFullscreen() {
    if (document.fullscreenElement) document.exitFullscreen();
    else $('#viewport').requestFullscreen?.().catch(() => {});
  }
  new ResizeObserver(() => S.view && S.view.resize()).observe($('#viewport'));
  input.addEventListener('change', updatePadMessage);
  input.attach();
  window.addEventListener('beforeunload', (e) => { if (S.state === 'running') { e.preventDefault(); e.returnValue = ''; } });
  window.addEventListener('pagehide', () => {
    try { if (S.state === 'running' && S.id) sessionStorage.setItem(LEFT_KEY, S.id); } catch { /* storage unavailable */ }
  });

  serverBadge($('#server-state'));
  setInterval(() => serverBadge($('#server-state')), 15000);
  setState('none');
  showSessionInfo();
  updatePadMessage();
  if (!opts.embedded) loadScenarios();
  setInterval(inputTick, 1000 / INPUT_RATE_HZ);
  requestAnimationFrame(renderFrame);
  if (!opts.embedded) {
    const p = params();
    if (p.get('session') && p.get('token')) joinFromUrl(p.get('session'), p.get('token'));
  }
}
