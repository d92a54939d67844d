// The identification section of a run page. It shows what the server says about identifying
// this run's operator as a PID-like controller — nothing is computed or invented here.
//
// The run document (GET /api/runs/{id}) carries `identification`: one entry per job,
//   {job_id, domain: "time"|"frequency"|"both", status: "queued"|"running"|"done"|"failed"|
//    "cancelled", progress: 0..1, attempts, error, result}
// where `result` is the document of server/src/ident_json.cpp: `request` (camera, h, window
// [t0, t1], video_delay, ...), `converged`, `warnings`, `models[]` ({label, pid {K_P, K_I, K_D:
// {x, y, psi}, T_dh, T_hat, units}, metrics {mse_identified, mse_non_identified, mse_run,
// mse_run_vs_intended, vaf_percent}, pose {x, y, psi}: the model's closed loop on series.t}),
// `series` {t, recorded, intended}, `time_domain` {parameters[] {name, unit, value, se, ci95,
// poorly_determined, at_bound}, ...}, `frequency_complex` / `frequency_magnitude` {pid, spectra
// {f_hz, band_bins, modes {x|y|psi: {recorded_magnitude, model_magnitude}}, units}, ...}.
// The figures and tables follow the paper: Table 1 (parameters), Table 2 (MSE on the identified
// and the non-identified interval), Table 3 (MSE over the run), Figs. 5–6 (spectra), Figs. 7–9
// (recorded vs PID-model time evolution), Fig. 10 (the path in the plane).
// A run flown with multisine forcing functions also has `manual_control` (issue 14): the
// operator's and the open loop's frequency responses, the crossover, the remnant and the
// crossover / precision model fits; bode.js draws it (null: that analysis failed, the reason in
// `warnings`; absent: no forcing, no section).
import { h, fmt, sig, intervalText } from './ui.js';
import { timePlot, planePlot, unwrapDeg, COLORS } from './plots.js';
import { manualControlSection } from './bode.js';

const isNum = (v) => typeof v === 'number' && Number.isFinite(v);

export const MODES = [
  { key: 'x', label: 'x (surge)', mse: 'm²', sym: 'x' },
  { key: 'y', label: 'y (sway)', mse: 'm²', sym: 'y' },
  { key: 'psi', label: 'ψ (yaw)', mse: 'deg²', sym: 'ψ' },
];
const GAINS = ['K_P', 'K_I', 'K_D'];
// the units ident_json gives per gain, split into translation and yaw
const GAIN_UNITS = {
  K_P: { xy: 'deg/m', psi: 'deg/deg' },
  K_I: { xy: 'deg/(m s)', psi: 'deg/(deg s)' },
  K_D: { xy: 'deg s/m', psi: 'deg s/deg' },
};
const MODEL_NAMES = {
  time: 'time domain (output error)',
  frequency_complex: 'frequency domain (complex spectrum)',
  frequency_magnitude: 'frequency domain (magnitude only)',
};
// one colour per model label; the recorded run keeps COLORS.recorded
const MODEL_COLORS = { time: COLORS.model, frequency_complex: '#c39bff', frequency_magnitude: '#62d98b' };

export function modelName(label) { return MODEL_NAMES[label] || label || 'model'; }
const modelColor = (label, i) => MODEL_COLORS[label] || ['#ff7ad9', '#c39bff', '#62d98b'][i % 3];

export function identificationEntries(doc) {
  const v = doc.identification ?? doc.identifications;
  if (!v) return [];
  return (Array.isArray(v) ? v : [v]).filter((e) => e && typeof e === 'object');
}


function gainUnit(gain, mode) { return GAIN_UNITS[gain][mode === 'psi' ? 'psi' : 'xy']; }

// the parameters of a fit by name ("K_P_x", ...): result.time_domain / frequency_complex /
// frequency_magnitude .parameters (each with its 95 % interval)
const FIT_KEY = { time: 'time_domain', frequency_complex: 'frequency_complex', frequency_magnitude: 'frequency_magnitude' };
function paramsByName(result, label = 'time') {
  const m = new Map();
  for (const p of result?.[FIT_KEY[label]]?.parameters || []) if (p && typeof p.name === 'string') m.set(p.name, p);
  return m;
}

