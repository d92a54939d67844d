// Bad situations a participant can meet, each with a clear message and a way forward: a session
// link with a wrong token, a link to a session that does not exist, and the server stopping
// mid-run (then coming back on the same port: the page must offer a new session, which works).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { serverAndBrowser, startServer, launchBrowser, openPage, shot, json, until, sleep, createFromForm, startRun, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();

async function createSession(body = { scenario: 'paper_marks_inboard' }) {
  const r = await json(`${env.server.url}/api/sessions`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
  assert.equal(r.status, 201, JSON.stringify(r.body));
  return r.body;
}

test('a wrong token is refused with a message and a way to start anew', async () => {
  const s = await createSession();
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?session=${s.id}&token=not-the-token`);
  const msg = page.locator('.message[data-key="conn"]');
  await msg.waitFor({ timeout: 10000 });
  assert.match(await msg.textContent(), /refused/);
  assert.match(await msg.textContent(), /token/);
  assert.match(await page.locator('#conn').textContent(), /session closed/);
  assert.equal(await page.locator('#start').isDisabled(), true);
  await shot(page, 'error-wrong-token', { fullPage: true });
  await msg.getByRole('button', { name: 'Start a new session' }).click();
  assert.equal(await page.locator('#create').isDisabled(), false, 'the form is usable again');
  assert.doesNotMatch(page.url(), /token=/);
  // the real session is untouched by the refused attempt
  const live = await json(`${env.server.url}/api/sessions/${s.id}`);
  assert.equal(live.status, 200);
  assert.equal(live.body.state, 'ready');
  await json(`${env.server.url}/api/sessions/${s.id}`, { method: 'DELETE', headers: { Authorization: `Bearer ${s.token}` } });
  await page.close();
});

test('a link to a session that does not exist says so', async () => {
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?session=no-such-session&token=x`);
  const msg = page.locator('.message[data-key="conn"]');
  await msg.waitFor({ timeout: 10000 });
  assert.match(await msg.textContent(), /does not exist/);
  await page.close();
});

test('server stopped mid-run: the page says so, reconnects when it is back, and offers a new session', async () => {
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?scenario=paper_marks_external`);
  await createFromForm(page, 'paper_marks_external');
  await startRun(page);
  await page.keyboard.down('KeyW');
  await sleep(2000);
  const sessionId = new URL(page.url()).searchParams.get('session');

  // graceful stop (SIGTERM): the server closes the socket with "service restart"
  const { port, dataDir } = env.server;
  await env.server.stop();
  const msg = page.locator('.message[data-key="conn"]');
  await until(async () => /Connection lost/.test((await msg.textContent().catch(() => '')) || ''), { timeout: 10000, label: 'the lost-connection message' });
  assert.match(await msg.textContent(), /input is paused/);
  assert.match(await page.locator('#conn').textContent(), /connection lost|reconnecting|disconnected/);
  const sentAtLoss = Number(await page.locator('#d-inputs').textContent());
  await sleep(1200);
  assert.equal(Number(await page.locator('#d-inputs').textContent()), sentAtLoss, 'no input is counted as sent while disconnected');
  assert.match(await page.locator('#hud-alert').textContent(), /CONNECTION LOST/, 'the view itself says so (it may be full screen)');
  await shot(page, 'error-connection-lost', { fullPage: true });
  await page.keyboard.up('KeyW');

  // back on the same port and data directory: the old session is gone (stored as interrupted)
  env.server = await startServer({ port, dataDir });
  await msg.getByRole('button', { name: 'Reconnect now' }).click().catch(() => {});
  await until(async () => /no longer exists/.test((await msg.textContent().catch(() => '')) || ''), { timeout: 20000, label: 'the session-gone message' });
  await shot(page, 'error-server-restarted', { fullPage: true });
  const runs = await json(`${env.server.url}/api/runs?status=interrupted`, { key: ADMIN_KEY });
  assert.ok(runs.body.runs.some((r) => r.id === sessionId || r.scenario_name === 'paper_marks_external'), 'the interrupted run is stored');

  await msg.getByRole('button', { name: 'Start a new session' }).click();
  await page.click('#create');
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 10000 });
  assert.notEqual(new URL(page.url()).searchParams.get('session'), sessionId, 'a new session');
  assert.deepEqual(page.errors, []);
});

test('a full server (503 server_full) says so; Try again works once a place is free', async () => {
  const small = await startServer({ extraArgs: ['--max-sessions', '1'] });
  try {
    const r = await json(`${small.url}/api/sessions`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ scenario: 'paper_marks_inboard' }) });
    assert.equal(r.status, 201);
    const page = await openPage(env.browser.context, `${small.url}/teleop.html?scenario=paper_marks_inboard`);
    await until(() => page.locator('#scenario option[value="paper_marks_inboard"]').count(), { label: 'scenarios' });
    await page.click('#create');
    const msg = page.locator('.message[data-key="create"]');
    await msg.waitFor({ timeout: 5000 });
    assert.match(await msg.textContent(), /server is full/);
    assert.equal(await page.locator('#create').isDisabled(), false, 'the participant can try again');
    await shot(page, 'error-server-full');
    const del = await json(`${small.url}/api/sessions/${r.body.id}`, { method: 'DELETE', headers: { Authorization: `Bearer ${r.body.token}` } });
    assert.ok(del.status < 300, `DELETE answered ${del.status}`);
    await until(async () => (await json(`${small.url}/api/health`)).body.sessions === 0, { label: 'the aborted session to leave' });
    await msg.getByRole('button', { name: 'Try again' }).click();
    await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 10000 });
    assert.equal(await page.locator('.message[data-key="create"]').count(), 0, 'the message is gone');
    await page.close();
  } finally {
    await small.stop({ removeData: true });
  }
});

test('no gamepad: the page says the keyboard drives', async () => {
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html`);
  const msg = page.locator('.message[data-key="pad-info"]');
  await msg.waitFor({ timeout: 5000 });
  assert.match(await msg.textContent(), /No gamepad detected — the keyboard drives/);
  assert.match(await page.locator('#pad-name').textContent(), /No gamepad detected/);
  await page.close();
});

test('the runs list without the admin key says so; a wrong key is refused; the right one opens it', async () => {
  const bare = await launchBrowser();  // no key in sessionStorage
  try {
    const page = await openPage(bare.context, `${env.server.url}/runs.html`);
    const msg = page.locator('.message[data-key="load"]');
    await msg.waitFor({ timeout: 10000 });
    assert.match(await msg.textContent(), /needs the admin key/);
    await shot(page, 'error-runs-no-key');
    await msg.getByRole('button', { name: 'Enter the admin key' }).click();
    await page.locator('#admin-key').fill('wrong-key-0123456789');
    await page.press('#admin-key', 'Enter');
    await until(async () => /refused the credential/.test(await page.locator('#messages').textContent()), { label: 'the forbidden message' });
    await msg.getByRole('button', { name: 'Enter the admin key' }).click();
    await page.locator('#admin-key').fill(ADMIN_KEY);
    await page.press('#admin-key', 'Enter');
    await until(async () => /runs? match/.test(await page.locator('#runs-count').textContent()), { label: 'the list with the right key' });
    assert.equal(await page.locator('.message[data-key="load"]').count(), 0, 'the message is gone');
    assert.match(await page.locator('#admin-key-box summary').textContent(), /✓/);
    await page.close();
  } finally {
    await bare.close();
  }
});
