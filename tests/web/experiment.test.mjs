// Experiments end to end: the experimenter creates an experiment of two short trials (inboard,
// then external camera) and a participant over the API; the participant opens their link, agrees
// to the consent text, drives both trials with the keyboard through the runner (with a break in
// between) and reaches the thank-you; the runs carry the participant and the trial; the
// experimenter's pages list the experiment, add a participant from the form (a duplicate code
// is refused), and the report shows Tables 1–3 for both cameras once the identification is done.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, launchBrowser, openPage, shot, json, until, driveWithKeyboard, ADMIN_KEY } from './harness.mjs';

let server, participantBrowser, experimenterBrowser, experiment, link, accessCode;
const TRIAL_S = 25;

before(async () => {
  // the runner does not reconnect a dropped trial yet (web/README.md): without the server's
  // reconnect grace a reload while driving aborts the trial at once, as these tests expect
  server = await startServer({ extraArgs: ['--reconnect-grace', '0'] });
  participantBrowser = await launchBrowser();  // a participant has no admin key
  experimenterBrowser = await launchBrowser({ adminKey: ADMIN_KEY });
});
after(async () => {
  await participantBrowser?.close();
  await experimenterBrowser?.close();
  await server?.stop({ removeData: true });
});

async function inline(name, camera) {
  const { status, body } = await json(`${server.url}/api/scenarios/paper_marks_inboard`, { key: ADMIN_KEY });
  assert.equal(status, 200);
  return { ...body, name, camera, duration: TRIAL_S };
}

test('the experimenter creates an experiment and a participant over the API', async () => {
  const created = await json(`${server.url}/api/experiments`, { method: 'POST', key: ADMIN_KEY, body: {
    name: 'e2e cameras', instructions: 'Follow the marks in order.\nUse W/S, A/D, Q/E.', consent: 'Your runs are stored without your name.',
    break_seconds: 2,
    trials: [{ scenario: await inline('e2e_trial_inboard', 'inboard'), label: 'bow camera' },
      { scenario: await inline('e2e_trial_external', 'external'), camera: 'external', label: 'external camera' }] } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  experiment = created.body;
  assert.equal(experiment.trials.length, 2);
  const p = await json(`${server.url}/api/experiments/${experiment.id}/participants`, { method: 'POST', key: ADMIN_KEY, body: { code: 'P01' } });
  assert.equal(p.status, 201, JSON.stringify(p.body));
  ({ link, access_code: accessCode } = p.body);
  assert.match(link, /^\/experiment\.html\?access=/);
});

test('a wrong access code is refused with a way forward', async () => {
  const page = await openPage(participantBrowser.context, `${server.url}/experiment.html?access=not-a-real-code`);
  await page.locator('#exp-messages .message[data-tone="bad"]').waitFor({ timeout: 10000 });
  assert.match(await page.locator('#exp-messages').textContent(), /not valid/);
  assert.equal(await page.locator('#exp-join').isVisible(), true, 'the form to type the code stays');
  await shot(page, 'experiment-wrong-code');
  await page.close();
});

test('the participant goes through consent, two trials with a break, and the thank-you', async () => {
  const page = await openPage(participantBrowser.context, `${server.url}${link}`);
  await page.locator('#exp-intro').waitFor({ state: 'visible', timeout: 10000 });
  assert.match(await page.locator('#instructions').textContent(), /Follow the marks/);
  assert.match(await page.locator('#consent-text').textContent(), /without your name/);
  assert.equal(await page.locator('#begin').isDisabled(), true, 'Begin waits for the consent');
  await shot(page, 'experiment-intro');
  await page.locator('#consent').check();  // keyboard users: Space on the focused box
  await page.click('#begin');

  await page.locator('#exp-trial').waitFor({ state: 'visible', timeout: 10000 });
  assert.match(await page.locator('#trial-title').textContent(), /Trial 1 of 2 — bow camera/);
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 15000 });
  assert.match(await page.locator('#session-info').textContent(), /e2e_trial_inboard/);
  await driveWithKeyboard(page, { endedWhen: '#exp-break, #exp-done' });
  await shot(page, 'experiment-break');
  assert.match(await page.locator('#break-done').textContent(), /Trial 1 of 2 done/);
  await page.locator('#next-trial:enabled').waitFor({ timeout: 10000 });  // the 2 s break is over

  await page.click('#next-trial');
  await page.locator('#exp-trial').waitFor({ state: 'visible', timeout: 10000 });
  assert.match(await page.locator('#trial-title').textContent(), /Trial 2 of 2 — external camera/);
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 15000 });
  assert.match(await page.locator('#hud-camera').textContent(), /EXTERNAL/);
  await page.click('#start');
  await page.keyboard.down('KeyW');
  await until(async () => Number(await page.locator('#d-frames').textContent()) > 30, { label: 'frames of trial 2' });
  await shot(page, 'experiment-trial');
  await page.keyboard.up('KeyW');
  // the rest of the trial, driven as before (the run is already started)
  for (let i = 0; !(await page.locator('#exp-done').isVisible()); i++) {
    const keys = [['KeyW', 'KeyE'], ['KeyD'], [], ['KeyW', 'KeyQ'], ['KeyS']][i % 5];
    for (const k of keys) await page.keyboard.down(k);
    await new Promise((r) => setTimeout(r, 900));
    for (const k of keys) await page.keyboard.up(k);
    assert.ok(i < 200, 'trial 2 ends');
  }
  assert.match(await page.locator('#exp-done').textContent(), /Thank you/);
  await shot(page, 'experiment-done');
  assert.deepEqual(page.errors, [], 'no uncaught errors in the runner');

  // the server's record: both trials completed, each with a run that names the participant
  const ps = await json(`${server.url}/api/experiments/${experiment.id}/participants`, { key: ADMIN_KEY });
  const p01 = ps.body.participants.find((p) => p.code === 'P01');
  assert.deepEqual(p01.trials.map((t) => t.status), ['completed', 'completed']);
  for (const t of p01.trials) {
    const run = await json(`${server.url}/api/runs/${t.run_id}`, { key: ADMIN_KEY });
    assert.equal(run.body.participant, 'P01');
    assert.equal(run.body.experiment_id, experiment.id);
    assert.equal(run.body.trial_index, t.index);
  }
  // a reload with the same link resumes at the thank-you (the server keeps the order)
  await page.reload();
  await page.locator('#exp-done').waitFor({ state: 'visible', timeout: 10000 });
  const again = await json(`${server.url}/api/participant/trials/0/session`, { method: 'POST', key: accessCode, body: {} });
  assert.equal(again.status, 409, 'a completed trial cannot be driven again');
  assert.equal(again.body.error.code, 'trial_out_of_order');
});

