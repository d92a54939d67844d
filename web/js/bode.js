// The manual-control section of an identification result (issue 14): for a run flown with
// multisine forcing functions the server measures, per mode, the operator's frequency response
// H_p and the open loop H_ol at the forced frequencies, the crossover (ω_c, φ_m), the remnant
// and fits of the crossover and the precision model. This page draws those numbers and curves as
// the server sends them; nothing is fitted, interpolated or estimated here. The only arithmetic
// is presentation: f [Hz] to ω = 2πf [rad/s] (the unit manual-control papers plot in), and the
// confidence circle's radius r turned into error bars — |H| ± r on the magnitude (clipped at the
// plot's bottom when |H| − r ≤ 0) and ± asin(r/|H|) on the phase (± 180° when r ≥ |H|: the
// circle contains the origin, so every phase is possible).
//
// result.manual_control (server; the shape of /work/mc-sample/manual_control.sample.json):
//   forcing {measurement_time, base_hz, start, periods, target {x|y|psi: [k]}, disturbance {…}},
//   confidence, method, elapsed_s, warnings[],
//   modes {x|y|psi: {points[] {k, f_hz, omega, channel "target"|"disturbance",
//     H_p {re, im, magnitude, phase_deg (unwrapped), radius}, coherence, H_ol {…} | null},
//     remnant[] {f_hz, power}, linear_share, crossover {found, omega_c, omega_c_se,
//     phase_margin_deg, phase_margin_se}, models[] {model "crossover"|"precision",
//     domain "frequency"|"time", ok, message, params {name: {value, se, ci, at_bound, unit}},
//     vaf_percent, cost, bic, curve {of "H_p"|"H_ol", f_hz[], magnitude[], phase_deg[]} | null},
//     warnings[], units {H_p, H_ol, remnant, omega}}}
// manual_control null: the analysis failed (the reason is in the result's warnings); absent: the
// run had no forcing functions, and there is no section.
import uPlot from 'uplot';
import { h, fmt, sig, intervalText } from './ui.js';

const isNum = (v) => typeof v === 'number' && Number.isFinite(v);
const TWO_PI = 2 * Math.PI;
const DEG = 180 / Math.PI;

const MODES = [
  { key: 'x', label: 'x (surge)' },
  { key: 'y', label: 'y (sway)' },
  { key: 'psi', label: 'ψ (yaw)' },
];
const AXIS = { stroke: '#c4d0db', grid: { stroke: '#22303b', width: 1 }, ticks: { stroke: '#22303b', width: 1 } };
const OMEGA_LABEL = 'ω [rad/s] (log scale)';
const CHANNELS = {
  target: { label: 'FRF at a target-forcing frequency', color: '#5cc8ff', shape: 'circle' },
  disturbance: { label: 'FRF at a disturbance-forcing frequency', color: '#ffbe5c', shape: 'square' },
};
// one colour per fitted model, so the curves and the table rows match
const MODEL_STYLE = {
  'precision/frequency': { color: '#ff7ad9', name: 'precision model, frequency domain' },
  'precision/time': { color: '#c39bff', name: 'precision model, time domain' },
  'crossover/frequency': { color: '#62d98b', name: 'crossover model, frequency domain' },
  'crossover/time': { color: '#b5e86b', name: 'crossover model, time domain' },
  // the paper's PID identified on the same run, drawn against the FRF it was not fitted to
  'pid/time': { color: '#ff9f43', name: 'PID of the time-domain fit (not fitted to the FRF)' },
  'pid/frequency': { color: '#f368e0', name: 'PID of the spectrum fit (not fitted to the FRF)' },
};
const modelStyle = (m) => MODEL_STYLE[`${m.model}/${m.domain}`] || { color: '#e8eef3', name: `${m.model || 'model'} (${m.domain || '?'})` };
const VIEWS = {
  H_p: { button: 'Operator H_p', title: 'operator H_p' },
  H_ol: { button: 'Open loop H_ol', title: 'open loop H_ol' },
};
// the phase margin's mark: not a model colour, so it is not read as part of a curve
const PM_COLOR = '#ffd75e';
const unitText = (u) => (u === '1' || u === '' ? '–' : u);