// the modes the job fitted (result.mode_status, else request.modes): a mode not fitted is not shown
export function fittedModes(result) {
  const st = result?.mode_status;
  if (st && typeof st === 'object') return MODES.filter((m) => st[m.key] && st[m.key] !== 'not_fitted');
  const req = String(result?.request?.modes || 'x,y,psi').split(',');
  return MODES.filter((m) => req.includes(m.key));
}

const flagsOf = (result) => (Array.isArray(result?.flags) ? result.flags.filter((f) => f && typeof f.code === 'string') : []);

// the withholding flag of a gain of a mode in a fit: a data flag on the mode, or the fit's own on
// the mode, the parameter or the whole fit
export function withholdingFlag(result, label, gain, mode) {
  const param = `${gain}_${mode}`;
  return flagsOf(result).find((f) => f.withheld && (f.fit == null || f.fit === label)
    && ((f.mode === mode && f.param == null) || f.param === param || (f.fit != null && f.mode == null && f.param == null))) || null;
}

// Table 1: one row per model and fitted mode; each cell the gain with its 95 % interval, or the
// flag that withholds it
function parameterTable(result) {
  const models = Array.isArray(result.models) ? result.models : [];
  const modes = fittedModes(result);
  const rows = [];
  let poorly = 0, withheld = 0;
  for (const m of models) {
    const params = paramsByName(result, m.label);
    modes.forEach((mode, i) => {
      const cells = GAINS.map((g) => {
        const value = m.pid?.[g]?.[mode.key];
        const p = params.get(`${g}_${mode.key}`) || null;
        const ci = p ? intervalText(p.ci95) : null;
        const held = withholdingFlag(result, m.label, g, mode.key);
        const flags = [];
        if (held) { flags.push(`withheld: ${held.code}`); withheld++; }
        else if (p?.poorly_determined) { flags.push('poorly determined'); poorly++; }
        if (!held && p?.at_bound) flags.push('at a search bound');
        return h('td', { class: 'num', dataset: { gain: g, mode: mode.key, poor: p?.poorly_determined ? 'true' : 'false', withheld: held ? held.code : '' } },
          h('span', { class: held ? 'gain withheld' : 'gain', style: held ? 'text-decoration: line-through; opacity: 0.6' : null }, sig(isNum(value) ? value : p?.value)),
          ci && !held ? h('span', { class: 'ci', dataset: { interval: p.interval || 'jacobian' },
            title: p.interval === 'jackknife' ? 'the block jackknife\'s interval: wider than the Jacobian\'s, how far the estimate moves with the data' : null },
          p.interval === 'jackknife' ? `${ci} *` : ci) : null,
          flags.length ? h('span', { class: 'flag', title: held ? held.message : flags.join(', ') }, `⚠ ${flags.join(', ')}`) : null);
      });
      rows.push(h('tr', { dataset: { model: m.label, mode: mode.key } },
        i === 0 ? h('th', { scope: 'rowgroup', rowspan: String(modes.length) }, modelName(m.label)) : null,
        h('th', { scope: 'row' }, mode.label), ...cells));
    });
  }
  if (!rows.length) return null;
  const unitNote = GAINS.map((g) => `${g}: ${GAIN_UNITS[g].xy} (x, y), ${GAIN_UNITS[g].psi} (ψ)`).join('; ');
  const table = h('table', { class: 'ident-table', dataset: { table: '1' } },
    h('caption', {}, 'Identified PID parameters with 95 % intervals (like Table 1 of the paper)'),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'fit'), h('th', { scope: 'col' }, 'mode'),
      ...GAINS.map((g) => h('th', { scope: 'col', class: 'num' }, g)))),
    h('tbody', {}, rows));
  const notes = [h('p', { class: 'hint' }, `Units — ${unitNote}. Intervals: 95 % from each fit's covariance (time domain: the prediction-error Jacobian, or for a person's run the block jackknife where it is wider, marked *; frequency domain: the spectrum Jacobian with the spectral noise estimate).`)];
  const d = result.delays;
  if (d && typeof d === 'object') {
    const fits = models.map((m) => `${modelName(m.label)}: T_dh = ${fmt(m.pid?.T_dh, 3)} s`).join('; ');
    notes.push(h('p', { class: 'hint', dataset: { delays: d.T_dh?.status || '' } }, d.T_dh?.status === 'fitted'
      ? `Delays: video T_d = ${fmt(d.T_d?.value, 2)} s (known); reaction delay T_dh fitted in every domain (${fits}); prediction T̂ tied to T_d + T_dh.`
      : `Delays: video T_d = ${fmt(d.T_d?.value, 2)} s (known); reaction delay T_dh = ${fmt(d.T_dh?.value, 2)} s and T̂ = ${fmt(d.T_hat?.value, 2)} s FIXED, not estimated.`));
  } else {
    const t = models[0]?.pid;
    if (t && (isNum(t.T_dh) || isNum(t.T_hat))) notes.push(h('p', { class: 'hint' }, `Delays: video T_d = ${fmt(result.request?.video_delay, 2)} s, reaction T_dh = ${fmt(t.T_dh, 2)} s, total T̂ = ${fmt(t.T_hat, 2)} s.`));
  }
  if (withheld) {
    notes.unshift(h('p', { class: 'message', dataset: { tone: 'warn' } },
      `${withheld} value${withheld === 1 ? ' is' : 's are'} withheld: the flags below say why; ${withheld === 1 ? 'it is' : 'they are'} not a result.`));
  }
  if (poorly) {
    notes.unshift(h('p', { class: 'message', dataset: { tone: 'warn' } },
      `${poorly} parameter${poorly === 1 ? ' is' : 's are'} poorly determined by this run (the 95 % interval is wide or contains zero): read ${poorly === 1 ? 'it' : 'them'} as “not identified”, not as a value.`));
  }
  return h('div', {}, table, notes);
}

