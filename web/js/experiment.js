// The experiment runner (experiment.html?access=CODE): a participant joins with the access code
// the experimenter gave them, reads the consent and instructions, drives the trials in order —
// each one a live session driven through the teleop page's own code (teleop.js, embedded) — with
// a break between trials, and ends on a thank-you. The server keeps the order
// (GET /api/participant says which trial is `next`; POST /api/participant/trials/{i}/session
// refuses any other with 409 trial_out_of_order), so a reload resumes where the participant is.
//
// An online study (issue 15; web/README.md "Online studies") adds: the public link
// (experiment.html?study=ID&PROLIFIC_PID=…: enrolment, then the same flow with the access code the
// server hands out), the pre-checks before consent (prechecks.js), a consent record (a reload does
// not ask again), the questionnaires whenever one is due (questionnaire.js), a comprehension
// question before the first real trial, practice trials, invalid trials repeated, and the
// thank-you with the completion code, the redirect, and the withdrawal of one's data.
import { api, ApiError, credentials, describeError } from './api.js';
import { Messages, $, h, fmtDuration, fmtTime, serverBadge, params } from './ui.js';
import { startTeleop, joinSession, resetTeleop } from './teleop.js';
import { questionnaireForm } from './questionnaire.js';
import { runPrechecks, failureText } from './prechecks.js';

const msgs = new Messages($('#exp-messages'));
const PHASES = ['study', 'join', 'checks', 'screened', 'intro', 'form', 'comprehension', 'trial', 'break', 'done', 'withdrawn'];
const REDIRECT_S = 5;  // the notice before a redirect to the completion or screened-out URL
let P = null;          // the GET /api/participant document
let current = null;    // the trial being driven (an entry of P.trials)
let breakTimer = null;

function phase(name) {
  $('#exp-main').dataset.phase = name;
  for (const p of PHASES) $(`#exp-${p}`).hidden = p !== name;
  if (name !== 'trial') msgs.clear('trial');
}

// the trials in this participant's order (practice first); an old server without `order`: the
// protocol's
const study = () => P.experiment.study || {};
const ordered = () => (Array.isArray(P.order) && P.order.length ? P.order.map((i) => P.trials.find((t) => t.index === i)).filter(Boolean) : P.trials.slice());
const real = () => ordered().filter((t) => !t.practice);
const byIndex = (i) => P.trials.find((t) => t.index === i);
function trialName(t) {
  if (t.practice) return `Practice trial${t.label ? ` — ${t.label}` : ''}`;
  const r = real();
  return `Trial ${r.findIndex((x) => x.index === t.index) + 1} of ${r.length}${t.label ? ` — ${t.label}` : ''}`;
}
const completed = () => real().filter((t) => t.status === 'completed').length;

function trialItems(list) {
  return list.map((t) => h('li', { dataset: { status: t.status, index: String(t.index), practice: String(!!t.practice) } },
    h('span', {}, t.practice ? `Practice${t.label ? `: ${t.label}` : ''}` : (t.label || `${t.camera === 'external' ? 'external' : 'inboard'} camera`)),
    h('span', { class: 'hint' }, ` · ${t.camera} camera · ${fmtDuration(t.duration)}${t.practice ? ' · practice, not analysed' : ''}`),
    h('span', { class: `trial-status status-${t.status}` }, t.status === 'pending' ? '' : ` · ${t.status}`)));
}