test('the experimenter pages: list, a participant from the form, a duplicate refused, the runs filter', async () => {
  const page = await openPage(experimenterBrowser.context, `${server.url}/experiments.html`);
  const row = page.locator(`#exp-table tr[data-experiment="${experiment.id}"]`);
  await row.waitFor({ timeout: 10000 });
  assert.match(await row.textContent(), /e2e cameras/);
  await row.locator('a', { hasText: 'participants' }).click();
  await page.locator('#participants-table tr[data-participant="P01"]').waitFor({ timeout: 10000 });
  assert.match(await page.locator('#participants-table tr[data-participant="P01"]').textContent(), /1: completed.*2: completed/);
  // a lost link handed out again
  await page.locator('#participants-table tr[data-participant="P01"] button', { hasText: 'Show link' }).click();
  await page.locator('#new-links [data-participant="P01"]').waitFor({ timeout: 10000 });
  assert.ok((await page.locator('#new-links [data-participant="P01"] input').inputValue()).endsWith(`access=${accessCode}`), 'the same link again');
  await page.fill('#p-code', 'P02');
  await page.press('#p-code', 'Enter');
  await page.locator('#new-links [data-participant="P02"]').waitFor({ timeout: 10000 });
  assert.match(await page.locator('#new-links [data-participant="P02"] input').inputValue(), /\/experiment\.html\?access=/);
  await page.fill('#p-code', 'P02');
  await page.press('#p-code', 'Enter');
  await page.locator('#p-messages .message[data-tone="bad"]').filter({ hasText: 'already used' }).waitFor({ timeout: 10000 });
  await shot(page, 'experiments', { fullPage: true });

  // a pasted protocol with a mistake: the server's error names the field
  await page.locator('#json-box summary').click();
  await page.fill('#x-json', JSON.stringify({ name: 'bad protocol', instructions: 'x', trials: [{ scenario: 'paper_marks_inboard', camera: 'sideways' }] }));
  await page.click('#json-form button[type="submit"]');
  await page.locator('#messages .message[data-tone="bad"]').filter({ hasText: 'not created' }).waitFor({ timeout: 10000 });
  assert.match(await page.locator('#messages').textContent(), /\/trials\/0\/camera/);
  // and one from the form is created and opened
  await page.fill('#x-name', 'form protocol');
  await page.fill('#x-instructions', 'Drive the marks.');
  await page.fill('#t0-duration', '60');
  await page.fill('#t1-duration', '60');
  await page.click('#create');
  await page.locator('#messages .message[data-tone="ok"]').filter({ hasText: 'form protocol' }).waitFor({ timeout: 10000 });
  await until(async () => (await page.locator('#detail-title').textContent()) === 'form protocol', { label: 'the new experiment opened' });

  await page.goto(`${server.url}/runs.html?experiment=${experiment.id}&participant=P01`);
  await until(async () => (await page.locator('#runs-table tbody tr[data-run]').count()) === 2, { label: 'the two runs of P01' });
  assert.match(await page.locator('#runs-table tbody').textContent(), /e2e cameras · 1/);
  await shot(page, 'runs-experiment-filter');
  assert.deepEqual(page.errors, []);
});

