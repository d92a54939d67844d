// Two servers on one PostgreSQL (issue 16): a participant drives a session in the browser through
// the second server; the first server lists that session as the second's while it runs, and
// once it ends serves its run (the runs list, the run page) as its own. Needs a PostgreSQL server:
// ROVLAB_TEST_POSTGRES=postgresql://USER@HOST:PORT (scripts/test starts one with
// tests/pg/cluster.sh); skipped without it, unless ROVLAB_TEST_REQUIRE_POSTGRES=1 (then it fails).
import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { join } from 'node:path';
import { ROOT, startServer, launchBrowser, openPage, shot, json, sleep, until, startRun, ADMIN_KEY } from './harness.mjs';

const base = process.env.ROVLAB_TEST_POSTGRES || '';
const required = process.env.ROVLAB_TEST_REQUIRE_POSTGRES === '1';
const cluster = join(ROOT, 'tests', 'pg', 'cluster.sh');
const cleanup = [];
after(async () => { for (const f of cleanup.reverse()) await f(); });

test('a session driven through the second of two servers on one PostgreSQL', { skip: !base && !required && 'ROVLAB_TEST_POSTGRES is not set' }, async () => {
  assert.ok(base, 'ROVLAB_TEST_REQUIRE_POSTGRES=1 but ROVLAB_TEST_POSTGRES is not set');
  const name = `rovlab_web_${process.pid}`;
  const db = execFileSync(cluster, ['createdb', base, name], { encoding: 'utf8' }).trim();
  cleanup.push(async () => { execFileSync(cluster, ['dropdb', base, name]); });
  const a = await startServer({ extraArgs: ['--database', db, '--instance', 'a', '--workers', '1'] });
  cleanup.push(() => a.stop({ removeData: true }));
  const b = await startServer({ extraArgs: ['--database', db, '--instance', 'b', '--workers', '1'] });
  cleanup.push(() => b.stop({ removeData: true }));
  const browser = await launchBrowser({ adminKey: ADMIN_KEY });
  cleanup.push(() => browser.close());

  // the participant's page comes from b, and so its session
  const page = await openPage(browser.context, `${b.url}/teleop.html?scenario=paper_marks_inboard&camera=external`);
  await until(() => page.locator('#scenario option[value="paper_marks_inboard"]').count(), { label: 'scenario list' });
  await page.click('#create');
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 10000 });
  await startRun(page);
  await page.keyboard.down('KeyW');
  await page.keyboard.down('KeyE');
  await sleep(3000);
  await page.keyboard.up('KeyE');
  await until(async () => Number(await page.locator('#d-frames').textContent()) >= 60, { label: '2 s of frames through b' });
  await shot(page, 'servers-teleop-through-b');

  // a knows it: the session list spans both servers, the session is b's
  const listed = await json(`${a.url}/api/sessions`);
  assert.equal(listed.status, 200);
  const sessions = listed.body.sessions;
  assert.equal(sessions.length, 1, JSON.stringify(sessions));
  const id = sessions[0].id;
  assert.match(id, /^b-/, 'the id names its server (the reverse proxy routes by it)');
  assert.equal(sessions[0].server, 'b');
  assert.equal(sessions[0].state, 'running');
  const remote = await json(`${a.url}/api/sessions/${id}`);
  assert.equal(remote.status, 200);
  assert.equal(remote.body.server, 'b');

  // stop: completed through b, every input stored, and a serves the run
  await page.keyboard.up('KeyW');
  await page.click('#stop');
  await page.locator('#summary-panel').waitFor({ state: 'visible', timeout: 10000 });
  assert.match(await page.locator('#messages').textContent(), /Run completed/);
  const href = await page.locator('#run-link').getAttribute('href');
  const runId = new URL(href, b.url).searchParams.get('id');
  assert.equal(runId, id);
  const sent = Number(await page.locator('#d-inputs').textContent());
  const inputs = await json(`${a.url}/api/runs/${runId}/inputs`, { key: ADMIN_KEY });
  assert.equal(inputs.status, 200);
  assert.equal(inputs.body.inputs.length, sent, 'every input sent through b is in the database a reads');
  const run = await json(`${a.url}/api/runs/${runId}`, { key: ADMIN_KEY });
  assert.equal(run.body.status, 'completed');
  assert.ok(run.body.samples.x[run.body.samples.x.length - 1] > run.body.samples.x[0] + 0.1, 'driving forward moved it north');

  const onA = await openPage(browser.context, `${a.url}/runs.html`);
  const row = onA.locator(`#runs-table tr[data-run="${runId}"]`);
  await row.waitFor({ timeout: 10000 });
  assert.match(await row.textContent(), /completed/);
  await shot(onA, 'servers-runs-list-on-a');
  await onA.goto(`${a.url}/run.html?id=${encodeURIComponent(runId)}`);
  await onA.locator('#content').waitFor({ state: 'visible', timeout: 10000 });
  assert.match(await onA.locator('#meta').textContent(), /paper_marks_inboard/);
  await shot(onA, 'servers-run-page-on-a');
  // its automatic jobs, queued by b's end of the run, are done by a worker of either server
  await until(async () => {
    const r = await json(`${a.url}/api/runs/${runId}`, { key: ADMIN_KEY });
    const ents = r.body.identification || [];
    return ents.length === 2 && ents.every((e) => e.status === 'done' || e.status === 'failed');
  }, { timeout: 120000, every: 1000, label: 'the run\'s two identification jobs to end' });
  assert.deepEqual(page.errors, []);
  assert.deepEqual(onA.errors, []);
});
