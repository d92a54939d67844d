// The experiment runner (experiment.html?access=CODE): a participant joins with the access code
// the experimenter gave them, reads the consent and instructions, drives the trials in order —
// each one a live session driven through the teleop page's own code (teleop.js, embedded) — with
// a break between trials, and ends on a thank-you. The server keeps the order
// (GET /api/participant says which trial is `next`; POST /api/participant/trials/{i}/session
// refuses any other with 409 trial_out_of_order), so a reload resumes where the participant is.
import { api, ApiError, credentials, describeError } from './api.js';
import { Messages, $, h, fmtDuration, serverBadge, params } from './ui.js';
import { startTeleop, joinSession, resetTeleop } from './teleop.js';

const msgs = new Messages($('#exp-messages'));
const PHASES = ['join', 'intro', 'trial', 'break', 'done'];
let P = null;          // the GET /api/participant document
let current = null;    // the trial being driven (an entry of P.trials)
let breakTimer = null;

function phase(name) {
  $('#exp-main').dataset.phase = name;
  for (const p of PHASES) $(`#exp-${p}`).hidden = p !== name;
  if (name !== 'trial') msgs.clear('trial');
}

const trialName = (t) => `Trial ${t.index + 1} of ${P.trials.length}${t.label ? ` — ${t.label}` : ''}`;
const completed = () => P.trials.filter((t) => t.status === 'completed').length;

function trialItems(list) {
  return list.map((t) => h('li', { dataset: { status: t.status, index: String(t.index) } },
    h('span', {}, t.label || `${t.camera === 'external' ? 'external' : 'inboard'} camera`),
    h('span', { class: 'hint' }, ` · ${t.camera} camera · ${fmtDuration(t.duration)}`),
    h('span', { class: `trial-status status-${t.status}` }, t.status === 'pending' ? '' : ` · ${t.status}`)));
}

// ---- join ----
async function join(code) {
  code = String(code || '').trim();
  if (!code) return;
  credentials.usePageToken(code);
  msgs.clear('join');
  $('#join').disabled = true;
  try {
    P = await api.participant();
  } catch (e) {
    $('#join').disabled = false;
    credentials.usePageToken(null);
    phase('join');
    const refused = e instanceof ApiError && (e.status === 401 || e.status === 403);
    msgs.show('join', { tone: 'bad', title: refused ? 'This access code is not valid' : e.status === 404 ? 'This server does not run experiments' : 'Could not join the experiment',
      text: refused ? 'The server does not know this code (a typing mistake, or an old link). Check it, or ask the experimenter for your link.' : describeError(e),
      actions: refused ? [] : [{ label: 'Try again', primary: true, onClick: () => join(code) }] });
    $('#access').focus();
    return;
  }
  $('#join').disabled = false;
  // a reload (or a typed code) resumes from the address
  const u = new URL(location.href);
  u.searchParams.set('access', code);
  history.replaceState(null, '', u);
  showIntro();
}

function showIntro() {
  const x = P.experiment;
  document.title = `${x.name} — rovlab`;
  $('#exp-title-bar').textContent = `${x.name} · participant ${P.code}`;
  $('#intro-title').textContent = x.name;
  $('#intro-who').textContent = `Participant ${P.code} · ${P.trials.length} trial${P.trials.length === 1 ? '' : 's'}, ${completed()} done${x.break_seconds ? ` · a ${x.break_seconds} s break between trials` : ''}`;
  $('#instructions').textContent = x.instructions || 'No instructions were given.';
  const hasConsent = !!(x.consent && x.consent.trim());
  $('#consent-box').hidden = !hasConsent;
  $('#consent-text').textContent = x.consent || '';
  $('#trial-list').replaceChildren(...trialItems(P.trials));
  if (P.next === null || P.next === undefined) return showDone();
  const resuming = completed() > 0 || P.trials.find((t) => t.index === P.next)?.status !== 'pending';
  $('#begin').textContent = resuming ? `Continue with trial ${P.next + 1}` : 'Begin the first trial';
  $('#begin').disabled = hasConsent && !$('#consent').checked;
  phase('intro');
  (hasConsent ? $('#consent') : $('#begin')).focus();
}

// ---- trials ----
// the session of a trial, kept in this tab (sessionStorage) so that a reload rejoins it: the
// server refuses a second session of a running trial (409 trial_running)
const sessionKey = (index) => `rovlab.trial.${P.experiment.id}.${P.code}.${index}`;
function remember(index, r) {
  try { sessionStorage.setItem(sessionKey(index), JSON.stringify({ id: r.id, token: r.token, ws_url: r.ws_url })); } catch { /* storage off: no rejoin */ }
}
function forget(index) {
  try { sessionStorage.removeItem(sessionKey(index)); } catch { /* nothing kept */ }
}
function remembered(index) {
  try { return JSON.parse(sessionStorage.getItem(sessionKey(index)) || 'null'); } catch { return null; }
}
async function startTrial() {
  clearInterval(breakTimer);
  const t = P.trials.find((x) => x.index === P.next);
  if (!t) return showDone();
  current = t;
  resetTeleop();
  phase('trial');
  $('#trial-title').textContent = trialName(t);
  const pct = Math.round((100 * completed()) / P.trials.length);
  $('#trial-progress').setAttribute('aria-valuenow', String(pct));
  $('#trial-progress').setAttribute('aria-valuetext', `${completed()} of ${P.trials.length} trials done`);
  $('#trial-progress > div').style.width = `${pct}%`;
  $('#trial-hint').textContent = `${t.camera === 'external' ? 'External camera: a fixed view of the vehicle and the marks.' : 'Inboard camera: the view from the bow of the vehicle.'} ${fmtDuration(t.duration)}. Press Start when you are ready, then keep the vehicle with the magenta pacer (or target) and its heading.`;
  // this tab's own live session of the trial (the page was reloaded mid-trial): join it again,
  // as teleop.html does, rather than start a second one
  const mine = remembered(t.index);
  if (mine) {
    try {
      const live = await api.session(mine.id);
      if (live.state !== 'ended') { joinSession(mine); return; }
    } catch { /* gone: a new session below */ }
    forget(t.index);
  }
  let r;
  try {
    r = await api.trialSession(t.index);
  } catch (e) {
    return trialRefused(e);
  }
  remember(t.index, r);
  joinSession(r);  // Start gets the focus when the session is ready
}