// ---- the public study link ----
const accessKey = (id, pid) => `rovlab.study.${id}.${pid}`;
async function fromStudyLink(id) {
  phase('study');
  const p = params();
  const say = (title, text, actions = []) => {
    $('#study-title').textContent = title;
    $('#study-text').textContent = '';
    msgs.show('study', { tone: 'bad', title, text, actions });
  };
  let s;
  try {
    s = await api.study(id);
  } catch (e) {
    if (e instanceof ApiError && e.code === 'not_found') return say('This study link is not valid', `The server has no open study “${id}”. Check the link, or contact the researchers through the platform you came from.`);
    return say('The study could not be reached', describeError(e), [{ label: 'Try again', primary: true, onClick: () => { msgs.clear('study'); fromStudyLink(id); } }]);
  }
  document.title = `${s.name} — rovlab`;
  $('#exp-title-bar').textContent = s.name;
  $('#study-title').textContent = s.name;
  const idParam = s.id_param || 'PROLIFIC_PID';
  const pid = (p.get(idParam) || '').trim();
  if (!pid) return say('Your participant id is missing from the link', `This study's link carries your id in the “${idParam}” parameter (…&${idParam}=your id). Open the study again from the recruitment platform, or add it to the address.`);
  // the same person again in this tab: the code the server gave before (the server would give it again too)
  let known = null;
  try { known = sessionStorage.getItem(accessKey(id, pid)); } catch { /* no storage */ }
  if (!known && !s.open) return say('This study is closed', 'It does not take new participants at the moment. Thank you for your interest.');
  const body = { [idParam]: pid };
  for (const x of s.extra_params || []) if (p.get(x)) body[x] = p.get(x);
  $('#study-text').textContent = 'Joining the study…';
  let r;
  try {
    r = await api.enrol(id, body);
  } catch (e) {
    if (e instanceof ApiError && e.code === 'enrolment_closed') return say('This study is closed', 'It does not take new participants at the moment. Thank you for your interest.');
    if (e instanceof ApiError && e.code === 'quota_full') return say('This study is full', 'It has as many participants as it needs. Thank you for your interest; please return the study on the platform you came from.');
    if (e instanceof ApiError && e.code === 'forbidden') return say('You withdrew from this study', 'Your data were deleted when you withdrew, and the study cannot be taken again with the same id.');
    if (e instanceof ApiError && e.code === 'invalid_document') return say('Your participant id in the link is not valid', `${e.message} (the “${idParam}” parameter: 1–128 letters, digits, “.”, “_” or “-”).`);
    return say('Could not join the study', describeError(e), [{ label: 'Try again', primary: true, onClick: () => { msgs.clear('study'); fromStudyLink(id); } }]);
  }
  try { sessionStorage.setItem(accessKey(id, pid), r.access_code); } catch { /* the address keeps it too */ }
  // from here on the address is the personal one: a reload resumes without enrolling again
  const u = new URL(location.href);
  u.search = `?access=${encodeURIComponent(r.access_code)}`;
  history.replaceState(null, '', u);
  join(r.access_code);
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
    // a wrong code and one whose participation ended (screened out, withdrawn) look alike: 403
    const refused = e instanceof ApiError && (e.status === 401 || e.status === 403);
    msgs.show('join', { tone: 'bad', title: refused ? 'This access code is not valid' : e.status === 404 ? 'This server does not run experiments' : 'Could not join the experiment',
      text: refused ? 'The server does not know this code (a typing mistake, or an old link), or the participation it belonged to has ended (screened out by the pre-checks, or withdrawn). Check it, or ask the experimenter for your link.' : describeError(e),
      actions: refused ? [] : [{ label: 'Try again', primary: true, onClick: () => join(code) }] });
    $('#access').focus();
    return;
  }
  $('#join').disabled = false;
  // a reload (or a typed code) resumes from the address
  const u = new URL(location.href);
  u.searchParams.set('access', code);
  history.replaceState(null, '', u);
  entry();
}

// where a participant who (re)joins starts: screened out, pre-checks, or the intro (consent and
// instructions; a recorded consent is not asked again)
function entry() {
  document.title = `${P.experiment.name} — rovlab`;
  $('#exp-title-bar').textContent = `${P.experiment.name} · participant ${P.code}`;
  if (P.state === 'screened_out') return showScreened({ failures: [], redirect: study().screened_out_url, code: study().screened_out_code });
  if (needsPrechecks()) return showChecks();
  return showIntro();
}

