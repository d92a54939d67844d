// The run page's manual-control section (issue 14) rendered from a fixture. The real server's
// multisine run is in manual-control-real.test.mjs (run.html, its points, ω_c, K_p, widths);
// this file keeps what a real model-operator run never shows: disturbance-forcing points, points
// without H_ol, a parameter at a search bound flagged, mode warnings, a failed analysis, and the
// experiment report's rows. It renders the identification module (web/js/identification.js + bode.js, served by the real
// server) into a page shell with the sample document (tests/web/fixtures/, the shape the server
// emits) and checks that the page draws the server's numbers: the Bode plots with every FRF
// point, the ω_c line in the open-loop view, the remnant, the tables. Screenshots at 1280×800 and
// 390×844 in tests/web/artifacts/.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { serverAndBrowser, openPage, shot, until } from './harness.mjs';

const env = serverAndBrowser();
// import.meta.dirname is node >= 20.11; Debian 12 has node 18
const FIXTURES = join(dirname(fileURLToPath(import.meta.url)), 'fixtures');
const SAMPLE = JSON.parse(readFileSync(join(FIXTURES, 'manual_control.sample.json'), 'utf8'));
const SHELL = readFileSync(join(FIXTURES, 'render.html'), 'utf8');
const MODES = ['x', 'y', 'psi'];
// ui.js sig(): the page's number format
const sig = (v, d = 4) => v.toPrecision(d).replace(/(\.\d*?)0+$/, '$1').replace(/\.$/, '');
// ui.js fmt(): integers as they are, else a fixed number of decimals
const fmt = (v, d = 2) => (Number.isInteger(v) ? String(v) : v.toFixed(d));

// a done identification job whose result carries `manual_control` (and nothing else to plot)
const entry = (manualControl, warnings = []) => ({
  job_id: 7, domain: 'frequency', status: 'done', progress: 1, attempts: 1, error: null,
  result: { request: { camera: 'external', h: 0.1, modes: 'x,y,psi' }, converged: true, warnings, models: [],
    ...(manualControl === undefined ? {} : { manual_control: manualControl }) },
});

async function render(entries, viewport) {
  const page = await openPage(env.browser.context, 'about:blank');
  await page.setViewportSize(viewport);
  const url = `${env.server.url}/__render/identification.html`;
  await page.route(url, (r) => r.fulfill({ status: 200, contentType: 'text/html; charset=utf-8', body: SHELL }));
  await page.goto(url);
  await page.evaluate(async (es) => {
    const m = await import('/js/identification.js');
    m.renderIdentification(document.getElementById('ident-body'), es);
  }, entries);
  return page;
}

