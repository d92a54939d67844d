// A pointer run of the paper's length (issue 12): a scripted person holds the on-screen stick of
// the teleop page with the mouse and steers by what the frames show — the magenta target's offset
// from the vehicle and its rate, as the page receives them over its WebSocket — with a PID of its
// own and half of the target's cruise fed forward. The run is 270 s of a random path whose heading
// holds still, on an admin session clock at 4x (68 s of wall time); the server's own jobs identify
// it, and the run page shows K_P of x and y identified: a value with its 95 % interval, not
// withheld and named by no flag, near the script's gains. Yaw is left alone (one pointer, one pad):
// its mode is flagged and withheld, as it must be.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { serverAndBrowser, openPage, shot, json, sleep, writeArtifact, identifiedRun, startRun, stickPad, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();

// the script's law, in the identification's units (deg of stick per m of error, ...)
const LAW = { K_P: 3.0, K_I: 0.01, K_D: 0.3, g: 0.5 };
const TIME_SCALE = 4;
const DURATION = 270;

test('a pointer run of the paper\'s length gives identified, unflagged K_P of x and y on the run page', async () => {
  const { status, body: preset } = await json(`${env.server.url}/api/scenarios/paper_random_external`, { key: ADMIN_KEY });
  assert.equal(status, 200);
  const scenario = structuredClone(preset);
  scenario.name = 'e2e_paper_length_pointer';
  scenario.duration = DURATION;
  scenario.mission.amplitude_psi_deg = 0;
  const gamma = scenario.operator.gamma, deltaMax = scenario.operator.delta_max;
  const created = await json(`${env.server.url}/api/sessions`, { method: 'POST', key: ADMIN_KEY, body: { scenario, time_scale: TIME_SCALE } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const { id, token } = created.body;
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?session=${id}&token=${encodeURIComponent(token)}`);
  // the latest frame the page received: what is on the screen
  let frame = null;
  page.on('websocket', (ws) => ws.on('framereceived', (f) => {
    try {
      const m = JSON.parse(f.payload);
      if (m.type === 'frame' && m.target && (!frame || m.k > frame.k)) frame = m;
    } catch { /* not JSON */ }
  }));
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 15000 });
  await startRun(page);
  const { cx, cy, r } = await stickPad(page);
  await page.mouse.move(cx, cy);
  await page.mouse.down();

  // the scripted person: on each new frame, the error in earth axes (the external camera), its
  // integral and rate over the frames' simulated time, and the target's rate fed forward
  const integral = [0, 0];
  let prev = null, moves = 0;
  const ended = () => page.locator('#summary-panel').isVisible();
  for (let i = 0; ; i++) {
    if (i % 20 === 0 && (await ended())) break;
    const f = frame;
    if (f && (!prev || f.k > prev.k)) {
      const e = [f.target.x - f.pose.x, f.target.y - f.pose.y];
      const dt = prev ? f.t_sim - prev.t_sim : 0;
      const de = prev && dt > 0 ? [(e[0] - prev.e[0]) / dt, (e[1] - prev.e[1]) / dt] : [0, 0];
      const ff = [f.target.vx, f.target.vy];
      const axes = [0, 1].map((m) => {
        integral[m] += e[m] * dt;
        const delta = LAW.K_P * e[m] + LAW.K_I * integral[m] + LAW.K_D * de[m] + LAW.g * ff[m] / gamma[m];
        return Math.max(-1, Math.min(1, delta / deltaMax));
      });
      // the pad: up is surge (+x), right is sway (+y), proportional to the offset from its centre
      await page.mouse.move(cx + axes[1] * r, cy - axes[0] * r);
      moves++;
      prev = { k: f.k, t_sim: f.t_sim, e };
    }
    await sleep(15);
  }
  await page.mouse.up();
  assert.ok(moves > 500, `the script moved the stick ${moves} times`);
  const runId = new URL(await page.locator('#run-link').getAttribute('href'), env.server.url).searchParams.get('id');
  assert.ok(runId);

  const doc = await identifiedRun(env.server.url, runId, { timeout: 240000 });
  assert.ok(doc.duration >= DURATION - 1, `the run lasted ${doc.duration} s`);
  const time = doc.identification.find((e) => e.domain === 'time');
  writeArtifact('paper-length-identification.json', JSON.stringify(time.result, (k, v) => (Array.isArray(v) && v.length > 20 ? `[${v.length} values]` : v), 1));
  const flags = time.result.flags || [];
  for (const mode of ['x', 'y']) {
    const name = `K_P_${mode}`;
    const p = time.result.time_domain.parameters.find((q) => q.name === name);
    assert.ok(p, `${name} fitted`);
    const naming = flags.filter((f) => f.param === name || (f.withheld && (f.mode === mode || (!f.mode && !f.param))));
    assert.deepEqual(naming, [], `${name} = ${p.value}: no flag names it or withholds it`);
    assert.ok(!p.poorly_determined && !p.at_bound, `${name} = ${p.value} [${p.ci95}] determined, off its bounds`);
    assert.ok(Math.abs(p.value - LAW.K_P) <= 0.25 * LAW.K_P, `${name} = ${p.value} near the script's ${LAW.K_P}`);
  }

  // the run page shows them so: a value and an interval, not withheld
  await page.goto(`${env.server.url}/run.html?id=${encodeURIComponent(runId)}`);
  const entry = page.locator('#ident-body .ident-entry[data-domain="time"][data-status="done"]');
  await entry.waitFor({ timeout: 20000 });
  for (const mode of ['x', 'y']) {
    const cell = entry.locator(`[data-table="1"] tr[data-model="time"] td[data-gain="K_P"][data-mode="${mode}"]`);
    const text = await cell.textContent();
    assert.doesNotMatch(text, /withheld/, `K_P_${mode} shown as ${text}`);
    assert.match(text, /\[.+, .+\]/, `K_P_${mode} shown with its interval: ${text}`);
    assert.equal(await cell.getAttribute('data-poor'), 'false');
  }
  await shot(page.locator('#ident'), 'paper-length-pointer-ident', { fullPage: false });
  assert.deepEqual(page.errors, [], 'no uncaught errors in the pages');
  await page.close();
});