// the flags of the result: a stable code and a message each, withheld ones first
function flagList(result) {
  const flags = flagsOf(result);
  if (!flags.length) return h('p', { class: 'hint', dataset: { flags: '0' } }, 'No flags: the data excited every fitted mode and every fit passed its checks.');
  const sorted = [...flags].sort((a, b) => Number(b.withheld) - Number(a.withheld));
  return h('div', { class: 'ident-flags', dataset: { flags: String(flags.length) } },
    h('p', { class: 'message', dataset: { tone: flags.some((f) => f.withheld) ? 'bad' : 'warn' } },
      `${flags.length} flag${flags.length === 1 ? '' : 's'} on this identification${flags.some((f) => f.withheld) ? ' — values withheld' : ''}:`),
    h('ul', {}, sorted.map((f) => h('li', { dataset: { code: f.code, mode: f.mode || '', fit: f.fit || '', withheld: String(Boolean(f.withheld)) } },
      h('code', {}, f.code), ` ${[f.fit, f.mode, f.param].filter(Boolean).join(' / ')}${f.withheld ? ' (withheld)' : ''}: `, String(f.message || '')))));
}

// the structure comparison (request.structure auto): the PID beside the PID with each lag
function structureTable(result) {
  const st = Array.isArray(result.structures) ? result.structures : [];
  if (!st.length) return null;
  const modes = fittedModes(result);
  const NAMES = { pid: 'PID (the paper; Table 1 above)', 'pid+lag1': 'PID + first-order lag', 'pid+lag2': 'PID + second-order lag' };
  const lagText = (p) => (p?.lag?.order === 1 ? `T_n = ${fmt(p.lag.T_n, 3)} s` : p?.lag?.order === 2 ? `ω_nm = ${fmt(p.lag.omega_nm, 2)} rad/s, ζ_nm = ${fmt(p.lag.zeta_nm, 2)}` : '—');
  return h('table', { class: 'ident-table', dataset: { table: 'structures' } },
    h('caption', {}, 'Which operator structure explains the run best (time domain): BIC (lower is better), VAF of the tracking deviation, Ljung–Box p of the whitened residual (small: not white)'),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'structure'), h('th', { scope: 'col', class: 'num' }, 'BIC'),
      ...modes.map((m) => h('th', { scope: 'col', class: 'num' }, `VAF ${m.sym} [%]`)),
      ...modes.map((m) => h('th', { scope: 'col', class: 'num' }, `whiteness p ${m.sym}`)),
      h('th', { scope: 'col' }, 'T_dh, lag'))),
    h('tbody', {}, st.map((s) => h('tr', { dataset: { structure: s.structure, best: String(Boolean(s.best)) } },
      h('th', { scope: 'row' }, `${NAMES[s.structure] || s.structure}${s.best ? ' ← best' : ''}`),
      h('td', { class: 'num' }, fmt(s.bic, 1)),
      ...modes.map((m) => h('td', { class: 'num' }, fmt(s.vaf_tracking_percent?.[m.key], 1))),
      ...modes.map((m) => h('td', { class: 'num' }, sig(s.whiteness?.[m.key]?.p, 2))),
      h('td', {}, `T_dh = ${fmt(s.pid?.T_dh, 3)} s; ${lagText(s.pid)}`)))));
}

