// End to end: a participant opens the teleop page with a preset from the link, drives with the
// keyboard, stops the run; the run shows up in the runs list and its page has plots and a replay.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { serverAndBrowser, openPage, shot, json, pixelDiff, lumaStd, until, sleep, startRun, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();

test('keyboard drive: frames, a changing view, the measured delay, stop, runs list, run page', async () => {
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?scenario=paper_marks_inboard&camera=inboard`);
  await until(() => page.locator('#scenario option[value="paper_marks_inboard"]').count(), { label: 'scenario list' });
  assert.equal(await page.locator('#scenario').inputValue(), 'paper_marks_inboard');
  assert.equal(await page.locator('#scenario').isDisabled(), true, 'a scenario set by the link is locked');
  await shot(page, 'teleop-setup');

  await page.click('#create');
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 10000 });
  assert.match(await page.locator('#view-note').textContent(), /first frame/);
  await shot(page, 'teleop-ready');
  await startRun(page);
  await until(async () => Number(await page.locator('#d-frames').textContent()) > 0, { label: 'the first frame' });
  assert.equal(await page.locator('#view-note').isHidden(), true, 'the note gives way to the view');

  // forward and a yaw to the right, held: the view must change
  const before = await page.locator('#view').screenshot();
  await page.keyboard.down('KeyW');
  await page.keyboard.down('KeyE');
  await sleep(2500);
  await page.keyboard.up('KeyE');
  await sleep(1500);
  const after1 = await page.locator('#view').screenshot();
  await shot(page, 'teleop-inboard-driving');
  let changed = pixelDiff(before, after1);
  if (changed <= 0.02) {
    // a slow software renderer may show less motion in 4 s: keep driving and turning until the
    // view has clearly moved (bounded), rather than depend on the machine's speed
    await page.keyboard.down('KeyE');
    changed = await until(async () => {
      const d = pixelDiff(before, await page.locator('#view').screenshot());
      return d > 0.02 ? d : null;
    }, { timeout: 10000, label: 'the view to change while driving' });
    await page.keyboard.up('KeyE');
  }
  await page.keyboard.up('KeyW');

  const frames = Number(await page.locator('#d-frames').textContent());
  assert.ok(frames >= 60, `at least 2 s of frames at 30 Hz arrived (got ${frames})`);
  assert.ok(lumaStd(after1) > 5, 'the camera view is not a blank canvas');
  assert.ok(changed > 0.02, `the view changed while driving (${(changed * 100).toFixed(1)} % of pixels)`);

  // HUD: the delay measured by the server from our frame_acks, near the scenario's 500 ms
  const delayText = await until(async () => {
    const t = await page.locator('#hud-delay').textContent();
    return /^\d+ ms$/.test(t) ? t : null;
  }, { label: 'a delay value in the HUD' });
  const delay = Number(delayText.split(' ')[0]);
  assert.ok(delay >= 450 && delay < 1500, `measured delay ${delay} ms is about the 500 ms video delay`);
  assert.match(await page.locator('#hud-camera').textContent(), /INBOARD/);
  assert.match(await page.locator('#hud-marks').textContent(), /^\d+ \/ 7$/);
  assert.match(await page.locator('#hud-time').textContent(), /\/ 400 s$/);

  // stop: the run ends, the summary and the link to its run page appear
  await page.click('#stop');
  await page.locator('#summary-panel').waitFor({ state: 'visible', timeout: 10000 });
  const href = await page.locator('#run-link').getAttribute('href');
  const runId = new URL(href, env.server.url).searchParams.get('id');
  assert.ok(runId, 'the run link names the run');
  assert.match(await page.locator('#messages').textContent(), /Run completed/);
  assert.ok(await page.locator('#summary tr[data-key="ticks"]').count() === 1, 'the summary lists the ticks');
  await shot(page, 'teleop-ended');

  // no input was dropped: the server recorded every input the page says it sent, in order
  const sent = Number(await page.locator('#d-inputs').textContent());
  const { status, body } = await json(`${env.server.url}/api/runs/${runId}/inputs`, { key: ADMIN_KEY });
  assert.equal(status, 200);
  const inputs = body.inputs;
  assert.equal(inputs.length, sent, 'every input sent was recorded');
  for (let i = 1; i < inputs.length; i++) assert.ok(inputs[i].seq > inputs[i - 1].seq, 'seq increases strictly');
  const span = (inputs[inputs.length - 1].t_client - inputs[0].t_client) / 1000;
  // a steady stream, not only on change: the page sends at 50 Hz; a loaded 2-core machine slows
  // headless Chromium's timers (29.2 Hz seen at load 7), so the bar is 20 Hz
  assert.ok(inputs.length / span >= 20, `input rate ${(inputs.length / span).toFixed(1)} Hz >= 20 Hz`);
  // the keyboard law (input.js): a held key approaches 0.6 of full stick, never beyond
  assert.ok(inputs.some((r) => r.axes[0] > 0.5), 'holding W approaches the keyboard level 0.6');
  assert.ok(inputs.every((r) => r.axes[0] <= 0.6 + 1e-9), 'never full stick from a key');
  assert.ok(inputs.some((r) => r.axes[0] > 0 && r.axes[0] < 0.3), 'surge grows smoothly with the hold');
  assert.ok(inputs.some((r) => r.axes[2] > 0.5), 'holding E yaws clockwise');

  // the runs list shows it; the camera filter keeps it, the other camera hides it
  await page.goto(`${env.server.url}/runs.html`);
  const row = page.locator(`#runs-table tr[data-run="${runId}"]`);
  await row.waitFor({ timeout: 5000 });
  assert.match(await row.textContent(), /completed/);
  assert.match(await row.textContent(), /paper_marks_inboard/);
  await shot(page, 'runs-list');
  // the list's downloads (fetched with the admin key, saved as files)
  for (const [button, check] of [['#dl-csv', (t) => t.startsWith('id,created_at') && t.includes(runId)], ['#dl-json', (t) => JSON.parse(t).runs.some((r) => r.id === runId)]]) {
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click(button)]);
    const text = readFileSync(await dl.path(), 'utf8');
    assert.ok(check(text), `${button} saved the list: ${text.slice(0, 200)}`);
  }
  await page.selectOption('#f-camera', 'external');
  await page.click('#filters button[type="submit"]');
  await until(async () => (await page.locator(`#runs-table tr[data-run="${runId}"]`).count()) === 0, { label: 'the filter to hide the inboard run' });
  assert.match(page.url(), /camera=external/);

  // the run page: plots of x, y, psi and the input, the path in the plane, a replay
  await page.goto(`${env.server.url}/run.html?id=${encodeURIComponent(runId)}`);
  await page.locator('#content').waitFor({ state: 'visible', timeout: 10000 });
  await until(async () => (await page.locator('.uplot').count()) >= 4, { label: 'four uPlot charts' });
  assert.equal(await page.locator('#plane canvas').count(), 1);
  assert.match(await page.locator('#plot-x').textContent(), /recorded/);
  assert.match(await page.locator('#plot-x').textContent(), /intended/);
  // a completed run with a person at the joystick is queued for identification in both domains
  await until(async () => {
    const t = await page.locator('#ident-body').textContent();
    return /Time domain/.test(t) && /Frequency domain/.test(t);
  }, { timeout: 15000, label: 'the time and frequency identification entries' });
  await sleep(1000);
  await shot(page, 'run-detail', { fullPage: true });
  const r0 = await page.locator('#replay-view').screenshot();
  assert.ok(lumaStd(r0) > 5, 'the replay shows the first view');
  await page.locator('#r-seek').focus();
  await page.keyboard.press('End');  // keyboard-only: jump to the end of the replay
  const changedBy = await until(async () => {
    const d = pixelDiff(r0, await page.locator('#replay-view').screenshot());
    return d > 0.02 ? d : null;
  }, { timeout: 5000, label: 'the replay view to change after seeking' });
  assert.ok(changedBy > 0.02);
  assert.match(await page.locator('#r-time').textContent(), /^\d+\.\d s$/);
  assert.deepEqual(page.errors, [], 'no uncaught errors in the pages');
});

