// End to end: what the participant tracks and how they steer. The views draw the reference the
// identification assumes (the frames' `target`: the pacer of a path of marks, the target of a
// random path) in both cameras, and it follows the frames; a held key deflects proportionally
// (tracking the documented first-order law) and returns on release; the on-screen stick gives an
// analog deflection that reaches the server; the participant and the experimenter are warned of
// runs that cannot be identified.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { serverAndBrowser, openPage, shot, json, until, sleep, decodePng, createFromForm, startRun, stickPad, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();

// the frames the page receives, by k (read off the WebSocket, not from the page's code)
function recordFrames(page) {
  const frames = new Map();
  page.on('websocket', (ws) => ws.on('framereceived', (f) => {
    try {
      const m = JSON.parse(f.payload);
      if (m.type === 'frame') frames.set(m.k, m);
    } catch { /* not JSON */ }
  }));
  return frames;
}

// pixels of the reference's magenta (scene.js REFERENCE_COLOR #e040fb, fogged and blended)
function magentaPixels(png) {
  const a = decodePng(png);
  let n = 0;
  for (let i = 0; i < a.px.length; i += a.bpp) {
    const r = a.px[i], g = a.px[i + 1], b = a.px[i + 2];
    if (r > 110 && b > 110 && g < 0.7 * Math.min(r, b) && Math.abs(r - b) < 90) n++;
  }
  return n;
}

const reference = async (page) => JSON.parse((await page.locator('#view').getAttribute('data-reference')) || 'null');

async function drive(scenario, camera, shotName) {
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?scenario=${scenario}&camera=${camera}`);
  const frames = recordFrames(page);
  await createFromForm(page, scenario);
  // the page says what to follow, for this mission
  const target = scenario.includes('random') || scenario.includes('multisine');
  assert.match(await page.locator('#track-text').textContent(), target ? /magenta target/ : /magenta pacer/);
  await startRun(page);
  // the pacer moves away from the vehicle at rest: after a few seconds it is ahead in the view
  await until(async () => (await reference(page))?.k > 150, { timeout: 20000, label: 'frame 150 shown' });
  // the references drawn over 1.5 s of the run (45 frames at 30 Hz), counted in frames rather than
  // wall time: on a loaded machine the page may draw less often, never the wrong place
  const checks = [await reference(page)];
  await until(async () => {
    const r = await reference(page);
    if (r && r.k !== checks[checks.length - 1]?.k) checks.push(r);
    return checks.length >= 5 && r.k - checks[0].k >= 45;
  }, { timeout: 30000, every: 300, label: '1.5 s of the run drawn' });
  const png = await shot(page.locator('#view'), shotName);
  await shot(page, `${shotName}-page`);
  const hudRef = await page.locator('#hud-ref').textContent();
  await page.click('#stop');
  await page.locator('#summary-panel').waitFor({ state: 'visible', timeout: 10000 });
  assert.deepEqual(page.errors, []);
  await page.close();
  return { frames, checks, png, hudRef };
}

// the drawn reference lies between the targets of the two frames it was interpolated from
function assertFollowsFrames(frames, checks, label) {
  for (const r of checks) {
    assert.ok(r, `${label}: a reference is drawn`);
    const a = frames.get(r.k), b = frames.get(r.k + 1);
    assert.ok(a && a.target, `${label}: frame ${r.k} carries its target`);
    const step = b && b.target ? Math.hypot(b.target.x - a.target.x, b.target.y - a.target.y) : 0;
    const off = Math.hypot(r.x - a.target.x, r.y - a.target.y);
    assert.ok(off <= step + 1e-3, `${label}: drawn at ${r.x},${r.y}, frame ${r.k}'s target ${a.target.x},${a.target.y} (step ${step})`);
    const dpsi = Math.abs((((r.psi_deg - a.target.psi_deg) % 360) + 540) % 360 - 180);
    assert.ok(dpsi < 1, `${label}: heading drawn ${r.psi_deg}, frame ${a.target.psi_deg}`);
  }
  // it moves: the references over 1.5 s of the run are not all at one place
  const first = checks[0], last = checks[checks.length - 1];
  return Math.hypot(last.x - first.x, last.y - first.y);
}

