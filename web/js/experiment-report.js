// The experiment report (experiment-report.html?id=…): GET /api/experiments/{id}/report, shown
// as the paper's tables per participant and over all participants — Table 1 (identified PID
// gains per camera, domain and mode, with 95 % intervals), Table 2 (MSE between the PID model and
// the run on the identified and the non-identified interval), Table 3 (MSE over the run per mode).
// Rows come from the server as objects; nothing is averaged here. A Table 1 gain the run's
// identification flagged (row.withheld, row.withheld_reasons) is marked with the flags' codes. While identification jobs are
// pending the page says how many and reloads the report by itself. For runs flown with multisine
// forcing the report also has `manual_control` rows (per camera and mode: the crossover ω_c and
// φ_m, the crossover model's τ_e, the precision model's K_p, T_L, τ, ω_nm); the table is shown
// only when there are such rows.
import { api, download, describeError } from './api.js';
import { Messages, $, h, fmt, fmtTime, serverBadge, params, adminKeyBox, authActions, sig, intervalText } from './ui.js';

const msgs = new Messages($('#messages'));
const id = params().get('id');
const keyBox = adminKeyBox($('#admin-key-box'), { onChange: () => load() });
const POLL_MS = 5000;
let timer = null;

const MODE_LABEL = { x: 'x (surge)', y: 'y (sway)', psi: 'ψ (yaw)' };
const MSE_UNIT = { x: 'm²', y: 'm²', psi: 'deg²' };
const CAMERA_ORDER = ['external', 'inboard'];  // the paper's column order
const MODE_ORDER = ['x', 'y', 'psi'];

// a value with the spread the row gives for it: `${k}_ci95` [lo, hi], `${k}_sd` (or `sd` when
// the row has a single value column)
function cell(row, k, { single = false } = {}) {
  const v = row[k];
  const ci = intervalText(row[`${k}_ci95`]);
  const sd = row[`${k}_sd`] ?? (single ? row.sd : undefined);
  // Table 1: gains a flag withheld (mode not excited, stick clamped, at a bound, ...) are not in
  // the mean; say how many and why rather than show a bare number or a bare dash
  const held = Number(row.withheld?.[k]) || 0;
  const why = Array.isArray(row.withheld_reasons) ? row.withheld_reasons.join(', ') : '';
  return h('td', { class: 'num', dataset: { col: k, withheld: held ? String(held) : '0' } },
    h('span', { class: 'gain' }, sig(v)),
    Number.isFinite(sd) ? h('span', { class: 'ci' }, `± ${sig(sd, 3)}`) : null,
    ci ? h('span', { class: 'ci' }, ci) : null,
    held ? h('span', { class: 'flag', title: `withheld by the identification's flags: ${why}` },
      `⚠ ${held} run${held === 1 ? '' : 's'} withheld${why ? ` (${why})` : ''}`) : null);
}

const runsCell = (r) => h('td', { class: 'num' }, `${fmt(r.runs)}${Number.isFinite(r.participants) ? ` (${r.participants} p.)` : ''}`);

const byOrder = (a, b) => (CAMERA_ORDER.indexOf(a.camera) - CAMERA_ORDER.indexOf(b.camera))
  || String(a.domain || '').localeCompare(String(b.domain || ''))
  || (MODE_ORDER.indexOf(a.mode) - MODE_ORDER.indexOf(b.mode));

function table1(rows) {
  return h('table', { class: 'ident-table', dataset: { table: '1' } },
    h('caption', {}, 'Table 1 — identified PID gains (K_P [deg/m, deg/deg], K_I [deg/(m s), deg/(deg s)], K_D [deg s/m, deg s/deg]) with 95 % intervals'),
    h('thead', {}, h('tr', {}, ['camera', 'domain', 'mode'].map((c) => h('th', { scope: 'col' }, c)),
      ['K_P', 'K_I', 'K_D', 'runs (participants)'].map((c) => h('th', { scope: 'col', class: 'num' }, c)))),
    h('tbody', {}, [...rows].sort(byOrder).map((r) => h('tr', { dataset: { camera: r.camera, domain: r.domain, mode: r.mode } },
      h('td', {}, r.camera), h('td', {}, r.domain), h('th', { scope: 'row' }, MODE_LABEL[r.mode] || r.mode),
      cell(r, 'K_P'), cell(r, 'K_I'), cell(r, 'K_D'), runsCell(r)))));
}

