// The run page: GET /api/runs/{id} (the run document with all samples and inputs), shown as
// metadata, summary, downloads, a replay through the teleop renderer, time plots of x, y, psi
// against the intended path, the path in the plane, and — in a section of its own — the
// identification results when the server provides them.
import { api, credentials, download, describeError } from './api.js';
import { Messages, $, h, fmt, fmtTime, fmtDuration, serverBadge, params, adminKeyBox, authActions } from './ui.js';
import { summaryTable } from './summary.js';
import { timePlot, planePlot, unwrapDeg, COLORS } from './plots.js';
import { Replay } from './replay.js';
import { renderIdentification, identificationEntries } from './identification.js';

const msgs = new Messages($('#messages'));
const id = params().get('id');
// a free-play participant opens their run from the end of the session with its token in the
// address's fragment (never sent to the server in a URL): it reads that one run
const hashToken = new URLSearchParams(location.hash.slice(1)).get('token');
if (hashToken) credentials.usePageToken(hashToken);
const keyBox = adminKeyBox($('#admin-key-box'), { onChange: () => location.reload() });
const POLL_IDENT_MS = 3000;

// the columns this page needs from doc.samples (columnar: {t: [...], x: [...], ...})
const NEEDED = ['t', 'x', 'y', 'z', 'phi_deg', 'theta_deg', 'psi_deg'];

function columns(doc) {
  const s = doc.samples;
  if (!s || typeof s !== 'object' || Array.isArray(s)) throw new Error('the run document has no samples object (expected columns {t: [...], x: [...], ...})');
  const missing = NEEDED.filter((c) => !Array.isArray(s[c]));
  if (missing.length) throw new Error(`the run document's samples lack the columns ${missing.join(', ')}`);
  return s;
}

function inputsOf(doc) {
  const a = doc.inputs;
  if (Array.isArray(a)) return a;
  if (a && Array.isArray(a.inputs)) return a.inputs;
  return null;
}

function showMeta(doc) {
  const sc = doc.scenario || {};
  const rows = [
    ['run', doc.id ?? id], ['status', doc.status], ['scenario', doc.scenario_name ?? sc.name], ['camera', doc.camera ?? sc.camera],
    ['operator', doc.operator], ['participant', doc.participant], ['started', fmtTime(doc.created_at)], ['ended', fmtTime(doc.ended_at)],
    ['duration', fmtDuration(doc.duration ?? doc.summary?.duration)], ['video delay', Number.isFinite(sc.video_delay) ? `${fmt(sc.video_delay * 1000, 0)} ms` : undefined],
    ['error', doc.error],
  ].filter(([, v]) => v !== undefined && v !== null && v !== '');
  $('#meta').replaceChildren(...rows.flatMap(([k, v]) => [h('dt', {}, k), h('dd', { class: k === 'status' ? `status-${v}` : '' }, String(v))]));
  // fetched with the page's credential (a plain link could not send it), saved as files
  const dl = (label, path, name) => h('button', { type: 'button', dataset: { download: name }, onclick: async () => {
    try { await download(path, name); msgs.clear('download'); } catch (e) { msgs.show('download', { tone: 'bad', title: `${label} could not be downloaded`, text: describeError(e), actions: authActions(e, keyBox) || [] }); }
  } }, label);
  $('#downloads').replaceChildren(
    dl('Run document (JSON)', api.runJsonUrl(id), `${id}.json`),
    dl('Samples (CSV)', api.samplesCsvUrl(id), `${id}.csv`),
    dl('Joystick inputs (JSON)', `/api/runs/${encodeURIComponent(id)}/inputs`, `${id}-inputs.json`));
}

function liveStats(doc) {
  const live = typeof doc.live === 'string' ? safeParse(doc.live) : doc.live;
  if (!live) return null;
  const d = live.effective_delay_ms;
  const rows = [];
  if (d) rows.push(['effective delay (display)', `mean ${fmt(d.mean, 0)} ms · p50 ${fmt(d.p50, 0)} · p95 ${fmt(d.p95, 0)} · max ${fmt(d.max, 0)} (${d.count} frames acknowledged)`]);
  if (Number.isFinite(live.frames_sent)) rows.push(['frames sent / dropped', `${live.frames_sent} / ${live.frames_dropped ?? 0}`]);
  if (Number.isFinite(live.inputs)) rows.push(['joystick inputs received', String(live.inputs)]);
  if (Number.isFinite(live.resyncs) && live.resyncs) rows.push(['schedule re-syncs', `${live.resyncs} (${fmt(live.resync_ms, 0)} ms)`]);
  return { live, el: h('div', {}, h('h3', { style: 'margin-top:1rem' }, 'Live session'), h('dl', { class: 'kv' }, rows.flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, v)]))) };
}

function safeParse(s) { try { return JSON.parse(s); } catch { return null; } }

