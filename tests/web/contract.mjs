// The contract held against what the real server says in the browser tests: every /api/
// response checked against api/openapi.yaml (its route, method and status documented, a JSON body
// valid against that response's schema) and every WebSocket message against api/ws/*.schema.json
// (a known type, the direction its schema names, a valid body). The document is first validated
// by @apidevtools/swagger-parser; the schemas compile with Ajv (OpenAPI 3.0 schemas are draft-04
// with `nullable`; the api/ JSON Schemas are 2020-12). A violation is printed when it happens,
// returned to the caller (harness.mjs puts page-seen ones into page.errors) and, at the end of
// the test file, makes the process exit non-zero with the list, so a drift fails the suite.
import { readFileSync, readdirSync, appendFileSync } from 'node:fs';
import { join, resolve, dirname, basename } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';

const here = dirname(fileURLToPath(import.meta.url));
export const ROOT_DIR = resolve(here, '..', '..');
export const OPENAPI_PATH = join(ROOT_DIR, 'api', 'openapi.yaml');
const require = createRequire(join(ROOT_DIR, 'web', 'package.json'));
const SwaggerParser = require('@apidevtools/swagger-parser');
const AjvDraft04 = require('ajv-draft-04');
const Ajv2020 = require('ajv/dist/2020');
const addFormats = require('ajv-formats');

// validates api/openapi.yaml; resolves to the dereferenced document, throws with every error
export async function validateOpenApi(path = OPENAPI_PATH) {
  return SwaggerParser.validate(path);
}

let contract = null;  // {routes, ajv, ws} once loaded

async function load() {
  if (contract) return contract;
  const api = await validateOpenApi();
  const routes = Object.entries(api.paths).map(([template, item]) => {
    const names = [];
    const src = template.split(/(\{[^}]+\})/).map((part) => {
      const m = part.match(/^\{([^}]+)\}$/);
      if (m) { names.push(m[1]); return '([^/]+)'; }
      return part.replace(/[.*+?^${}()|[\]\\]/g, '\\$&');
    }).join('');
    return { template, item, params: names.length, re: new RegExp(`^${src}$`) };
  });
  // a literal route beats a templated one (/api/run.schema.json before /api/ws/{message}...)
  routes.sort((a, b) => a.params - b.params);
  const ajv = new AjvDraft04({ strict: false, allErrors: true });
  addFormats(ajv);
  const ws = new Ajv2020({ strict: true, allErrors: true });
  addFormats(ws);
  const apiDir = join(ROOT_DIR, 'api');
  for (const f of readdirSync(apiDir).filter((n) => n.endsWith('.schema.json'))) ws.addSchema(JSON.parse(readFileSync(join(apiDir, f), 'utf8')));
  const messages = {};
  for (const f of readdirSync(join(apiDir, 'ws')).filter((n) => n.endsWith('.schema.json'))) {
    const schema = JSON.parse(readFileSync(join(apiDir, 'ws', f), 'utf8'));
    const direction = /^server -> client/.test(schema.description) ? 'received' : /^client -> server/.test(schema.description) ? 'sent' : null;
    messages[basename(f, '.schema.json')] = { validate: ws.compile(schema), direction };
  }
  contract = { routes, ajv, messages, compiled: new Map() };
  return contract;
}

export const violations = [];
export const checked = { http: 0, ws: 0 };  // how many responses and messages were checked
export const exercised = new Set();  // 'METHOD /template' of every documented operation answered

function record(text) {
  violations.push(text);
  console.error(`contract violation: ${text}`);
  if (process.env.ROVLAB_CONTRACT_LOG) appendFileSync(process.env.ROVLAB_CONTRACT_LOG, `${basename(process.argv[1] || '')}: ${text}\n`);
  return text;
}

const describeErrors = (errors) => (errors || []).slice(0, 6)
  .map((e) => `${e.instancePath || '/'} ${e.message}${e.params && Object.keys(e.params).length && !e.params.allowedValues ? ` ${JSON.stringify(e.params)}` : ''}`).join('; ');
