// The experimenter's page (admin key): the experiments on the server, a new one from the form or
// from a pasted JSON protocol (POST /api/experiments), and for one experiment (?id=) its trials,
// its participants with their trial statuses, and new participants with their links.
import { api, ApiError, describeError, download } from './api.js';
import { Messages, $, h, fmt, fmtTime, fmtDuration, serverBadge, params, adminKeyBox, authActions } from './ui.js';
import { DEFAULT_INSTRUCTIONS, MIN_TRIAL_S, IDENT_WINDOW_S, VALIDATION_S } from './tracking.js';

const msgs = new Messages($('#messages'));
const pmsgs = new Messages($('#p-messages'));  // next to the participant form
const keyBox = adminKeyBox($('#admin-key-box'), { onChange: () => { loadList(); if (selected) openExperiment(selected); } });
let scenarios = [];
let selected = params().get('id');
let monitorTimer = null;
const MONITOR_EVERY_MS = 3000;

function showError(key, title, e, retry) {
  const actions = authActions(e, keyBox) || [];
  if (retry) actions.push({ label: 'Try again', onClick: retry });
  msgs.show(key, { tone: 'bad', title, text: describeError(e), actions });
}

// ---- the list ----
async function loadList() {
  const tbody = $('#exp-table tbody');
  $('#exp-count').textContent = 'loading…';
  try {
    const { experiments, total } = await api.experiments();
    msgs.clear('list');
    $('#exp-count').textContent = `${total ?? experiments.length} experiment${(total ?? experiments.length) === 1 ? '' : 's'}.`;
    tbody.replaceChildren(...experiments.map((x) => h('tr', { dataset: { experiment: x.id } },
      h('td', {}, x.name), h('td', { class: 'mono' }, x.id), h('td', {}, fmtTime(x.created_at)),
      h('td', { class: 'num' }, String(x.trials?.length ?? '—')), h('td', { class: 'num' }, String(x.participants ?? '—')),
      h('td', {}, h('a', { href: `experiments.html?id=${encodeURIComponent(x.id)}`, onclick: (e) => { e.preventDefault(); openExperiment(x.id); } }, 'participants'), ' · ',
        h('a', { href: `experiment-report.html?id=${encodeURIComponent(x.id)}` }, 'report'), ' · ',
        h('a', { href: `runs.html?experiment=${encodeURIComponent(x.id)}` }, 'runs')))));
    if (!experiments.length) tbody.replaceChildren(h('tr', {}, h('td', { colspan: 6 }, 'No experiments yet: create one below.')));
  } catch (e) {
    $('#exp-count').textContent = '';
    tbody.replaceChildren();
    showError('list', e.code === 'unauthorized' || e.code === 'forbidden' ? 'The experiments need the admin key' : 'The experiments could not be loaded', e, loadList);
  }
}

