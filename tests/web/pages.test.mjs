// The pages as delivered (issue 15): static files with strong ETags (304 on revalidation), gzip,
// `no-cache` pages and modules, one-year immutable versioned vendor files, minified three.js; the
// teleop page's weight on a second load (Chromium's own network events, encodedDataLength); the
// layouts at 390×844 and 1280×800 by screenshot (tests/web/artifacts/layout-*.png); and the
// teleop page's fixes: no red session_ended above "Run completed" after Stop, the focus on the
// view after Start, a reload mid-run says the run was ended by leaving the page.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { gunzipSync } from 'node:zlib';
import http from 'node:http';
import { serverAndBrowser, openPage, shot, json, until, sleep, startRun, createFromForm, writeArtifact, ADMIN_KEY } from './harness.mjs';

const env = serverAndBrowser();

const THREE = '/vendor/three-0.187.0/three.module.min.js';
const THREE_CORE = '/vendor/three-0.187.0/three.core.min.js';

// one GET with node's http client, which (unlike fetch) hands over the bytes as sent: a gzipped
// body stays gzipped
function get(path, headers = {}) {
  return new Promise((ok, fail) => {
    const req = http.get({ host: '127.0.0.1', port: env.server.port, path, headers }, (res) => {  // the path as given, not normalised
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () => ok({ status: res.statusCode, headers: { get: (k) => res.headers[k.toLowerCase()] ?? null }, buf: Buffer.concat(chunks) }));
      res.on('error', fail);
    });
    req.on('error', fail);
  });
}

test('static files: ETag and 304, gzip once, caching rules, minified three.js', async () => {
  // node's fetch asks for gzip and undoes it; the raw bytes are checked with an explicit header
  const page = await get('/teleop.html', { 'Accept-Encoding': 'identity' });
  assert.equal(page.status, 200);
  assert.equal(page.headers.get('cache-control'), 'no-cache', 'a page is revalidated on every use');
  const etag = page.headers.get('etag');
  assert.match(etag, /^"[0-9a-f]{16}-[0-9a-f]{8}-[0-9a-f]+"$/, 'a strong tag of the content');
  assert.equal(page.headers.get('content-encoding'), null);
  const again = await get('/teleop.html', { 'Accept-Encoding': 'identity', 'If-None-Match': etag });
  assert.equal(again.status, 304);
  assert.equal(again.buf.length, 0);
  assert.equal(again.headers.get('etag'), etag);
  assert.equal((await get('/teleop.html', { 'Accept-Encoding': 'identity', 'If-None-Match': '"other"' })).status, 200);

  const gz = await get('/js/teleop.js', { 'Accept-Encoding': 'gzip, deflate, br' });
  assert.equal(gz.headers.get('content-encoding'), 'gzip');
  assert.equal(gz.headers.get('vary'), 'Accept-Encoding');
  assert.equal(gz.headers.get('cache-control'), 'no-cache');
  const plain = await get('/js/teleop.js', { 'Accept-Encoding': 'identity' });
  assert.deepEqual(gunzipSync(gz.buf), plain.buf, 'the gzipped body is the file');
  assert.ok(gz.buf.length < plain.buf.length / 2, `gzip pays (${gz.buf.length} of ${plain.buf.length} bytes)`);
  assert.notEqual(gz.headers.get('etag'), plain.headers.get('etag'), 'each representation has its own tag');
  assert.equal((await get('/js/teleop.js', { 'Accept-Encoding': 'gzip', 'If-None-Match': gz.headers.get('etag') })).status, 304);

  for (const f of [THREE, THREE_CORE, '/vendor/uplot-1.6.32/uPlot.esm.js']) {
    const v = await get(f, { 'Accept-Encoding': 'gzip' });
    assert.equal(v.status, 200, f);
    assert.equal(v.headers.get('cache-control'), 'public, max-age=31536000, immutable', f);
    assert.equal(v.headers.get('content-encoding'), 'gzip', f);
  }
  // minified: the whole of three.js (module + core) is under 800 kB, under 250 kB gzipped
  const mod = await get(THREE, { 'Accept-Encoding': 'identity' });
  const core = await get(THREE_CORE, { 'Accept-Encoding': 'identity' });
  const modGz = await get(THREE, { 'Accept-Encoding': 'gzip' });
  const coreGz = await get(THREE_CORE, { 'Accept-Encoding': 'gzip' });
  const raw = mod.buf.length + core.buf.length, packed = modGz.buf.length + coreGz.buf.length;
  assert.ok(raw < 800e3, `three.js is minified (${raw} bytes)`);
  assert.ok(packed < 250e3, `and gzipped (${packed} bytes)`);
  assert.match(mod.buf.toString('utf8'), /from"\.\/three\.core\.min\.js"/, 'the module imports the minified core');
  // an unversioned vendor path does not exist any more; the path checks still hold
  assert.equal((await get(['', 'vendor', 'three', 'three.module.js'].join('/'))).status, 404);
  assert.equal((await get('/%2e%2e/README.md')).status, 404);  // web/../README.md
  // the API keeps no-store
  const health = await fetch(`${env.server.url}/api/health`);
  assert.equal(health.headers.get('cache-control'), 'no-store');
  writeArtifact('static-sizes.json', JSON.stringify({ three_raw: raw, three_gzip: packed, teleop_js_gzip: gz.buf.length }, null, 2));
});

