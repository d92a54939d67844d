// Plots of a run: time series with uPlot (recorded vs intended, later the PID model too) and the
// path in the plane on a plain canvas with equal scales on both axes (like Fig. 10: the shape of
// a path is only readable when a metre is as long north as east).
import uPlot from 'uplot';

export const COLORS = { recorded: '#5cc8ff', intended: '#ffbe5c', model: '#ff7ad9', surge: '#5cc8ff', sway: '#62d98b', yaw: '#ffbe5c' };
const AXIS = { stroke: '#c4d0db', grid: { stroke: '#22303b', width: 1 }, ticks: { stroke: '#22303b', width: 1 } };

// unwrap an angle series in degrees so plots have no +-180 jumps
export function unwrapDeg(a) {
  const out = new Array(a.length);
  let off = 0;
  for (let i = 0; i < a.length; i++) {
    if (i > 0) {
      const d = a[i] + off - out[i - 1];
      if (d > 180) off -= 360;
      else if (d < -180) off += 360;
    }
    out[i] = a[i] + off;
  }
  return out;
}

// a translucent band over [x0, x1] of the x scale (the identified window, the fitted band)
function bandHook(band) {
  return (u) => {
    const x0 = u.valToPos(band[0], 'x', true), x1 = u.valToPos(band[1], 'x', true);
    const { top, height, left, width } = u.bbox;
    const a = Math.max(left, Math.min(x0, x1)), b = Math.min(left + width, Math.max(x0, x1));
    if (!(b > a)) return;
    u.ctx.save();
    u.ctx.fillStyle = 'rgba(92, 200, 255, 0.08)';
    u.ctx.fillRect(a, top, b - a, height);
    u.ctx.restore();
  };
}

// series: [{label, data, color, dash}], all on the base t (time [s], or xLabel's quantity);
// band: [x0, x1] shaded
export function timePlot(el, { title, unit, t, series, height = 200, xLabel = 'time [s]', band = null }) {
  const width = Math.max(300, el.clientWidth - 8);
  const opts = {
    title, width, height,
    scales: { x: { time: false } },
    axes: [{ ...AXIS, label: xLabel, labelSize: 22 }, { ...AXIS, label: unit, labelSize: 30, size: 56 }],
    hooks: band ? { drawClear: [bandHook(band)] } : {},
    series: [{ label: xLabel === 'time [s]' ? 't [s]' : xLabel, value: (u, v) => (v === null || v === undefined ? '—' : v.toFixed(xLabel === 'time [s]' ? 1 : 3)) },
      ...series.map((s) => ({ label: s.label, stroke: s.color, width: 1.6, dash: s.dash, value: (u, v) => (v === null || v === undefined ? '—' : v.toFixed(3)) }))],
    cursor: { drag: { x: true, y: false } },
  };
  const plot = new uPlot(opts, [t, ...series.map((s) => s.data)], el);
  el.setAttribute('role', 'img');
  el.setAttribute('aria-label', `${title}: ${series.map((s) => s.label).join(' and ')} over ${xLabel} 0–${t.length ? (+t[t.length - 1].toFixed(2)) : 0}`);
  new ResizeObserver(() => plot.setSize({ width: Math.max(300, el.clientWidth - 8), height })).observe(el);
  return plot;
}

