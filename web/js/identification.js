// The identification section of a run page. It shows what the server says about identifying
// this run's operator — nothing is computed or invented here. Expected (issue 5; see
// web/README.md): the run document carries `identification`, an array (or one object) of
//   {job_id, domain: "time"|"frequency", status: "queued"|"running"|"done"|"failed"|"cancelled",
//    progress: 0..1, error, result: {K_P: [x, y, psi], K_I: [..], K_D: [..], T_hat_d, T_hat_dh,
//    window: {t0, t1}, mse: {identified: [3], non_identified: [3]}, vaf: [3],
//    series: {x: [], y: [], psi_deg: []} (PID-model closed loop on the run's time base),
//    spectra: {f_hz: [], recorded: {x, y, psi}, model: {x, y, psi}}}}
import { h, fmt } from './ui.js';
import { timePlot, COLORS } from './plots.js';

const MODES = ['x (surge)', 'y (sway)', 'ψ (yaw)'];

export function identificationEntries(doc) {
  const v = doc.identification ?? doc.identifications;
  if (!v) return [];
  return (Array.isArray(v) ? v : [v]).filter((e) => e && typeof e === 'object');
}

function paramTable(r) {
  const rows = MODES.map((m, i) => h('tr', {}, h('th', { scope: 'row' }, m),
    h('td', { class: 'num' }, fmt(r.K_P?.[i], 4)), h('td', { class: 'num' }, fmt(r.K_I?.[i], 4)), h('td', { class: 'num' }, fmt(r.K_D?.[i], 4)),
    r.vaf ? h('td', { class: 'num' }, fmt(r.vaf[i], 1)) : null));
  return h('table', {}, h('caption', {}, 'Identified PID parameters (like Table 1 of the paper)'),
    h('thead', {}, h('tr', {}, h('th', {}, 'mode'), h('th', { class: 'num' }, 'K_P'), h('th', { class: 'num' }, 'K_I'), h('th', { class: 'num' }, 'K_D'), r.vaf ? h('th', { class: 'num' }, 'VAF [%]') : null)),
    h('tbody', {}, rows));
}

function mseTable(r) {
  if (!r.mse) return null;
  const win = r.window ? ` (identified interval ${fmt(r.window.t0, 0)}–${fmt(r.window.t1, 0)} s)` : '';
  return h('table', {}, h('caption', {}, `Mean square error between the PID model and the recorded run (like Table 2)${win}`),
    h('thead', {}, h('tr', {}, h('th', {}, 'mode'), h('th', { class: 'num' }, 'identified interval'), h('th', { class: 'num' }, 'non-identified interval'))),
    h('tbody', {}, MODES.map((m, i) => h('tr', {}, h('th', { scope: 'row' }, m), h('td', { class: 'num' }, fmt(r.mse.identified?.[i], 4)), h('td', { class: 'num' }, fmt(r.mse.non_identified?.[i], 4))))));
}

function spectraPlots(r) {
  const sp = r.spectra;
  if (!sp || !Array.isArray(sp.f_hz)) return null;
  const box = h('div', { class: 'grid-2' });
  const keys = [['x', 'x'], ['y', 'y'], ['psi', 'ψ']];
  requestAnimationFrame(() => {
    for (const [k, label] of keys) {
      if (!sp.recorded?.[k]) continue;
      const el = h('div', { class: 'plot' });
      box.append(el);
      const series = [{ label: 'recorded', data: sp.recorded[k], color: COLORS.recorded }];
      if (sp.model?.[k]) series.push({ label: 'PID model', data: sp.model[k], color: COLORS.model });
      timePlot(el, { title: `|FFT| of ${label} (like Figs. 5–6)`, unit: 'magnitude', t: sp.f_hz, series, height: 180 });
      el.querySelector('.u-axis')?.setAttribute('aria-label', 'frequency [Hz]');
    }
  });
  return box;
}

export function renderIdentification(el, entries) {
  if (!entries.length) {
    el.replaceChildren(h('p', {}, 'The server reports no identification for this run.'),
      h('p', { class: 'hint' }, 'The server queues identification jobs (time and frequency domain) for every completed run with a person at the joystick; a model run, or a run that did not complete, has none unless one is asked for with POST /api/jobs.'));
    return;
  }
  el.replaceChildren(...entries.map((e) => {
    const head = h('h3', {}, `${e.domain === 'frequency' ? 'Frequency' : e.domain === 'time' ? 'Time' : 'Identification'} domain · ${e.status || 'unknown'}${e.job_id ? ` · job ${e.job_id}` : ''}`);
    const parts = [head];
    if (e.status === 'queued' || e.status === 'running') {
      const p = Math.max(0, Math.min(1, Number(e.progress) || 0));
      parts.push(h('div', { class: 'progress', role: 'progressbar', 'aria-valuemin': '0', 'aria-valuemax': '100', 'aria-valuenow': String(Math.round(p * 100)), 'aria-label': 'identification progress' },
        Object.assign(h('div'), { style: `width:${p * 100}%` })), h('p', { class: 'hint' }, `${e.status === 'queued' ? 'Waiting for a worker' : `${Math.round(p * 100)} % done`}; this page updates by itself.`));
    } else if (e.status === 'failed' || e.status === 'cancelled') {
      parts.push(h('p', { class: 'message', dataset: { tone: 'bad' } }, e.error || `The job was ${e.status}.`));
    } else if (e.status === 'done' && e.result) {
      parts.push(paramTable(e.result), mseTable(e.result), spectraPlots(e.result));
      if (Number.isFinite(e.result.T_hat_d) || Number.isFinite(e.result.T_hat_dh)) {
        parts.push(h('p', {}, `Estimated delays: T̂_d = ${fmt(e.result.T_hat_d, 3)} s, T̂_dh = ${fmt(e.result.T_hat_dh, 3)} s`));
      }
    }
    return h('div', { class: 'ident-entry', dataset: { status: e.status || '' } }, parts);
  }));
}
