// The run page's manual-control section (issue 14) against the real server: a batch of one run
// of the `multisine_target_external` preset (its compensatory gain-only model operator, at full
// speed on the job workers), the server's identification job of that run with its
// `manual_control`, and run.html drawing it: one Bode plot (magnitude and phase) per mode with
// every H_p point the server measured (10 target-forcing frequencies a mode), the ω_c line of the
// open-loop view at the server's crossover, the precision model's K_p in the table as the server
// computed it, nothing wider than the viewport at 1280×800 and 390×844. The preset's operator
// crosses over near K_P·Γ: 10·0.033 = 0.33 rad/s on x, y and 1.2·0.75 = 0.9 rad/s on ψ.
// Screenshots: tests/web/artifacts/run-manual-control-real-*.png.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { serverAndBrowser, openPage, shot, json, until, writeArtifact, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();
const MODES = ['x', 'y', 'psi'];
const PRESET = 'multisine_target_external';
// the model operator's K_P·Γ [rad/s]: the crossover frequency of a gain on an integrating vehicle
const EXPECTED_OMEGA_C = { x: 10 * 0.033, y: 10 * 0.033, psi: 1.2 * 0.75 };

// a number shown on the page equals the server's to the digits shown
function sameToShown(shown, value, label) {
  const m = String(shown).trim().match(/^[-+]?\d*\.?\d+(e[-+]?\d+)?/i);
  assert.ok(m, `${label}: no number in ${JSON.stringify(shown)}`);
  const digits = m[0].replace(/^[-+]/, '').replace(/e.*$/i, '').replace('.', '').replace(/^0+/, '').length || 1;
  assert.equal(Number(m[0]), Number(value.toPrecision(digits)), `${label}: shown ${m[0]}, server ${value}`);
}

