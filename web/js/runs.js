// The runs list: GET /api/runs with the filters of the form (mirrored in the address, so a
// filtered list can be bookmarked or sent to a colleague) and offset paging.
import { api, download, describeError } from './api.js';
import { Messages, $, h, fmt, fmtTime, fmtDuration, serverBadge, params, adminKeyBox, authActions } from './ui.js';

const msgs = new Messages($('#messages'));
const form = $('#filters');
const FIELDS = ['status', 'camera', 'scenario', 'experiment', 'participant', 'limit'];
const keyBox = adminKeyBox($('#admin-key-box'), { onChange: () => loadExperiments().then(load) });
let experimentNames = new Map();
let offset = 0;

function readUrl() {
  const p = params();
  for (const f of FIELDS) {
    const v = p.get(f);
    if (!v) continue;
    const el = form.elements[f];
    // an experiment in the address that the list has not loaded (yet) still filters
    if (el.tagName === 'SELECT' && ![...el.options].some((o) => o.value === v)) el.append(h('option', { value: v }, v));
    el.value = v;
  }
  offset = Math.max(0, Number(p.get('offset')) || 0);
}

function writeUrl() {
  const u = new URL(location.href);
  u.search = '';
  for (const f of FIELDS) if (form.elements[f].value && !(f === 'limit' && form.elements[f].value === '50')) u.searchParams.set(f, form.elements[f].value);
  if (offset) u.searchParams.set('offset', String(offset));
  history.replaceState(null, '', u);
}

function mseCells(summary) {
  const m = summary && summary.mse;
  const v = m ? (Array.isArray(m) ? m : [m.x_m2, m.y_m2, m.psi_deg2]) : [];
  return [0, 1, 2].map((i) => h('td', { class: 'num' }, fmt(v[i], 4)));
}

async function load() {
  writeUrl();
  const limit = Number(form.elements.limit.value) || 50;
  const q = { limit, offset, status: form.elements.status.value, camera: form.elements.camera.value, scenario: form.elements.scenario.value.trim(),
    experiment: form.elements.experiment.value, participant: form.elements.participant.value.trim() };
  lastQuery = q;
  const tbody = $('#runs-table tbody');
  $('#runs-count').textContent = 'loading…';
  try {
    const { runs, total } = await api.runs(q);
    msgs.clear('load');
    tbody.replaceChildren(...runs.map((r) => {
      const s = r.summary || {};
      const exp = r.experiment_id ? `${experimentNames.get(r.experiment_id) || r.experiment_id}${Number.isInteger(r.trial_index) ? ` · ${r.trial_index + 1}` : ''}` : '—';
      return h('tr', { dataset: { run: r.id } },
        h('td', {}, h('a', { href: `run.html?id=${encodeURIComponent(r.id)}` }, r.id)),
        h('td', {}, fmtTime(r.created_at)),
        h('td', {}, r.scenario_name || '—'),
        h('td', {}, r.camera || '—'),
        h('td', {}, r.participant || (r.operator && r.operator !== 'human' ? r.operator : '—')),
        h('td', {}, r.experiment_id ? h('a', { href: `experiment-report.html?id=${encodeURIComponent(r.experiment_id)}` }, exp) : exp),
        h('td', { class: `status-${r.status}` }, r.status),
        h('td', { class: 'num' }, fmtDuration(r.duration)),
        h('td', { class: 'num' }, s.marks_total ? `${s.marks_reached}/${s.marks_total}` : '—'),
        ...mseCells(s));
    }));
    if (!runs.length) tbody.replaceChildren(h('tr', {}, h('td', { colspan: 12 }, total ? 'No runs on this page.' : 'No runs match these filters. Runs appear here when a teleoperation session ends.')));
    $('#runs-count').textContent = `${total} run${total === 1 ? '' : 's'} match${total === 1 ? 'es' : ''}.`;
    const pages = Math.max(1, Math.ceil(total / limit));
    $('#page').textContent = `page ${Math.floor(offset / limit) + 1} of ${pages}`;
    $('#prev').disabled = offset <= 0;
    $('#next').disabled = offset + limit >= total;
  } catch (e) {
    $('#runs-count').textContent = '';
    tbody.replaceChildren();
    const auth = e.code === 'unauthorized' || e.code === 'forbidden';
    msgs.show('load', { tone: 'bad', title: auth ? 'The runs list needs the admin key' : 'The runs could not be loaded', text: describeError(e),
      actions: [...(authActions(e, keyBox) || []), { label: 'Try again', primary: !auth, onClick: load }] });
  }
}

