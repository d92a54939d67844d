// Every documented /api/ operation asked of the real server (a fresh one on 127.0.0.1, port 0,
// a temporary data folder), with its success and its usual error answers (401, 404, 400, 405,
// 409), each body checked against api/openapi.yaml by the json() helper (tests/web/contract.mjs).
// The browser tests check what the pages see; this sweep reaches the operations they do not.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer, json, ADMIN_KEY } from './harness.mjs';
import { violations, exercised, operations } from './contract.mjs';

let server;
before(async () => { server = await startServer({ extraArgs: ['--workers', '0'] }); });
after(async () => { await server?.stop({ removeData: true }); });

test('every /api/ operation answers as api/openapi.yaml says, on success and on error', async () => {
  const u = (p) => `${server.url}${p}`;
  const key = ADMIN_KEY;
  const get = (p, init = {}) => json(u(p), init);
  const post = (p, body, init = {}) => json(u(p), { method: 'POST', body, ...init });

  for (const p of ['/api/health', '/api/openapi.yaml', '/api/run.schema.json', '/api/ws/frame.schema.json',
    '/api/ws/nothing.schema.json', '/api/vehicles', '/api/vehicles/no_such_vehicle', '/api/scenarios',
    '/api/scenarios/paper_marks_inboard', '/api/scenarios/no_such_scenario']) await get(p);
  const vehicles = await get('/api/vehicles');
  const vname = vehicles.body.vehicles?.[0]?.name ?? vehicles.body[0]?.name;
  if (vname) await get(`/api/vehicles/${vname}`);
  await json(u('/api/health'), { method: 'PUT' });  // 405

  // sessions: made, listed, read, refused, deleted
  const s = await post('/api/sessions', {});
  assert.equal(s.status, 201);
  await post('/api/sessions', { camera: 'sideways' });
  await post('/api/sessions', '{not json', { headers: { 'Content-Type': 'application/json' } });
  await get('/api/sessions');
  await get(`/api/sessions/${s.body.id}`);
  await get('/api/sessions/0000000000000000');
  await json(u(`/api/sessions/${s.body.id}`), { method: 'DELETE' });
  await json(u(`/api/sessions/${s.body.id}`), { method: 'DELETE', key: s.body.token });

  // runs and jobs: behind the admin key
  await get('/api/runs');
  await get('/api/runs', { key });
  await get('/api/runs?limit=-1', { key });
  for (const p of ['/api/runs/nope', '/api/runs/nope/samples.csv', '/api/runs/nope/inputs']) await get(p, { key });
  await get('/api/jobs', { key });
  await post('/api/jobs', { run_id: 'nope' }, { key });
  await post('/api/jobs', { run_id: 'nope', window: -1 }, { key });
  await get('/api/jobs/999999', { key });
  await json(u('/api/jobs/999999'), { method: 'DELETE', key });

  // an experiment, a participant, their trial
  const e = await post('/api/experiments', { name: 'sweep', instructions: 'follow the marks', trials: [{ scenario: 'paper_marks_inboard', duration: 5 }] }, { key });
  assert.equal(e.status, 201);
  await post('/api/experiments', { name: 'sweep' }, { key });
  await get('/api/experiments');
  await get('/api/experiments', { key });
  await get(`/api/experiments/${e.body.id}`, { key });
  await get('/api/experiments/999999', { key });
  const p = await post(`/api/experiments/${e.body.id}/participants`, { code: 'P01' }, { key });
  assert.equal(p.status, 201);
  await post(`/api/experiments/${e.body.id}/participants`, { code: 'P01' }, { key });  // duplicate
  await get(`/api/experiments/${e.body.id}/participants`, { key });
  await get(`/api/experiments/${e.body.id}/participants/P01`, { key });
  await get(`/api/experiments/${e.body.id}/participants/P99`, { key });
  await get(`/api/experiments/${e.body.id}/report`, { key });
  await get('/api/participant', { key: p.body.access_code });
  await get('/api/participant', { key: 'f'.repeat(64) });
  await post('/api/participant/trials/3/session', {}, { key: p.body.access_code });
  await post('/api/participant/trials/0/session', {}, { key: p.body.access_code });

  // batches
  await get('/api/batches', { key });
  await post('/api/batches', {}, { key });
  const b = await post('/api/batches', { scenario: 'paper_marks_inboard', operators: [{ K_P: [1, 1, 1] }] }, { key });
  await get('/api/batches/999999', { key });
  await get('/api/batches/999999/results', { key });
  await post('/api/batches/999999/cancel', {}, { key });
  if (b.status === 201 || b.status === 202) {
    await get(`/api/batches/${b.body.id}`, { key });
    await get(`/api/batches/${b.body.id}/results`, { key });
    await post(`/api/batches/${b.body.id}/cancel`, {}, { key });
  }

  assert.deepEqual(violations, [], 'every answer matches api/openapi.yaml');
  const missed = (await operations()).filter((op) => !exercised.has(op));
  assert.deepEqual(missed, [], 'every documented operation was asked');
});
