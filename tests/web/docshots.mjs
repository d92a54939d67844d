// Scales the test screenshots the web README shows into web/docs/ (small PNGs), with Chromium
// itself as the image scaler: node tests/web/docshots.mjs (after tests/web/run.sh).
import { readFileSync, existsSync, mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { launchBrowser, ARTIFACTS, WEB_ROOT } from './harness.mjs';

// artifact -> [docs name, width in CSS px, crop height of the source in px (null: whole)];
// docs/teleop.png is an earlier full-page shot of the gamepad test, kept as it is
const SHOTS = {
  'experiment-trial': ['experiment-trial', 600, 860],
  'experiment-break': ['experiment-break', 760, 520],
  'experiments': ['experiments', 900, 1300],
  'experiment-report': ['experiment-report', 900, 1500],
  'run-ident-done': ['run-ident', 800, 1750],
};

const out = join(WEB_ROOT, 'docs');
mkdirSync(out, { recursive: true });
const browser = await launchBrowser();
try {
  const page = await browser.context.newPage();
  for (const [src, [name, width, crop]] of Object.entries(SHOTS)) {
    const file = join(ARTIFACTS, `${src}.png`);
    if (!existsSync(file)) { console.log(`docshots: no ${src}.png (run the tests first); skipped`); continue; }
    const data = readFileSync(file).toString('base64');
    await page.setContent(`<body style="margin:0;background:#0d1318"><div id="box" style="width:${width}px;overflow:hidden"><img id="img" src="data:image/png;base64,${data}" style="width:${width}px;display:block"></div></body>`);
    const { w, h } = await page.evaluate(() => new Promise((ok) => {
      const img = document.getElementById('img');
      const done = () => ok({ w: img.naturalWidth, h: img.naturalHeight });
      if (img.complete) done(); else img.onload = done;
    }));
    const scale = width / w;
    const height = Math.round(Math.min(h, crop || h) * scale);
    await page.evaluate((hh) => { document.getElementById('box').style.height = `${hh}px`; }, height);
    await page.setViewportSize({ width, height });
    await page.locator('#box').screenshot({ path: join(out, `${name}.png`) });
    console.log(`docshots: web/docs/${name}.png ${width}x${height}`);
  }
} finally {
  await browser.close();
}