const brief = (body) => { const s = typeof body === 'string' ? body : JSON.stringify(body); return s.length > 300 ? `${s.slice(0, 300)}…` : s; };

// checks one HTTP response of an /api/ route; returns the violation text or null.
// body: the parsed JSON (or the text when it is not JSON)
export async function checkHttp({ method, url, status, contentType = '', body }) {
  const { routes, ajv, compiled } = await load();
  const path = new URL(url).pathname;
  if (!path.startsWith('/api/')) return null;
  checked.http++;
  const m = method.toLowerCase();
  const where = `${method.toUpperCase()} ${path} → ${status}`;
  const route = routes.find((r) => r.re.test(path));
  if (!route) return record(`${where}: the route is not in api/openapi.yaml`);
  const op = route.item[m];
  if (!op) {
    // 405 for an undocumented method is the server's documented answer to every route
    if (status === 405) return null;
    return record(`${where}: ${route.template} documents no ${method.toUpperCase()}`);
  }
  exercised.add(`${method.toUpperCase()} ${route.template}`);
  const key = [String(status), `${String(status)[0]}XX`, 'default'].find((k) => op.responses[k]);
  if (!key) return record(`${where}: ${method.toUpperCase()} ${route.template} documents no ${status} response (documented: ${Object.keys(op.responses).join(', ')})`);
  const response = op.responses[key];
  const isJson = /application\/json/.test(contentType);
  if (!isJson) return null;
  const media = response.content && (response.content['application/json'] || response.content['*/*']);
  if (!media) {
    if (body === '' || body === null) return null;
    return record(`${where}: a JSON body where ${method.toUpperCase()} ${route.template} ${key} documents ${response.content ? Object.keys(response.content).join(', ') : 'no body'}: ${brief(body)}`);
  }
  if (!media.schema) return null;
  const id = `${m} ${route.template} ${key}`;
  if (!compiled.has(id)) compiled.set(id, ajv.compile(media.schema));
  const validate = compiled.get(id);
  if (validate(body)) return null;
  return record(`${where}: the body does not match ${method.toUpperCase()} ${route.template} ${key}: ${describeErrors(validate.errors)}; body ${brief(body)}`);
}

// checks one WebSocket text message; direction 'sent' (client -> server) or 'received'
// every documented operation as 'METHOD /template'
export async function operations() {
  const { routes } = await load();
  return routes.flatMap((r) => ['get', 'post', 'put', 'delete', 'patch'].filter((m) => r.item[m]).map((m) => `${m.toUpperCase()} ${r.template}`));
}

export async function checkWs(direction, payload, url = '') {
  const { messages } = await load();
  checked.ws++;
  const text = typeof payload === 'string' ? payload : Buffer.from(payload).toString('utf8');
  const where = `WebSocket ${direction} ${url ? new URL(url).pathname : ''}`.trim();
  let msg;
  try { msg = JSON.parse(text); } catch { return record(`${where}: not JSON: ${brief(text)}`); }
  const type = msg && typeof msg === 'object' ? msg.type : undefined;
  const schema = messages[type];
  if (!schema) return record(`${where}: no api/ws schema for type ${JSON.stringify(type)}: ${brief(msg)}`);
  if (schema.direction && schema.direction !== direction) return record(`${where}: "${type}" is a ${schema.direction === 'sent' ? 'client -> server' : 'server -> client'} message: ${brief(msg)}`);
  if (schema.validate(msg)) return null;
  return record(`${where}: "${type}" does not match api/ws/${type}.schema.json: ${describeErrors(schema.validate.errors)}; message ${brief(msg)}`);
}

// the file fails when any check failed, whether or not a test looked at the result
process.on('exit', () => {
  if (checked.http || checked.ws) console.log(`contract: ${checked.http} /api/ responses and ${checked.ws} WebSocket messages checked, ${violations.length} violation(s)`);
  if (!violations.length) return;
  console.error(`\n${violations.length} contract violation(s) in ${process.argv[1] || 'this file'}:\n${[...new Set(violations)].map((v) => `  ${v}`).join('\n')}`);
  process.exitCode = 1;
});