// ---- one experiment ----
async function openExperiment(id) {
  selected = id;
  const u = new URL(location.href);
  u.searchParams.set('id', id);
  history.replaceState(null, '', u);
  let x, ps;
  try {
    [x, ps] = await Promise.all([api.experiment(id), api.participants(id)]);
  } catch (e) {
    $('#exp-detail').hidden = true;
    showError('detail', e.code === 'not_found' ? `No experiment ${id}` : 'The experiment could not be loaded', e, () => openExperiment(id));
    return;
  }
  msgs.clear('detail');
  $('#exp-detail').hidden = false;
  $('#delete-confirm').hidden = true;
  showStudy(x);
  $('#detail-title').textContent = x.name;
  $('#detail-meta').replaceChildren(...[['id', x.id], ['created', fmtTime(x.created_at)], ['break', `${fmt(x.break_seconds)} s`], ['participants', String(ps.participants.length)]]
    .flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, v)]));
  $('#detail-links').replaceChildren(
    h('a', { class: 'button', href: `experiment-report.html?id=${encodeURIComponent(x.id)}` }, 'Report (Tables 1–3)'),
    h('a', { class: 'button', href: `runs.html?experiment=${encodeURIComponent(x.id)}` }, 'Runs of this experiment'));
  $('#detail-trials tbody').replaceChildren(...x.trials.map((t) => h('tr', {},
    h('td', { class: 'num' }, String(t.index + 1)), h('td', {}, t.label || '—'), h('td', {}, t.scenario_name), h('td', {}, t.camera), h('td', { class: 'num' }, fmtDuration(t.duration)))));
  $('#participants-table tbody').replaceChildren(...ps.participants.map((p) => h('tr', { dataset: { participant: p.code, state: p.state || '' } },
    h('td', { class: 'mono' }, p.code, p.external_id ? h('div', { class: 'hint' }, p.external_id) : null), h('td', {}, fmtTime(p.created_at)),
    h('td', {}, p.state || '—', p.source === 'public' ? h('div', { class: 'hint' }, 'public link') : null),
    h('td', {}, h('span', { class: 'trial-chips' }, (p.trials || []).map((t) => (t.run_id
      ? h('a', { class: `chip status-${t.status}`, href: `run.html?id=${encodeURIComponent(t.run_id)}`, title: `trial ${t.index + 1}: ${t.status}` }, `${t.index + 1}: ${t.status}`)
      : h('span', { class: `chip status-${t.status}`, title: `trial ${t.index + 1}: ${t.status}` }, `${t.index + 1}: ${t.status}`))))),
    h('td', {}, p.state === 'withdrawn' ? '' : h('button', { type: 'button', class: 'small', 'aria-label': `Show the link of ${p.code} again`, onclick: () => linkAgain(p.code) }, 'Show link')),
    h('td', {}, p.state === 'withdrawn' ? h('span', { class: 'hint' }, 'data deleted') : h('button', { type: 'button', class: 'small danger', 'aria-label': `Delete participant ${p.code} and their data`, onclick: () => deleteParticipant(p.code) }, 'Delete')))));
  if (!ps.participants.length) $('#participants-table tbody').replaceChildren(h('tr', {}, h('td', { colspan: 6 }, 'No participants yet: add one above.')));
  $('#exp-detail').scrollIntoView({ block: 'start' });
}

// ---- an online study: the public link, open/close, quota, the live monitor ----
function showStudy(x) {
  const st = x.study || {};
  const enrol = st.enrolment;
  $('#study-box').hidden = !enrol && !x.public_link;
  clearTimeout(monitorTimer);
  if (!$('#study-box').hidden) {
    const idParam = enrol?.id_param || 'PROLIFIC_PID';
    const extra = enrol?.extra_params || [];
    const base = new URL(x.public_link || `experiment.html?study=${encodeURIComponent(x.id)}`, location.href);
    // in Prolific's placeholder syntax ({{%NAME%}}), which Prolific replaces by each participant's
    // values; an experimenter on another platform edits the copied link to that platform's syntax
    let link = `${base.toString()}&${idParam}={{%${idParam}%}}`;
    for (const e of extra) link += `&${e}={{%${e}%}}`;
    const input = h('input', { type: 'text', readonly: true, value: link, class: 'mono', id: 'public-link-text', 'aria-label': 'The public link of the study' });
    const copy = h('button', { type: 'button', onclick: async () => {
      try { await navigator.clipboard.writeText(link); copy.textContent = 'Copied'; } catch { input.select(); copy.textContent = 'Press Ctrl+C'; }
    } }, 'Copy');
    $('#public-link').replaceChildren(h('p', {}, `Enrolment is ${enrol?.open === false ? 'closed' : 'open'}${enrol?.quota ? ` · quota ${enrol.quota}` : ' · no quota'} · order ${st.order || 'fixed'}. The public link (the participant's id in “${idParam}”; the same id rejoins):`),
      h('div', { class: 'row' }, input, h('div', { class: 'shrink' }, copy)));
    $('#study-toggle').textContent = enrol?.open === false ? 'Open enrolment' : 'Close enrolment';
    $('#study-toggle').dataset.open = String(enrol?.open !== false);
    $('#study-quota').value = enrol?.quota ?? '';
    pollMonitor(x.id);  // only for a study: the monitor lives in its box
  }
}

async function patchStudy(body) {
  try {
    const x = await api.patchStudy(selected, body);
    msgs.clear('study');
    showStudy(x);
  } catch (e) {
    showError('study', 'The enrolment could not be changed', e);
  }
}