test('teleop.html and the experiment runner show the one view template, with their own slots', async () => {
  const ids = async (url) => {
    const page = await openPage(env.browser.context, url);
    await page.locator('[data-teleop-view][data-mounted="true"] #view').waitFor({ state: 'attached', timeout: 10000 });
    const r = await page.evaluate(() => ({
      ids: [...document.querySelectorAll('[data-teleop-view] [id]')].map((e) => e.id),
      hint: document.querySelector('#run-title').parentElement.querySelector('p.hint:last-of-type').textContent,
      label: document.querySelector('#controls').getAttribute('aria-label'),
    }));
    await page.close();
    return r;
  };
  const teleop = await ids(`${env.server.url}/teleop.html`);
  const runner = await ids(`${env.server.url}/experiment.html`);
  // the same elements, in the same order, but for teleop.html's session form and run summary
  const own = new Set(['setup-panel', 'setup-title', 'setup-form', 'scenario', 'scenario-desc', 'camera', 'participant',
    'participant-hint', 'link-note', 'create', 'summary-panel', 'summary-title', 'summary', 'run-link', 'again']);
  assert.deepEqual(teleop.ids.filter((id) => !own.has(id)), runner.ids);
  assert.ok(runner.ids.includes('hud-input') && runner.ids.includes('cal-dialog') && runner.ids.includes('stick'));
  assert.equal(runner.ids.filter((id) => own.has(id)).length, 0, 'the runner has no session form or summary of its own');
  assert.match(teleop.hint, /stores it as completed/);
  assert.match(runner.hint, /counts as done/);
  assert.equal(teleop.label, 'Session controls');
  assert.equal(runner.label, 'Trial controls');
});