// the bytes one load of url moves over the network, from Chromium's own events: per request its
// encodedDataLength (headers and body as received; 0-ish for a memory/disk-cache hit, headers only
// for a 304)
async function measureLoad(context, url, { settle = () => sleep(1500) } = {}) {
  const page = await context.newPage();
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(String(e)));
  const cdp = await context.newCDPSession(page);
  await cdp.send('Network.enable');
  const reqs = new Map();
  cdp.on('Network.responseReceived', (e) => {
    const r = reqs.get(e.requestId) || {};
    Object.assign(r, { url: e.response.url, status: e.response.status, fromCache: !!(e.response.fromDiskCache || e.response.fromPrefetchCache) });
    reqs.set(e.requestId, r);
  });
  cdp.on('Network.requestServedFromCache', (e) => { const r = reqs.get(e.requestId) || {}; r.memoryCache = true; reqs.set(e.requestId, r); });
  cdp.on('Network.loadingFinished', (e) => { const r = reqs.get(e.requestId) || {}; r.bytes = e.encodedDataLength; reqs.set(e.requestId, r); });
  await page.goto(url, { waitUntil: 'load' });
  await settle(page);
  await sleep(500);
  await cdp.detach();
  const list = [...reqs.values()].filter((r) => r.url && !r.url.startsWith('data:'));
  const total = list.reduce((s, r) => s + (r.bytes || 0), 0);
  return { page, total, list };
}

test('page weight: the teleop page on a second load moves under 300 KB', async () => {
  const url = `${env.server.url}/teleop.html?scenario=paper_marks_inboard`;
  const ready = (p) => until(() => p.locator('#scenario option[value="paper_marks_inboard"]').count(), { label: 'scenario list' });
  const first = await measureLoad(env.browser.context, url, { settle: ready });
  await first.page.close();
  const second = await measureLoad(env.browser.context, url, { settle: ready });
  assert.deepEqual(second.page.errors, []);
  await second.page.close();
  const table = (m) => m.list.map((r) => `${String(r.bytes ?? '-').padStart(8)} ${r.status} ${r.memoryCache ? 'memory' : r.fromCache ? 'disk' : 'net'} ${r.url.replace(env.server.url, '')}`).join('\n');
  writeArtifact('teleop-weight.txt', `first load: ${first.total} bytes\n${table(first)}\n\nsecond load: ${second.total} bytes\n${table(second)}\n`);
  console.log(`teleop page: first load ${(first.total / 1024).toFixed(0)} KB, second ${(second.total / 1024).toFixed(0)} KB (tests/web/artifacts/teleop-weight.txt)`);
  assert.ok(first.list.some((r) => r.url.endsWith(THREE_CORE)), 'the first load fetched three.js');
  assert.ok(first.total < 700 * 1024, `the first load is gzipped and minified (${first.total} bytes)`);
  assert.ok(second.total < 300 * 1024, `the second load moves ${second.total} bytes, under 300 KB`);
  const core = second.list.find((r) => r.url.endsWith(THREE_CORE));
  assert.ok(core && (core.memoryCache || core.fromCache), 'three.js comes from the cache, not even revalidated');
});

