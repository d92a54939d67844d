// Shared pieces of the end-to-end tests: start and stop the real `rovlab serve` on 127.0.0.1
// with a temporary data directory, launch Debian's Chromium through playwright-core (never a
// downloaded browser), save screenshots, and decode PNGs to compare pixels.
import { before, after } from 'node:test';
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync, writeFileSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { inflateSync } from 'node:zlib';
import { createRequire } from 'node:module';
import { checkHttp, checkWs } from './contract.mjs';

const here = dirname(fileURLToPath(import.meta.url));
export const ROOT = resolve(here, '..', '..');
export const WEB_ROOT = join(ROOT, 'web');
export const ARTIFACTS = join(here, 'artifacts');
export const BIN = resolve(ROOT, process.env.ROVLAB_BIN || 'build/server/rovlab');
const require = createRequire(join(WEB_ROOT, 'package.json'));
const { chromium } = require('playwright-core');

export const CHROMIUM = process.env.ROVLAB_CHROMIUM || '/usr/bin/chromium';
const CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];

// the admin key every test server gets (--admin-key): the runs, jobs and experiment endpoints
// need it once the server has one
export const ADMIN_KEY = 'e2e-admin-key-0123456789abcdef';

// Starts the server; resolves when it prints its address. opts: {port, dataDir, extraArgs,
// adminKey (default ADMIN_KEY; '' for none)}
export async function startServer({ port = 0, dataDir, extraArgs = [], adminKey = ADMIN_KEY } = {}) {
  if (!existsSync(BIN)) throw new Error(`the server binary ${BIN} does not exist: build it (scripts/build) or set ROVLAB_BIN`);
  const dir = dataDir || mkdtempSync(join(tmpdir(), 'rovlab-web-'));
  const args = ['serve', '--host', '127.0.0.1', '--port', String(port), '--data-dir', dir, '--web-root', WEB_ROOT,
    ...(adminKey ? ['--admin-key', adminKey] : []), ...extraArgs];
  const proc = spawn(BIN, args, { stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '';
  const url = await new Promise((ok, fail) => {
    const timer = setTimeout(() => fail(new Error(`the server did not print its address within 20 s:\n${out}`)), 20000);
    const onData = (d) => {
      out += d.toString();
      const m = out.match(/listening on (http:\/\/127\.0\.0\.1:(\d+))/);
      if (m) { clearTimeout(timer); ok(m[1]); }
    };
    proc.stdout.on('data', onData);
    proc.stderr.on('data', onData);
    proc.on('exit', (code) => { clearTimeout(timer); fail(new Error(`the server exited with ${code} before listening:\n${out}`)); });
  });
  proc.removeAllListeners('exit');
  const exited = new Promise((ok) => proc.on('exit', (code, signal) => ok({ code, signal })));
  return {
    url, port: Number(new URL(url).port), dataDir: dir, proc, exited, adminKey,
    log: () => out,
    // SIGTERM (graceful: live runs stored as interrupted), then SIGKILL after a deadline
    async stop({ signal = 'SIGTERM', removeData = false } = {}) {
      if (proc.exitCode === null && proc.signalCode === null) {
        proc.kill(signal);
        const t = setTimeout(() => proc.kill('SIGKILL'), 10000);
        await exited;
        clearTimeout(t);
      }
      if (removeData) rmSync(dir, { recursive: true, force: true });
    },
  };
}

// opts.adminKey: put the key into every page's sessionStorage before its scripts run (what the
// experimenter does once with the admin-key box)
export async function launchBrowser({ adminKey } = {}) {
  const userDataDir = mkdtempSync(join(tmpdir(), 'rovlab-chromium-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM, headless: true, args: CHROMIUM_ARGS,
    viewport: { width: 1440, height: 900 }, deviceScaleFactor: 1,
  });
  if (adminKey) await context.addInitScript((k) => { try { sessionStorage.setItem('rovlab.adminKey', k); } catch { /* opaque origin */ } }, adminKey);
  return {
    context,
    async close() {
      await context.close().catch(() => {});
      rmSync(userDataDir, { recursive: true, force: true });
    },
  };
}

// The server and the browser (with the admin key) that a test file's tests share: started before
// them, stopped after them (the server's data removed). The tests read env.server and
// env.browser; a test that restarts the server keeps the new one in env.server, which is then the
// one stopped.
export function serverAndBrowser({ server = {}, browser = { adminKey: ADMIN_KEY } } = {}) {
  const env = { server: null, browser: null };
  before(async () => {
    env.server = await startServer(server);
    env.browser = await launchBrowser(browser);
  });
  after(async () => {
    await env.browser?.close();
    await env.server?.stop({ removeData: true });
  });
  return env;
}

// a page that fails the test on uncaught errors and keeps the console for the report
export async function openPage(context, url) {
  const page = await context.newPage();
  page.errors = [];
  page.consoleLines = [];
  page.on('pageerror', (e) => page.errors.push(String(e && e.stack || e)));
  // errors in the page's workers (the camera view draws in one)
  page.on('worker', (w) => w.on('console', (m) => { if (m.type() === 'error') page.errors.push(`worker: ${m.text()}`); }));
  context.on('weberror', (e) => { if (!e.page() || e.page() === page) page.errors.push(`weberror: ${e.error()}`); });
  page.on('console', (m) => page.consoleLines.push(`${m.type()}: ${m.text()}`));
  watchContract(page);
  await page.goto(url);
  return page;
}

// every /api/ response and WebSocket message the page sees, checked against api/openapi.yaml
// and api/ws/*.schema.json (tests/web/contract.mjs); a violation lands in page.errors too
function watchContract(page) {
  const fail = (v) => { if (v) page.errors.push(`contract: ${v}`); };
  page.on('response', async (res) => {
    const u = new URL(res.url());
    if (!u.pathname.startsWith('/api/')) return;
    const contentType = res.headers()['content-type'] || '';
    let body = null;
    if (/application\/json/.test(contentType)) {
      let text;
      try { text = await res.text(); } catch { return; }  // the page went away before the body
      // an empty text is a body Chromium no longer holds (a navigation dropped it, or it came
      // from the cache); the json() helper sees every body the server sends
      if (text === '') return;
      try { body = JSON.parse(text); } catch { body = text; }
    }
    fail(await checkHttp({ method: res.request().method(), url: res.url(), status: res.status(), contentType, body }));
  });
  page.on('websocket', (ws) => {
    ws.on('framesent', (f) => checkWs('sent', f.payload, ws.url()).then(fail));
    ws.on('framereceived', (f) => checkWs('received', f.payload, ws.url()).then(fail));
  });
}

export async function shot(pageOrLocator, name, opts = {}) {
  mkdirSync(ARTIFACTS, { recursive: true });
  const path = join(ARTIFACTS, `${name}.png`);
  const buf = await pageOrLocator.screenshot({ path, ...opts });
  return buf;
}

// fetch + JSON; init.key: sent as Authorization: Bearer (a body object is sent as JSON). The
// answer of an /api/ route is checked against api/openapi.yaml (a violation fails the file)
export async function json(url, init = {}) {
  const { key, body: sent, headers = {}, ...rest } = init;
  const h = { ...headers };
  if (key) h.Authorization = `Bearer ${key}`;
  let b = sent;
  if (b !== undefined && typeof b !== 'string') { b = JSON.stringify(b); h['Content-Type'] = 'application/json'; }
  const res = await fetch(url, { ...rest, headers: h, body: b });
  const text = await res.text();
  let body = null;
  try { body = JSON.parse(text); } catch { body = text; }
  const contentType = res.headers.get('content-type') || '';
  await checkHttp({ method: rest.method || 'GET', url, status: res.status, contentType, body });
  return { status: res.status, body };
}

export function writeArtifact(name, text) {
  mkdirSync(ARTIFACTS, { recursive: true });
  writeFileSync(join(ARTIFACTS, name), text);
}

// ---- PNG decoding (8-bit RGB/RGBA, non-interlaced: what Chromium writes) ----
export function decodePng(buf) {
  const sig = buf.subarray(0, 8).toString('hex');
  if (sig !== '89504e470d0a1a0a') throw new Error('not a PNG');
  let off = 8, width = 0, height = 0, ctype = 0, depth = 0;
  const idat = [];
  while (off < buf.length) {
    const len = buf.readUInt32BE(off);
    const type = buf.subarray(off + 4, off + 8).toString('ascii');
    const data = buf.subarray(off + 8, off + 8 + len);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0); height = data.readUInt32BE(4); depth = data[8]; ctype = data[9];
      if (data[12] !== 0) throw new Error('interlaced PNG not supported');
    } else if (type === 'IDAT') idat.push(data);
    else if (type === 'IEND') break;
    off += 12 + len;
  }
  if (depth !== 8 || (ctype !== 2 && ctype !== 6)) throw new Error(`PNG type ${ctype}/${depth} not supported`);
  const bpp = ctype === 6 ? 4 : 3;
  const raw = inflateSync(Buffer.concat(idat));
  const stride = width * bpp;
  const px = Buffer.alloc(height * stride);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)];
    const line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? px[y * stride + x - bpp] : 0;
      const b = y > 0 ? px[(y - 1) * stride + x] : 0;
      const c = x >= bpp && y > 0 ? px[(y - 1) * stride + x - bpp] : 0;
      let v = line[x];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) { const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c); v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      px[y * stride + x] = v & 255;
    }
  }
  return { width, height, bpp, px };
}

