// A participant drives a short run with the keyboard; the server identifies the operator in the
// time and the frequency domain (its own jobs); the run page shows the jobs' progress while they
// run and, once they are done, the parameter table with 95 % intervals (Table 1), the MSE tables
// (Tables 2, 3), the recorded vs PID-model plots (Figs. 7–9), the spectra (Figs. 5–6) and the
// model's path in the plane (Fig. 10) — all from the server's result, checked against it.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { serverAndBrowser, openPage, shot, json, until, shortScenario, driveWithKeyboard, writeArtifact, identifiedRun, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();

const sigOf = (v) => Number(v.toPrecision(4));

test('the run page shows the identified parameters, intervals, MSE tables and model plots once the jobs are done', async () => {
  const scenario = await shortScenario(env.server.url, { name: 'e2e_ident', duration: 30, camera: 'external' });
  // a participant code labels a free run only with the admin key (issue 11)
  const created = await json(`${env.server.url}/api/sessions`, { method: 'POST', key: ADMIN_KEY, body: { scenario, participant: 'P-ident' } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const { id, token } = created.body;
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?session=${id}&token=${encodeURIComponent(token)}`);
  await driveWithKeyboard(page);
  const runId = new URL(await page.locator('#run-link').getAttribute('href'), env.server.url).searchParams.get('id');
  assert.ok(runId);

  // straight to the run page: the jobs are queued or running, or (on a fast machine) done
  await page.goto(`${env.server.url}/run.html?id=${encodeURIComponent(runId)}`);
  await page.locator('#content').waitFor({ state: 'visible', timeout: 10000 });
  await until(async () => (await page.locator('#ident-body .ident-entry').count()) === 2, { label: 'two identification entries' });
  const first = await page.locator('#ident-body').textContent();
  if (/queued|running/.test(first)) {
    assert.ok(await page.locator('#ident-body [role="progressbar"]').count() >= 1, 'a queued or running job shows a progress bar');
    await shot(page.locator('#ident'), 'run-ident-progress');
  }

  // the page polls by itself until both jobs are done (bounded; the API says when)
  const doc = await identifiedRun(env.server.url, runId);
  await until(async () => (await page.locator('#ident-body .ident-entry[data-status="done"]').count()) === 2, { timeout: 15000, label: 'the page to show both jobs done' });
  await until(async () => (await page.locator('#ident-body .uplot').count()) >= 9, { timeout: 15000, label: 'the model and spectrum plots' });

  // the identification as the server sent it, without the long series, for a reader of the artifacts
  writeArtifact('run-identification.json', JSON.stringify(doc.identification, (k, v) => (Array.isArray(v) && v.length > 20 ? `[${v.length} values]` : v), 1));
  const time = doc.identification.find((e) => e.domain === 'time');
  const freq = doc.identification.find((e) => e.domain === 'frequency');
  assert.ok(time && freq, 'one time-domain and one frequency-domain job');
  const tEntry = page.locator('#ident-body .ident-entry[data-domain="time"]');
  const fEntry = page.locator('#ident-body .ident-entry[data-domain="frequency"]');

  // Table 1: each time-domain gain with its 95 % interval, as the server computed them
  for (const p of time.result.time_domain.parameters) {
    const [, g, mode] = p.name.match(/^(K_[PID])_(x|y|psi)$/) || [];
    if (!g) continue;
    const cell = tEntry.locator(`[data-table="1"] tr[data-model="time"] td[data-gain="${g}"][data-mode="${mode}"]`);
    const text = await cell.textContent();
    assert.ok(Math.abs(parseFloat(await cell.locator('.gain').textContent()) - sigOf(p.value)) <= Math.abs(p.value) * 1e-3 + 1e-9, `${p.name} shown as ${text}, server ${p.value}`);
    // a withheld value (issue 12) says so with the flag's code instead of an interval; the result
    // must hold a withholding flag that covers it (this parameter, its mode, or the whole fit)
    const covering = (time.result.flags || []).filter((f) => f.withheld && (f.param === p.name || (!f.param && (!f.mode || f.mode === mode))));
    if (/withheld/.test(text)) assert.ok(covering.some((f) => text.includes(f.code)), `${p.name} withheld as ${text}; flags ${JSON.stringify(covering)}`);
    else if (Number.isFinite(p.ci95?.[0])) {
      assert.match(text, /\[.+, .+\]/, `${p.name} has its interval`);
      // where the interval comes from (a person's run: the block jackknife where wider, marked *)
      const ci = cell.locator('.ci');
      assert.equal(await ci.getAttribute('data-interval'), p.interval || 'jacobian', `${p.name} interval source`);
      assert.equal((await ci.textContent()).trim().endsWith('*'), p.interval === 'jackknife', `${p.name} jackknife mark`);
    }
    assert.equal(await cell.getAttribute('data-poor'), String(!!p.poorly_determined), `${p.name} poorly-determined flag`);
  }
  if (time.result.time_domain.parameters.some((p) => p.poorly_determined)) assert.match(await tEntry.textContent(), /poorly determined/);
  // the frequency job's two fits, without intervals
  assert.equal(await fEntry.locator('[data-table="1"] tr[data-model="frequency_complex"]').count(), 3);
  assert.equal(await fEntry.locator('[data-table="1"] tr[data-model="frequency_magnitude"]').count(), 3);

  // Tables 2 and 3 with units; the identified-interval MSE as the server has it
  const m = time.result.models[0].metrics;
  const row = tEntry.locator('[data-table="2"] tr[data-model="time"][data-mode="x"]');
  assert.match(await row.textContent(), /m²/);
  const shown = parseFloat(await row.locator('td.num').first().textContent());
  assert.ok(Math.abs(shown - m.mse_identified.x) <= Math.abs(m.mse_identified.x) * 1e-3, `Table 2 x: ${shown} vs ${m.mse_identified.x}`);
  assert.match(await tEntry.locator('[data-table="3"] tr[data-mode="psi"]').textContent(), /deg²/);

  // the figures: recorded vs model in time, spectra, the plane
  for (const k of ['x', 'y', 'psi']) {
    assert.equal(await tEntry.locator(`[data-plot="model-${k}"] .uplot`).count(), 1, `time plot of ${k}`);
    assert.equal(await fEntry.locator(`[data-plot="spectrum-${k}"] .uplot`).count(), 1, `spectrum of ${k}`);
  }
  assert.match(await tEntry.locator('[data-plot="model-x"]').textContent(), /PID model/);
  assert.equal(await tEntry.locator('[data-plot="model-plane"] canvas').count(), 1);
  assert.equal(await page.locator('#ident-body [role="progressbar"]').count(), 0, 'no progress bar once done');
  await shot(page.locator('#ident'), 'run-ident-done');
  await shot(page, 'run-detail-identified', { fullPage: true });
  assert.deepEqual(page.errors, [], 'no uncaught errors in the pages');
});