// Table 2: MSE between the PID model and the run on the identified interval and, when the window
// leaves some of the run out, on the rest
function mseTable(result) {
  const models = Array.isArray(result.models) ? result.models : [];
  if (!models.length) return null;
  const modes = fittedModes(result);
  const w = result.request?.window;
  const win = Array.isArray(w) ? `${fmt(w[0], 0)}–${fmt(w[1], 0)} s` : 'the window';
  const rest = models.some((m) => m.metrics?.mse_non_identified);
  const rows = [];
  for (const m of models) {
    modes.forEach((mode, i) => {
      const mt = m.metrics || {};
      rows.push(h('tr', { dataset: { model: m.label, mode: mode.key } },
        i === 0 ? h('th', { scope: 'rowgroup', rowspan: String(modes.length) }, modelName(m.label)) : null,
        h('th', { scope: 'row' }, `${mode.label} [${mode.mse}]`),
        h('td', { class: 'num' }, sig(mt.mse_identified?.[mode.key])),
        rest ? h('td', { class: 'num' }, mt.mse_non_identified ? sig(mt.mse_non_identified[mode.key]) : '—') : null,
        h('td', { class: 'num' }, fmt(mt.vaf_percent?.[mode.key], 1))));
    });
  }
  return h('table', { class: 'ident-table', dataset: { table: '2' } },
    h('caption', {}, rest ? `Mean square error between the PID model and the recorded run (like Table 2): identified interval ${win}, and the rest of the run`
      : `Mean square error between the PID model and the recorded run (like Table 2): the window ${win} covers the whole run, so there is no non-identified interval`),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'fit'), h('th', { scope: 'col' }, 'mode [unit]'),
      h('th', { scope: 'col', class: 'num' }, 'identified interval'), rest ? h('th', { scope: 'col', class: 'num' }, 'non-identified interval') : null,
      h('th', { scope: 'col', class: 'num' }, 'VAF [%]'))),
    h('tbody', {}, rows));
}

// Table 3: MSE over the whole run per mode (model vs run), and how far the run was from the
// intended path (the same for every model: it is the participant's tracking error)
function runMseTable(result) {
  const models = Array.isArray(result.models) ? result.models : [];
  if (!models.length) return null;
  const tracking = models[0].metrics?.mse_run_vs_intended;
  return h('table', { class: 'ident-table', dataset: { table: '3' } },
    h('caption', {}, 'Mean square error over the whole run for each motion mode (like Table 3)'),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'mode [unit]'),
      ...models.map((m) => h('th', { scope: 'col', class: 'num' }, `PID model vs run: ${modelName(m.label)}`)),
      tracking ? h('th', { scope: 'col', class: 'num' }, 'run vs intended path') : null)),
    h('tbody', {}, fittedModes(result).map((mode) => h('tr', { dataset: { mode: mode.key } },
      h('th', { scope: 'row' }, `${mode.label} [${mode.mse}]`),
      ...models.map((m) => h('td', { class: 'num' }, sig(m.metrics?.mse_run?.[mode.key]))),
      tracking ? h('td', { class: 'num' }, sig(tracking[mode.key])) : null))));
}