// time plots of the run against its intended path (the PID model has its own plots in the
// identification section)
function drawPlots(s, inputs) {
  const t = s.t;
  const defs = [
    ['#plot-x', 'x (north)', 'x [m]', s.x, s.x_hr],
    ['#plot-y', 'y (east)', 'y [m]', s.y, s.y_hr],
    ['#plot-psi', 'ψ (heading)', 'ψ [deg]', unwrapDeg(s.psi_deg), s.psi_hr_deg ? unwrapDeg(s.psi_hr_deg) : null],
  ];
  for (const [sel, title, unit, rec, intended] of defs) {
    const series = [{ label: 'recorded', data: rec, color: COLORS.recorded }];
    if (intended) series.push({ label: 'intended', data: intended, color: COLORS.intended, dash: [6, 5] });
    $(sel).replaceChildren();
    timePlot($(sel), { title, unit, t, series });
  }
  $('#plot-input').replaceChildren();
  if (inputs && inputs.length) {
    const ti = inputs.map((r) => r.t_sim);
    timePlot($('#plot-input'), { title: 'joystick (as received)', unit: 'axis [-1, 1]', t: ti, height: 170, series: [
      { label: 'surge', data: inputs.map((r) => r.axes[0]), color: COLORS.surge },
      { label: 'sway', data: inputs.map((r) => r.axes[1]), color: COLORS.sway },
      { label: 'yaw', data: inputs.map((r) => r.axes[2]), color: COLORS.yaw }] });
  }
}

function drawPlane(doc, s) {
  const { marks, reach } = marksOf(doc);
  const paths = [{ label: 'recorded', north: s.x, east: s.y, color: COLORS.recorded }];
  if (s.x_hr && s.y_hr) paths.push({ label: 'intended', north: s.x_hr, east: s.y_hr, color: COLORS.intended, dash: true });
  planePlot($('#plane'), { paths, marks, reach });
}

// the marks of the run's mission as [{x, y}] and their reach radius, for the plane plots
function marksOf(doc) {
  const mission = doc.scenario?.mission || {};
  const marks = Array.isArray(mission.marks) ? mission.marks.map((m) => (Array.isArray(m) ? { x: m[0], y: m[1] } : m)) : [];
  return { marks, reach: mission.reach_radius || 0 };
}

// the section is re-read every POLL_IDENT_MS while a job is queued or running, and drawn again
// only when an entry's status or progress changed (the figures are heavy)
let identTimer = null;
let identKey = '';
function showIdentification(doc) {
  const entries = identificationEntries(doc);
  const key = JSON.stringify(entries.map((e) => [e.job_id, e.status, e.progress]));
  if (key !== identKey) {
    identKey = key;
    renderIdentification($('#ident-body'), entries, marksOf(doc));
  }
  clearTimeout(identTimer);
  if (entries.some((e) => e.status === 'queued' || e.status === 'running')) {
    identTimer = setTimeout(async () => {
      try {
        showIdentification(await api.run(id));
        msgs.clear('ident-poll');
      } catch (e) {
        msgs.show('ident-poll', { tone: 'warn', title: 'The identification progress could not be read', text: `${describeError(e)} Retrying in ${POLL_IDENT_MS / 1000} s.` });
        identTimer = setTimeout(() => showIdentification(doc), POLL_IDENT_MS);
      }
    }, POLL_IDENT_MS);
  }
}

async function main() {
  serverBadge($('#server-state'));
  if (!id) {
    msgs.show('load', { tone: 'bad', title: 'No run given', text: 'This page shows one run: open it from the runs list.', actions: [{ label: 'Go to the runs', href: 'runs.html' }] });
    return;
  }
  $('#title').textContent = `Run ${id}`;
  document.title = `Run ${id} — rovlab`;
  let doc;
  try {
    doc = await api.run(id);
  } catch (e) {
    const notFound = e.code === 'not_found' || e.code === 'unknown_run';
    const auth = e.code === 'unauthorized' || e.code === 'forbidden';
    msgs.show('load', { tone: 'bad', title: notFound ? 'No such run' : auth ? 'This run needs the admin key' : 'The run could not be loaded', text: describeError(e),
      actions: notFound ? [{ label: 'Go to the runs', href: 'runs.html' }] : authActions(e, keyBox) || [{ label: 'Try again', primary: true, onClick: () => location.reload() }] });
    return;
  }
  $('#content').hidden = false;
  showMeta(doc);
  $('#summary').replaceChildren(summaryTable(doc.summary || {}));
  const ls = liveStats(doc);
  if (ls) $('#live-stats').replaceChildren(ls.el);

  let s;
  try {
    s = columns(doc);
  } catch (e) {
    msgs.show('samples', { tone: 'bad', title: 'The samples of this run cannot be shown', text: e.message });
    showIdentification(doc);
    return;
  }
  let inputs = inputsOf(doc);
  if (!inputs) {
    try { inputs = (await api.runInputs(id)).inputs; } catch { inputs = null; }
  }
  if (s.t.length < 2) {
    msgs.show('samples', { tone: 'warn', title: 'This run has no recorded motion', text: 'It ended before the clock started (or before the first checkpoint), so there is nothing to plot or replay.' });
  } else {
    drawPlots(s, inputs);
    drawPlane(doc, s);
    const delayMs = ls?.live?.effective_delay_ms?.mean;
    new Replay({ canvas: $('#replay-view'), doc, samples: s, inputs, measuredDelayMs: delayMs });
  }
  showIdentification(doc);
}

main();
