// The gamepad path with a scripted pad: navigator.getGamepads() is replaced before the page loads
// (page.addInitScript), so the production input code polls it as it would a real pad. The test
// checks the axes the server recorded (GET /api/runs/{id}/inputs), then unplugs the pad mid-trial.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { serverAndBrowser, openPage, shot, json, until, sleep, shortScenario, startRun, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();

// the scripted pad: the test sets window.__pad.axes and window.__pad.connected
function scriptedGamepad() {
  const pad = {
    id: 'rovlab scripted pad (STANDARD GAMEPAD Vendor: 0000 Product: 0000)', index: 0, connected: true, mapping: 'standard',
    axes: [0, 0, 0, 0], buttons: Array.from({ length: 17 }, () => ({ pressed: false, touched: false, value: 0 })), timestamp: 0,
  };
  window.__pad = pad;
  navigator.getGamepads = () => [pad.connected ? { ...pad, axes: pad.axes.slice(), timestamp: performance.now() } : null];
  window.__unplug = () => {
    pad.connected = false;
    window.dispatchEvent(Object.assign(new Event('gamepaddisconnected'), { gamepad: pad }));
  };
}

// the documented default mapping: surge = -axis 1, sway = axis 0, yaw = axis 2; dead zone 0.08
// rescaled to reach 1; values rounded to 1e-4 on the wire
const DZ = 0.08;
const dz = (v) => (Math.abs(v) <= DZ ? 0 : Math.sign(v) * (Math.abs(v) - DZ) / (1 - DZ));
const r4 = (v) => Math.round(v * 1e4) / 1e4 + 0;
const expected = (raw) => [r4(-dz(raw[1])), r4(dz(raw[0])), r4(dz(raw[2]))];
const same = (a, b) => a.every((v, i) => Math.abs(v - b[i]) < 1.5e-4);

test('scripted gamepad: the server records the scripted axes; unplugging holds zero and offers the keyboard', async () => {
  await env.browser.context.addInitScript(scriptedGamepad);
  // a 30 s inline scenario, created over REST and joined through the page's session link
  const scenario = await shortScenario(env.server.url, { name: 'e2e_gamepad', duration: 30, camera: 'external' });
  const created = await json(`${env.server.url}/api/sessions`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ scenario }) });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const { id, token } = created.body;

  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?session=${id}&token=${encodeURIComponent(token)}`);
  await until(async () => /rovlab scripted pad/.test(await page.locator('#pad-name').textContent()), { label: 'the pad name shown' });
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 10000 });
  assert.match(await page.locator('#hud-camera').textContent(), /EXTERNAL/);
  await startRun(page);

  const A = [0.3, -0.6, -0.5, 0];
  const B = [-0.9, 0.2, 0.95, 0.1];
  await page.evaluate((a) => { window.__pad.axes = a; }, A);
  await sleep(1500);
  await shot(page, 'teleop-external-gamepad');
  await page.evaluate((b) => { window.__pad.axes = b; }, B);
  await sleep(1500);
  assert.equal(await page.locator('#val-1').textContent(), expected(B)[1].toFixed(2), 'the sway bar shows the scripted axis');

  // unplug mid-trial: a clear message, zero input, a way forward
  await page.evaluate(() => window.__unplug());
  const msg = page.locator('.message[data-key="pad"]');
  await msg.waitFor({ timeout: 3000 });
  assert.match(await msg.textContent(), /unplugged/);
  // the HUD is redrawn at the display rate: give it a frame or two to catch up with the message
  await until(async () => /NONE/.test(await page.locator('#hud-input').textContent()), { timeout: 3000, label: 'the HUD input to read NONE' });
  await until(async () => /GAMEPAD UNPLUGGED/.test(await page.locator('#hud-alert').textContent()), { timeout: 3000, label: 'the in-view unplugged alert' });
  assert.equal(await page.locator('#scenario').inputValue(), 'e2e_gamepad', 'the form shows the joined inline scenario');
  await sleep(1000);
  await shot(page, 'teleop-gamepad-unplugged', { fullPage: true });
  assert.equal(await msg.getByRole('button', { name: 'Use the keyboard' }).count(), 1, 'a button chooses the keyboard');
  // ... and so does a driving key: the keyboard takes over
  await page.keyboard.down('KeyD');
  await until(async () => (await page.locator('.message[data-key="pad"]').count()) === 0, { label: 'the message to go once the keyboard drives' });
  await until(async () => /INPUT KEYBOARD/.test(await page.locator('#hud-input').textContent()), { timeout: 3000, label: 'the HUD input to read KEYBOARD' });
  await sleep(800);
  await page.keyboard.up('KeyD');
  await page.click('#stop');
  await page.locator('#summary-panel').waitFor({ state: 'visible', timeout: 10000 });
  const runId = new URL(await page.locator('#run-link').getAttribute('href'), env.server.url).searchParams.get('id');

  const { body } = await json(`${env.server.url}/api/runs/${runId}/inputs`, { key: ADMIN_KEY });
  const axes = body.inputs.map((r) => r.axes);
  const ea = expected(A), eb = expected(B);
  const iA = axes.findIndex((a) => same(a, ea));
  const iB = axes.findIndex((a) => same(a, eb));
  assert.ok(iA >= 0, `the scripted axes A ${JSON.stringify(ea)} were recorded`);
  assert.ok(iB > iA, `then the scripted axes B ${JSON.stringify(eb)}`);
  assert.ok(axes.filter((a) => same(a, ea)).length >= 40, 'A was streamed for over a second at >= 30 Hz');
  // from the first A to the last B nothing else was sent (the script's values only)
  const lastB = axes.length - 1 - [...axes].reverse().findIndex((a) => same(a, eb));
  for (let i = iA; i <= lastB; i++) assert.ok(same(axes[i], ea) || same(axes[i], eb), `input ${i} ${JSON.stringify(axes[i])} is A or B`);
  // after the unplug: zeros, then the keyboard's sway ramp
  const after = axes.slice(lastB + 1);
  const firstKey = after.findIndex((a) => a[1] > 0);
  assert.ok(firstKey > 20, 'zero input was streamed while the pad was gone');
  assert.ok(after.slice(0, firstKey).every((a) => a.every((v) => v === 0)), 'the unplugged pad sends exactly zero');
  assert.ok(after.some((a) => a[1] > 0.3), 'the keyboard takes over once the participant presses a key (0.8 s held: 0.38 by the keyboard law)');
  assert.deepEqual(page.errors, []);
});