// ---- pre-checks: for a study (a public link, or thresholds beyond WebGL); once per participant
function needsPrechecks() {
  if (P.prechecks) return false;
  const s = study();
  const t = s.prechecks || {};
  const beyondWebgl = ['min_fps', 'min_width', 'min_height', 'max_rtt_ms'].some((k) => t[k] !== null && t[k] !== undefined) || (t.input && t.input !== 'any');
  return P.source === 'public' || !!s.enrolment || beyondWebgl;
}

async function showChecks() {
  phase('checks');
  $('#checks-title').focus();
  const t = study().prechecks || { webgl: true };
  const result = await runPrechecks(t, { list: $('#check-list'), ping: () => api.ping(), inputArea: $('#check-input'), giveUp: $('#check-giveup') });
  $('#check-input').hidden = true;
  let r;
  try {
    r = await api.prechecks({ passed: result.passed, checks: result.checks, user_agent: result.user_agent });
  } catch (e) {
    msgs.show('checks', { tone: 'bad', title: 'The results of the checks could not be sent', text: describeError(e),
      actions: [{ label: 'Try again', primary: true, onClick: () => { msgs.clear('checks'); showChecks(); } }] });
    return;
  }
  // the server's verdict is the one that counts (its reasons: fps, screen, …, or <check>_missing)
  if (r.state === 'screened_out') {
    const reasons = Array.isArray(r.reasons) && r.reasons.length ? r.reasons.map((x) => String(x).replace(/_missing$/, '')) : result.failures;
    return showScreened({ failures: [...new Set(reasons)], checks: result.checks, redirect: r.redirect, code: r.code });
  }
  try { await refresh(); } catch { return; }
  showIntro();
}

function showScreened({ failures, checks = {}, redirect, code }) {
  phase('screened');
  const t = study().prechecks || {};
  $('#screened-why').replaceChildren(...(failures.length ? failures : ['unknown']).map((f) => h('li', {}, f === 'unknown' ? 'This computer or browser does not meet the study\'s requirements.' : failureText(f, checks, t))));
  $('#screened-code').textContent = code ? `Your code for the platform: ${code}` : '';
  $('#screened-code').classList.toggle('mono', !!code);
  redirectSoon(redirect, $('#screened-redirect'), 'screened');
  $('#screened-title').focus();
}

// location.assign(url) after a short notice (once per tab and participant: coming back to the
// page shows the link instead, so the thank-you's withdrawal stays reachable)
let redirectTimer = null;
function redirectSoon(url, where, kind) {
  clearTimeout(redirectTimer);
  where.replaceChildren();
  if (!url) return;
  const key = `rovlab.redirected.${P.experiment.id}.${P.code}.${kind}`;
  let before = false;
  try { before = sessionStorage.getItem(key) === '1'; } catch { /* no storage */ }
  const go = h('a', { class: 'button primary', href: url, id: `${kind}-go` }, 'Continue to the study platform');
  if (before) { where.append(h('p', {}, 'You were sent back to the study platform already. '), go); return; }
  const note = h('p', { role: 'status' }, `Returning you to the study platform in ${REDIRECT_S} s…`);
  where.append(note, go);
  redirectTimer = setTimeout(() => {
    try { sessionStorage.setItem(key, '1'); } catch { /* no storage */ }
    location.assign(url);
  }, REDIRECT_S * 1000);
  go.addEventListener('click', () => { try { sessionStorage.setItem(key, '1'); } catch { /* no storage */ } });
}

const hasConsentText = () => !!(P.experiment.consent && P.experiment.consent.trim());