test('the manual-control section draws the sample: Bode points with bars, ω_c, models, remnant, tables', async () => {
  // one parameter on a search bound, to see it flagged (the sample has none)
  const doc = structuredClone(SAMPLE);
  doc.modes.y.models[0].params.T_L.at_bound = true;
  doc.modes.psi.warnings = ['psi: coherence below 0.5 at k = 33'];
  for (const viewport of [{ width: 1280, height: 800 }, { width: 390, height: 844 }]) {
    const page = await render([entry(doc)], viewport);
    const sec = page.locator('#ident-body section.mc[data-manual-control="done"]');
    await sec.waitFor({ timeout: 10000 });
    assert.match(await sec.locator('h3').textContent(), /Manual control \(multisine forcing\)/);
    await until(async () => (await sec.locator('.uplot').count()) === 9, { label: 'three Bode panels per mode' });

    for (const k of MODES) {
      const mode = doc.modes[k];
      const box = sec.locator(`.mc-mode[data-mode="${k}"]`);
      const mag = box.locator(`[data-plot="bode-mag-${k}"]`), phase = box.locator(`[data-plot="bode-phase-${k}"]`);
      // H_p: every point of the sample drawn, with the unit in the axis label
      const nHp = mode.points.filter((p) => p.H_p).length;
      await until(async () => (await mag.getAttribute('data-points')) === String(nHp), { label: `${k}: ${nHp} H_p points drawn` });
      assert.equal(await phase.getAttribute('data-points'), String(nHp));
      assert.equal(await mag.getAttribute('data-omega-c'), '', 'no ω_c line in the operator view');
      assert.match(await mag.getAttribute('aria-label'), /precision model, frequency domain/);
      assert.equal(await box.locator('[data-legend] [data-channel="disturbance"]').count(), 1, 'disturbance points have their own marker');
      assert.equal(await box.locator(`[data-plot="remnant-${k}"]`).getAttribute('data-points'), String(mode.remnant.length));

      // the open loop: only the points that have H_ol, the crossover model, ω_c drawn
      await box.locator('button[data-view="H_ol"]').click();
      const nOl = mode.points.filter((p) => p.H_ol).length;
      assert.ok(nOl > 0 && nOl < nHp, 'the sample has points without H_ol');
      await until(async () => (await mag.getAttribute('data-points')) === String(nOl), { label: `${k}: ${nOl} H_ol points drawn` });
      assert.equal(Number(await mag.getAttribute('data-omega-c')), mode.crossover.omega_c);
      assert.equal(Number(await phase.getAttribute('data-omega-c')), mode.crossover.omega_c);
      assert.equal(await box.getAttribute('data-view'), 'H_ol');
      assert.match(await box.locator('[data-legend]').textContent(), /crossover model.*phase margin φ_m/s);

      // the table: crossover ± se, linear share, every parameter with its interval, VAF, BIC
      const table = box.locator(`[data-table="manual-control-${k}"]`);
      const cr = mode.crossover;
      assert.match(await table.locator('tr[data-q="omega_c"]').textContent(), new RegExp(`${sig(cr.omega_c, 3)} ± ${sig(cr.omega_c_se, 2)}`));
      assert.match(await table.locator('tr[data-q="phase_margin"]').textContent(), new RegExp(`${sig(cr.phase_margin_deg, 3)} ± ${sig(cr.phase_margin_se, 2)}`));
      assert.match(await table.locator('tr[data-q="linear_share"]').textContent(), new RegExp(sig(mode.linear_share, 3)));
      for (const m of mode.models) {
        const id = `${m.model}/${m.domain}`;
        const head = await table.locator(`tr.mc-model-head[data-model="${id}"]`).textContent();
        assert.ok(head.includes(`VAF ${fmt(m.vaf_percent, 1)} %`) && head.includes(`BIC ${sig(m.bic)}`), `${k} ${id}: ${head}`);
        for (const [name, p] of Object.entries(m.params)) {
          const row = table.locator(`tr[data-model="${id}"][data-param="${name}"]`);
          const text = await row.textContent();
          assert.ok(text.includes(sig(p.value)) && text.includes(`[${sig(p.ci[0], 3)}, ${sig(p.ci[1], 3)}]`), `${k} ${id} ${name}: ${text}`);
          assert.equal(await row.getAttribute('data-at-bound'), String(p.at_bound));
          assert.equal(/at a search bound/.test(text), p.at_bound, `${k} ${id} ${name} bound flag`);
        }
      }
      await box.locator('button[data-view="H_p"]').click();
      await until(async () => (await mag.getAttribute('data-points')) === String(nHp), { label: `${k}: back to H_p` });
    }
    assert.match(await sec.locator('.mc-mode[data-mode="psi"]').textContent(), /coherence below 0\.5/);
    // the axis labels (drawn on the canvas; the plot's accessible name has them) with units
    const label = (k, which) => sec.locator(`[data-plot="bode-${which}-${k}"]`).getAttribute('aria-label');
    assert.match(await label('x', 'mag'), /\|H_p\| \[deg\/m\] over ω \[rad\/s\]/);
    assert.match(await label('psi', 'mag'), /\|H_p\| \[deg\/deg\]/);
    assert.match(await label('y', 'phase'), /∠H_p \[deg\] over ω \[rad\/s\]/);

    // readable on the screen: nothing wider than the viewport
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert.ok(overflow <= 0, `the page is ${overflow} px wider than ${viewport.width}`);
    await shot(sec.locator('.mc-mode[data-mode="y"]'), `manual-control-y-hp-${viewport.width}`);
    // the open-loop view of x in the screenshots: ω_c and φ_m marked
    await sec.locator('.mc-mode[data-mode="x"] button[data-view="H_ol"]').click();
    await until(async () => (await sec.locator('[data-plot="bode-mag-x"]').getAttribute('data-omega-c')) !== '', { label: 'x in H_ol' });
    await shot(page, `manual-control-${viewport.width}x${viewport.height}`, { fullPage: true });
    await shot(sec.locator('.mc-mode[data-mode="x"]'), `manual-control-x-${viewport.width}`);
    assert.deepEqual(page.errors, [], 'no uncaught errors');
    await page.close();
  }
});