// fraction of pixels whose RGB differs by more than `tol` in any channel
export function pixelDiff(pngA, pngB, tol = 8) {
  const a = decodePng(pngA), b = decodePng(pngB);
  if (a.width !== b.width || a.height !== b.height) return 1;
  let n = 0;
  for (let i = 0, j = 0; i < a.px.length; i += a.bpp, j += b.bpp) {
    if (Math.abs(a.px[i] - b.px[j]) > tol || Math.abs(a.px[i + 1] - b.px[j + 1]) > tol || Math.abs(a.px[i + 2] - b.px[j + 2]) > tol) n++;
  }
  return n / (a.width * a.height);
}

// standard deviation of luminance: ~0 for a blank (single-colour) image
export function lumaStd(png) {
  const a = decodePng(png);
  let s = 0, s2 = 0, n = 0;
  for (let i = 0; i < a.px.length; i += a.bpp) {
    const l = 0.2126 * a.px[i] + 0.7152 * a.px[i + 1] + 0.0722 * a.px[i + 2];
    s += l; s2 += l * l; n++;
  }
  const m = s / n;
  return Math.sqrt(Math.max(0, s2 / n - m * m));
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// polls fn until it returns a truthy value or the time is up (then throws with the label)
export async function until(fn, { timeout = 10000, every = 100, label = 'condition' } = {}) {
  const end = Date.now() + timeout;
  let last;
  while (Date.now() < end) {
    last = await fn();
    if (last) return last;
    await sleep(every);
  }
  throw new Error(`timed out after ${timeout} ms waiting for ${label} (last: ${JSON.stringify(last)})`);
}

// a short marks scenario derived from a preset, posted inline in POST /api/sessions
export async function shortScenario(base, { name = 'e2e_short', duration = 8, camera } = {}) {
  const { status, body } = await json(`${base}/api/scenarios/paper_marks_inboard`, { key: ADMIN_KEY });
  if (status !== 200) throw new Error(`GET /api/scenarios/paper_marks_inboard answered ${status}`);
  const doc = structuredClone(body);
  doc.name = name;
  doc.duration = duration;
  if (camera) doc.camera = camera;
  return doc;
}

// the run's document once both automatic identification jobs are done (throws when one failed)
export async function identifiedRun(base, runId, { timeout = 180000 } = {}) {
  return until(async () => {
    const r = await json(`${base}/api/runs/${runId}`, { key: ADMIN_KEY });
    const ents = r.body.identification || [];
    if (ents.some((e) => e.status === 'failed')) throw new Error(`a job failed: ${JSON.stringify(ents.map((e) => e.error))}`);
    return ents.length === 2 && ents.every((e) => e.status === 'done') ? r.body : null;
  }, { timeout, every: 1000, label: 'both identification jobs to finish' });
}

// a participant drives the teleop page's live session with the keyboard: start, then a varied
// pattern of surge, sway and yaw keys (so each mode has both moving and resting stretches, which
// the identification needs) until the run ends (by itself, or with Stop after `stopAfterMs`)
const PATTERN = [['KeyW', 'KeyE'], ['KeyW'], [], ['KeyQ', 'KeyD'], ['KeyS'], ['KeyW', 'KeyA'], ['KeyE'], [], ['KeyW', 'KeyQ'], ['KeyD']];
// (`endedWhen`: a selector that becomes visible when the run has ended)
export async function driveWithKeyboard(page, { stopAfterMs = null, endTimeout = 90000, stepMs = 900, endedWhen = '#summary-panel' } = {}) {
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 15000 });
  await page.click('#start');
  const t0 = Date.now();
  const ended = () => page.locator(endedWhen).first().isVisible();
  for (let i = 0; !(await ended()); i++) {
    if (Date.now() - t0 > endTimeout) throw new Error(`the run did not end within ${endTimeout} ms`);
    if (stopAfterMs !== null && Date.now() - t0 > stopAfterMs && await page.locator('#stop').isEnabled()) await page.click('#stop');
    const keys = PATTERN[i % PATTERN.length];
    for (const k of keys) await page.keyboard.down(k);
    await sleep(stepMs);
    for (const k of keys) await page.keyboard.up(k);
  }
}

// ---- the teleop page, step by step as a participant takes it ----

// the session set-up form: the scenario the link chose is in the list, Create session, and the
// page says it is ready to start
export async function createFromForm(page, scenario) {
  await until(() => page.locator(`#scenario option[value="${scenario}"]`).count(), { label: 'scenario list' });
  await page.click('#create');
  await page.locator('#conn').filter({ hasText: 'ready to start' }).waitFor({ timeout: 10000 });
}

// Start, and the page says the run is running
export async function startRun(page) {
  await page.click('#start');
  await page.locator('#conn').filter({ hasText: 'running' }).waitFor({ timeout: 5000 });
}

// the on-screen stick's round pad scrolled into view: its centre and half-width in page pixels
export async function stickPad(page) {
  await page.locator('#stick').evaluate((e) => e.scrollIntoView({ block: 'center' }));
  const pad = await page.locator('#stick').boundingBox();
  return { cx: pad.x + pad.width / 2, cy: pad.y + pad.height / 2, r: pad.width / 2 };
}