const LAYOUTS = [{ name: 'phone', width: 390, height: 844 }, { name: 'desktop', width: 1280, height: 800 }];

// no horizontal scrolling of the page itself: its content is no wider than the viewport
async function pageWidth(page) {
  return page.evaluate(() => ({ scroll: document.documentElement.scrollWidth, inner: window.innerWidth }));
}

test('layouts at 390×844 and 1280×800: landing page, teleop HUD, runs table, experimenter pages', async () => {
  // each layout drives (and stops) one run on the teleop page, so the runs table has rows
  for (const L of LAYOUTS) {
    const ctx = env.browser.context;
    const page = await openPage(ctx, `${env.server.url}/index.html`);
    await page.setViewportSize({ width: L.width, height: L.height });
    await sleep(200);
    let w = await pageWidth(page);
    await shot(page, `layout-${L.name}-index`, { fullPage: true });
    assert.ok(w.scroll <= w.inner, `${L.name}: the landing page is ${w.scroll} px wide in a ${w.inner} px viewport`);

    // teleop with a live session: the HUD leaves most of the view free
    await page.goto(`${env.server.url}/teleop.html?scenario=paper_marks_inboard`);
    await createFromForm(page, 'paper_marks_inboard');
    await startRun(page);
    await until(async () => Number(await page.locator('#d-frames').textContent()) > 10, { label: 'frames' });
    await sleep(500);
    w = await pageWidth(page);
    await shot(page, `layout-${L.name}-teleop`);
    await shot(page.locator('#viewport'), `layout-${L.name}-teleop-view`);
    assert.ok(w.scroll <= w.inner, `${L.name}: the teleop page is ${w.scroll} px wide in a ${w.inner} px viewport`);
    const cover = await page.evaluate(() => {
      const vp = document.querySelector('#viewport').getBoundingClientRect();
      // the share of the view's pixels under a HUD box, sampled on a grid
      const boxes = [...document.querySelectorAll('#hud > div:not([hidden])')].map((e) => e.getBoundingClientRect());
      let n = 0, hit = 0;
      for (let x = vp.left + 2; x < vp.right; x += 6) {
        for (let y = vp.top + 2; y < vp.bottom; y += 6) {
          n++;
          if (boxes.some((b) => x >= b.left && x <= b.right && y >= b.top && y <= b.bottom)) hit++;
        }
      }
      return { share: hit / n, vp: { w: vp.width, h: vp.height } };
    });
    assert.ok(cover.share < 0.4, `${L.name}: the HUD covers ${(cover.share * 100).toFixed(0)} % of the ${cover.vp.w}×${cover.vp.h} view`);
    await page.click('#stop');
    await page.locator('#summary-panel').waitFor({ timeout: 15000 });

    // the runs table: its box scrolls sideways, the page does not
    await page.goto(`${env.server.url}/runs.html`);
    await page.locator('#runs-table tbody tr').first().waitFor({ timeout: 10000 });
    await sleep(300);
    w = await pageWidth(page);
    await shot(page, `layout-${L.name}-runs`, { fullPage: true });
    assert.ok(w.scroll <= w.inner, `${L.name}: the runs page is ${w.scroll} px wide in a ${w.inner} px viewport`);
    const table = await page.evaluate(() => {
      const t = document.querySelector('#runs-table');
      const box = t.parentElement;
      const cs = getComputedStyle(box);
      return { table: t.scrollWidth, box: box.clientWidth, overflow: cs.overflowX, lastCell: (() => {
        const c = t.querySelector('tbody tr td:last-child').getBoundingClientRect();
        return c.right;
      })() };
    });
    if (table.table > table.box) assert.match(table.overflow, /auto|scroll/, `${L.name}: a table wider than its box scrolls in it`);

    await page.goto(`${env.server.url}/experiments.html`);
    await sleep(500);
    w = await pageWidth(page);
    await shot(page, `layout-${L.name}-experiments`, { fullPage: true });
    assert.ok(w.scroll <= w.inner, `${L.name}: the experiments page is ${w.scroll} px wide in a ${w.inner} px viewport`);

    await page.goto(`${env.server.url}/experiment.html`);
    await sleep(300);
    w = await pageWidth(page);
    await shot(page, `layout-${L.name}-experiment-join`);
    assert.ok(w.scroll <= w.inner, `${L.name}: the participant's page is ${w.scroll} px wide in a ${w.inner} px viewport`);
    assert.deepEqual(page.errors, []);
    await page.close();
  }
});

