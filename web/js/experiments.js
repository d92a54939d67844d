// The experimenter's page (admin key): the experiments on the server, a new one from the form or
// from a pasted JSON protocol (POST /api/experiments), and for one experiment (?id=) its trials,
// its participants with their trial statuses, and new participants with their links.
import { api, ApiError, describeError } from './api.js';
import { Messages, $, h, fmt, fmtTime, fmtDuration, serverBadge, params, adminKeyBox, authActions } from './ui.js';
import { DEFAULT_INSTRUCTIONS, MIN_TRIAL_S, IDENT_WINDOW_S, VALIDATION_S } from './tracking.js';

const msgs = new Messages($('#messages'));
const pmsgs = new Messages($('#p-messages'));  // next to the participant form
const keyBox = adminKeyBox($('#admin-key-box'), { onChange: () => { loadList(); if (selected) openExperiment(selected); } });
let scenarios = [];
let selected = params().get('id');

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
  $('#detail-title').textContent = x.name;
  $('#detail-meta').replaceChildren(...[['id', x.id], ['created', fmtTime(x.created_at)], ['break', `${fmt(x.break_seconds)} s`], ['participants', String(ps.participants.length)]]
    .flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, v)]));
  $('#detail-links').replaceChildren(
    h('a', { class: 'button', href: `experiment-report.html?id=${encodeURIComponent(x.id)}` }, 'Report (Tables 1–3)'),
    h('a', { class: 'button', href: `runs.html?experiment=${encodeURIComponent(x.id)}` }, 'Runs of this experiment'));
  $('#detail-trials tbody').replaceChildren(...x.trials.map((t) => h('tr', {},
    h('td', { class: 'num' }, String(t.index + 1)), h('td', {}, t.label || '—'), h('td', {}, t.scenario_name), h('td', {}, t.camera), h('td', { class: 'num' }, fmtDuration(t.duration)))));
  $('#participants-table tbody').replaceChildren(...ps.participants.map((p) => h('tr', { dataset: { participant: p.code } },
    h('td', { class: 'mono' }, p.code), h('td', {}, fmtTime(p.created_at)),
    h('td', {}, h('span', { class: 'trial-chips' }, p.trials.map((t) => (t.run_id
      ? h('a', { class: `chip status-${t.status}`, href: `run.html?id=${encodeURIComponent(t.run_id)}`, title: `trial ${t.index + 1}: ${t.status}` }, `${t.index + 1}: ${t.status}`)
      : h('span', { class: `chip status-${t.status}`, title: `trial ${t.index + 1}: ${t.status}` }, `${t.index + 1}: ${t.status}`))))),
    h('td', {}, h('button', { type: 'button', class: 'small', 'aria-label': `Show the link of ${p.code} again`, onclick: () => linkAgain(p.code) }, 'Show link')))));
  if (!ps.participants.length) $('#participants-table tbody').replaceChildren(h('tr', {}, h('td', { colspan: 4 }, 'No participants yet: add one above.')));
  $('#exp-detail').scrollIntoView({ block: 'start' });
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
    return t;
  });
  return body;
}

// the server names the field of an error by JSON pointer (/trials/1/camera): point at it
function focusField(field, fromJson) {
  if (!field || fromJson) return;
  const m = field.match(/^\/trials\/(\d+)\/(\w+)/);
  let el = null;
  if (m) el = $('#trial-rows tbody').children[Number(m[1])]?.querySelector(`[name=${m[2]}]`);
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
serverBadge($('#server-state'));
loadScenarios();
loadList();
if (selected) openExperiment(selected);
