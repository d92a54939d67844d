// REST client for the routes of api/PROTOCOL.md. Every failure becomes an ApiError carrying the
// server's error document ({"error": {"code", "message", "field"}}) or, when the server could
// not be reached at all, the code "network" — so pages can say what happened and what to do.

export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.name = 'ApiError';
    this.status = status;  // HTTP status, 0 when there was no answer
    this.code = code;      // stable code from the error document, or "network" / "bad_response"
    this.field = field || null;
  }
}

// The credential sent as `Authorization: Bearer …` when a call names none: the page's own (a
// participant's access code, the session token a free-play run page was opened with) or else the
// experimenter's admin key, kept in sessionStorage (this tab only, gone when it closes).
const ADMIN_KEY = 'rovlab.adminKey';
let pageToken = null;
export const credentials = {
  get admin() { try { return sessionStorage.getItem(ADMIN_KEY) || ''; } catch { return ''; } },
  set admin(v) { try { if (v) sessionStorage.setItem(ADMIN_KEY, v); else sessionStorage.removeItem(ADMIN_KEY); } catch { /* storage off: the key lasts this page */ } },
  usePageToken(t) { pageToken = t || null; },
  get current() { return pageToken || this.admin || ''; },
};

// a call that must carry no credential at all (the public study link)
const NO_TOKEN = Symbol('no token');

function authHeaders(token) {
  if (token === NO_TOKEN) return {};
  const t = token || credentials.current;
  return t ? { Authorization: `Bearer ${t}` } : {};
}