async function trialRefused(e) {
  if (e instanceof ApiError && e.code === 'trial_out_of_order') {
    // another tab (or an earlier visit) moved on: take the server's word for what is next
    await refresh();
    msgs.show('trial', { tone: 'warn', title: 'That trial is not the next one', text: `The server says the next trial is ${P.next === null ? 'none (all done)' : P.next + 1}. ${describeError(e)}`,
      actions: [{ label: P.next === null ? 'Finish' : `Go to trial ${P.next + 1}`, primary: true, onClick: () => (P.next === null ? showDone() : startTrial()) }] });
    return;
  }
  if (e instanceof ApiError && e.code === 'trial_running') {
    // this tab's own session of the trial (a reload): join it again, as teleop.html does
    const mine = remembered(current.index);
    if (mine) { joinSession(mine); return; }
    msgs.show('trial', { tone: 'warn', title: 'This trial is already running', text: 'Another tab or window (maybe on another computer) is driving it now. Close it, or wait until it ends, then try again.',
      actions: [{ label: 'Try again', primary: true, onClick: () => { msgs.clear('trial'); startTrial(); } }] });
    return;
  }
  const full = e instanceof ApiError && e.code === 'server_full';
  msgs.show('trial', { tone: 'bad', title: full ? 'The server is full' : 'The trial could not be started',
    text: full ? 'It is hosting as many live sessions as it allows. Wait a moment, then try again.' : describeError(e),
    actions: [{ label: 'Try again', primary: true, onClick: () => { msgs.clear('trial'); startTrial(); } }] });
}

async function refresh() {
  try { P = await api.participant(); } catch (e) { msgs.show('refresh', { tone: 'bad', title: 'The experiment could not be read', text: describeError(e), actions: [{ label: 'Try again', primary: true, onClick: () => { msgs.clear('refresh'); refresh().then(afterTrial, () => {}); } }] }); throw e; }
  msgs.clear('refresh');
}

// the trial's session ended (the `end` message): completed -> break or thank-you; otherwise the
// trial stays next and can be repeated
async function onTrialEnd(m) {
  const t = current;
  forget(t.index);
  try { await refresh(); } catch { return; }
  if (m.status !== 'completed') {
    msgs.show('trial', { tone: 'warn', title: `The trial ended ${m.status}`, text: `${trialName(t)} did not complete, so it is repeated. Press the button when you are ready.`,
      actions: [{ label: 'Repeat this trial', primary: true, onClick: () => { msgs.clear('trial'); startTrial(); } }] });
    return;
  }
  afterTrial();
}

function afterTrial() {
  if (P.next === null || P.next === undefined) return showDone();
  showBreak();
}

function showBreak() {
  phase('break');
  const secs = Math.max(0, Number(P.experiment.break_seconds) || 0);
  const n = completed();
  $('#break-done').textContent = `Trial ${n} of ${P.trials.length} done. Next: ${trialName(P.trials.find((x) => x.index === P.next))}.`;
  const btn = $('#next-trial');
  const due = Date.now() + secs * 1000;
  const tick = () => {
    const left = Math.max(0, Math.ceil((due - Date.now()) / 1000));
    $('#break-count').textContent = left > 0 ? `${Math.floor(left / 60)}:${String(left % 60).padStart(2, '0')}` : 'Ready';
    $('#break-hint').textContent = left > 0 ? 'Take a rest: let go of the joystick, look away from the screen. The next trial can start when the break is over.' : 'Start the next trial when you are ready.';
    btn.disabled = left > 0;
    if (left <= 0) { clearInterval(breakTimer); btn.focus(); }
  };
  clearInterval(breakTimer);
  tick();
  if (secs > 0) breakTimer = setInterval(tick, 250);
}

function showDone() {
  phase('done');
  $('#done-list').replaceChildren(...trialItems(P.trials));
  $('#done-title').focus();
}

// the teleop code asks what to offer when a trial's session is gone (server restart, refused)
function newSessionActions() {
  return [{ label: 'Repeat this trial', primary: true, onClick: async () => {
    try { await refresh(); } catch { return; }
    if (P.next === null) showDone(); else startTrial();
  } }];
}

// ---- wiring ----
startTeleop({ embedded: true, onEnd: onTrialEnd, newSessionActions });
$('#join-form').addEventListener('submit', (e) => { e.preventDefault(); join($('#access').value); });
$('#consent').addEventListener('change', () => { $('#begin').disabled = !$('#consent').checked; });
$('#begin').addEventListener('click', startTrial);
$('#next-trial').addEventListener('click', startTrial);
serverBadge($('#server-state'));
{
  const code = params().get('access');
  phase('join');
  if (code) { $('#access').value = code; join(code); } else $('#access').focus();
}