test('the report shows Tables 1–3 for both cameras once the identification is done', async () => {
  const page = await openPage(experimenterBrowser.context, `${server.url}/experiment-report.html?id=${experiment.id}`);
  await page.locator('#content').waitFor({ state: 'visible', timeout: 10000 });
  const rep = await until(async () => {
    const r = await json(`${server.url}/api/experiments/${experiment.id}/report`, { key: ADMIN_KEY });
    return r.status === 200 && r.body.pending_jobs === 0 ? r.body : null;
  }, { timeout: 240000, every: 2000, label: 'the identification jobs of both trials' });
  assert.ok(rep.overall.table3.length >= 6, `Table 3 has rows for both cameras: ${JSON.stringify(rep.overall.table3)}`);
  await until(async () => (await page.locator('#pending').isHidden()) && (await page.locator('#overall [data-table="3"] td[data-camera="external"]').count()) === 3, { timeout: 20000, label: 'the page to show the finished report' });
  assert.equal(await page.locator('#overall [data-table="3"] td[data-camera="inboard"]').count(), 3);
  const r1 = rep.overall.table1.find((r) => r.camera === 'external' && r.domain === 'time' && r.mode === 'x');
  assert.ok(r1, 'Table 1 has the external camera, time domain, x');
  const cellText = await page.locator('#overall [data-table="1"] tr[data-camera="external"][data-domain="time"][data-mode="x"] td[data-col="K_P"] .gain').textContent();
  if (r1.K_P === null) {
    // a short keyboard trial's gain can be withheld (issue 12: flagged, never a bare number):
    // the report then counts it and names why, and the page shows no number
    assert.ok(r1.withheld && r1.withheld.K_P >= 1 && (r1.withheld_reasons || []).length >= 1, JSON.stringify(r1));
    assert.doesNotMatch(cellText, /\d/, `a withheld K_P shows no number: ${cellText}`);
  } else {
    assert.ok(Math.abs(parseFloat(cellText) - r1.K_P) <= Math.abs(r1.K_P) * 1e-3 + 1e-9, `K_P shown ${cellText}, report ${r1.K_P}`);
  }
  assert.equal(await page.locator('#participants-body details[data-participant="P01"] [data-table="2"]').count(), 1);
  await shot(page, 'experiment-report', { fullPage: true });
  assert.deepEqual(page.errors, []);
});

