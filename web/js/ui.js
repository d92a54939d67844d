// Small DOM helpers shared by the pages: element building, the message area (each message says
// what happened and offers actions), number formatting, and the server badge in the top bar.
import { api, credentials } from './api.js';

// h('div', {class: 'x', onclick: f}, child, 'text', ...)
export function h(tag, attrs, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on') && typeof v === 'function') el.addEventListener(k.slice(2), v);
    else if (k === 'class') el.className = v;
    else if (k === 'text') el.textContent = v;
    else if (k === 'dataset') Object.assign(el.dataset, v);
    else el.setAttribute(k, v === true ? '' : String(v));
  }
  for (const c of children.flat()) {
    if (c === undefined || c === null || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return el;
}

export const $ = (sel, root = document) => root.querySelector(sel);

// The message area: keyed messages, so a later state replaces an earlier one of the same kind.
export class Messages {
  constructor(container) {
    this.el = container;
    this.byKey = new Map();
  }
  // tone: ok | warn | bad | info; actions: [{label, onClick, primary}] or [{label, href}]
  show(key, { tone = 'info', title, text, actions = [] }) {
    this.clear(key);
    const buttons = actions.map((a) => a.href
      ? h('a', { class: 'button', href: a.href }, a.label)
      : h('button', { type: 'button', class: a.primary ? 'primary' : '', onclick: a.onClick }, a.label));
    const el = h('div', { class: 'message', role: tone === 'bad' ? 'alert' : 'status', dataset: { tone, key } },
      title ? h('strong', {}, title) : null,
      text ? h('div', {}, text) : null,
      buttons.length ? h('div', { class: 'buttons' }, buttons) : null);
    this.el.append(el);
    this.byKey.set(key, el);
    return el;
  }
  clear(key) {
    const el = this.byKey.get(key);
    if (el) el.remove();
    this.byKey.delete(key);
  }
  clearAll() { for (const k of [...this.byKey.keys()]) this.clear(k); }
  has(key) { return this.byKey.has(key); }
}

export function fmt(v, digits = 2) {
  if (v === null || v === undefined || (typeof v === 'number' && !Number.isFinite(v))) return '—';
  if (typeof v === 'number') return Number.isInteger(v) ? String(v) : v.toFixed(digits);
  return String(v);
}

export function fmtTime(ms) {
  if (ms === null || ms === undefined || ms === '') return '—';
  const d = typeof ms === 'number' ? new Date(ms) : new Date(String(ms));
  if (Number.isNaN(d.getTime())) return String(ms);
  return d.toLocaleString(undefined, { year: 'numeric', month: '2-digit', day: '2-digit', hour: '2-digit', minute: '2-digit', second: '2-digit' });
}

export function fmtDuration(s) {
  if (typeof s !== 'number' || !Number.isFinite(s)) return '—';
  const m = Math.floor(s / 60);
  const r = s - 60 * m;
  return m > 0 ? `${m}:${r.toFixed(1).padStart(4, '0')}` : `${r.toFixed(1)} s`;
}

// the badge at the right of the top bar: server reachable, version, live sessions
export async function serverBadge(el) {
  try {
    const hth = await api.health();
    el.textContent = `server ${hth.status} · v${hth.version} · ${hth.sessions} live session${hth.sessions === 1 ? '' : 's'}`;
    el.dataset.state = 'ok';
  } catch {
    el.textContent = 'server not reachable';
    el.dataset.state = 'bad';
  }
}

export function params() { return new URLSearchParams(location.search); }

// The experimenter's admin key: a small form (in a <details> of the top bar) that keeps the key
// in sessionStorage for this tab; onChange runs after it is saved or forgotten (pages reload
// what was refused).
export function adminKeyBox(container, { onChange } = {}) {
  const input = h('input', { type: 'password', id: 'admin-key', name: 'admin-key', autocomplete: 'off', spellcheck: 'false', 'aria-describedby': 'admin-key-hint' });
  const state = h('span', { class: 'hint', id: 'admin-key-state', role: 'status', 'aria-live': 'polite' });
  const summary = h('summary', {}, 'Admin key');
  const refresh = () => {
    const set = !!credentials.admin;
    state.textContent = set ? 'A key is set for this tab.' : 'No key set.';
    summary.textContent = set ? 'Admin key ✓' : 'Admin key';
    container.dataset.set = String(set);
  };
  const form = h('form', { class: 'admin-key-form', 'aria-label': 'Admin key' },
    h('label', { for: 'admin-key' }, 'Admin key of this server'),
    input,
    h('p', { class: 'hint', id: 'admin-key-hint' }, 'Printed by the server at its first start (or set with --admin-key). Kept in this browser tab only.'),
    h('div', { class: 'buttons' },
      h('button', { type: 'submit', class: 'primary' }, 'Use this key'),
      h('button', { type: 'button', onclick: () => { credentials.admin = ''; input.value = ''; refresh(); onChange?.(); } }, 'Forget')),
    state);
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    credentials.admin = input.value.trim();
    input.value = '';
    refresh();
    container.open = false;
    onChange?.();
  });
  container.replaceChildren(summary, form);
  refresh();
  return { open: () => { container.open = true; input.focus(); }, refresh };
}

// an error that needs the admin key gets a button that opens the box
export function authActions(e, box) {
  if (e && (e.code === 'unauthorized' || e.code === 'forbidden') && box) return [{ label: 'Enter the admin key', primary: true, onClick: () => box.open() }];
  return null;
}

const isNum = (v) => typeof v === 'number' && Number.isFinite(v);

// a number to a few significant digits: gains span 1e-3 .. 1e2
export function sig(v, digits = 4) {
  if (!isNum(v)) return '—';
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(digits - 1);
  return v.toPrecision(digits).replace(/(\.\d*?)0+$/, '$1').replace(/\.$/, '');
}

export function intervalText(ci) {
  if (!Array.isArray(ci) || ci.length !== 2 || !isNum(ci[0]) || !isNum(ci[1])) return null;
  return `[${sig(ci[0], 3)}, ${sig(ci[1], 3)}]`;
}