let lastQuery = {};
async function loadExperiments() {
  const sel = form.elements.experiment;
  const keep = sel.value;
  try {
    const { experiments } = await api.experiments();
    experimentNames = new Map(experiments.map((x) => [x.id, x.name]));
    sel.replaceChildren(h('option', { value: '' }, 'any (or none)'), ...experiments.map((x) => h('option', { value: x.id }, `${x.name} (${x.id})`)));
    if (keep && !experimentNames.has(keep)) sel.append(h('option', { value: keep }, keep));
    sel.value = keep;
  } catch { /* without the key (or an older server) the filter keeps what the address says */ }
}

async function loadScenarioNames() {
  try {
    const { scenarios } = await api.scenarios();
    $('#scenario-names').replaceChildren(...scenarios.map((s) => h('option', { value: s.name })));
  } catch { /* the filter still takes any name */ }
}

$('#dl-json').addEventListener('click', async () => {
  const { limit, offset: o, ...filters } = lastQuery;
  try { await download(api.runsUrl({ ...filters, limit, offset: o }), 'runs.json'); msgs.clear('download'); }
  catch (e) { msgs.show('download', { tone: 'bad', title: 'The list could not be downloaded', text: describeError(e), actions: authActions(e, keyBox) || [] }); }
});
// the same list as CSV, one row per run (the columns of the table; every run's samples are on
// its own page as CSV)
const CSV_COLS = ['id', 'created_at', 'ended_at', 'scenario_name', 'camera', 'operator', 'participant', 'experiment_id', 'trial_index', 'status', 'duration', 'marks_reached', 'marks_total', 'mse_x_m2', 'mse_y_m2', 'mse_psi_deg2'];
function csvValue(v) {
  if (v === null || v === undefined) return '';
  const s = String(v);
  return /[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}
$('#dl-csv').addEventListener('click', async () => {
  try {
    const { runs } = await api.runs(lastQuery);
    const lines = [CSV_COLS.join(',')];
    for (const r of runs) {
      const s = r.summary || {};
      const m = s.mse ? (Array.isArray(s.mse) ? s.mse : [s.mse.x_m2, s.mse.y_m2, s.mse.psi_deg2]) : [];
      const row = { ...r, marks_reached: s.marks_reached, marks_total: s.marks_total, mse_x_m2: m[0], mse_y_m2: m[1], mse_psi_deg2: m[2] };
      lines.push(CSV_COLS.map((c) => csvValue(row[c])).join(','));
    }
    const url = URL.createObjectURL(new Blob([`${lines.join('\n')}\n`], { type: 'text/csv' }));
    const a = Object.assign(document.createElement('a'), { href: url, download: 'runs.csv' });
    document.body.append(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
    msgs.clear('download');
  } catch (e) { msgs.show('download', { tone: 'bad', title: 'The list could not be downloaded', text: describeError(e), actions: authActions(e, keyBox) || [] }); }
});
form.addEventListener('submit', (e) => { e.preventDefault(); offset = 0; load(); });
$('#f-clear').addEventListener('click', () => { form.reset(); offset = 0; load(); });
$('#prev').addEventListener('click', () => { offset = Math.max(0, offset - (Number(form.elements.limit.value) || 50)); load(); });
$('#next').addEventListener('click', () => { offset += Number(form.elements.limit.value) || 50; load(); });

serverBadge($('#server-state'));
readUrl();
loadScenarioNames();
// the experiments' names first: the table shows them instead of ids
loadExperiments().then(load);