async function pollMonitor(id) {
  clearTimeout(monitorTimer);
  if (selected !== id || $('#exp-detail').hidden) return;
  let m;
  try {
    m = await api.monitor(id);
  } catch (e) {
    if (e instanceof ApiError && (e.code === 'not_found' || e.status === 404)) { $('#monitor-at').textContent = '(not available on this server)'; return; }
    $('#monitor-at').textContent = `(could not be read: ${e.message}; trying again)`;
    monitorTimer = setTimeout(() => pollMonitor(id), MONITOR_EVERY_MS * 2);
    return;
  }
  const c = m.counts || {};
  $('#monitor-counts').replaceChildren(...['enrolled', 'screened_out', 'consented', 'in_progress', 'completed', 'withdrawn']
    .flatMap((k) => [h('dt', {}, k.replace('_', ' ')), h('dd', { dataset: { count: k } }, String(c[k] ?? 0))]));
  $('#monitor-trials tbody').replaceChildren(...(m.trials || []).map((t) => h('tr', { dataset: { trial: String(t.index) } },
    h('td', {}, `${t.index + 1}${t.label ? `: ${t.label}` : ''}${t.practice ? ' (practice)' : ''}`),
    ...['started', 'completed', 'invalid', 'aborted', 'dropped_out'].map((k) => h('td', { class: 'num' }, String(t[k] ?? 0))))));
  $('#monitor-at').textContent = `· live, updated ${new Date(m.at || Date.now()).toLocaleTimeString()}`;
  monitorTimer = setTimeout(() => pollMonitor(id), MONITOR_EVERY_MS);
}

async function deleteParticipant(code) {
  if (!window.confirm(`Delete participant ${code} and all their data (runs, samples, inputs, answers, consent)? This cannot be undone; it is recorded in the audit log.`)) return;
  try {
    const r = await api.deleteParticipant(selected, code);
    pmsgs.show('participant', { tone: 'ok', title: `Participant ${code} deleted`, text: `${r.deleted?.runs ?? 0} run(s) and ${r.deleted?.answers ?? 0} answer(s) removed.` });
    openExperiment(selected);
    loadList();
  } catch (e) {
    pmsgs.show('participant', { tone: 'bad', title: `Participant ${code} could not be deleted`, text: describeError(e), actions: authActions(e, keyBox) || [] });
  }
}

function askDeleteExperiment() {
  const box = $('#delete-confirm');
  const name = $('#detail-title').textContent;
  box.hidden = false;
  box.replaceChildren(h('strong', {}, `Delete “${name}” (${selected}) with all its participants, runs and answers?`),
    h('div', {}, 'This cannot be undone. Export the data first if you need them.'),
    h('div', { class: 'buttons' },
      h('button', { type: 'button', class: 'danger', id: 'delete-experiment-yes', onclick: deleteExperiment }, 'Yes, delete everything'),
      h('button', { type: 'button', onclick: () => { box.hidden = true; $('#delete-experiment').focus(); } }, 'No, keep it')));
  $('#delete-experiment-yes').focus();
}

async function deleteExperiment() {
  const id = selected;
  try {
    await api.deleteExperiment(id);
  } catch (e) {
    showError('delete', 'The experiment could not be deleted', e);
    return;
  }
  clearTimeout(monitorTimer);
  selected = null;
  $('#exp-detail').hidden = true;
  const u = new URL(location.href);
  u.searchParams.delete('id');
  history.replaceState(null, '', u);
  msgs.show('delete', { tone: 'ok', title: `Experiment ${id} deleted`, text: 'With its participants, their runs and answers (recorded in the audit log).' });
  loadList();
}

async function exportData() {
  const name = ($('#detail-title').textContent || 'experiment').replace(/[^A-Za-z0-9_-]+/g, '_');
  try {
    await download(api.exportUrl(selected), `${name}-${selected}.zip`);
  } catch (e) {
    showError('export', 'The export could not be downloaded', e);
  }
}

// a participant's link (it holds their access code: their credential) with a copy button
function showLink(r, title) {
  const link = new URL(r.link, location.href).toString();
  const input = h('input', { type: 'text', readonly: true, value: link, class: 'mono', 'aria-label': `Link for ${r.code}` });
  const copy = h('button', { type: 'button', onclick: async () => {
    try { await navigator.clipboard.writeText(link); copy.textContent = 'Copied'; } catch { input.select(); copy.textContent = 'Press Ctrl+C'; }
  } }, 'Copy');
  $('#new-links').querySelector(`[data-participant="${CSS.escape(r.code)}"]`)?.remove();
  $('#new-links').prepend(h('div', { class: 'message', dataset: { tone: 'ok', participant: r.code } },
    h('strong', {}, title),
    h('div', { class: 'row' }, input, h('div', { class: 'shrink' }, copy)),
    h('div', { class: 'hint' }, `Access code ${r.access_code}. Whoever has this link drives as ${r.code}: give it only to them.`)));
}