function table2(rows) {
  return h('table', { class: 'ident-table', dataset: { table: '2' } },
    h('caption', {}, 'Table 2 — mean square error between the PID model and the human run, identified and non-identified interval'),
    h('thead', {}, h('tr', {}, ['camera', 'domain', 'mode [unit]'].map((c) => h('th', { scope: 'col' }, c)),
      ['identified interval', 'non-identified interval', 'runs (participants)'].map((c) => h('th', { scope: 'col', class: 'num' }, c)))),
    h('tbody', {}, [...rows].sort(byOrder).map((r) => h('tr', { dataset: { camera: r.camera, domain: r.domain, mode: r.mode } },
      h('td', {}, r.camera), h('td', {}, r.domain), h('th', { scope: 'row' }, `${MODE_LABEL[r.mode] || r.mode} [${MSE_UNIT[r.mode] || ''}]`),
      cell(r, 'mse_identified'), cell(r, 'mse_non_identified'), runsCell(r)))));
}

// Table 3 like the paper: modes down, cameras across
function table3(rows) {
  const cams = CAMERA_ORDER.filter((c) => rows.some((r) => r.camera === c)).concat([...new Set(rows.map((r) => r.camera))].filter((c) => !CAMERA_ORDER.includes(c)));
  const modes = MODE_ORDER.filter((m) => rows.some((r) => r.mode === m));
  return h('table', { class: 'ident-table', dataset: { table: '3' } },
    h('caption', {}, 'Table 3 — mean square error in time for each motion mode'),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'mode'), ...cams.map((c) => h('th', { scope: 'col', class: 'num', dataset: { camera: c } }, `${c} camera`)))),
    h('tbody', {}, modes.map((m) => h('tr', { dataset: { mode: m } }, h('th', { scope: 'row' }, MODE_LABEL[m] || m),
      ...cams.map((c) => {
        const r = rows.find((x) => x.mode === m && x.camera === c);
        if (!r) return h('td', { class: 'num' }, '—');
        const td = cell(r, 'mse', { single: true });
        td.dataset.camera = c;
        td.append(h('span', { class: 'ci' }, `${r.unit || MSE_UNIT[m] || ''} · ${fmt(r.runs)} run${r.runs === 1 ? '' : 's'}`));
        return td;
      })))));
}

// the manual-control quantities in the server's row (units in row.units)
const MC_COLS = [
  ['omega_c', 'ω_c'], ['phase_margin_deg', 'φ_m'], ['tau_e', 'τ_e'],
  ['K_p', 'K_p'], ['T_L', 'T_L'], ['tau', 'τ'], ['omega_nm', 'ω_nm'],
];

// a manual-control value: the mean, its sd and interval, and how many runs it leaves out (no
// crossover found, a failed fit, a parameter at a search bound: the codes in excluded_reasons)
function mcCell(row, k) {
  const ci = intervalText(row[`${k}_ci95`]);
  const sd = row[`${k}_sd`];
  const out = Number(row.excluded?.[k]) || 0;
  const why = Array.isArray(row.excluded_reasons) ? row.excluded_reasons.join(', ') : '';
  return h('td', { class: 'num', dataset: { col: k, excluded: String(out) } },
    h('span', { class: 'gain' }, sig(row[k])),
    Number.isFinite(sd) ? h('span', { class: 'ci' }, `± ${sig(sd, 3)}`) : null,
    ci ? h('span', { class: 'ci' }, ci) : null,
    out ? h('span', { class: 'flag', title: `not in the mean: ${why}` }, `⚠ ${out} run${out === 1 ? '' : 's'} left out${why ? ` (${why})` : ''}`) : null);
}

function manualControlTable(rows) {
  const unitOf = (k) => {
    const us = [...new Set(rows.map((r) => r.units?.[k]).filter(Boolean))];
    return us.length ? ` [${us.join(', ')}]` : '';
  };
  // the title above the scrolling box (a caption would be as wide as the table on a phone)
  const title = h('p', { class: 'table-title' }, 'Manual control (runs with multisine forcing) — crossover frequency ω_c and phase margin φ_m as measured, the crossover model’s τ_e, the frequency-domain precision model’s K_p, T_L, τ, ω_nm');
  return h('div', {}, title, h('div', { class: 'table-scroll' }, h('table', { class: 'ident-table', dataset: { table: 'manual-control' }, 'aria-label': title.textContent },
    h('thead', {}, h('tr', {}, ['camera', 'mode'].map((c) => h('th', { scope: 'col' }, c)),
      ...MC_COLS.map(([k, label]) => h('th', { scope: 'col', class: 'num' }, `${label}${unitOf(k)}`)),
      h('th', { scope: 'col', class: 'num' }, 'runs (participants)'))),
    h('tbody', {}, [...rows].sort(byOrder).map((r) => h('tr', { dataset: { camera: r.camera, mode: r.mode } },
      h('td', {}, r.camera), h('th', { scope: 'row' }, MODE_LABEL[r.mode] || r.mode),
      ...MC_COLS.map(([k]) => mcCell(r, k)), runsCell(r)))))));
}

