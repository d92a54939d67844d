// api/openapi.yaml checked by an OpenAPI validator (@apidevtools/swagger-parser, pinned in
// web/package.json): the document must be valid OpenAPI 3.0.3, so code generators, Swagger UI
// and the response checks of the browser tests (tests/web/contract.mjs) can read it. Needs no
// server. Run alone: node --test tests/web/openapi.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { createRequire } from 'node:module';
import { ROOT_DIR, OPENAPI_PATH, validateOpenApi, checkHttp, checkWs, violations } from './contract.mjs';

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
      // (null inside an enum is how OpenAPI 3.0 lets a nullable enum take null: not a lost key)
      if (v === null && !(Array.isArray(o) && at.endsWith('/enum'))) nulls.push(`${at}/${k}`);
      walk(v, `${at}/${k}`);
    }
  };
  walk(doc, '#');
  assert.deepEqual(nulls, []);
});

// the checks the browser tests run on every response and message can fail: a drifted body, an
// undocumented route or status and a malformed message are each reported (and then forgotten,
// so this file still passes)
test('the response and message checks report a drift', async () => {
  const err = (code) => ({ error: { code, message: 'm' } });
  assert.equal(await checkHttp({ method: 'GET', url: 'http://h/api/runs/x', status: 404, contentType: 'application/json', body: err('not_found') }), null);
  assert.match(await checkHttp({ method: 'GET', url: 'http://h/api/runs/x', status: 404, contentType: 'application/json', body: err('no_such_code') }), /error\/code must be equal to one of the allowed values/);
  assert.match(await checkHttp({ method: 'GET', url: 'http://h/api/jobs/1', status: 200, contentType: 'application/json', body: { id: 1 } }), /must have required property 'kind'/);
  assert.match(await checkHttp({ method: 'GET', url: 'http://h/api/nowhere', status: 200, contentType: 'application/json', body: {} }), /not in api\/openapi.yaml/);
  assert.match(await checkHttp({ method: 'GET', url: 'http://h/api/health', status: 418, contentType: 'application/json', body: {} }), /documents no 418/);
  assert.equal(await checkWs('sent', JSON.stringify({ type: 'stop' })), null);
  assert.match(await checkWs('received', JSON.stringify({ type: 'stop' })), /client -> server message/);
  assert.match(await checkWs('sent', JSON.stringify({ type: 'ping' })), /ping.schema.json/);
  assert.match(await checkWs('received', 'not json'), /not JSON/);
  assert.match(await checkWs('received', JSON.stringify({ type: 'nonsense' })), /no api\/ws schema/);
  violations.length = 0;
});