test('the tracked reference is drawn in both views and follows the frames', async () => {
  const inboard = await drive('paper_marks_inboard', 'inboard', 'tracking-pacer-inboard');
  const moved = assertFollowsFrames(inboard.frames, inboard.checks, 'marks, inboard');
  assert.ok(moved > 0.2, `the pacer moves at the cruise speed (0.3 m/s): moved ${moved} m in 1.5 s`);
  // the pacer moves at the cruise speed along the first leg, its heading the leg's
  const f = inboard.frames.get(150);
  assert.ok(Math.abs(Math.hypot(f.target.vx, f.target.vy) - 0.3) < 1e-3, `pacer speed ${JSON.stringify(f.target)}`);
  assert.ok(magentaPixels(inboard.png) > 200, `the pacer is visible in the inboard view (${magentaPixels(inboard.png)} magenta pixels)`);
  assert.match(inboard.hudRef, /^PACER \d+\.\d m ahead/, `the HUD says where the pacer is: ${inboard.hudRef}`);

  const external = await drive('paper_marks_external', 'external', 'tracking-pacer-external');
  assertFollowsFrames(external.frames, external.checks, 'marks, external');
  assert.ok(magentaPixels(external.png) > 50, `the pacer is visible in the external view (${magentaPixels(external.png)} magenta pixels)`);

  const random = await drive('paper_random_external', 'external', 'tracking-target-external');
  assertFollowsFrames(random.frames, random.checks, 'random, external');
  assert.ok(magentaPixels(random.png) > 50, `the target is visible in the external view (${magentaPixels(random.png)} magenta pixels)`);
  assert.match(random.hudRef, /^TARGET /);
});

// the multisine mission's target (issue 14) is the random path's mechanism: one moving mark
test('the multisine target is drawn in the participant\'s view and follows the frames', async () => {
  const ms = await drive('multisine_target_external', 'external', 'tracking-multisine-external');
  const moved = assertFollowsFrames(ms.frames, ms.checks, 'multisine, external');
  assert.ok(moved > 0.01, `the multisine target moves: ${moved} m in 1.5 s`);
  assert.ok(magentaPixels(ms.png) > 50, `the target is visible in the external view (${magentaPixels(ms.png)} magenta pixels)`);
  assert.match(ms.hudRef, /^TARGET /, `the HUD names the target: ${ms.hudRef}`);
});