// |H| ± r and the phase ± asin(r/|H|) of one FRF value, or null when the server gave no number
function frfBars(v) {
  if (!v || !isNum(v.magnitude) || !isNum(v.phase_deg)) return null;
  const r = isNum(v.radius) ? v.radius : null;
  const dphi = r === null ? null : r >= v.magnitude ? 180 : Math.asin(r / v.magnitude) * DEG;
  return {
    mag: v.magnitude, magLo: r === null ? null : v.magnitude - r, magHi: r === null ? null : v.magnitude + r,
    phase: v.phase_deg, phaseLo: dphi === null ? null : v.phase_deg - dphi, phaseHi: dphi === null ? null : v.phase_deg + dphi,
  };
}

// the FRF points of one view: [{omega, channel, k, coherence, bars}]
function viewPoints(mode, view) {
  const out = [];
  for (const p of Array.isArray(mode.points) ? mode.points : []) {
    const omega = isNum(p?.omega) ? p.omega : isNum(p?.f_hz) ? TWO_PI * p.f_hz : null;
    const bars = frfBars(p?.[view]);
    if (omega === null || omega <= 0 || !bars) continue;
    out.push({ omega, channel: p.channel === 'disturbance' ? 'disturbance' : 'target', k: p.k, coherence: p.coherence, bars });
  }
  return out;
}

// the fitted models whose curve is of this view, with the curve on ω
function viewCurves(mode, view) {
  const out = [];
  for (const m of Array.isArray(mode.models) ? mode.models : []) {
    const c = m?.curve;
    if (!m?.ok || !c || c.of !== view || !Array.isArray(c.f_hz)) continue;
    out.push({ model: m, style: modelStyle(m), omega: c.f_hz.map((f) => (isNum(f) ? TWO_PI * f : null)),
      magnitude: Array.isArray(c.magnitude) ? c.magnitude : [], phase: Array.isArray(c.phase_deg) ? c.phase_deg : [] });
  }
  return out;
}

// the x values of every series merged (uPlot's aligned data), and each series on them
function align(xsList, ysList) {
  const xs = [...new Set(xsList.flat().filter((v) => isNum(v) && v > 0))].sort((a, b) => a - b);
  const at = new Map(xs.map((v, i) => [v, i]));
  const ys = ysList.map((y, s) => {
    const out = new Array(xs.length).fill(null);
    xsList[s].forEach((x, i) => { if (at.has(x) && isNum(y[i])) out[at.get(x)] = y[i]; });
    return out;
  });
  return [xs, ...ys];
}

// a log axis' range around [lo, hi]: padded by 6 % of its span in decades, at least `minDecades`
// wide (centred on the values, so a flat |H_p| sits mid-plot, not on an edge), its ends on whole
// mantissas (0.6, 3, 20: uPlot's log ticks step from the range's minimum)
function logRange(lo, hi, minDecades = 0.6) {
  let a = Math.log10(lo), b = Math.log10(hi);
  const pad = Math.max(0.06 * (b - a), (minDecades - (b - a)) / 2, 0);
  a -= pad; b += pad;
  const floorM = (e) => { const d = Math.floor(e); return Math.floor(10 ** (e - d) + 1e-9) * 10 ** d; };
  const ceilM = (e) => { const d = Math.floor(e); return Math.ceil(10 ** (e - d) - 1e-9) * 10 ** d; };
  return [Number(floorM(a).toPrecision(2)), Number(ceilM(b).toPrecision(2))];
}

// a log axis' tick labels: 3 significant digits, powers of ten for very small or large values
// (uPlot's default prints 1e-8 as "0")
const logTicks = (u, splits) => splits.map((v) => {
  if (!isNum(v)) return '';
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e5)) return v.toExponential(0).replace('e+', 'e');
  return String(Number(v.toPrecision(3)));
});

