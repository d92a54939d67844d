// Copies the browser files the pages need from node_modules/ into vendor/ (git-ignored), so the
// served pages load nothing from a CDN. Run by `npm run vendor` after `npm ci`.
//
// Each package lands in a folder named with its version (vendor/three-0.187.0/, vendor/uplot-1.6.32/):
// the server sends files under such a folder as `immutable` with a one-year max-age
// (server/src/net/static_files.cpp), so a new version must be a new URL. The pages' import maps
// and js/scene.js name these folders; this script refuses to finish while one names a version
// that is not the installed one (a dependency bump must update them).
//
// three.js 0.187 ships no minified build on npm: its two modules are minified here with esbuild
// (a pinned devDependency), as three.module.min.js and three.core.min.js.
import { copyFileSync, mkdirSync, existsSync, readFileSync, writeFileSync, rmSync, readdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const modules = join(web, 'node_modules');
const vendor = join(web, 'vendor');

function fail(msg) {
  console.error(`vendor: ${msg}`);
  process.exit(1);
}

let esbuild;
try {
  esbuild = createRequire(join(web, 'package.json'))('esbuild');
} catch {
  fail('esbuild is not installed (it minifies three.js); run `npm ci` in web/ first');
}
const minify = (code) => esbuild.transformSync(code, { minify: true, format: 'esm', legalComments: 'inline' }).code;

// package -> files (relative to the package root) -> destination under vendor/<package>-<version>/,
// with an optional transform of the text
const files = {
  three: {
    'build/three.module.js': ['three.module.min.js',
      (s) => minify(s.replace(/(['"])\.\/three\.core\.js\1/g, '$1./three.core.min.js$1'))],
    'build/three.core.js': ['three.core.min.js', minify],
    'LICENSE': ['LICENSE'],
  },
  uplot: {
    'dist/uPlot.esm.js': ['uPlot.esm.js'],
    'dist/uPlot.min.css': ['uPlot.min.css'],
    'LICENSE': ['LICENSE'],
  },
};

rmSync(vendor, { recursive: true, force: true });
const versions = {};
for (const [pkg, map] of Object.entries(files)) {
  const root = join(modules, pkg);
  if (!existsSync(root)) fail(`${pkg} is not installed; run \`npm ci\` in web/ first`);
  versions[pkg] = JSON.parse(readFileSync(join(root, 'package.json'), 'utf8')).version;
  for (const [from, [to, transform]] of Object.entries(map)) {
    const dest = join(vendor, `${pkg}-${versions[pkg]}`, to);
    mkdirSync(dirname(dest), { recursive: true });
    if (transform) {
      const out = transform(readFileSync(join(root, from), 'utf8'));
      if (out.includes('./three.core.js')) fail(`${to} still imports the unminified three.core.js`);
      writeFileSync(dest, out);
    } else copyFileSync(join(root, from), dest);
  }
}

// every reference to vendor/<pkg>-<version>/ in the pages, their modules and the test fixtures
// must name the installed version
const stale = [];
const scan = (dir) => {
  if (!existsSync(dir)) return;
  for (const e of readdirSync(dir, { withFileTypes: true })) {
    if (e.isDirectory()) {
      if (e.name === 'js' || e.name === 'fixtures') scan(join(dir, e.name));
      continue;
    }
    if (!/\.(html|js|mjs|css)$/.test(e.name)) continue;
    const text = readFileSync(join(dir, e.name), 'utf8');
    for (const m of text.matchAll(/vendor\/([a-zA-Z]+)(-[0-9][^/'"]*)?\//g)) {
      if (!(m[1] in versions)) continue;
      if (m[2] !== `-${versions[m[1]]}`) stale.push(`${join(dir, e.name)}: ${m[0]} (installed: ${m[1]}-${versions[m[1]]})`);
    }
  }
};
scan(web);
scan(join(web, '..', 'tests', 'web'));
if (stale.length) fail('these references do not name the installed versions; update them:\n  ' + stale.join('\n  '));
console.log('vendor: ' + Object.entries(versions).map(([p, v]) => `${p}@${v}`).join(', ') +
  ' into web/vendor/ (three minified)');