test('a held key deflects proportionally, by the documented law, and returns when released', async () => {
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html`);
  // the law itself (input.js keyStep), stepped as the page's 50 Hz loop does
  const law = await page.evaluate(async () => {
    const m = await import('/js/input.js');
    let a = 0;
    const held = [];
    for (let i = 1; i <= 100; i++) { a = m.keyStep(a, 1, 0.02); if (i % 10 === 0) held.push(a); }
    const released = [];
    for (let i = 1; i <= 50; i++) { a = m.keyStep(a, 0, 0.02); if (i % 10 === 0) released.push(a); }
    return { held, released, level: m.KEY_LEVEL, tauHold: m.KEY_TAU_HOLD, tauRelease: m.KEY_TAU_RELEASE };
  });
  law.held.forEach((v, i) => {
    const t = 0.2 * (i + 1);
    assert.ok(Math.abs(v - law.level * (1 - Math.exp(-t / law.tauHold))) < 1e-9, `held ${t} s: ${v}`);
  });
  assert.ok(law.held[0] < 0.2, 'no instant full stick: 0.2 s of a held key is a small deflection');
  assert.ok(law.held[law.held.length - 1] < law.level && law.level < 1, 'never past the level, below full stick');
  const top = law.held[law.held.length - 1];
  law.released.forEach((v, i) => assert.ok(Math.abs(v - top * Math.exp(-(0.2 * (i + 1)) / law.tauRelease)) < 1e-4, `released ${0.2 * (i + 1)} s: ${v}`));

  // and in the page: the surge bar grows while W is held and falls back once it is released
  await page.locator('#source').selectOption('keyboard');
  await page.locator('body').click({ position: { x: 5, y: 5 } });
  const val = async () => Number(await page.locator('#val-0').textContent());
  const t0 = Date.now();
  await page.keyboard.down('KeyW');
  const seen = [];
  while (Date.now() - t0 < 1500) { seen.push([Date.now() - t0, await val()]); await sleep(60); }
  await page.keyboard.up('KeyW');
  for (let i = 1; i < seen.length; i++) assert.ok(seen[i][1] >= seen[i - 1][1] - 1e-9, `grows with the hold: ${JSON.stringify(seen)}`);
  const early = seen.find(([t]) => t >= 150);
  assert.ok(early[1] > 0 && early[1] < 0.3, `no step to full stick: ${early[1]} after ${early[0]} ms`);
  const end = seen[seen.length - 1][1];
  // the law at 1.5 s is 0.51; the page's timers are coarse on a loaded machine
  assert.ok(end > 0.3 && end <= law.level + 1e-9, `after 1.5 s held: ${end} (the law: ${(law.level * (1 - Math.exp(-1.5 / law.tauHold))).toFixed(2)})`);
  await until(async () => (await val()) < 0.02, { timeout: 3000, label: 'the surge to return to centre' });
  await page.close();
});

test('the on-screen stick gives analog deflection that reaches the server', async () => {
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?scenario=paper_marks_external`);
  await createFromForm(page, 'paper_marks_external');
  await startRun(page);
  const { cx, cy, r } = await stickPad(page);
  const vals = async () => [0, 1, 2].map(async (i) => Number(await page.locator(`#val-${i}`).textContent()));
  const read = async () => Promise.all(await vals());
  // half forward, a quarter right: surge 0.5, sway 0.25
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  await page.mouse.move(cx + 0.25 * r, cy - 0.5 * r, { steps: 5 });
  await until(async () => { const [s] = await read(); return Math.abs(s - 0.5) < 0.03; }, { timeout: 3000, label: 'surge 0.5 from the stick' });
  let [surge, sway] = await read();
  assert.ok(Math.abs(sway - 0.25) < 0.03, `sway ${sway}`);
  assert.match(await page.locator('#hud-input').textContent(), /STICK/);
  await sleep(600);  // held: sent at 50 Hz
  // further: the deflection follows the pointer, proportionally
  await page.mouse.move(cx, cy - 0.8 * r, { steps: 5 });
  await until(async () => { const [s] = await read(); return Math.abs(s - 0.8) < 0.03; }, { timeout: 3000, label: 'surge 0.8' });
  await page.mouse.up();
  await until(async () => { const [s, w] = await read(); return s === 0 && w === 0; }, { timeout: 3000, label: 'the stick springs back' });
  // the yaw strip
  const strip = await page.locator('#stick-yaw').boundingBox();
  await page.mouse.move(strip.x + strip.width / 2, strip.y + strip.height / 2);
  await page.mouse.down();
  await page.mouse.move(strip.x + strip.width * 0.2, strip.y + strip.height / 2, { steps: 4 });
  await until(async () => { const [, , y] = await read(); return Math.abs(y + 0.6) < 0.04; }, { timeout: 3000, label: 'yaw -0.6 from the strip' });
  await shot(page, 'tracking-stick');
  await page.mouse.up();
  await sleep(300);
  await page.click('#stop');
  await page.locator('#summary-panel').waitFor({ state: 'visible', timeout: 10000 });
  const runId = new URL(await page.locator('#run-link').getAttribute('href'), env.server.url).searchParams.get('id');
  const { status, body } = await json(`${env.server.url}/api/runs/${runId}/inputs`, { key: ADMIN_KEY });
  assert.equal(status, 200);
  const surges = body.inputs.map((i) => i.axes[0]);
  assert.ok(surges.some((v) => Math.abs(v - 0.5) < 0.03), 'the half deflection was sent');
  assert.ok(surges.some((v) => Math.abs(v - 0.8) < 0.03), 'the larger one too');
  assert.ok(body.inputs.some((i) => Math.abs(i.axes[2] + 0.6) < 0.04), 'and the yaw');
  assert.ok(body.inputs.some((i) => Number.isInteger(i.tick)), 'the stored inputs name the tick that applied them');
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('the participant and the experimenter are warned of runs that cannot be identified', async () => {
  // a short inline scenario driven with the keyboard: both warnings before Start
  const scn = await json(`${env.server.url}/api/scenarios/paper_marks_inboard`);
  const doc = { ...scn.body, duration: 60 };
  const created = await json(`${env.server.url}/api/sessions`, { method: 'POST', body: { scenario: doc } });
  assert.equal(created.status, 201);
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?session=${created.body.id}&token=${created.body.token}`);
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 10000 });
  await page.locator('#source').selectOption('keyboard');
  const warn = page.locator('#messages .message').filter({ hasText: 'too short to be identified' });
  await warn.waitFor({ timeout: 5000 });
  const text = await warn.textContent();
  assert.match(text, /at least 275 s/);
  assert.match(text, /keyboard gives coarse input/);
  await shot(page, 'tracking-warnings');
  // a gamepad-free but analog device: only the duration remains
  await page.locator('#source').selectOption('stick');
  await until(async () => !/coarse/.test(await page.locator('#messages').textContent()), { label: 'the keyboard warning to go' });
  await page.close();

  const form = await openPage(env.browser.context, `${env.server.url}/experiments.html`);
  await until(() => form.locator('#trial-rows tbody tr').count(), { label: 'the trial rows' });
  assert.match(await form.locator('#x-instructions').inputValue(), /magenta pacer/, 'the default instructions say what to follow');
  assert.equal(await form.locator('#trial-warnings .message').count(), 0, 'the 400 s presets need no warning');
  await form.locator('#trial-rows tbody tr').first().locator('[name=duration]').fill('120');
  const w = form.locator('#trial-warnings .message');
  await w.waitFor({ timeout: 3000 });
  assert.match(await w.textContent(), /trial 1 \(120 s\)/);
  assert.match(await w.textContent(), /at least 275 s/);
  await shot(form, 'tracking-form-warning');
  assert.deepEqual(form.errors, []);
  await form.close();
});