function extent(values) {
  let lo = Infinity, hi = -Infinity;
  for (const v of values) if (isNum(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  return lo <= hi ? [lo, hi] : null;
}

function marker(g, shape, x, y, size) {
  g.beginPath();
  if (shape === 'square') g.rect(x - size, y - size, 2 * size, 2 * size);
  else g.arc(x, y, size, 0, 2 * Math.PI);
  g.fill();
  g.stroke();
}

// One panel of a Bode plot (kind: 'mag' log-log, or 'phase' deg on log ω). marks: {omegaC,
// phaseMargin (deg), unity (draw |H| = 1), minus180 (draw −180°)}. The draw hook writes what it
// drew into the element's dataset (points, omega-c), so a reader or a test can check it.
function bodePanel(el, { kind, title, yLabel, points, curves, marks, height }) {
  const val = kind === 'mag' ? (b) => b.mag : (b) => b.phase;
  const lo = kind === 'mag' ? (b) => b.magLo : (b) => b.phaseLo;
  const hi = kind === 'mag' ? (b) => b.magHi : (b) => b.phaseHi;
  const cy = (c) => (kind === 'mag' ? c.magnitude : c.phase);
  const logY = kind === 'mag';
  const okY = (v) => isNum(v) && (!logY || v > 0);
  const pts = points.filter((p) => okY(val(p.bars)));

  // the ranges cover the points with their bars, the curves and the marks (a bar end below zero
  // on the log magnitude is clipped, so it does not set the range)
  const ys = [...pts.flatMap((p) => [val(p.bars), lo(p.bars), hi(p.bars)]), ...curves.flatMap(cy)].filter(okY);
  if (kind === 'phase' && marks.minus180) ys.push(-180);
  if (kind === 'phase' && marks.minus180 && isNum(marks.phaseMargin)) ys.push(-180 + marks.phaseMargin);
  if (kind === 'mag' && marks.unity) ys.push(1);
  const xs = [...pts.map((p) => p.omega), ...curves.flatMap((c) => c.omega)].filter((v) => isNum(v) && v > 0);
  if (isNum(marks.omegaC) && marks.omegaC > 0) xs.push(marks.omegaC);
  const xr = extent(xs), yr = extent(ys);
  if (!xr || !yr) { el.replaceChildren(h('p', { class: 'hint' }, `${title}: no values to plot.`)); return null; }
  const xRange = logRange(xr[0], xr[1], 1);
  const yRange = logY ? logRange(yr[0], yr[1]) : (() => {
    const pad = Math.max(10, (yr[1] - yr[0]) * 0.06);
    return [Math.floor((yr[0] - pad) / 10) * 10, Math.ceil((yr[1] + pad) / 10) * 10];
  })();

  // series: the two channels' points (drawn by the hook: markers with bars) and the curves
  const chans = ['target', 'disturbance'].map((ch) => pts.filter((p) => p.channel === ch));
  const data = align([...chans.map((c) => c.map((p) => p.omega)), ...curves.map((c) => c.omega)],
    [...chans.map((c) => c.map((p) => val(p.bars))), ...curves.map(cy)]);

  const draw = (u) => {
    const g = u.ctx;
    const { left, top, width, height: bh } = u.bbox;
    const dpr = uPlot.pxRatio || 1;
    g.save();
    g.beginPath(); g.rect(left, top, width, bh); g.clip();
    const X = (v) => u.valToPos(v, 'x', true), Y = (v) => u.valToPos(v, 'y', true);
    const line = (x0, y0, x1, y1) => { g.beginPath(); g.moveTo(x0, y0); g.lineTo(x1, y1); g.stroke(); };
    const labels = [];  // drawn last, over the points
    // text on a dark box, readable over the grid and the points
    const boxText = (text, x, y, color) => {
      const w = g.measureText(text).width;
      g.fillStyle = 'rgba(10, 16, 21, 0.85)';
      g.fillRect(x - 2 * dpr, y - 12 * dpr, w + 4 * dpr, 16 * dpr);
      g.fillStyle = color;
      g.fillText(text, x, y);
    };
    // a label beside a vertical line at x: right of it, else left of it, else as far right as fits
    const labelX = (x, tw, gap = 6 * dpr) => {
      if (x + gap + tw <= left + width) return x + gap;
      if (x - gap - tw >= left) return x - gap - tw;
      return Math.max(left + 2 * dpr, left + width - tw - 2 * dpr);
    };
    // uPlot leaves its axes' text alignment on the context
    g.font = `${Math.round(12 * dpr)}px system-ui, sans-serif`;
    g.textAlign = 'left'; g.textBaseline = 'alphabetic';
    // reference lines: |H_ol| = 1 (the crossover's definition), −180°
    g.strokeStyle = '#8a9aa8'; g.lineWidth = dpr; g.setLineDash([4 * dpr, 4 * dpr]);
    if (kind === 'mag' && marks.unity) line(left, Y(1), left + width, Y(1));
    if (kind === 'phase' && marks.minus180) {
      line(left, Y(-180), left + width, Y(-180));
      g.fillStyle = '#c4d0db'; g.fillText('−180°', left + 4 * dpr, Y(-180) + 14 * dpr);
    }
    g.setLineDash([]);
    // the crossover the server found: ω_c, and φ_m as the distance from −180° at ω_c
    let omegaDrawn = false;
    if (isNum(marks.omegaC) && marks.omegaC > 0) {
      const x = X(marks.omegaC);
      if (x >= left && x <= left + width) {
        g.strokeStyle = '#ffffff'; g.lineWidth = 1.5 * dpr; g.setLineDash([7 * dpr, 4 * dpr]);
        line(x, top, x, top + bh);
        g.setLineDash([]);
        // its value once, on the magnitude panel (the phase panel carries φ_m's)
        if (kind === 'mag') {
          const text = `ω_c = ${sig(marks.omegaC, 3)}${isNum(marks.omegaCSe) ? ` ± ${sig(marks.omegaCSe, 2)}` : ''} rad/s`;
          const tw = g.measureText(text).width;
          labels.push(() => boxText(text, labelX(x, tw), top + 14 * dpr, '#ffffff'));
        }
        omegaDrawn = true;
        if (kind === 'phase' && marks.minus180 && isNum(marks.phaseMargin)) {
          const y0 = Y(-180), y1 = Y(-180 + marks.phaseMargin);
          g.strokeStyle = PM_COLOR; g.fillStyle = PM_COLOR; g.lineWidth = 3 * dpr;
          line(x, y0, x, y1);
          const dir = y1 < y0 ? 1 : -1;  // arrow head at −180° + φ_m
          g.beginPath(); g.moveTo(x, y1); g.lineTo(x - 5 * dpr, y1 + dir * 8 * dpr); g.lineTo(x + 5 * dpr, y1 + dir * 8 * dpr); g.closePath(); g.fill();
          const pm = `φ_m = ${sig(marks.phaseMargin, 3)}${isNum(marks.phaseMarginSe) ? ` ± ${sig(marks.phaseMarginSe, 2)}` : ''}°`;
          const pw = g.measureText(pm).width;
          labels.push(() => boxText(pm, labelX(x, pw, 9 * dpr), Math.min(y0, y1) - 6 * dpr, PM_COLOR));
        }
      }
    }
    // the FRF points with their confidence bars
    let drawn = 0;
    const yBottom = top + bh;
    for (const p of pts) {
      const st = CHANNELS[p.channel];
      const x = X(p.omega), y = Y(val(p.bars));
      if (!Number.isFinite(x) || !Number.isFinite(y)) continue;
      const l = lo(p.bars), u2 = hi(p.bars);
      g.strokeStyle = st.color; g.lineWidth = 1.3 * dpr;
      if (isNum(u2)) {
        const yHi = Y(u2);
        const yLo = okY(l) ? Y(l) : yBottom;  // |H| − r ≤ 0: the bar runs off the bottom
        line(x, yLo, x, yHi);
        for (const e of okY(l) ? [yLo, yHi] : [yHi]) line(x - 4 * dpr, e, x + 4 * dpr, e);
      }
      g.fillStyle = st.color; g.strokeStyle = '#0a1015'; g.lineWidth = dpr;
      marker(g, st.shape, x, y, 4 * dpr);
      drawn++;
    }
    labels.forEach((f) => f());
    g.restore();
    el.dataset.points = String(drawn);
    el.dataset.omegaC = omegaDrawn ? String(marks.omegaC) : '';
  };

  const width = () => Math.max(240, el.clientWidth - 8);
  const opts = {
    title, width: width(), height,
    scales: { x: { time: false, distr: 3, range: () => xRange }, y: logY ? { distr: 3, range: () => yRange } : { range: () => yRange } },
    axes: [{ ...AXIS, label: OMEGA_LABEL, labelSize: 22, values: logTicks },
      { ...AXIS, label: yLabel, labelSize: 30, size: 60, ...(logY ? { values: logTicks } : {}) }],
    legend: { show: false },
    cursor: { show: false },
    series: [{},
      ...chans.map(() => ({ paths: () => null, points: { show: false } })),
      ...curves.map((c) => ({ stroke: c.style.color, width: 2, spanGaps: true, points: { show: false } }))],
    hooks: { draw: [draw] },
  };
  const plot = new uPlot(opts, data, el);
  el.setAttribute('role', 'img');
  el.setAttribute('aria-label', `${title}, ${yLabel} over ${OMEGA_LABEL}: ${pts.length} measured points${curves.length ? ` and the curves of ${curves.map((c) => c.style.name).join(', ')}` : ''}${isNum(marks.omegaC) ? `; crossover ω_c = ${sig(marks.omegaC, 3)} rad/s` : ''}`);
  const ro = new ResizeObserver(() => plot.setSize({ width: width(), height }));
  ro.observe(el);
  return { destroy: () => { ro.disconnect(); plot.destroy(); } };
}

// the remnant spectrum (power at the frequencies no forcing function excites), log-log
function remnantPlot(el, mode, unit) {
  const rem = (Array.isArray(mode.remnant) ? mode.remnant : []).filter((r) => isNum(r?.f_hz) && r.f_hz > 0 && isNum(r.power) && r.power > 0);
  if (!rem.length) { el.replaceChildren(h('p', { class: 'hint' }, 'No remnant spectrum in the result.')); return null; }
  const height = 200;
  const width = () => Math.max(240, el.clientWidth - 8);
  const omega = rem.map((r) => TWO_PI * r.f_hz), power = rem.map((r) => r.power);
  const xr = extent(omega), yr = extent(power);
  const xRange = logRange(xr[0], xr[1], 1), yRange = logRange(yr[0], yr[1], 1);
  const plot = new uPlot({
    title: 'Remnant spectrum', width: width(), height,
    scales: { x: { time: false, distr: 3, range: () => xRange }, y: { distr: 3, range: () => yRange } },
    axes: [{ ...AXIS, label: OMEGA_LABEL, labelSize: 22, values: logTicks },
      { ...AXIS, label: `power [${unit.replace('^2', '²')}]`, labelSize: 30, size: 60, values: logTicks }],
    legend: { show: false },
    series: [{}, { stroke: '#a9b8c6', width: 1.4, points: { show: true, size: 4, fill: '#a9b8c6' } }],
  }, [omega, power], el);
  el.dataset.points = String(rem.length);
  el.setAttribute('role', 'img');
  el.setAttribute('aria-label', `Remnant spectrum: ${rem.length} values of power [${unit}] over ω`);
  const ro = new ResizeObserver(() => plot.setSize({ width: width(), height }));
  ro.observe(el);
  return { destroy: () => { ro.disconnect(); plot.destroy(); } };
}

function legendOf(points, curves, marks) {
  const item = (sym, text, data) => h('span', { class: 'mc-legend-item', dataset: data || {} }, sym, ` ${text}`);
  const swatch = (color, dash) => h('span', { class: 'mc-swatch', style: `border-top: 3px ${dash ? 'dashed' : 'solid'} ${color}` });
  const items = [];
  for (const ch of ['target', 'disturbance']) {
    if (!points.some((p) => p.channel === ch)) continue;
    const st = CHANNELS[ch];
    items.push(item(h('span', { class: `mc-marker ${st.shape}`, style: `background: ${st.color}` }), `${st.label} (bar: ${marks.confidence} confidence circle)`, { channel: ch }));
  }
  for (const c of curves) items.push(item(swatch(c.style.color), `${c.style.name}${isNum(c.model.vaf_percent) ? ` (VAF ${fmt(c.model.vaf_percent, 1)} %)` : ''}`, { model: `${c.model.model}/${c.model.domain}` }));
  if (isNum(marks.omegaC)) items.push(item(swatch('#ffffff', true), 'crossover frequency ω_c'));
  if (marks.minus180 && isNum(marks.phaseMargin)) items.push(item(swatch(PM_COLOR), 'phase margin φ_m (from −180° at ω_c)'));
  return h('div', { class: 'mc-legend hint' }, items);
}

// the table of a mode: the crossover, the linear share, each model's parameters with intervals,
// VAF, BIC; a parameter on a search bound is flagged
function modeTable(mode, key, confidence) {
  const cr = mode.crossover || {};
  const pct = isNum(confidence) ? `${fmt(confidence * 100, 0)} %` : 'the';
  const rows = [];
  const summary = (label, value, data) => h('tr', { dataset: data }, h('th', { scope: 'row' }, label), h('td', { class: 'num' }, value));
  if (cr.found) {
    rows.push(summary('crossover frequency ω_c [rad/s]', `${sig(cr.omega_c, 3)} ± ${sig(cr.omega_c_se, 2)} (se)`, { q: 'omega_c' }));
    rows.push(summary('phase margin φ_m [deg]', `${sig(cr.phase_margin_deg, 3)} ± ${sig(cr.phase_margin_se, 2)} (se)`, { q: 'phase_margin' }));
  } else {
    rows.push(summary('crossover', 'not found: |H_ol| does not cross 1 in the measured band', { q: 'omega_c' }));
  }
  rows.push(summary('linear share', sig(mode.linear_share, 3), { q: 'linear_share' }));
  const body = [h('tbody', { class: 'mc-summary' }, rows)];
  for (const m of Array.isArray(mode.models) ? mode.models : []) {
    const st = modelStyle(m);
    const head = h('tr', { class: 'mc-model-head', dataset: { model: `${m.model}/${m.domain}`, ok: String(Boolean(m.ok)) } },
      h('th', { scope: 'rowgroup', colspan: '2' },
        h('span', { class: 'mc-swatch', style: `border-top: 3px solid ${st.color}` }), ` ${st.name}`,
        h('span', { class: 'ci' }, m.ok
          ? `VAF ${fmt(m.vaf_percent, 1)} % · BIC ${sig(m.bic, 4)} · cost ${sig(m.cost, 4)}${m.curve ? ` · curve of ${m.curve.of}` : ''}`
          : `fit failed: ${m.message || 'no reason given'}`),
        // the server's note on the fit: a warning when it did not converge or its intervals are
        // too narrow, else plain (how it converged, the PID's points inside the circles)
        m.ok && m.message ? (/not converged|too narrow/.test(m.message)
          ? h('span', { class: 'flag' }, `⚠ ${m.message}`) : h('span', { class: 'note' }, m.message)) : null));
    // the value with its se and interval under it (as Table 1 above), so two columns fit a phone
    const params = Object.entries(m.params && typeof m.params === 'object' ? m.params : {}).map(([name, p]) =>
      h('tr', { dataset: { model: `${m.model}/${m.domain}`, param: name, atBound: String(Boolean(p?.at_bound)) } },
        h('th', { scope: 'row' }, name, p?.unit ? h('span', { class: 'ci' }, `[${unitText(p.unit)}]`) : null),
        h('td', { class: 'num' }, h('span', { class: 'gain' }, sig(p?.value, 4)),
          isNum(p?.se) ? h('span', { class: 'ci' }, `se ${sig(p.se, 2)}`) : null,
          h('span', { class: 'ci', dataset: { ci: '' } }, intervalText(p?.ci) || 'no interval'),
          p?.at_bound ? h('span', { class: 'flag', title: 'the estimate sits on a bound of the search: read it as “not identified”, its interval as not meaningful' }, '⚠ at a search bound') : null)));
    body.push(h('tbody', { dataset: { model: `${m.model}/${m.domain}` } }, head, params));
  }
  return h('div', { class: 'table-scroll' }, h('table', { class: 'ident-table mc-table', dataset: { table: `manual-control-${key}` } },
    h('caption', {}, `Crossover, linear share and the fitted models (parameters with ${pct} intervals)`),
    h('thead', {}, h('tr', {}, h('th', { scope: 'col' }, 'quantity [unit]'), h('th', { scope: 'col', class: 'num' }, `value, se, ${pct} interval`))),
    body));
}

function forcingText(mc) {
  const f = mc.forcing || {};
  const ks = (o) => MODES.filter((m) => Array.isArray(o?.[m.key])).map((m) => `${m.key}: ${o[m.key].join(', ')}`).join('; ');
  return [
    isNum(f.base_hz) ? `base frequency ${sig(f.base_hz, 4)} Hz (ω₀ = ${sig(TWO_PI * f.base_hz, 4)} rad/s)` : null,
    isNum(f.measurement_time) ? `measurement time ${fmt(f.measurement_time, 1)} s${isNum(f.periods) ? ` × ${f.periods} periods` : ''}${isNum(f.start) ? ` from ${fmt(f.start, 1)} s` : ''}` : null,
    f.target ? `target harmonics k — ${ks(f.target)}` : null,
    f.disturbance ? `disturbance harmonics k — ${ks(f.disturbance)}` : null,
    mc.method ? `method: ${mc.method}` : null,
    isNum(mc.elapsed_s) ? `analysis took ${fmt(mc.elapsed_s, 2)} s` : null,
  ].filter(Boolean).join(' · ');
}

const warningList = (ws, what) => (Array.isArray(ws) && ws.length
  ? h('div', { class: 'message', dataset: { tone: 'warn', warnings: String(ws.length) } }, `${what}:`, h('ul', {}, ws.map((w) => h('li', {}, String(w)))))
  : null);

// The section for result.manual_control, or null when the result has none (no forcing). Returns
// {el, draw}: draw() makes the plots once el is in the document (uPlot measures its box).
export function manualControlSection(result) {
  if (!result || typeof result !== 'object' || !('manual_control' in result)) return null;
  const mc = result.manual_control;
  const title = h('h3', {}, 'Manual control (multisine forcing)');
  if (!mc || typeof mc !== 'object') {
    const ws = Array.isArray(result.warnings) ? result.warnings : [];
    const el = h('section', { class: 'mc', dataset: { manualControl: 'failed' } }, title,
      h('p', { class: 'message', dataset: { tone: 'bad' } }, `The manual-control analysis of this run's forcing functions failed: there are no frequency responses to show. ${ws.length ? 'The identification’s warnings say why:' : 'The result gives no reason.'}`),
      ws.length ? h('ul', {}, ws.map((w) => h('li', {}, String(w)))) : null);
    return { el, draw: () => {} };
  }
  const conf = isNum(mc.confidence) ? `${fmt(mc.confidence * 100, 0)} %` : '';
  const modes = MODES.filter((m) => mc.modes?.[m.key] && typeof mc.modes[m.key] === 'object');
  const drawers = [];
  const parts = modes.map((m) => {
    const mode = mc.modes[m.key];
    const units = mode.units || {};
    const cr = mode.crossover || {};
    const mag = h('div', { class: 'plot', dataset: { plot: `bode-mag-${m.key}` } });
    const phase = h('div', { class: 'plot', dataset: { plot: `bode-phase-${m.key}` } });
    const legend = h('div', { dataset: { legend: m.key } });
    const remnant = h('div', { class: 'plot', dataset: { plot: `remnant-${m.key}` } });
    const buttons = Object.entries(VIEWS).map(([view, v]) => h('button', { type: 'button', class: 'small', dataset: { view }, 'aria-pressed': String(view === 'H_p') }, v.button));
    const toggle = h('div', { class: 'buttons mc-toggle', role: 'group', 'aria-label': `${m.label}: which frequency response the Bode plot shows` }, buttons);
    let live = [];
    const show = (view) => {
      live.forEach((p) => p?.destroy());
      const unit = unitText(units[view] ?? (view === 'H_ol' ? '1' : ''));
      const dimensionless = unit === '–' ? ' (dimensionless)' : '';
      const points = viewPoints(mode, view);
      const curves = viewCurves(mode, view);
      const marks = view === 'H_ol' && cr.found
        ? { omegaC: cr.omega_c, omegaCSe: cr.omega_c_se, phaseMargin: cr.phase_margin_deg, phaseMarginSe: cr.phase_margin_se, unity: true, minus180: true, confidence: conf }
        : { confidence: conf, unity: view === 'H_ol', minus180: view === 'H_ol' };
      const what = `${m.label}: ${VIEWS[view].title}`;
      live = [
        bodePanel(mag, { kind: 'mag', title: `${what}${dimensionless} — magnitude`, yLabel: `|${view}| [${unit}]`, points, curves, marks, height: 250 }),
        bodePanel(phase, { kind: 'phase', title: `${what} — phase`, yLabel: `∠${view} [deg]`, points, curves, marks, height: 250 }),
      ];
      legend.replaceChildren(legendOf(points, curves, marks));
      for (const b of buttons) b.setAttribute('aria-pressed', String(b.dataset.view === view));
      box.dataset.view = view;
    };
    for (const b of buttons) b.addEventListener('click', () => show(b.dataset.view));
    const box = h('div', { class: 'mc-mode', dataset: { mode: m.key } },
      h('h4', {}, m.label),
      h('div', { class: 'grid-2 mc-grid' },
        h('div', {}, toggle, mag, phase, legend),
        h('div', {}, remnant, modeTable(mode, m.key, mc.confidence), warningList(mode.warnings, `Warnings for ${m.label}`))));
    drawers.push(() => { show('H_p'); remnantPlot(remnant, mode, units.remnant || 'deg²'); });
    return box;
  });
  const el = h('section', { class: 'mc', dataset: { manualControl: 'done' } }, title,
    h('p', { class: 'hint' }, forcingText(mc)),
    h('p', { class: 'hint' }, `Points: the frequency response the server measured at each forced frequency (circles: target forcing, squares: disturbance forcing), with bars from its ${conf} confidence circle — |H| ± radius on the magnitude, ± asin(radius/|H|) on the phase (± 180° when the circle contains the origin). Lines: the server's fitted model curves. The button switches between the operator H_p and the open loop H_ol, where the crossover frequency ω_c and the phase margin φ_m (at ω_c, above −180°) are marked.`),
    warningList(mc.warnings, 'Warnings from the manual-control analysis'),
    modes.length ? parts : h('p', { class: 'hint' }, 'The analysis returned no modes.'));
  return { el, draw: () => drawers.forEach((d) => d()) };
}
