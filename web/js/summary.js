// The run summary (as `rovlab simulate` reports it) as a table. Known fields get names and units;
// any other field the server adds is still shown, under its own name, so nothing is hidden.
import { h, fmt } from './ui.js';

const KNOWN = {
  duration: ['simulated time', 's', 1],
  ticks: ['control ticks', '', 0],
  marks_reached: ['marks reached', '', 0],
  marks_total: ['marks in the path', '', 0],
  saturation_time: ['time with a thruster saturated', 's', 1],
  saturation_fraction: ['fraction of time saturated', '', 3],
  thruster_saturation_time: ['saturated time per thruster', 's', 1],
  clamped_sqrt: ['ticks with the correction term clamped', '', 0],
  failed: ['numerical failure', '', 0],
  error: ['error', '', 0],
};
const MODES = ['x', 'y', 'ψ'];
const MSE_UNITS = ['m²', 'm²', 'deg²'];

function value(v, digits) {
  if (Array.isArray(v)) return v.map((x) => fmt(x, 3)).join(', ');
  if (v && typeof v === 'object') return JSON.stringify(v);
  if (typeof v === 'boolean') return v ? 'yes' : 'no';
  return fmt(v, digits);
}

export function summaryTable(summary) {
  const rows = [];
  const seen = new Set();
  for (const [k, [label, unit, digits]] of Object.entries(KNOWN)) {
    if (!(k in summary)) continue;
    if (k === 'error' && !summary[k]) { seen.add(k); continue; }
    seen.add(k);
    rows.push([label, value(summary[k], digits), unit, k]);
  }
  // tracking MSE against the intended path, per mode; an array [x, y, psi] or an object
  const mse = summary.mse;
  if (mse !== undefined) {
    seen.add('mse');
    const arr = Array.isArray(mse) ? mse : [mse.x_m2, mse.y_m2, mse.psi_deg2];
    arr.forEach((v, i) => rows.push([`tracking MSE, ${MODES[i]}`, fmt(v, 4), MSE_UNITS[i], 'mse']));
  }
  for (const [k, v] of Object.entries(summary)) if (!seen.has(k)) rows.push([k.replace(/_/g, ' '), value(v, 3), '', k]);
  return h('table', { class: 'summary' },
    h('tbody', {}, rows.map(([label, v, unit, key]) => h('tr', { dataset: { key } }, h('th', { scope: 'row' }, label), h('td', { class: 'num' }, v), h('td', {}, unit)))));
}
