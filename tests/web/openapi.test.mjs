// api/openapi.yaml checked by an OpenAPI validator (@apidevtools/swagger-parser, pinned in
// web/package.json): the document must be valid OpenAPI 3.0.3, so code generators, Swagger UI
// and the response checks of the browser tests (tests/web/contract.mjs) can read it. Needs no
// server. Run alone: node --test tests/web/openapi.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { createRequire } from 'node:module';
import { ROOT_DIR, OPENAPI_PATH, validateOpenApi } from './contract.mjs';

const require = createRequire(join(ROOT_DIR, 'web', 'package.json'));
const yaml = require('js-yaml');

test('api/openapi.yaml is valid OpenAPI 3.0.3 (swagger-parser)', async () => {
  const api = await validateOpenApi();  // throws with every error the validator found
  assert.equal(api.openapi, '3.0.3');
  assert.ok(Object.keys(api.paths).length > 20, 'the document lists the routes');
});

// a YAML flow mapping whose unquoted text holds a comma ({description: a, b}) silently makes
// "b" a key with a null value; where the validator cannot see it (free-form objects), this can
test('api/openapi.yaml has no key without a value (a comma in an unquoted flow-mapping text)', () => {
  const doc = yaml.load(readFileSync(OPENAPI_PATH, 'utf8'));
  const nulls = [];
  const walk = (o, at) => {
    if (!o || typeof o !== 'object') return;
    for (const [k, v] of Object.entries(o)) {
      if (v === null) nulls.push(`${at}/${k}`);
      walk(v, `${at}/${k}`);
    }
  };
  walk(doc, '#');
  assert.deepEqual(nulls, []);
});