async function request(method, path, { body, token, signal } = {}) {
  const headers = { Accept: 'application/json', ...authHeaders(token) };
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  let res;
  try {
    res = await fetch(path, {
      method, headers, signal, cache: 'no-store',
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (e) {
    if (e.name === 'AbortError') throw e;
    throw new ApiError(0, 'network', 'The server could not be reached.', null);
  }
  const text = await res.text();
  let doc = null;
  if (text) {
    try { doc = JSON.parse(text); } catch { doc = null; }
  }
  if (!res.ok) {
    const err = doc && doc.error;
    if (err && typeof err.code === 'string') throw new ApiError(res.status, err.code, err.message || err.code, err.field);
    throw new ApiError(res.status, 'bad_response', `The server answered ${res.status} ${res.statusText} without an error document.`, null);
  }
  if (text && doc === null) throw new ApiError(res.status, 'bad_response', 'The server sent a response that is not JSON.', null);
  return doc;
}

function query(params) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(params || {})) if (v !== undefined && v !== null && v !== '') q.set(k, String(v));
  const s = q.toString();
  return s ? `?${s}` : '';
}

// a GET that saves the answer as a file: plain links cannot carry the Authorization header
export async function download(path, filename) {
  let res;
  try {
    res = await fetch(path, { headers: authHeaders(), cache: 'no-store' });
  } catch {
    throw new ApiError(0, 'network', 'The server could not be reached.', null);
  }
  if (!res.ok) {
    let doc = null;
    try { doc = await res.json(); } catch { doc = null; }
    const err = doc && doc.error;
    throw new ApiError(res.status, err?.code || 'bad_response', err?.message || `The server answered ${res.status}.`, err?.field);
  }
  const url = URL.createObjectURL(await res.blob());
  const a = Object.assign(document.createElement('a'), { href: url, download: filename });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

export const api = {
  health: (o) => request('GET', '/api/health', o),
  scenarios: (o) => request('GET', '/api/scenarios', o),
  scenario: (name, o) => request('GET', `/api/scenarios/${encodeURIComponent(name)}`, o),
  createSession: (body, o) => request('POST', '/api/sessions', { ...o, body }),
  session: (id, o) => request('GET', `/api/sessions/${encodeURIComponent(id)}`, o),
  abortSession: (id, token, o) => request('DELETE', `/api/sessions/${encodeURIComponent(id)}`, { ...o, token }),
  runs: (params, o) => request('GET', `/api/runs${query(params)}`, o),
  run: (id, o) => request('GET', `/api/runs/${encodeURIComponent(id)}`, o),
  runInputs: (id, o) => request('GET', `/api/runs/${encodeURIComponent(id)}/inputs`, o),
  samplesCsvUrl: (id) => `/api/runs/${encodeURIComponent(id)}/samples.csv`,
  runJsonUrl: (id) => `/api/runs/${encodeURIComponent(id)}`,
  runsUrl: (params) => `/api/runs${query(params)}`,
  // experiments (admin key)
  experiments: (o) => request('GET', '/api/experiments', o),
  experiment: (id, o) => request('GET', `/api/experiments/${encodeURIComponent(id)}`, o),
  createExperiment: (body, o) => request('POST', '/api/experiments', { ...o, body }),
  addParticipant: (id, code, o) => request('POST', `/api/experiments/${encodeURIComponent(id)}/participants`, { ...o, body: { code } }),
  participantOf: (id, code, o) => request('GET', `/api/experiments/${encodeURIComponent(id)}/participants/${encodeURIComponent(code)}`, o),
  participants: (id, o) => request('GET', `/api/experiments/${encodeURIComponent(id)}/participants`, o),
  report: (id, o) => request('GET', `/api/experiments/${encodeURIComponent(id)}/report`, o),
  reportUrl: (id, format) => `/api/experiments/${encodeURIComponent(id)}/report${format ? `?format=${format}` : ''}`,
  // online studies (issue 15), the experimenter's side (admin key)
  patchStudy: (id, body, o) => request('PATCH', `/api/experiments/${encodeURIComponent(id)}/study`, { ...o, body }),
  monitor: (id, o) => request('GET', `/api/experiments/${encodeURIComponent(id)}/monitor`, o),
  deleteParticipant: (id, code, o) => request('DELETE', `/api/experiments/${encodeURIComponent(id)}/participants/${encodeURIComponent(code)}`, o),
  deleteRun: (id, o) => request('DELETE', `/api/runs/${encodeURIComponent(id)}`, o),
  deleteExperiment: (id, o) => request('DELETE', `/api/experiments/${encodeURIComponent(id)}`, o),
  exportUrl: (id) => `/api/experiments/${encodeURIComponent(id)}/export`,
  audit: (params, o) => request('GET', `/api/audit${query(params)}`, o),
  // the public link: the study's face and enrolment (no credential)
  study: (id, o) => request('GET', `/api/studies/${encodeURIComponent(id)}`, { ...o, token: NO_TOKEN }),
  enrol: (id, params, o) => request('POST', `/api/studies/${encodeURIComponent(id)}/enrol`, { ...o, token: NO_TOKEN, body: { params } }),
  // a participant (the access code as the token)
  participant: (o) => request('GET', '/api/participant', o),
  trialSession: (index, o) => request('POST', `/api/participant/trials/${encodeURIComponent(index)}/session`, { ...o, body: {} }),
  ping: (o) => request('GET', '/api/participant/ping', o),
  prechecks: (body, o) => request('POST', '/api/participant/prechecks', { ...o, body }),
  consent: (body, o) => request('POST', '/api/participant/consent', { ...o, body }),
  comprehension: (answer, o) => request('POST', '/api/participant/comprehension', { ...o, body: { answer } }),
  answer: (qid, body, o) => request('POST', `/api/participant/questionnaires/${encodeURIComponent(qid)}`, { ...o, body }),
  withdraw: (o) => request('POST', '/api/participant/withdraw', { ...o, body: {} }),
};

// A sentence for the person in front of the screen, for an ApiError (or any error).
export function describeError(e) {
  if (!(e instanceof ApiError)) return String(e && e.message || e);
  if (e.code === 'network') return 'The rovlab server is not reachable. Check that it is running and that this computer is on the lab network.';
  if (e.code === 'unauthorized') return `This needs the experimenter's admin key: enter it in the “Admin key” box (it is printed when the server starts for the first time). [${e.message}]`;
  if (e.code === 'forbidden') return `The server refused the credential this page sent (a wrong admin key, or a link that is not for this). Check the admin key or ask for a new link. [${e.message}]`;
  const where = e.field ? ` (at ${e.field})` : '';
  return `${e.message}${where} [${e.code}, HTTP ${e.status}]`;
}