// paths: [{label, north: [], east: [], color, dash}], marks: [{x, y}] (NED), reach [m]
export function planePlot(el, { paths, marks = [], reach = 0 }) {
  const canvas = document.createElement('canvas');
  canvas.setAttribute('role', 'img');
  canvas.setAttribute('aria-label', `Path in the plane: ${paths.map((p) => p.label).join(', ')}${marks.length ? `, ${marks.length} marks` : ''}`);
  el.replaceChildren(canvas);
  const legend = document.createElement('div');
  legend.className = 'hint';
  legend.append(...paths.map((p) => {
    const s = document.createElement('span');
    s.style.marginRight = '1rem';
    s.innerHTML = `<span style="display:inline-block;width:1.6rem;border-top:3px ${p.dash ? 'dashed' : 'solid'} ${p.color};vertical-align:middle"></span> `;
    s.append(p.label);
    return s;
  }));
  el.append(legend);

  const draw = () => {
    const dpr = window.devicePixelRatio || 1;
    const W = Math.max(300, el.clientWidth), H = Math.round(Math.min(W, 640) * 0.95);
    canvas.width = W * dpr; canvas.height = H * dpr;
    canvas.style.height = `${H}px`;
    const g = canvas.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.fillStyle = '#0a1015'; g.fillRect(0, 0, W, H);
    let n0 = Infinity, n1 = -Infinity, e0 = Infinity, e1 = -Infinity;
    const grow = (n, e) => { if (Number.isFinite(n) && Number.isFinite(e)) { n0 = Math.min(n0, n); n1 = Math.max(n1, n); e0 = Math.min(e0, e); e1 = Math.max(e1, e); } };
    for (const p of paths) for (let i = 0; i < p.north.length; i++) grow(p.north[i], p.east[i]);
    for (const m of marks) { grow(m.x - reach, m.y - reach); grow(m.x + reach, m.y + reach); }
    if (!Number.isFinite(n0)) return;
    const pad = 48;
    const span = Math.max(n1 - n0, e1 - e0, 1) * 1.08;
    const scale = Math.min((W - 2 * pad) / span, (H - 2 * pad) / span);
    const cn = (n0 + n1) / 2, ce = (e0 + e1) / 2;
    const X = (e) => W / 2 + (e - ce) * scale;
    const Y = (n) => H / 2 - (n - cn) * scale;
    // grid with a "nice" step
    const raw = span / 8, mag = 10 ** Math.floor(Math.log10(raw));
    const step = [1, 2, 5, 10].map((k) => k * mag).find((s) => s >= raw);
    g.strokeStyle = '#22303b'; g.lineWidth = 1; g.fillStyle = '#c4d0db'; g.font = '12px system-ui, sans-serif';
    for (let e = Math.ceil((ce - W / 2 / scale) / step) * step; X(e) < W; e += step) {
      g.beginPath(); g.moveTo(X(e), 0); g.lineTo(X(e), H - 20); g.stroke();
      g.fillText(`${+e.toFixed(6)}`, X(e) + 2, H - 6);
    }
    for (let n = Math.ceil((cn - H / 2 / scale) / step) * step; Y(n) > 0; n += step) {
      g.beginPath(); g.moveTo(30, Y(n)); g.lineTo(W, Y(n)); g.stroke();
      g.fillText(`${+n.toFixed(6)}`, 2, Y(n) - 2);
    }
    g.fillStyle = '#e8eef3';
    g.fillText('↑ north x [m]', 36, 16);
    g.fillText('east y [m] →', W - 92, 16);
    // marks and reach circles
    marks.forEach((m, i) => {
      g.strokeStyle = '#e9f4f7'; g.lineWidth = 1;
      g.beginPath(); g.arc(X(m.y), Y(m.x), Math.max(4, reach * scale), 0, 2 * Math.PI); g.stroke();
      g.fillStyle = '#e9f4f7'; g.fillText(String(i + 1), X(m.y) + 6, Y(m.x) - 6);
    });
    for (const p of paths) {
      g.strokeStyle = p.color; g.lineWidth = 2; g.setLineDash(p.dash ? [6, 5] : []);
      g.beginPath();
      let pen = false;
      for (let i = 0; i < p.north.length; i++) {
        const x = X(p.east[i]), y = Y(p.north[i]);
        if (!Number.isFinite(x) || !Number.isFinite(y)) { pen = false; continue; }
        if (pen) g.lineTo(x, y); else g.moveTo(x, y);
        pen = true;
      }
      g.stroke();
      g.setLineDash([]);
      if (p.north.length) {  // start marker
        g.fillStyle = p.color;
        g.beginPath(); g.arc(X(p.east[0]), Y(p.north[0]), 4, 0, 2 * Math.PI); g.fill();
      }
    }
  };
  draw();
  new ResizeObserver(draw).observe(el);
  return { redraw: draw };
}