function showIntro() {
  const x = P.experiment;
  $('#intro-title').textContent = x.name;
  const nPractice = P.trials.filter((t) => t.practice).length;
  $('#intro-who').textContent = `Participant ${P.code} · ${real().length} trial${real().length === 1 ? '' : 's'}${nPractice ? ` and ${nPractice} practice` : ''}, ${completed()} done${x.break_seconds ? ` · a ${x.break_seconds} s break between trials` : ''}`;
  $('#instructions').textContent = x.instructions || 'No instructions were given.';
  const hasConsent = hasConsentText();
  // a consent recorded by the server is not asked again (a reload, another visit)
  const recorded = !!P.consent;
  $('#consent-box').hidden = !hasConsent;
  $('#consent-text').textContent = x.consent || '';
  $('#consent').closest('label').hidden = recorded;
  $('#consent-recorded').hidden = !recorded;
  if (recorded) $('#consent-recorded').textContent = `You agreed on ${fmtTime(P.consent.at)} (consent version ${P.consent.version}).`;
  $('#trial-list').replaceChildren(...trialItems(ordered()));
  if ((P.next === null || P.next === undefined) && !P.pending_questionnaire) return showDone();
  const nextT = byIndex(P.next);
  const resuming = completed() > 0 || (nextT && nextT.status !== 'pending') || P.trials.some((t) => t.practice && t.status === 'completed');
  const nextName = nextT ? (nextT.practice ? 'the practice trial' : `trial ${real().indexOf(nextT) + 1}`) : '';
  $('#begin').textContent = resuming && nextT ? `Continue with ${nextName}` : nextT && !P.pending_questionnaire ? `Begin ${nextT.practice ? 'the practice trial' : 'the first trial'}` : 'Begin';
  $('#begin').disabled = hasConsent && !recorded && !$('#consent').checked;
  phase('intro');
  (hasConsent && !recorded ? $('#consent') : $('#begin')).focus();
}

// Begin: record the consent (when the experiment has a text and none is recorded), then on
async function begin() {
  // `consent: null` is the server's "none recorded yet" (a server without consent records has no such field)
  if (hasConsentText() && P.consent === null) {
    $('#begin').disabled = true;
    try {
      // the version and hash the server sent with the text shown: if the text changed since
      // (another version or hash now), the server answers consent_changed and the page shows it
      await api.consent({ version: P.experiment.consent_version || '1', text_sha256: P.experiment.consent_sha256 });
    } catch (e) {
      $('#begin').disabled = false;
      if (e instanceof ApiError && e.code === 'consent_changed') {
        msgs.show('consent', { tone: 'warn', title: 'The consent text has changed', text: 'The researchers updated it while this page was open. Please read it again.' });
        try { await refresh(); } catch { return; }
        $('#consent').checked = false;
        return showIntro();
      }
      msgs.show('consent', { tone: 'bad', title: 'Your consent could not be recorded', text: describeError(e), actions: [{ label: 'Try again', primary: true, onClick: () => { msgs.clear('consent'); begin(); } }] });
      return;
    }
    msgs.clear('consent');
    try { await refresh(); } catch { return; }
  }
  proceed(false);
}

// what comes next: a questionnaire that is due, the thank-you, the comprehension question before
// the first real trial, a break after a trial, or the next trial
function proceed(afterATrial) {
  if (P.pending_questionnaire) return showQuestionnaire(P.pending_questionnaire, afterATrial);
  if (P.next === null || P.next === undefined) return showDone();
  const nextT = byIndex(P.next);
  if (study().comprehension && nextT && !nextT.practice && P.comprehension_passed !== true) return showComprehension();
  if (afterATrial) return showBreak();
  return startTrial();
}