async function linkAgain(code) {
  try {
    showLink(await api.participantOf(selected, code), `The link of participant ${code} (again):`);
    pmsgs.clear('participant');
  } catch (e) {
    pmsgs.show('participant', { tone: 'bad', title: `The link of ${code} could not be read`, text: describeError(e), actions: authActions(e, keyBox) || [] });
  }
}

async function addParticipant(e) {
  e.preventDefault();
  const code = $('#p-code').value.trim();
  pmsgs.clear('participant');
  try {
    const r = await api.addParticipant(selected, code);
    showLink(r, `Participant ${r.code} added — their link:`);
    $('#p-code').value = '';
    openExperiment(selected);
    loadList();
  } catch (err) {
    if (err instanceof ApiError && err.code === 'duplicate_participant') {
      pmsgs.show('participant', { tone: 'bad', title: `The code ${code} is already used in this experiment`, text: 'Choose another code: each participant of an experiment has their own.' });
      $('#p-code').focus();
    } else {
      pmsgs.show('participant', { tone: 'bad', title: 'The participant could not be added', text: describeError(err), actions: authActions(err, keyBox) || [] });
      $('#p-code').focus();
    }
  }
}

// ---- a new experiment ----
function scenarioOptions(value) {
  return scenarios.map((s) => h('option', { value: s.name, selected: s.name === value }, `${s.name} (${s.camera}, ${fmtDuration(s.duration)})`));
}

function addTrialRow(t = {}) {
  const tbody = $('#trial-rows tbody');
  const n = tbody.children.length;
  const id = (k) => `t${n}-${k}`;
  const row = h('tr', {},
    h('td', { class: 'num' }, String(n + 1)),
    h('td', {}, h('label', { for: id('scenario'), class: 'visually-hidden' }, `Trial ${n + 1} scenario`), h('select', { id: id('scenario'), name: 'scenario' }, scenarioOptions(t.scenario))),
    h('td', {}, h('label', { for: id('camera'), class: 'visually-hidden' }, `Trial ${n + 1} camera`), h('select', { id: id('camera'), name: 'camera' },
      h('option', { value: '' }, 'as the scenario says'), h('option', { value: 'inboard', selected: t.camera === 'inboard' }, 'inboard'), h('option', { value: 'external', selected: t.camera === 'external' }, 'external'))),
    h('td', {}, h('label', { for: id('label'), class: 'visually-hidden' }, `Trial ${n + 1} label`), h('input', { type: 'text', id: id('label'), name: 'label', maxlength: '100', value: t.label || '' })),
    h('td', {}, h('label', { for: id('duration'), class: 'visually-hidden' }, `Trial ${n + 1} duration in seconds`), h('input', { type: 'number', id: id('duration'), name: 'duration', min: '1', step: '1', value: t.duration || '' })),
    h('td', {}, h('label', { for: id('practice'), class: 'visually-hidden' }, `Trial ${n + 1} is a practice trial`), h('input', { type: 'checkbox', id: id('practice'), name: 'practice', checked: !!t.practice })),
    h('td', {}, h('button', { type: 'button', 'aria-label': `Remove trial ${n + 1}`, onclick: () => { row.remove(); renumber(); checkTrials(); } }, 'Remove')));
  row.addEventListener('input', checkTrials);
  row.addEventListener('change', checkTrials);
  tbody.append(row);
  checkTrials();
}