test('a failed manual-control analysis says so with the warnings; no forcing, no section', async () => {
  const page = await render([entry(null, ['manual control: the forcing periods do not fit in the run (2 of 4)']), entry(undefined)], { width: 1280, height: 800 });
  const entries = page.locator('#ident-body .ident-entry');
  await until(async () => (await entries.count()) === 2, { label: 'two entries' });
  const failed = entries.nth(0).locator('section.mc[data-manual-control="failed"]');
  assert.match(await failed.textContent(), /analysis .* failed.*forcing periods do not fit/s);
  assert.equal(await failed.locator('.uplot').count(), 0);
  assert.equal(await entries.nth(1).locator('section.mc').count(), 0, 'no section without manual_control');
  assert.deepEqual(page.errors, []);
  await page.close();
});

// The experiment report's manual-control table: the real server's report of a real experiment
// (no run has forcing yet, so its manual_control arrays are empty), with the rows of
// tests/web/fixtures/report.manual_control.json put in on the way to the page (the response is
// still checked against api/openapi.yaml's Report by the harness).
test('the experiment report shows the manual-control rows beside Tables 1-3, and none without', async () => {
  const { json: call, ADMIN_KEY: key } = await import('./harness.mjs');
  const preset = (await call(`${env.server.url}/api/scenarios/paper_marks_inboard`, { key })).body;
  const created = await call(`${env.server.url}/api/experiments`, { method: 'POST', key, body: {
    name: 'e2e manual control', instructions: 'Track the target.', trials: [{ scenario: { ...preset, name: 'e2e_mc', camera: 'external', duration: 6 } }] } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  assert.equal((await call(`${env.server.url}/api/experiments/${id}/participants`, { method: 'POST', key, body: { code: 'P01' } })).status, 201);
  const real = (await call(`${env.server.url}/api/experiments/${id}/report`, { key })).body;
  assert.deepEqual(real.participants[0].manual_control, [], 'no forcing, no rows');
  assert.deepEqual(real.overall.manual_control, []);

  const rows = JSON.parse(readFileSync(join(FIXTURES, 'report.manual_control.json'), 'utf8'));
  for (const viewport of [{ width: 1280, height: 800 }, { width: 390, height: 844 }]) {
    const page = await openPage(env.browser.context, 'about:blank');
    await page.setViewportSize(viewport);
    // without rows first: no table
    await page.goto(`${env.server.url}/experiment-report.html?id=${encodeURIComponent(id)}`);
    await page.locator('#content').waitFor({ state: 'visible', timeout: 10000 });
    assert.equal(await page.locator('[data-table="manual-control"]').count(), 0);
    const wider = () => page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    const before = await wider();
    await page.route(`**/api/experiments/${id}/report`, async (route) => {
      const res = await route.fetch();
      const body = await res.json();
      body.participants[0].manual_control = rows.participant;
      body.overall.manual_control = rows.overall;
      await route.fulfill({ response: res, json: body });
    });
    await page.reload();
    const overall = page.locator('#overall-body [data-table="manual-control"]');
    await overall.waitFor({ timeout: 10000 });
    const mine = page.locator('#participants-body [data-participant="P01"] [data-table="manual-control"]');
    assert.equal(await mine.locator('tbody tr').count(), 3);
    for (const r of rows.participant) {
      const tr = mine.locator(`tr[data-mode="${r.mode}"]`);
      for (const k of ['omega_c', 'phase_margin_deg', 'tau_e', 'K_p', 'T_L', 'tau', 'omega_nm']) {
        const td = tr.locator(`td[data-col="${k}"]`);
        assert.equal(await td.locator('.gain').textContent(), sig(r[k]), `${r.mode} ${k}`);
        if (r[`${k}_ci95`]) assert.match(await td.textContent(), new RegExp(`\\[${sig(r[`${k}_ci95`][0], 3)}, ${sig(r[`${k}_ci95`][1], 3)}\\]`));
        assert.equal(await td.getAttribute('data-excluded'), String(r.excluded[k]));
      }
    }
    assert.match(await mine.locator('tr[data-mode="y"] td[data-col="T_L"]').textContent(), /1 run left out \(at_bound\)/);
    assert.match(await overall.locator('thead').textContent(), /ω_c \[rad\/s\].*K_p \[deg\/m, deg\/deg\]/s);
    await shot(page, `report-manual-control-${viewport.width}x${viewport.height}`, { fullPage: true });
    // the table scrolls in its own box: the page is no wider than without it
    const after = await wider();
    assert.ok(after <= Math.max(0, before), `the page is ${after} px wider than ${viewport.width} (${before} without the table)`);
    assert.deepEqual(page.errors, [], 'no uncaught errors, and the report still fits api/openapi.yaml');
    await page.close();
  }
});
