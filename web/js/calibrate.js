// The gamepad calibration dialog: centre offsets (sticks released), ranges (sticks moved round
// their full circle), axis mapping with inversion, and the dead zone; saved per pad id in
// localStorage by CalibrationStore. It reads the pad through navigator.getGamepads() like the
// input loop does.
import { AXIS_NAMES, DEFAULT_MAPPING, padAxes } from './input.js';
import { $, h } from './ui.js';

const CENTRE_MS = 1000;

function livePad(input) {
  if (!input.pad) return null;
  const pads = navigator.getGamepads ? Array.from(navigator.getGamepads() || []) : [];
  return pads.find((p) => p && p.index === input.pad.index) || null;
}

export function openCalibration(input) {
  const dlg = $('#cal-dialog');
  const status = $('#cal-status');
  const tbody = $('#cal-map tbody');
  const pad = livePad(input);
  if (!pad) {
    $('#cal-pad').textContent = 'No gamepad is in use. Plug one in, press one of its buttons, and open this again.';
  } else {
    $('#cal-pad').textContent = `Gamepad: ${pad.id} (${pad.axes.length} axes)`;
  }
  const stored = pad ? input.store.get(pad.id) : { mapping: { ...DEFAULT_MAPPING } };
  const work = {
    mapping: JSON.parse(JSON.stringify(stored.mapping)),
    centre: stored.centre ? stored.centre.slice() : null,
    min: stored.min ? stored.min.slice() : null,
    max: stored.max ? stored.max.slice() : null,
  };
  let measuring = null;  // {kind: 'centre'|'range', until, sums, n}
  const nAxes = pad ? pad.axes.length : 4;

  tbody.replaceChildren(...AXIS_NAMES.map((name) => {
    const sel = h('select', { 'aria-label': `pad axis for ${name}`, dataset: { motion: name } },
      Array.from({ length: nAxes }, (_, i) => h('option', { value: String(i) }, `axis ${i}`)));
    sel.value = String(work.mapping[name].axis);
    sel.addEventListener('change', () => { work.mapping[name] = { ...work.mapping[name], axis: Number(sel.value) }; });
    const inv = h('input', { type: 'checkbox', 'aria-label': `invert ${name}` });
    inv.checked = !!work.mapping[name].invert;
    inv.addEventListener('change', () => { work.mapping[name] = { ...work.mapping[name], invert: inv.checked }; });
    return h('tr', {}, h('th', { scope: 'row' }, name), h('td', {}, sel, h('span', { class: 'mono hint', dataset: { raw: name } }, '')), h('td', {}, inv), h('td', { class: 'num', dataset: { out: name } }, '0.00'));
  }));
  const dz = $('#cal-deadzone');
  dz.value = String(work.mapping.deadzone);
  dz.onchange = () => { const v = Number(dz.value); if (v >= 0 && v <= 0.5) work.mapping.deadzone = v; };

  $('#cal-centre').disabled = $('#cal-range').disabled = $('#cal-save').disabled = !pad;
  $('#cal-centre').onclick = () => {
    measuring = { kind: 'centre', until: performance.now() + CENTRE_MS, sums: new Array(nAxes).fill(0), n: 0 };
    status.textContent = 'Measuring the centre: keep the sticks released…';
  };
  $('#cal-range').onclick = () => {
    if (measuring && measuring.kind === 'range') {
      measuring = null;
      $('#cal-range').textContent = 'Measure range';
      status.textContent = 'Range measured. Check the outputs, then Save.';
      return;
    }
    const p = livePad(input);
    work.min = p ? Array.from(p.axes) : null;
    work.max = p ? Array.from(p.axes) : null;
    measuring = { kind: 'range' };
    $('#cal-range').textContent = 'Done';
    status.textContent = 'Move both sticks round their full circle, then press Done.';
  };
  $('#cal-save').onclick = () => {
    input.store.put(pad.id, { mapping: work.mapping, centre: work.centre, min: work.min, max: work.max, calibrated_at: new Date().toISOString() });
    input.reloadCalibration();
    status.textContent = 'Saved for this gamepad on this computer.';
  };
  $('#cal-reset').onclick = () => {
    if (pad) input.store.remove(pad.id);
    input.reloadCalibration();
    dlg.close();
  };
  $('#cal-close').onclick = () => dlg.close();

  let raf = 0;
  const loop = () => {
    raf = requestAnimationFrame(loop);
    const p = livePad(input);
    if (!p) return;
    const raw = Array.from(p.axes);
    if (measuring?.kind === 'centre') {
      raw.forEach((v, i) => { measuring.sums[i] += v; });
      measuring.n++;
      if (performance.now() >= measuring.until) {
        work.centre = measuring.sums.map((s) => s / measuring.n);
        measuring = null;
        status.textContent = `Centre: ${work.centre.map((c) => c.toFixed(3)).join(', ')}. Now measure the range.`;
      }
    } else if (measuring?.kind === 'range') {
      raw.forEach((v, i) => { work.min[i] = Math.min(work.min[i], v); work.max[i] = Math.max(work.max[i], v); });
    }
    const out = padAxes(raw, work);
    AXIS_NAMES.forEach((name, i) => {
      tbody.querySelector(`[data-out="${name}"]`).textContent = out[i].toFixed(2);
      tbody.querySelector(`[data-raw="${name}"]`).textContent = ` raw ${raw[work.mapping[name].axis]?.toFixed(2) ?? '—'}`;
    });
  };
  dlg.addEventListener('close', () => cancelAnimationFrame(raf), { once: true });
  status.textContent = work.centre ? 'This gamepad has a stored calibration.' : 'Not calibrated yet: defaults are in use.';
  dlg.showModal();
  loop();
}