// the run a batch of one multisine run stores, once its identification job is done
async function multisineRun(base) {
  const created = await json(`${base}/api/batches`, { method: 'POST', key: ADMIN_KEY, body: { name: 'e2e multisine', scenarios: [PRESET] } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  assert.equal(created.body.combinations, 1);
  const batch = await until(async () => {
    const b = (await json(`${base}/api/batches/${created.body.id}`, { key: ADMIN_KEY })).body;
    if (b.status === 'failed' || b.status === 'cancelled') throw new Error(`the batch ${b.status}: ${JSON.stringify(b)}`);
    return b.status === 'done' ? b : null;
  }, { timeout: 300000, every: 1000, label: 'the batch (simulation and identification) to end' });
  const row = batch.summary[0];
  assert.equal(row.run_status, 'completed', JSON.stringify(row));
  assert.equal(row.identification?.status, 'done', JSON.stringify(row));
  const run = (await json(`${base}/api/runs/${encodeURIComponent(row.run_id)}`, { key: ADMIN_KEY })).body;
  const done = (run.identification || []).filter((e) => e.status === 'done' && e.result?.manual_control);
  assert.equal(done.length, 1, `one done job with manual_control: ${JSON.stringify((run.identification || []).map((e) => [e.job_id, e.status, e.error]))}`);
  return { runId: row.run_id, run, mc: done[0].result.manual_control };
}

test('run.html draws the manual-control section of a real multisine run from the server\'s numbers', async () => {
  const { runId, mc } = await multisineRun(env.server.url);
  // the analysis for a reader of the artifacts, without the long curves
  writeArtifact('run-manual-control-real.json', JSON.stringify(mc, (k, v) => (Array.isArray(v) && v.length > 30 ? `[${v.length} values]` : v), 1));

  // the server's analysis itself: what the page is to show
  for (const k of MODES) {
    const mode = mc.modes[k];
    assert.ok(mode, `mode ${k} analysed`);
    const hp = mode.points.filter((p) => p.H_p);
    assert.equal(hp.length, 10, `${k}: 10 forced frequencies with H_p`);
    assert.ok(hp.every((p) => p.channel === 'target'), `${k}: target forcing only`);
    assert.ok(mode.crossover.found, `${k}: a crossover found`);
    const wc = mode.crossover.omega_c;
    assert.ok(Math.abs(wc / EXPECTED_OMEGA_C[k] - 1) < 0.35, `${k}: ω_c = ${wc} rad/s, the operator's K_P·Γ = ${EXPECTED_OMEGA_C[k]}`);
    assert.ok(mode.models.some((m) => m.model === 'precision' && m.ok && m.params.K_p), `${k}: a precision model with K_p`);
  }

  for (const viewport of [{ width: 1280, height: 800 }, { width: 390, height: 844 }]) {
    const page = await openPage(env.browser.context, 'about:blank');
    await page.setViewportSize(viewport);
    await page.goto(`${env.server.url}/run.html?id=${encodeURIComponent(runId)}`);
    await page.locator('#content').waitFor({ state: 'visible', timeout: 10000 });
    const sec = page.locator('#ident-body section.mc[data-manual-control="done"]');
    await sec.waitFor({ timeout: 15000 });
    // magnitude, phase and remnant a mode
    await until(async () => (await sec.locator('.uplot').count()) === 3 * MODES.length, { timeout: 15000, label: 'three plots per mode' });

    for (const k of MODES) {
      const mode = mc.modes[k];
      const box = sec.locator(`.mc-mode[data-mode="${k}"]`);
      assert.equal(await box.count(), 1, `one block for ${k}`);
      const mag = box.locator(`[data-plot="bode-mag-${k}"]`), phase = box.locator(`[data-plot="bode-phase-${k}"]`);
      assert.equal(await mag.locator('.uplot').count(), 1, `${k}: one magnitude plot`);
      assert.equal(await phase.locator('.uplot').count(), 1, `${k}: one phase plot`);
      await until(async () => (await mag.getAttribute('data-points')) === '10', { label: `${k}: 10 H_p points on the magnitude` });
      assert.equal(await phase.getAttribute('data-points'), '10', `${k}: 10 H_p points on the phase`);
      assert.equal(await mag.getAttribute('data-omega-c'), '', `${k}: no ω_c line in the operator view`);

      // the precision model's K_p in the table, to the digits shown
      const table = box.locator(`[data-table="manual-control-${k}"]`);
      for (const m of mode.models.filter((mm) => mm.model === 'precision' && mm.ok)) {
        const id = `${m.model}/${m.domain}`;
        const cell = table.locator(`tr[data-model="${id}"][data-param="K_p"] .gain`);
        sameToShown(await cell.textContent(), m.params.K_p.value, `${k} ${id} K_p`);
      }
      sameToShown((await table.locator('tr[data-q="omega_c"] td').textContent()), mode.crossover.omega_c, `${k} ω_c in the table`);

      // the open loop: ω_c drawn at the server's value, on both panels
      await box.locator('button[data-view="H_ol"]').click();
      const nOl = mode.points.filter((p) => p.H_ol).length;
      await until(async () => (await mag.getAttribute('data-omega-c')) !== '', { label: `${k}: ω_c drawn` });
      assert.equal(Number(await mag.getAttribute('data-omega-c')), mode.crossover.omega_c);
      assert.equal(Number(await phase.getAttribute('data-omega-c')), mode.crossover.omega_c);
      assert.equal(await mag.getAttribute('data-points'), String(nOl), `${k}: every H_ol point`);
      await box.locator('button[data-view="H_p"]').click();
      await until(async () => (await mag.getAttribute('data-omega-c')) === '', { label: `${k}: back to H_p` });
    }

    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    assert.ok(overflow <= 0, `the page is ${overflow} px wider than ${viewport.width}`);
    // the screenshots: x in the open loop (ω_c, φ_m), y and ψ in the operator view
    await sec.locator('.mc-mode[data-mode="x"] button[data-view="H_ol"]').click();
    await until(async () => (await sec.locator('[data-plot="bode-mag-x"]').getAttribute('data-omega-c')) !== '', { label: 'x in H_ol' });
    await sec.scrollIntoViewIfNeeded();
    await shot(sec, `run-manual-control-real-${viewport.width}`);
    await shot(sec.locator('.mc-mode[data-mode="x"]'), `run-manual-control-real-x-${viewport.width}`);
    await shot(sec.locator('.mc-mode[data-mode="psi"]'), `run-manual-control-real-psi-${viewport.width}`);
    assert.deepEqual(page.errors, [], 'no uncaught errors, and every response fits api/openapi.yaml');
    await page.close();
  }
});
