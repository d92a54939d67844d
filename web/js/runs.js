// The runs list: GET /api/runs with the filters of the form (mirrored in the address, so a
// filtered list can be bookmarked or sent to a colleague) and offset paging.
import { api, describeError } from './api.js';
import { Messages, $, h, fmt, fmtTime, fmtDuration, serverBadge, params } from './ui.js';

const msgs = new Messages($('#messages'));
const form = $('#filters');
const FIELDS = ['status', 'camera', 'scenario', 'limit'];
let offset = 0;

function readUrl() {
  const p = params();
  for (const f of FIELDS) if (p.get(f)) form.elements[f].value = p.get(f);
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
  const q = { limit, offset, status: form.elements.status.value, camera: form.elements.camera.value, scenario: form.elements.scenario.value.trim() };
  const tbody = $('#runs-table tbody');
  $('#runs-count').textContent = 'loading…';
  try {
    const { runs, total } = await api.runs(q);
    msgs.clear('load');
    tbody.replaceChildren(...runs.map((r) => {
      const s = r.summary || {};
      const who = [r.operator, r.participant].filter(Boolean).join(' · ');
      return h('tr', { dataset: { run: r.id } },
        h('td', {}, h('a', { href: `run.html?id=${encodeURIComponent(r.id)}` }, r.id)),
        h('td', {}, fmtTime(r.created_at)),
        h('td', {}, r.scenario_name || '—'),
        h('td', {}, r.camera || '—'),
        h('td', {}, who || '—'),
        h('td', { class: `status-${r.status}` }, r.status),
        h('td', { class: 'num' }, fmtDuration(r.duration)),
        h('td', { class: 'num' }, s.marks_total ? `${s.marks_reached}/${s.marks_total}` : '—'),
        ...mseCells(s));
    }));
    if (!runs.length) tbody.replaceChildren(h('tr', {}, h('td', { colspan: 11 }, total ? 'No runs on this page.' : 'No runs match these filters. Runs appear here when a teleoperation session ends.')));
    $('#runs-count').textContent = `${total} run${total === 1 ? '' : 's'} match${total === 1 ? 'es' : ''}.`;
    const pages = Math.max(1, Math.ceil(total / limit));
    $('#page').textContent = `page ${Math.floor(offset / limit) + 1} of ${pages}`;
    $('#prev').disabled = offset <= 0;
    $('#next').disabled = offset + limit >= total;
  } catch (e) {
    $('#runs-count').textContent = '';
    msgs.show('load', { tone: 'bad', title: 'The runs could not be loaded', text: describeError(e), actions: [{ label: 'Try again', primary: true, onClick: load }] });
  }
}

async function loadScenarioNames() {
  try {
    const { scenarios } = await api.scenarios();
    $('#scenario-names').replaceChildren(...scenarios.map((s) => h('option', { value: s.name })));
  } catch { /* the filter still takes any name */ }
}

form.addEventListener('submit', (e) => { e.preventDefault(); offset = 0; load(); });
$('#f-clear').addEventListener('click', () => { form.reset(); offset = 0; load(); });
$('#prev').addEventListener('click', () => { offset = Math.max(0, offset - (Number(form.elements.limit.value) || 50)); load(); });
$('#next').addEventListener('click', () => { offset += Number(form.elements.limit.value) || 50; load(); });

serverBadge($('#server-state'));
readUrl();
loadScenarioNames();
load();