test('teleop fixes: focus on the view after Start, no session_ended after Stop, a reload mid-run is named', async () => {
  const page = await openPage(env.browser.context, `${env.server.url}/teleop.html?scenario=paper_marks_inboard`);
  await createFromForm(page, 'paper_marks_inboard');
  await startRun(page);
  await until(() => page.evaluate(() => document.activeElement?.id === 'viewport'), { timeout: 3000, label: 'the focus on the view after Start' });
  // the keyboard drives from there
  await page.keyboard.down('KeyW');
  await sleep(1200);
  await page.keyboard.up('KeyW');
  assert.notEqual(await page.locator('#val-0').textContent(), '0.00');
  await page.click('#stop');
  await page.locator('#summary-panel').waitFor({ timeout: 15000 });
  await sleep(2500);  // the frames still in the playout buffer are shown and must not be acknowledged to an ended session
  const texts = await page.locator('#messages .message').allTextContents();
  assert.ok(texts.some((t) => /Run completed/.test(t)), texts.join(' | '));
  assert.ok(!texts.some((t) => /session_ended|already ended/.test(t)), `no error after a normal Stop: ${texts.join(' | ')}`);
  assert.equal(await page.locator('#messages .message[data-tone="bad"]').count(), 0);
  await shot(page, 'teleop-stopped');

  // a reload while driving, back within the server's reconnect grace (10 s): the run goes on, the
  // page says why, and its inputs continue above the server's last seq (no invalid_message)
  await page.click('#again');
  await createFromForm(page, 'paper_marks_inboard');
  await startRun(page);
  await until(async () => Number(await page.locator('#d-frames').textContent()) > 5, { label: 'frames' });
  const sessionUrl = page.url();
  assert.match(sessionUrl, /session=/);
  page.once('dialog', (d) => d.accept());  // the beforeunload question
  await page.reload();
  let seen = '';
  const said = (re, label) => until(async () => {
    seen = (await page.locator('#messages .message').allTextContents()).join(' | ');
    return re.test(seen) ? seen : null;
  }, { timeout: 20000, label }).catch((e) => { throw new Error(`${e.message}; the page says: ${seen}`); });
  await said(/Back in the run/, 'the message after a reload mid-run');
  await page.keyboard.down('KeyD');
  await sleep(1500);
  await page.keyboard.up('KeyD');
  assert.match(await page.locator('#conn').textContent(), /running/);
  seen = (await page.locator('#messages .message').allTextContents()).join(' | ');
  assert.doesNotMatch(seen, /invalid_message|seq/, 'the inputs go on above the last seq');
  await shot(page, 'teleop-reloaded-mid-run');

  // left for longer than the grace: the server ended the run as aborted; coming back says so
  page.once('dialog', (d) => d.accept());
  await page.goto('about:blank');
  await sleep(12000);
  await page.goto(sessionUrl);
  const msg = await said(/left/, 'the message after coming back to an ended run');
  assert.match(msg, /The run was ended when this page was left/);
  assert.doesNotMatch(msg, /server was restarted|may have restarted/);
  await shot(page, 'teleop-left-mid-run');
  assert.deepEqual(page.errors, []);
  await page.close();
});