test('the server restarts mid-trial: the runner says so and the same trial is repeated', async () => {
  const p = await json(`${server.url}/api/experiments/${experiment.id}/participants`, { method: 'POST', key: ADMIN_KEY, body: { code: 'P03' } });
  assert.equal(p.status, 201);
  const page = await openPage(participantBrowser.context, `${server.url}${p.body.link}`);
  await page.locator('#exp-intro').waitFor({ state: 'visible', timeout: 10000 });
  // keyboard only: the consent box has the focus, Space ticks it, Tab reaches Begin, Enter;
  // then Start has the focus
  await until(async () => page.evaluate(() => document.activeElement?.id === 'consent'), { label: 'the focus on the consent box' });
  await page.keyboard.press('Space');
  await page.keyboard.press('Tab');
  assert.equal(await page.evaluate(() => document.activeElement?.id), 'begin');
  await page.keyboard.press('Enter');
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 15000 });
  await until(async () => page.evaluate(() => document.activeElement?.id === 'start' && !document.activeElement.disabled), { label: 'the focus on an enabled Start' });
  await page.keyboard.press('Enter');
  await until(async () => Number(await page.locator('#d-frames').textContent()) > 10, { label: 'frames of the trial' });

  const { port, dataDir } = server;
  await server.stop();
  const msg = page.locator('.message[data-key="conn"]');
  await until(async () => /Connection lost/.test((await msg.textContent().catch(() => '')) || ''), { timeout: 10000, label: 'the lost-connection message' });
  server = await startServer({ port, dataDir, extraArgs: ['--reconnect-grace', '0'] });
  await msg.getByRole('button', { name: 'Reconnect now' }).click().catch(() => {});
  await until(async () => /no longer exists/.test((await msg.textContent().catch(() => '')) || ''), { timeout: 20000, label: 'the session-gone message' });
  await shot(page, 'experiment-server-restarted');
  const ps = await json(`${server.url}/api/experiments/${experiment.id}/participants`, { key: ADMIN_KEY });
  assert.equal(ps.body.participants.find((x) => x.code === 'P03').trials[0].status, 'interrupted');

  await msg.getByRole('button', { name: 'Repeat this trial' }).click();
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 15000 });
  assert.match(await page.locator('#trial-title').textContent(), /Trial 1 of 2/);
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('with no job worker the report says the jobs are pending and the run page shows them queued', async () => {
  const idle = await startServer({ extraArgs: ['--workers', '0'] });
  try {
    const { body: preset } = await json(`${idle.url}/api/scenarios/paper_marks_inboard`, { key: ADMIN_KEY });
    const x = await json(`${idle.url}/api/experiments`, { method: 'POST', key: ADMIN_KEY, body: {
      name: 'e2e pending', instructions: 'One short trial.', break_seconds: 0,
      trials: [{ scenario: { ...preset, name: 'e2e_pending', duration: 6 } }] } });
    assert.equal(x.status, 201, JSON.stringify(x.body));
    const p = await json(`${idle.url}/api/experiments/${x.body.id}/participants`, { method: 'POST', key: ADMIN_KEY, body: { code: 'P09' } });
    const page = await openPage(participantBrowser.context, `${idle.url}${p.body.link}`);
    await page.locator('#exp-intro').waitFor({ state: 'visible', timeout: 10000 });
    assert.equal(await page.locator('#consent-box').isHidden(), true, 'no consent text, no consent box');
    await page.click('#begin');
    await driveWithKeyboard(page, { endedWhen: '#exp-done' });
    await page.close();

    const report = await openPage(experimenterBrowser.context, `${idle.url}/experiment-report.html?id=${x.body.id}`);
    await report.locator('#pending:visible').waitFor({ timeout: 10000 });
    assert.match(await report.locator('#pending').textContent(), /2 identification jobs are still queued or running/);
    assert.match(await report.locator('#overall-body').textContent(), /No identified runs yet/);
    await shot(report, 'experiment-report-pending');
    const ps = await json(`${idle.url}/api/experiments/${x.body.id}/participants`, { key: ADMIN_KEY });
    await report.goto(`${idle.url}/run.html?id=${ps.body.participants[0].trials[0].run_id}`);
    await until(async () => (await report.locator('#ident-body [role="progressbar"]').count()) === 2, { timeout: 10000, label: 'two queued jobs with progress bars' });
    assert.match(await report.locator('#ident-body').textContent(), /Queued: waiting for a worker/);
    assert.deepEqual(report.errors, []);
    await report.close();
  } finally {
    await idle.stop({ removeData: true });
  }
});

test('a reload before Start rejoins the trial\'s session; a reload while driving aborts the trial, which is then repeated', async () => {
  const p = await json(`${server.url}/api/experiments/${experiment.id}/participants`, { method: 'POST', key: ADMIN_KEY, body: { code: 'P04' } });
  assert.equal(p.status, 201);
  const page = await openPage(participantBrowser.context, `${server.url}${p.body.link}`);
  const begin = async () => {
    await page.locator('#exp-intro').waitFor({ state: 'visible', timeout: 10000 });
    await page.locator('#consent').check();
    await page.click('#begin');
    await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 15000 });
    return (await page.locator('#session-info dd').first().textContent()).trim();
  };
  const first = await begin();
  const live = (await json(`${server.url}/api/health`)).body.sessions;
  await page.reload();
  assert.equal(await begin(), first, 'the same (ready) session, not a second one');
  assert.equal((await json(`${server.url}/api/health`)).body.sessions, live, 'no second live session');

  // the server aborts a running trial whose page goes away (a run needs its person)
  await page.click('#start');
  await until(async () => Number(await page.locator('#d-frames').textContent()) > 10, { label: 'frames of the trial' });
  page.on('dialog', (d) => d.accept());  // the page asks before leaving a running trial
  await page.reload();
  await page.locator('#exp-intro').waitFor({ state: 'visible', timeout: 10000 });
  assert.match(await page.locator('#trial-list li[data-index="0"]').textContent(), /aborted/);
  assert.match(await page.locator('#begin').textContent(), /Continue with trial 1/);
  assert.notEqual(await begin(), first, 'the aborted trial is repeated in a new session');
  assert.match(await page.locator('#trial-title').textContent(), /Trial 1 of 2/);
  assert.deepEqual(page.errors, []);
  await page.close();
});
