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

  // an online study (issue 15): the public face, enrolment, the participant's steps, the
  // monitor, enrolment closed, deletion and withdrawal, the audit log and the export
  const st = await post('/api/experiments', {
    name: 'study sweep', instructions: 'follow the pacer', consent: 'I agree.', consent_version: 'v1',
    trials: [{ scenario: 'paper_marks_inboard', duration: 5 }],
    study: {
      enrolment: { quota: 5 }, completion_code: 'DONE',
      comprehension: { question: 'What do you follow?', choices: ['marks', 'pacer'], answer: 1 },
      questionnaires: [{ id: 'demo', kind: 'demographics', when: 'before_trials' }],
    },
  }, { key });
  assert.equal(st.status, 201, JSON.stringify(st.body));
  await post('/api/experiments', { name: 'bad study', instructions: 'x', trials: [{ scenario: 'paper_marks_inboard' }], study: { order: 'sideways' } }, { key });
  const sid = st.body.id;
  await get(`/api/studies/${sid}`);
  await get(`/api/studies/${e.body.id}`);  // no enrolment: 404
  const en = await post(`/api/studies/${sid}/enrol`, { params: { PROLIFIC_PID: 'sweepA' } });
  assert.equal(en.status, 201);
  await post(`/api/studies/${sid}/enrol`, { params: { PROLIFIC_PID: 'sweepA' } });  // rejoin: 200
  await post(`/api/studies/${sid}/enrol`, { params: { PROLIFIC_PID: 'not valid!' } });  // 400
  const pk = { key: en.body.access_code };
  await get('/api/participant/ping', pk);
  await get('/api/participant/ping');  // 401
  await post('/api/participant/prechecks', { passed: true, checks: { webgl: { ok: true, value: true }, input: { ok: true, value: ['keyboard'] } }, user_agent: 'sweep' }, pk);
  await post('/api/participant/prechecks', { passed: 'yes' }, pk);  // 400
  await post('/api/participant/consent', { version: 'v0', text_sha256: '0'.repeat(64) }, pk);  // 409 consent_changed
  const { createHash } = await import('node:crypto');
  await post('/api/participant/consent', { version: 'v1', text_sha256: createHash('sha256').update('I agree.').digest('hex') }, pk);
  await post('/api/participant/comprehension', { answer: 0 }, pk);
  await post('/api/participant/comprehension', { answer: 'one' }, pk);  // 400
  await post('/api/participant/questionnaires/demo', { trial_index: null, answers: { age: 'nine' } }, pk);  // 400 /answers/age
  await post('/api/participant/questionnaires/demo', { trial_index: null, answers: { age: '25-34', gender: 'prefer not to say', handedness: 'right', gaming: 2, rov_experience: 'none' } }, pk);
  await post('/api/participant/questionnaires/demo', { trial_index: null, answers: { age: '25-34', gender: 'prefer not to say', handedness: 'right', gaming: 2, rov_experience: 'none' } }, pk);  // 409
  await get(`/api/experiments/${sid}/monitor`, { key });
  await get('/api/experiments/999999/monitor', { key });
  await json(u(`/api/experiments/${sid}/study`), { method: 'PATCH', key, body: { open: false } });
  await json(u(`/api/experiments/${sid}/study`), { method: 'PATCH', key, body: { quota: -3 } });  // 400
  await post(`/api/studies/${sid}/enrol`, { params: { PROLIFIC_PID: 'sweepB' } });  // 409 enrolment_closed
  await get(`/api/experiments/${sid}/export`, { key });
  await get('/api/experiments/999999/export', { key });
  await json(u(`/api/experiments/${e.body.id}/participants/P01`), { method: 'DELETE', key });
  await json(u(`/api/experiments/${e.body.id}/participants/P99`), { method: 'DELETE', key });  // 404
  await json(u('/api/runs/nope'), { method: 'DELETE', key });  // 404
  await post('/api/participant/withdraw', {}, pk);
  await post('/api/participant/withdraw', {}, pk);  // the code no longer works: 403
  await get('/api/audit', { key });
  await get('/api/audit?limit=-1', { key });
  await json(u(`/api/experiments/${sid}`), { method: 'DELETE', key });
  await json(u(`/api/experiments/${sid}`), { method: 'DELETE', key });  // 404 now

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