// ---- questionnaires ----
function showQuestionnaire(pending, afterATrial) {
  // the pending entry carries its items; else the study's questionnaire of that id
  const q = pending.items ? pending : (study().questionnaires || []).find((x) => x.id === pending.id);
  if (!q) {
    msgs.show('form', { tone: 'bad', title: 'A questionnaire is missing', text: `The server asks for “${pending.id}”, which this experiment does not describe. Tell the researchers.` });
    return;
  }
  phase('form');
  const t = pending.trial_index === null || pending.trial_index === undefined ? null : byIndex(pending.trial_index);
  const builtIn = q.kind === 'nasa_tlx' ? 'How was the trial you just drove? Rate each scale by moving its slider.'
    : q.kind === 'demographics' ? 'A few questions about you. Your answers are stored with your participant code only.' : '';
  $('#form-title').textContent = q.kind === 'nasa_tlx' ? `Workload${t ? ` — ${trialName(t)}` : ''}` : q.kind === 'demographics' ? 'About you' : (q.title || 'A few questions');
  const f = questionnaireForm(q, {
    intro: builtIn,
    submitLabel: 'Send my answers',
    onSubmit: async (answers) => {
      f.setBusy(true);
      try {
        await api.answer(q.id, { trial_index: pending.trial_index ?? null, answers });
      } catch (e) {
        f.setBusy(false);
        if (e instanceof ApiError && e.code === 'already_answered') { /* a second tab: go on */ } else if (e instanceof ApiError && e.field && e.field.startsWith('/answers/')) {
          return f.markInvalid(e.field.slice('/answers/'.length).split('/')[0], `This answer was refused: ${e.message}`);
        } else {
          return f.markInvalid(null, `Your answers could not be sent: ${describeError(e)}`);
        }
      }
      try { await refresh(); } catch { f.setBusy(false); return; }
      proceed(afterATrial);
    },
  });
  $('#form-box').replaceChildren(f.form);
  $('#form-title').focus();
}

// ---- the comprehension question (retried until right; every attempt is recorded) ----
function showComprehension() {
  const c = study().comprehension;
  phase('comprehension');
  $('#comp-question').textContent = c.question;
  $('#comp-choices').replaceChildren(...c.choices.map((x, i) => h('label', { class: 'check' }, h('input', { type: 'radio', name: 'comp', value: String(i) }), h('span', {}, x))));
  $('#comp-result').replaceChildren();
  $('#comp-submit').disabled = false;
  $('#comp-title').focus();
}
async function checkComprehension(e) {
  e.preventDefault();
  const picked = $('#comp-choices input:checked');
  if (!picked) { $('#comp-result').replaceChildren(h('div', { class: 'message', dataset: { tone: 'warn' } }, 'Choose one of the answers first.')); return; }
  $('#comp-submit').disabled = true;
  let r;
  try {
    r = await api.comprehension(Number(picked.value));
  } catch (err) {
    $('#comp-submit').disabled = false;
    $('#comp-result').replaceChildren(h('div', { class: 'message', dataset: { tone: 'bad' } }, `Your answer could not be sent: ${describeError(err)}`));
    return;
  }
  if (!r.correct) {
    $('#comp-submit').disabled = false;
    picked.checked = false;
    $('#comp-result').replaceChildren(h('div', { class: 'message', dataset: { tone: 'warn' } },
      h('strong', {}, 'Not quite.'), h('div', {}, 'Read the instructions again (they are on the first page of the study, and repeated below), then try once more.'),
      h('div', { class: 'prose' }, P.experiment.instructions || '')));
    return;
  }
  $('#comp-result').replaceChildren(h('div', { class: 'message', dataset: { tone: 'ok' } }, 'Right.'));
  try { await refresh(); } catch { return; }
  proceed(false);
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
  $('#exp-trial').dataset.practice = String(!!t.practice);
  const nReal = real().length || 1;
  const pct = Math.round((100 * completed()) / nReal);
  $('#trial-progress').setAttribute('aria-valuenow', String(pct));
  $('#trial-progress').setAttribute('aria-valuetext', `${completed()} of ${nReal} trials done`);
  $('#trial-progress > div').style.width = `${pct}%`;
  $('#trial-hint').textContent = `${t.practice ? 'A practice trial, to get used to the controls: it is not analysed. ' : ''}${t.camera === 'external' ? 'External camera: a fixed view of the vehicle and the marks.' : 'Inboard camera: the view from the bow of the vehicle.'} ${fmtDuration(t.duration)}. Press Start when you are ready, then keep the vehicle with the magenta pacer (or target) and its heading.`;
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
  // completed, but below the study's data-quality criteria: it does not count and stays next
  const now = byIndex(t.index);
  if (now && now.status === 'invalid') {
    const v = study().validity || {};
    const why = now.invalid_reason === 'too_short' ? `it was shorter than the ${v.min_seconds ?? '?'} s of driving the study needs (was it stopped early?)`
      : now.invalid_reason === 'inactive' ? 'there was too little steering in it: keep the vehicle with the pacer all the way'
        : `it did not meet the study's criteria (${now.invalid_reason || 'invalid'})`;
    msgs.show('trial', { tone: 'warn', title: 'This trial does not count', text: `${trialName(t)} was stored, but ${why}. Please drive it again.`,
      actions: [{ label: 'Repeat this trial', primary: true, onClick: () => { msgs.clear('trial'); startTrial(); } }] });
    return;
  }
  afterTrial();
}

