// The questionnaire form engine of the experiment runner (issue 15): one form per questionnaire
// from its `items` as GET /api/participant gives them (the built-in NASA-TLX and demographics
// arrive expanded into items too, so every kind renders the same way). Item types:
//   likert  {points, left, right}  -> integer 1..points (a row of radio buttons)
//   slider  {min, max, step, left, right} -> a number on the step grid (a range input; it must
//           be moved — or confirmed with a key — before it counts as answered, so an untouched
//           default is never taken for an answer)
//   choice  {choices}              -> one of the strings (radio buttons)
//   text    {max_length}           -> a string (a textarea; empty = unanswered)
//   pairs   {pairs: [[a, b], ...]} -> an array with the chosen id of each pair, in order (NASA-TLX
//           weights; the labels come from the questionnaire's sliders of those ids)
// Every item without `optional: true` is required. The page checks that before sending; the
// server checks everything again and names a bad item as /answers/<id>, which markInvalid shows.
import { h } from './ui.js';

let formSeq = 0;

// builds the form; onSubmit(answers) is called with {item_id: value} once every required item is
// answered. Returns {form, markInvalid(itemId, message), setBusy(bool)}.
export function questionnaireForm(q, { title, intro, submitLabel = 'Continue', onSubmit } = {}) {
  const fid = `q${++formSeq}`;
  const labels = Object.fromEntries((q.items || []).filter((i) => i.type === 'slider').map((i) => [i.id, i.label]));
  const readers = [];  // per item: () => value | undefined
  const blocks = {};
  const error = h('div', { class: 'message', dataset: { tone: 'bad' }, role: 'alert', hidden: true });
  const fields = (q.items || []).map((it, n) => {
    const id = `${fid}-${n}`;
    const required = !it.optional;
    const legend = h('legend', {}, it.label || it.id, required ? '' : h('span', { class: 'hint' }, ' (optional)'));
    const desc = it.description ? h('p', { class: 'hint', id: `${id}-desc` }, it.description) : null;
    let body;
    let read;
    if (it.type === 'likert') {
      const points = Number(it.points) || 5;
      const radios = Array.from({ length: points }, (_, k) => h('label', { class: 'q-point' },
        h('input', { type: 'radio', name: id, value: String(k + 1), 'aria-label': `${k + 1} of ${points}${k === 0 && it.left ? ` (${it.left})` : ''}${k === points - 1 && it.right ? ` (${it.right})` : ''}` }),
        h('span', {}, String(k + 1))));
      body = h('div', { class: 'q-scale' },
        it.left ? h('span', { class: 'q-anchor' }, it.left) : null,
        h('div', { class: 'q-points', role: 'radiogroup' }, radios),
        it.right ? h('span', { class: 'q-anchor' }, it.right) : null);
      read = () => { const c = body.querySelector('input:checked'); return c ? Number(c.value) : undefined; };
    } else if (it.type === 'slider') {
      const min = Number(it.min ?? 0), max = Number(it.max ?? 100), step = Number(it.step ?? 1);
      const mid = min + Math.round((max - min) / 2 / step) * step;
      const out = h('output', { class: 'q-value', for: `${id}-in` }, 'not set');
      const input = h('input', { type: 'range', id: `${id}-in`, min: String(min), max: String(max), step: String(step), value: String(mid),
        'aria-describedby': desc ? `${id}-desc` : null, 'aria-valuetext': 'not set', dataset: { item: it.id } });
      const touch = () => { input.dataset.touched = 'true'; out.textContent = input.value; input.setAttribute('aria-valuetext', input.value); body.classList.add('q-touched'); };
      input.addEventListener('input', touch);
      input.addEventListener('change', touch);
      input.addEventListener('keydown', (e) => { if (e.key === 'Enter' || e.key === ' ') { e.preventDefault(); touch(); } });
      body = h('div', { class: 'q-slider' },
        h('div', { class: 'q-slider-row' }, h('span', { class: 'q-anchor' }, it.left ?? String(min)), input, h('span', { class: 'q-anchor' }, it.right ?? String(max))), out);
      read = () => (input.dataset.touched === 'true' ? Number(input.value) : undefined);
    } else if (it.type === 'choice') {
      body = h('div', { class: 'q-choices', role: 'radiogroup' }, (it.choices || []).map((c) => h('label', { class: 'check' },
        h('input', { type: 'radio', name: id, value: c }), h('span', {}, c))));
      read = () => body.querySelector('input:checked')?.value;
    } else if (it.type === 'text') {
      const ta = h('textarea', { id: `${id}-in`, rows: '3', maxlength: String(it.max_length || 2000), 'aria-describedby': desc ? `${id}-desc` : null, dataset: { item: it.id } });
      body = h('div', {}, ta);
      read = () => (ta.value.trim() ? ta.value : undefined);
    } else if (it.type === 'pairs') {
      const pairs = it.pairs || [];
      body = h('div', { class: 'q-pairs' }, pairs.map(([a, b], k) => h('div', { class: 'q-pair', role: 'radiogroup', 'aria-label': `pair ${k + 1} of ${pairs.length}` },
        h('label', { class: 'check' }, h('input', { type: 'radio', name: `${id}-${k}`, value: a }), h('span', {}, labels[a] || a)),
        h('span', { class: 'hint' }, 'or'),
        h('label', { class: 'check' }, h('input', { type: 'radio', name: `${id}-${k}`, value: b }), h('span', {}, labels[b] || b)))));
      read = () => {
        const v = pairs.map((_, k) => body.querySelector(`input[name="${id}-${k}"]:checked`)?.value);
        return v.every((x) => x !== undefined) ? v : undefined;
      };
    } else {
      body = h('p', { class: 'hint' }, `(an item of type “${it.type}” this page does not know)`);
      read = () => undefined;
    }
    const block = h('fieldset', { class: 'q-item', dataset: { item: it.id, type: it.type } }, legend, desc, body);
    blocks[it.id] = block;
    readers.push({ it, required, read });
    return block;
  });
  const submit = h('button', { type: 'submit', class: 'primary' }, submitLabel);
  const form = h('form', { class: 'questionnaire', dataset: { questionnaire: q.id }, novalidate: true },
    title ? h('h2', {}, title) : null, intro ? h('p', { class: 'hint' }, intro) : null,
    ...fields, error, h('div', { class: 'buttons' }, submit));

  function markInvalid(itemId, message) {
    for (const b of Object.values(blocks)) b.removeAttribute('aria-invalid');
    error.hidden = false;
    error.textContent = message;
    const b = blocks[itemId];
    if (b) {
      b.setAttribute('aria-invalid', 'true');
      b.scrollIntoView({ block: 'center' });
      b.querySelector('input, textarea, select')?.focus();
    }
  }
  // answering the item an error named clears the error
  const clearMark = (e) => {
    if (e.type === 'keydown' && !(e.key === 'Enter' || e.key === ' ' || e.key.startsWith('Arrow'))) return;
    const b = e.target.closest?.('.q-item');
    if (b && b.getAttribute('aria-invalid') === 'true') { b.removeAttribute('aria-invalid'); error.hidden = true; }
  };
  for (const ev of ['input', 'change', 'keydown']) form.addEventListener(ev, clearMark);
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    const answers = {};
    for (const { it, required, read } of readers) {
      const v = read();
      if (v === undefined) {
        if (required) {
          const how = it.type === 'slider' ? 'move the slider (or focus it and press Enter to keep its value)' : it.type === 'pairs' ? 'choose one of each pair' : it.type === 'text' ? 'write an answer' : 'choose an answer';
          markInvalid(it.id, `Please answer “${it.label || it.id}”: ${how}.`);
          return;
        }
        continue;
      }
      answers[it.id] = v;
    }
    error.hidden = true;
    onSubmit?.(answers);
  });
  return {
    form,
    markInvalid,
    setBusy(b) { submit.disabled = !!b; },
  };
}
