// Copies the browser files the pages need from node_modules/ into vendor/ (git-ignored), so the
// served pages load nothing from a CDN. Run by `npm run vendor` after `npm ci`.
import { copyFileSync, mkdirSync, existsSync, readFileSync, rmSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const modules = join(web, 'node_modules');
const vendor = join(web, 'vendor');

// package -> files (relative to the package root) -> destination under vendor/
const files = {
  three: {
    'build/three.module.js': 'three/three.module.js',
    'build/three.core.js': 'three/three.core.js',
    'LICENSE': 'three/LICENSE',
  },
  uplot: {
    'dist/uPlot.esm.js': 'uplot/uPlot.esm.js',
    'dist/uPlot.min.css': 'uplot/uPlot.min.css',
    'LICENSE': 'uplot/LICENSE',
  },
};

rmSync(vendor, { recursive: true, force: true });
const versions = {};
for (const [pkg, map] of Object.entries(files)) {
  const root = join(modules, pkg);
  if (!existsSync(root)) {
    console.error(`vendor: ${pkg} is not installed; run \`npm ci\` in web/ first`);
    process.exit(1);
  }
  versions[pkg] = JSON.parse(readFileSync(join(root, 'package.json'), 'utf8')).version;
  for (const [from, to] of Object.entries(map)) {
    const dest = join(vendor, to);
    mkdirSync(dirname(dest), { recursive: true });
    copyFileSync(join(root, from), dest);
  }
}
console.log('vendor: copied ' + Object.entries(versions).map(([p, v]) => `${p}@${v}`).join(', ') + ' into web/vendor/');
