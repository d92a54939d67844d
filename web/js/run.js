// The run page: GET /api/runs/{id} (the run document with all samples and inputs), shown as
// metadata, summary, downloads, a replay through the teleop renderer, time plots of x, y, psi
// against the intended path, the path in the plane, and — in a section of its own — the
// identification results when the server provides them.
import { api, describeError } from './api.js';
import { Messages, $, h, fmt, fmtTime, fmtDuration, serverBadge, params } from './ui.js';
import { summaryTable } from './summary.js';
import { timePlot, planePlot, unwrapDeg, COLORS } from './plots.js';
import { Replay } from './replay.js';
import { renderIdentification, identificationEntries } from './identification.js';

const msgs = new Messages($('#messages'));
const id = params().get('id');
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
  $('#downloads').replaceChildren(
    h('a', { class: 'button', href: api.runJsonUrl(id), download: `${id}.json` }, 'Run document (JSON)'),
    h('a', { class: 'button', href: api.samplesCsvUrl(id), download: `${id}.csv` }, 'Samples (CSV)'),
    h('a', { class: 'button', href: `/api/runs/${encodeURIComponent(id)}/inputs`, download: `${id}-inputs.json` }, 'Joystick inputs (JSON)'));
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

// time plots; `model` (identification series, optional) adds the PID-model curves
let plotState = null;
function drawPlots(s, inputs, model) {
  const t = s.t;
  const defs = [
    ['#plot-x', 'x (north)', 'x [m]', s.x, s.x_hr, model?.x],
    ['#plot-y', 'y (east)', 'y [m]', s.y, s.y_hr, model?.y],
    ['#plot-psi', 'ψ (heading)', 'ψ [deg]', unwrapDeg(s.psi_deg), s.psi_hr_deg ? unwrapDeg(s.psi_hr_deg) : null, model?.psi_deg ? unwrapDeg(model.psi_deg) : null],
  ];
  for (const [sel, title, unit, rec, intended, mod] of defs) {
    const series = [{ label: 'recorded', data: rec, color: COLORS.recorded }];
    if (intended) series.push({ label: 'intended', data: intended, color: COLORS.intended, dash: [6, 5] });
    if (mod) series.push({ label: 'PID model', data: mod, color: COLORS.model });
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
  plotState = { s, inputs };
}

function drawPlane(doc, s) {
  const mission = doc.scenario?.mission || {};
  const marks = Array.isArray(mission.marks) ? mission.marks.map((m) => (Array.isArray(m) ? { x: m[0], y: m[1] } : m)) : [];
  const paths = [{ label: 'recorded', north: s.x, east: s.y, color: COLORS.recorded }];
  if (s.x_hr && s.y_hr) paths.push({ label: 'intended', north: s.x_hr, east: s.y_hr, color: COLORS.intended, dash: true });
  planePlot($('#plane'), { paths, marks, reach: mission.reach_radius || 0 });
}

let identTimer = null;
function showIdentification(doc) {
  const entries = identificationEntries(doc);
  renderIdentification($('#ident-body'), entries, doc);
  const done = entries.find((e) => e.status === 'done' && e.result?.series);
  if (done && plotState) {
    const m = done.result.series;
    // the model series is on the run's time base when it has none of its own
    if (!m.t || m.t.length === plotState.s.t.length) drawPlots(plotState.s, plotState.inputs, { x: m.x, y: m.y, psi_deg: m.psi_deg });
  }
  clearTimeout(identTimer);
  if (entries.some((e) => e.status === 'queued' || e.status === 'running')) {
    identTimer = setTimeout(async () => {
      try { showIdentification(await api.run(id)); } catch { identTimer = setTimeout(() => showIdentification(doc), POLL_IDENT_MS); }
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
    const notFound = e.code === 'not_found';
    msgs.show('load', { tone: 'bad', title: notFound ? 'No such run' : 'The run could not be loaded', text: describeError(e),
      actions: notFound ? [{ label: 'Go to the runs', href: 'runs.html' }] : [{ label: 'Try again', primary: true, onClick: () => location.reload() }] });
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