// the experimenter is told which trials cannot give an identifiable run (too short: under the
// identification window plus the validation interval, tracking.js), and what the devices give
function checkTrials() {
  const box = $('#trial-warnings');
  if (!box) return;
  const short = [];
  [...$('#trial-rows tbody').children].forEach((r, i) => {
    const name = r.querySelector('[name=scenario]').value;
    const sc = scenarios.find((x) => x.name === name);
    const d = r.querySelector('[name=duration]').value;
    const duration = d !== '' ? Number(d) : sc?.duration;
    const tooShort = sc?.mission !== 'open_loop' && Number.isFinite(duration) && duration < MIN_TRIAL_S;
    r.querySelector('[name=duration]').toggleAttribute('data-too-short', tooShort);
    if (tooShort) short.push(`trial ${i + 1} (${Math.round(duration)} s)`);
  });
  box.replaceChildren(
    ...(short.length ? [h('div', { class: 'message', dataset: { tone: 'warn' }, role: 'status' },
      h('strong', {}, `Too short to be identified: ${short.join(', ')}`),
      h('div', {}, `A trial needs at least ${MIN_TRIAL_S} s for its run to be identified: the ${IDENT_WINDOW_S} s identification window (the paper's) and ${VALIDATION_S} s after it for Table 2's non-identified interval. Shorter runs are stored, but their identification is flagged.`))] : []),
    h('p', { class: 'hint' }, 'Devices: a gamepad or the on-screen stick (mouse or touch) give proportional input a model can be fitted to; the keyboard gives ramped steps (web/README.md, "Input devices") and participants who use it are warned before each trial.'));
}

function renumber() {
  [...$('#trial-rows tbody').children].forEach((r, i) => { r.firstChild.textContent = String(i + 1); });
}

function formProtocol() {
  const f = $('#create-form').elements;
  const body = { name: f.name.value.trim(), instructions: f.instructions.value, break_seconds: Number(f.break_seconds.value) };
  if (f.consent.value.trim()) body.consent = f.consent.value;
  body.trials = [...$('#trial-rows tbody').children].map((r) => {
    const t = { scenario: r.querySelector('[name=scenario]').value };
    const cam = r.querySelector('[name=camera]').value; if (cam) t.camera = cam;
    const label = r.querySelector('[name=label]').value.trim(); if (label) t.label = label;
    const d = r.querySelector('[name=duration]').value; if (d !== '') t.duration = Number(d);
    if (r.querySelector('[name=practice]').checked) t.practice = true;
    return t;
  });
  if (f.s_on.checked) {
    const num = (el) => (el.value === '' ? undefined : Number(el.value));
    const str = (el) => el.value.trim() || undefined;
    const st = { order: f.s_order.value };
    if (f.s_public.checked) {
      st.enrolment = { open: true, id_param: str(f.s_id_param) || 'PROLIFIC_PID' };
      if (num(f.s_quota) !== undefined) st.enrolment.quota = num(f.s_quota);
    }
    for (const [k, el] of [['completion_url', f.s_completion_url], ['completion_code', f.s_completion_code], ['screened_out_url', f.s_screened_url], ['screened_out_code', f.s_screened_code]]) if (str(el)) st[k] = str(el);
    const pc = { webgl: true, input: f.s_input.value };
    for (const [k, el] of [['min_fps', f.s_min_fps], ['min_width', f.s_min_width], ['min_height', f.s_min_height], ['max_rtt_ms', f.s_max_rtt]]) if (num(el) !== undefined) pc[k] = num(el);
    st.prechecks = pc;
    const qs = [];
    if (f.s_demographics.checked) qs.push({ id: 'demographics', kind: 'demographics', when: 'before_trials' });
    if (f.s_tlx.checked) qs.push({ id: 'tlx', kind: 'nasa_tlx', weights: f.s_tlx_weights.checked, when: 'after_each_trial' });
    if (qs.length) st.questionnaires = qs;
    const v = {};
    if (num(f.s_min_seconds) !== undefined) v.min_seconds = num(f.s_min_seconds);
    if (num(f.s_min_activity) !== undefined) v.min_input_activity = num(f.s_min_activity);
    if (Object.keys(v).length) st.validity = v;
    if (str(f.s_comp_q)) {
      st.comprehension = { question: str(f.s_comp_q), choices: f.s_comp_choices.value.split('\n').map((x) => x.trim()).filter(Boolean),
        answer: (num(f.s_comp_answer) ?? 1) - 1 };
    }
    body.study = st;
    if (str(f.s_consent_version)) body.consent_version = str(f.s_consent_version);
  }
  return body;
}