// rows over no run (a camera or domain nobody has an identified run of yet) are left out
function tables(t, empty) {
  const parts = [];
  const some = (rows) => (Array.isArray(rows) ? rows.filter((r) => !(Number(r.runs) === 0)) : []);
  const t1 = some(t?.table1), t2 = some(t?.table2), t3 = some(t?.table3);
  if (t1.length) parts.push(table1(t1));
  if (t2.length) parts.push(table2(t2));
  if (t3.length) parts.push(table3(t3));
  const mc = some(t?.manual_control);
  if (mc.length) parts.push(manualControlTable(mc));
  return parts.length ? parts : [h('p', { class: 'hint' }, empty)];
}

// a participant's identification jobs by status: {queued, running, done, failed, cancelled}
function jobsText(j) {
  if (!j || typeof j !== 'object') return '';
  const parts = ['done', 'queued', 'running', 'failed', 'cancelled'].filter((k) => Number(j[k]) > 0).map((k) => `${j[k]} ${k}`);
  return parts.length ? ` · jobs: ${parts.join(', ')}` : '';
}

async function load() {
  clearTimeout(timer);
  if (!id) {
    msgs.show('load', { tone: 'bad', title: 'No experiment given', text: 'Open a report from the experiments page.', actions: [{ label: 'Go to the experiments', href: 'experiments.html' }] });
    return;
  }
  let rep;
  try {
    rep = await api.report(id);
  } catch (e) {
    const auth = e.code === 'unauthorized' || e.code === 'forbidden';
    msgs.show('load', { tone: 'bad', title: auth ? 'The report needs the admin key' : e.code === 'not_found' ? `No experiment ${id}` : 'The report could not be loaded', text: describeError(e),
      actions: [...(authActions(e, keyBox) || []), { label: 'Try again', onClick: load }] });
    return;
  }
  msgs.clear('load');
  $('#content').hidden = false;
  const x = rep.experiment || {};
  $('#title').textContent = `Report: ${x.name || id}`;
  document.title = `Report ${x.name || id} — rovlab`;
  $('#meta').replaceChildren(...[['id', x.id || id], ['created', fmtTime(x.created_at)], ['trials', String(x.trials?.length ?? '—')],
    ['cameras', [...new Set((x.trials || []).map((t) => t.camera))].join(', ') || '—'], ['participants', String(rep.participants?.length ?? 0)]]
    .flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, v)]));
  const pending = Number(rep.pending_jobs) || 0;
  const failed = Number(rep.failed_jobs) || 0;
  $('#pending').hidden = !pending && !failed;
  $('#pending').dataset.tone = failed ? 'warn' : 'info';
  $('#pending').textContent = [
    pending ? `${pending} identification job${pending === 1 ? ' is' : 's are'} still queued or running: the tables below do not include ${pending === 1 ? 'its' : 'their'} runs yet. This page updates by itself.` : '',
    failed ? `${failed} identification job${failed === 1 ? '' : 's'} failed: ${failed === 1 ? 'its run is' : 'their runs are'} not in the tables (the run pages say why; queue a new job with POST /api/jobs).` : '',
  ].filter(Boolean).join(' ');
  $('#downloads').replaceChildren(
    h('button', { type: 'button', onclick: () => save(api.reportUrl(id, 'csv'), `report-${id}.csv`) }, 'Report (CSV)'),
    h('button', { type: 'button', onclick: () => save(api.reportUrl(id), `report-${id}.json`) }, 'Report (JSON)'),
    h('a', { class: 'button', href: `runs.html?experiment=${encodeURIComponent(id)}` }, 'The runs'));
  $('#overall-body').replaceChildren(...tables(rep.overall, 'No identified runs yet.'));
  const ps = rep.participants || [];
  $('#participants-body').replaceChildren(...(ps.length ? ps.map((p) => h('details', { class: 'participant-report', dataset: { participant: p.code }, open: ps.length <= 3 },
    h('summary', {}, `Participant ${p.code}${Number.isFinite(p.runs_completed) ? ` · ${p.runs_completed} completed trial run${p.runs_completed === 1 ? '' : 's'}` : ''}${jobsText(p.jobs)}`),
    ...tables(p, 'No identified runs for this participant yet.'))) : [h('p', { class: 'hint' }, 'No participants yet.')]));
  if (pending) timer = setTimeout(load, POLL_MS);
}

async function save(path, name) {
  try { await download(path, name); msgs.clear('download'); } catch (e) {
    msgs.show('download', { tone: 'bad', title: 'The download failed', text: describeError(e), actions: authActions(e, keyBox) || [] });
  }
}

$('#back').href = id ? `experiments.html?id=${encodeURIComponent(id)}` : 'experiments.html';
serverBadge($('#server-state'));
load();