function afterTrial() {
  proceed(true);
}

function showBreak() {
  phase('break');
  const secs = Math.max(0, Number(P.experiment.break_seconds) || 0);
  const n = completed();
  $('#break-done').textContent = `${n ? `Trial ${n} of ${real().length} done` : 'Practice done'}. Next: ${trialName(byIndex(P.next))}.`;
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
  $('#done-list').replaceChildren(...trialItems(ordered()));
  const c = P.completion || (P.state === 'completed' ? { url: study().completion_url, code: study().completion_code } : null);
  $('#completion').hidden = !(c && (c.code || c.url));
  $('#completion-code').textContent = c?.code || '—';
  $('#completion-code').closest('strong').hidden = !c?.code;
  if (c) redirectSoon(c.url, $('#completion-redirect'), 'completion'); else $('#completion-redirect').replaceChildren();
  // withdrawal: for a participant of a study (and any participant of a server that has it)
  $('#withdraw-box').hidden = false;
  $('#withdraw-confirm').hidden = true;
  $('#done-title').focus();
}

async function withdraw() {
  $('#withdraw-yes').disabled = true;
  try {
    await api.withdraw();
  } catch (e) {
    $('#withdraw-yes').disabled = false;
    msgs.show('withdraw', { tone: 'bad', title: 'Your data could not be deleted', text: describeError(e), actions: [{ label: 'Try again', primary: true, onClick: () => { msgs.clear('withdraw'); withdraw(); } }] });
    return;
  }
  clearTimeout(redirectTimer);
  msgs.clear('withdraw');
  try {
    for (let i = sessionStorage.length - 1; i >= 0; i--) {
      const k = sessionStorage.key(i);
      if (k && (k.startsWith('rovlab.study.') || k.startsWith('rovlab.trial.') || k.startsWith('rovlab.redirected.'))) sessionStorage.removeItem(k);
    }
  } catch { /* no storage */ }
  credentials.usePageToken(null);
  history.replaceState(null, '', new URL('experiment.html', location.href));
  phase('withdrawn');
  $('#withdrawn-title').focus();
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
$('#begin').addEventListener('click', begin);
$('#next-trial').addEventListener('click', () => proceed(false));
$('#comp-form').addEventListener('submit', checkComprehension);
// opening the withdrawal stops a pending redirect: the participant is reading it
$('#withdraw-box').addEventListener('toggle', () => { if ($('#withdraw-box').open) clearTimeout(redirectTimer); });
$('#withdraw').addEventListener('click', () => { $('#withdraw-confirm').hidden = false; $('#withdraw-no').focus(); });
$('#withdraw-no').addEventListener('click', () => { $('#withdraw-confirm').hidden = true; $('#withdraw').focus(); });
$('#withdraw-yes').addEventListener('click', withdraw);
serverBadge($('#server-state'));
{
  const p = params();
  const code = p.get('access');
  phase('join');
  if (code) { $('#access').value = code; join(code); } else if (p.get('study')) fromStudyLink(p.get('study')); else $('#access').focus();
}