// Figs. 7–9: recorded against each model's closed loop (and the intended path, dashed)
function timePlots(result, box) {
  const s = result.series;
  const models = (result.models || []).filter((m) => m.pose);
  if (!s || !Array.isArray(s.t) || !s.recorded || !models.length) return false;
  const w = result.request?.window;
  for (const mode of MODES) {
    const rec = s.recorded[mode.key];
    if (!Array.isArray(rec)) continue;
    const conv = mode.key === 'psi' ? unwrapDeg : (a) => a;
    const series = [{ label: 'recorded', data: conv(rec), color: COLORS.recorded }];
    if (Array.isArray(s.intended?.[mode.key])) series.push({ label: 'intended', data: conv(s.intended[mode.key]), color: COLORS.intended, dash: [6, 5] });
    models.forEach((m, i) => { if (Array.isArray(m.pose[mode.key])) series.push({ label: `PID model (${m.label.replace('frequency_', 'freq. ')})`, data: conv(m.pose[mode.key]), color: modelColor(m.label, i) }); });
    const el = h('div', { class: 'plot', dataset: { plot: `model-${mode.key}` } });
    box.append(el);
    const unit = mode.key === 'psi' ? 'ψ [deg]' : `${mode.key} [m]`;
    const title = `${mode.sym}: recorded vs PID model${Array.isArray(w) ? ` (identified ${fmt(w[0], 0)}–${fmt(w[1], 0)} s)` : ''}`;
    timePlot(el, { title, unit, t: s.t, series, height: 190, band: Array.isArray(w) ? w : null });
  }
  return true;
}

// Figs. 5–6: |FFT| of the recorded mode and of each spectrum fit's model, over the fitted band
// (and as far again above it, to show where the fit stops)
function spectraPlots(result, box) {
  const fits = [result.frequency_complex, result.frequency_magnitude].filter((f) => f?.spectra?.modes && Array.isArray(f.spectra.f_hz));
  if (!fits.length) return false;
  const sp0 = fits[0].spectra;
  const n = Math.min(sp0.f_hz.length, Math.max(8, Math.round((sp0.band_bins || sp0.f_hz.length) * 2)));
  const f = sp0.f_hz.slice(0, n);
  const bandHz = sp0.band_bins ? sp0.f_hz[Math.min(sp0.band_bins, sp0.f_hz.length) - 1] : null;
  for (const mode of MODES) {
    const rec = sp0.modes[mode.key]?.recorded_magnitude;
    if (!Array.isArray(rec)) continue;
    const series = [{ label: 'recorded', data: rec.slice(0, n), color: COLORS.recorded }];
    for (const fit of fits) {
      const mm = fit.spectra.modes[mode.key]?.model_magnitude;
      const label = `frequency_${fit.fit}`;
      if (Array.isArray(mm)) series.push({ label: `PID model (${fit.fit})`, data: mm.slice(0, n), color: modelColor(label, 0) });
    }
    const el = h('div', { class: 'plot', dataset: { plot: `spectrum-${mode.key}` } });
    box.append(el);
    const unit = mode.key === 'psi' ? '|FFT| [deg s]' : '|FFT| [m s]';
    timePlot(el, { title: `|FFT| of ${mode.sym}: recorded vs PID model${bandHz ? ` (fitted band ≤ ${fmt(bandHz, 2)} Hz)` : ''}`, unit, t: f, series, height: 190, xLabel: 'frequency [Hz]', band: bandHz ? [0, bandHz] : null });
  }
  return true;
}

// Fig. 10: the path in the plane, recorded and as each PID model flies it
function planeOfModels(result, box, ctx) {
  const s = result.series;
  const models = (result.models || []).filter((m) => m.pose && Array.isArray(m.pose.x));
  if (!s?.recorded?.x || !models.length) return false;
  const paths = [{ label: 'recorded', north: s.recorded.x, east: s.recorded.y, color: COLORS.recorded }];
  if (s.intended?.x) paths.push({ label: 'intended', north: s.intended.x, east: s.intended.y, color: COLORS.intended, dash: true });
  models.forEach((m, i) => paths.push({ label: `PID model (${modelName(m.label)})`, north: m.pose.x, east: m.pose.y, color: modelColor(m.label, i) }));
  const el = h('div', { class: 'plane-plot', dataset: { plot: 'model-plane' } });
  box.append(h('h4', {}, 'Path in the plane, recorded and PID model (like Fig. 10)'), el);
  planePlot(el, { paths, marks: ctx?.marks || [], reach: ctx?.reach || 0 });
  return true;
}

