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

async function request(method, path, { body, token, signal } = {}) {
  const headers = { Accept: 'application/json' };
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  if (token) headers.Authorization = `Bearer ${token}`;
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
};

// A sentence for the person in front of the screen, for an ApiError (or any error).
export function describeError(e) {
  if (!(e instanceof ApiError)) return String(e && e.message || e);
  if (e.code === 'network') return 'The rovlab server is not reachable. Check that it is running and that this computer is on the lab network.';
  const where = e.field ? ` (at ${e.field})` : '';
  return `${e.message}${where} [${e.code}, HTTP ${e.status}]`;
}
