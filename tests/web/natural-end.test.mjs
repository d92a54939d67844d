// A short scenario document posted inline (POST /api/sessions) and joined through the session
// link runs to its end by itself: the page shows the summary and the run page its duration.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { serverAndBrowser, launchBrowser, openPage, shot, json, shortScenario, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();

test('an inline 6 s scenario ends by itself and is stored as completed', async () => {
  const scenario = await shortScenario(env.server.url, { name: 'e2e_natural_end', duration: 6 });
  // a participant code labels a free run only with the admin key (issue 11)
  const created = await json(`${env.server.url}/api/sessions`, { method: 'POST', key: ADMIN_KEY, headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ scenario, participant: 'P-e2e.01' }) });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const { id, token } = created.body;
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?session=${id}&token=${encodeURIComponent(token)}`);
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 10000 });
  assert.match(await page.locator('#session-info').textContent(), /e2e_natural_end/);
  await page.click('#start');
  await page.keyboard.down('KeyW');
  await page.locator('#summary-panel').waitFor({ state: 'visible', timeout: 20000 });
  await page.keyboard.up('KeyW');
  const text = await page.locator('#summary').textContent();
  assert.match(text, /simulated time/);
  const href = await page.locator('#run-link').getAttribute('href');
  const runId = new URL(href, env.server.url).searchParams.get('id');
  assert.match(href, /#token=/, 'the run link carries the session token in its fragment');
  const run = await json(`${env.server.url}/api/runs/${runId}`, { key: ADMIN_KEY });
  assert.equal(run.status, 200);
  assert.equal(run.body.status, 'completed');
  assert.equal(run.body.participant, 'P-e2e.01');
  assert.ok(Math.abs(run.body.summary.duration - 6) < 0.11, `simulated ${run.body.summary.duration} s of 6`);
  assert.ok(run.body.samples.x[run.body.samples.x.length - 1] > run.body.samples.x[0], 'driving forward moved the vehicle north');
  await page.goto(`${env.server.url}/run.html?id=${encodeURIComponent(runId)}`);
  await page.locator('#content').waitFor({ state: 'visible', timeout: 10000 });
  assert.match(await page.locator('#meta').textContent(), /P-e2e\.01/);
  assert.match(await page.locator('#live-stats').textContent(), /effective delay/);
  await shot(page, 'run-detail-short');
  assert.deepEqual(page.errors, []);

  // the participant's own browser has no admin key: the link from the end of the session opens
  // the run with the session's token; the bare address says the key is needed
  const bare = await launchBrowser();
  try {
    const own = await openPage(bare.context, new URL(href, `${env.server.url}/`).toString());
    await own.locator('#content').waitFor({ state: 'visible', timeout: 10000 });
    assert.match(await own.locator('#meta').textContent(), /P-e2e\.01/);
    const [dl] = await Promise.all([own.waitForEvent('download'), own.click('#downloads [data-download$=".csv"]')]);
    assert.match(readFileSync(await dl.path(), 'utf8').split('\n')[0], /^t,/, 'the samples CSV downloads with the token');
    await own.goto(`${env.server.url}/run.html?id=${encodeURIComponent(runId)}`);
    await own.locator('.message[data-key="load"]').waitFor({ timeout: 10000 });
    assert.match(await own.locator('.message[data-key="load"]').textContent(), /needs the admin key/);
    assert.deepEqual(own.errors, []);
  } finally {
    await bare.close();
  }
});