function progressBar(e) {
  const p = Math.max(0, Math.min(1, Number(e.progress) || 0));
  const pct = Math.round(p * 100);
  return [
    h('div', { class: 'progress', role: 'progressbar', 'aria-valuemin': '0', 'aria-valuemax': '100', 'aria-valuenow': String(pct),
      'aria-label': `${e.domain || ''} identification progress` }, Object.assign(h('div'), { style: `width:${p * 100}%` })),
    h('p', { class: 'hint' }, `${e.status === 'queued' ? 'Queued: waiting for a worker' : `Running: ${pct} % done`}${e.attempts > 1 ? ` (attempt ${e.attempts})` : ''}; this page updates by itself.`),
  ];
}

function doneParts(e, ctx) {
  const r = e.result;
  const parts = [];
  const warnings = Array.isArray(r.warnings) ? r.warnings : [];
  if (r.converged === false) {
    parts.push(h('p', { class: 'message', dataset: { tone: 'warn' } }, 'An optimisation did not converge: the values below are its best point, not a converged estimate.'));
  }
  const req = r.request || {};
  parts.push(h('p', { class: 'hint' }, [
    `camera ${req.camera ?? '—'}`, `step h = ${fmt(req.h, 2)} s`, Array.isArray(req.window) ? `identified ${fmt(req.window[0], 0)}–${fmt(req.window[1], 0)} s of ${fmt(req.duration, 0)} s` : null,
    `modes ${req.modes ?? '—'}`, `plant ${req.plant ?? '—'}`].filter(Boolean).join(' · ')));
  parts.push(flagList(r), parameterTable(r), structureTable(r), mseTable(r), runMseTable(r));
  if (warnings.length) {
    parts.push(h('details', { class: 'warnings' }, h('summary', {}, `${warnings.length} warning${warnings.length === 1 ? '' : 's'} from the identification`),
      h('ul', {}, warnings.map((w) => h('li', {}, String(w))))));
  }
  // the figures are drawn once the section is in the document (uPlot measures its box)
  const figs = h('div', { class: 'grid-2 ident-figs' });
  const left = h('div', {}), right = h('div', {});
  figs.append(left, right);
  parts.push(figs);
  const mc = manualControlSection(r);
  if (mc) parts.push(mc.el);
  requestAnimationFrame(() => {
    mc?.draw();
    const anyTime = timePlots(r, left);
    const anySpec = spectraPlots(r, right);
    if (!anySpec) planeOfModels(r, right, ctx);
    else if (anyTime) planeOfModels(r, left, ctx);
    if (!anyTime && !anySpec) figs.replaceWith(h('p', { class: 'hint' }, 'The result carries no series to plot.'));
  });
  return parts;
}

const DOMAIN_TITLE = { time: 'Time domain', frequency: 'Frequency domain', both: 'Time and frequency domain' };

// ctx: {marks: [{x, y}], reach} for the plane plot
export function renderIdentification(el, entries, ctx = {}) {
  if (!entries.length) {
    el.replaceChildren(h('p', {}, 'The server reports no identification for this run.'),
      h('p', { class: 'hint' }, 'The server queues identification jobs (time and frequency domain) for every completed run with a person at the joystick; a model run, or a run that did not complete, has none unless one is asked for with POST /api/jobs.'));
    return;
  }
  el.replaceChildren(...entries.map((e) => {
    const parts = [h('h3', {}, `${DOMAIN_TITLE[e.domain] || 'Identification'} · ${e.status || 'unknown'}${e.job_id !== undefined ? ` · job ${e.job_id}` : ''}`)];
    if (e.status === 'queued' || e.status === 'running') parts.push(...progressBar(e));
    else if (e.status === 'failed' || e.status === 'cancelled') {
      parts.push(h('p', { class: 'message', dataset: { tone: 'bad' } }, `${e.status === 'failed' ? 'The identification failed' : 'The identification was cancelled'}${e.attempts ? ` after ${e.attempts} attempt${e.attempts === 1 ? '' : 's'}` : ''}: ${e.error || 'no reason given'}. Ask for a new one with POST /api/jobs {"run_id": …}.`));
    } else if (e.status === 'done' && e.result && typeof e.result === 'object') parts.push(...doneParts(e, ctx));
    else if (e.status === 'done') parts.push(h('p', { class: 'message', dataset: { tone: 'bad' } }, 'The job is done but its result is missing or not readable.'));
    return h('section', { class: 'ident-entry', dataset: { status: e.status || '', domain: e.domain || '' } }, parts);
  }));
}