// the study block's fields by the JSON pointer the server names
const STUDY_FIELDS = {
  '/study/order': 's_order', '/study/enrolment/quota': 's_quota', '/study/enrolment/id_param': 's_id_param',
  '/study/completion_url': 's_completion_url', '/study/completion_code': 's_completion_code',
  '/study/screened_out_url': 's_screened_url', '/study/screened_out_code': 's_screened_code',
  '/study/prechecks/min_fps': 's_min_fps', '/study/prechecks/min_width': 's_min_width', '/study/prechecks/min_height': 's_min_height',
  '/study/prechecks/max_rtt_ms': 's_max_rtt', '/study/prechecks/input': 's_input',
  '/study/validity/min_seconds': 's_min_seconds', '/study/validity/min_input_activity': 's_min_activity',
  '/study/comprehension/question': 's_comp_q', '/study/comprehension/choices': 's_comp_choices', '/study/comprehension/answer': 's_comp_answer',
  '/consent_version': 's_consent_version',
};

// the server names the field of an error by JSON pointer (/trials/1/camera): point at it
function focusField(field, fromJson) {
  if (!field || fromJson) return;
  const m = field.match(/^\/trials\/(\d+)\/(\w+)/);
  let el = null;
  const studyField = Object.entries(STUDY_FIELDS).find(([k]) => field === k || field.startsWith(`${k}/`));
  if (m) el = $('#trial-rows tbody').children[Number(m[1])]?.querySelector(`[name=${m[2]}]`);
  else if (studyField) { $('#study-form').open = true; el = $('#create-form').elements[studyField[1]]; }
  else el = $('#create-form').elements[field.slice(1)];
  if (el && el.focus) { el.setAttribute('aria-invalid', 'true'); el.focus(); }
}

async function create(body, fromJson) {
  msgs.clear('create');
  for (const el of document.querySelectorAll('[aria-invalid]')) el.removeAttribute('aria-invalid');
  try {
    const x = await api.createExperiment(body);
    msgs.show('create', { tone: 'ok', title: `Experiment “${x.name}” created`, text: `Its id is ${x.id}. Add participants to get their links.` });
    await loadList();
    openExperiment(x.id);
  } catch (e) {
    showError('create', 'The experiment was not created', e);
    focusField(e.field, fromJson);
  }
}

async function loadScenarios() {
  try {
    ({ scenarios } = await api.scenarios());
  } catch (e) {
    showError('scenarios', 'The scenarios could not be loaded', e, loadScenarios);
    return;
  }
  msgs.clear('scenarios');
  // what the participant is to track, said the way the runner says it (tracking.js)
  if (!$('#x-instructions').value.trim()) $('#x-instructions').value = DEFAULT_INSTRUCTIONS;
  $('#trial-rows tbody').replaceChildren();
  // the paper's pair by default: the marks with the inboard camera, then with the external one
  const pick = (cam) => (scenarios.find((s) => s.camera === cam && s.name.startsWith('paper_marks')) || scenarios.find((s) => s.camera === cam))?.name;
  const inb = pick('inboard');
  const ext = pick('external');
  addTrialRow({ scenario: inb, camera: 'inboard' });
  addTrialRow({ scenario: ext || inb, camera: 'external' });
}

$('#add-trial').addEventListener('click', () => addTrialRow({ scenario: scenarios[0]?.name }));
$('#create-form').addEventListener('submit', (e) => { e.preventDefault(); create(formProtocol(), false); });
$('#json-form').addEventListener('submit', (e) => {
  e.preventDefault();
  let body;
  try { body = JSON.parse($('#x-json').value); } catch (err) {
    msgs.show('create', { tone: 'bad', title: 'The pasted protocol is not JSON', text: `${err.message}. Paste the body of POST /api/experiments: {"name": …, "instructions": …, "trials": [...]}.` });
    return;
  }
  create(body, true);
});
$('#add-participant').addEventListener('submit', addParticipant);
$('#study-toggle').addEventListener('click', () => patchStudy({ open: $('#study-toggle').dataset.open !== 'true' }));
$('#study-quota-set').addEventListener('click', () => {
  const v = $('#study-quota').value;
  patchStudy({ quota: v === '' ? null : Number(v) });
});
$('#export').addEventListener('click', exportData);
$('#delete-experiment').addEventListener('click', askDeleteExperiment);
serverBadge($('#server-state'));
loadScenarios();
loadList();
if (selected) openExperiment(selected);
