#!/usr/bin/env bash
# End-to-end tests of the browser client: the real server (ROVLAB_BIN, default build/server/rovlab)
# driven through Debian's Chromium (/usr/bin/chromium) by playwright-core. Installs the pinned npm
# packages if needed (never a browser), vendors them into web/vendor/, runs node's test runner
# one file at a time, and exits non-zero when a test fails. Screenshots: tests/web/artifacts/.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
export ROVLAB_BIN=${ROVLAB_BIN:-build/server/rovlab}
[ -x "$ROVLAB_BIN" ] || { echo "tests/web: no server binary at $ROVLAB_BIN (build it, or set ROVLAB_BIN)" >&2; exit 1; }
command -v node >/dev/null || { echo "tests/web: node is not installed" >&2; exit 1; }
[ -x "${ROVLAB_CHROMIUM:-/usr/bin/chromium}" ] || { echo "tests/web: no Chromium at ${ROVLAB_CHROMIUM:-/usr/bin/chromium}" >&2; exit 1; }
if [ ! -d web/node_modules/playwright-core ] || [ ! -d web/node_modules/three ] || [ ! -d web/node_modules/uplot ] \
  || [ ! -d web/node_modules/esbuild ] || [ ! -d web/node_modules/@apidevtools/swagger-parser ] || [ ! -d web/node_modules/ajv-draft-04 ] || [ ! -d web/node_modules/ajv-formats ]; then
  (cd web && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund)
fi
(cd web && node scripts/vendor.mjs)
mkdir -p tests/web/artifacts
files=("$here"/*.test.mjs)
if [ $# -gt 0 ]; then files=("$@"); fi
# one file at a time: each starts its own server and browser, and the machine has two cores
major=$(node -p 'process.versions.node.split(".")[0]')
minor=$(node -p 'process.versions.node.split(".")[1]')
if [ "$major" -gt 20 ] || { [ "$major" -eq 20 ] && [ "$minor" -ge 10 ]; }; then
  exec node --test --test-concurrency=1 --test-reporter=spec "${files[@]}"
fi
rc=0
for f in "${files[@]}"; do node --test "$f" || rc=1; done
exit $rc
