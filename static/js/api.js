// The participant and experimenter API (docs/api.md), with retries that never lose an attempt.
//
// A lost connection (fetch rejects) or a 502/503/504 from a proxy is retried with growing pauses;
// the request body is built ONCE, so a retried placement carries the same client attempt id and
// the server answers with the first result ("replayed": true) instead of recording it twice.
// Any other error is an ApiError with the server's one error shape: {error: {code, message, detail}}.

const RETRY_STATUS = new Set([502, 503, 504]);

/** An error answer of the server (or a connection that never came back). */
export class ApiError extends Error {
  constructor(status, code, message, detail = {}) {
    super(message);
    this.name = 'ApiError';
    this.status = status;
    this.code = code;
    this.detail = detail;
  }
}

/** A fresh client attempt id (8-64 characters of A-Za-z0-9_-, as the server requires). */
export function newAttemptId() {
  const c = globalThis.crypto;
  if (c && typeof c.randomUUID === 'function') return c.randomUUID();
  const bytes = new Uint8Array(16);
  if (c && typeof c.getRandomValues === 'function') c.getRandomValues(bytes);
  else for (let i = 0; i < bytes.length; i++) bytes[i] = Math.floor(Math.random() * 256);
  return Array.from(bytes, (b) => b.toString(16).padStart(2, '0')).join('');
}

const defaultSleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

export class Api {
  /**
   * @param {object} options
   * @param {string} [options.base] URL prefix ('' = same origin)
   * @param {Function} [options.fetch] fetch implementation (tests pass a fake)
   * @param {Function} [options.sleep] ms -> Promise (tests pass an instant one)
   * @param {number[]} [options.backoff] pauses between tries, ms; the last repeats until maxWaitMs is spent
   * @param {number} [options.maxWaitMs] give up after this much waiting in total
   * @param {Function} [options.onRetry] called with (tryNumber, error) before each pause: show "reconnecting"
   * @param {Function} [options.onRecovered] called once a retried request got through
   * @param {string} [options.adminToken] bearer token for the experimenter endpoints
   */
  constructor(options = {}) {
    this.base = options.base || '';
    this.fetch = options.fetch || ((...a) => globalThis.fetch(...a));
    this.sleep = options.sleep || defaultSleep;
    this.backoff = options.backoff || [500, 1000, 2000, 4000, 8000];
    this.maxWaitMs = options.maxWaitMs ?? 5 * 60 * 1000;
    this.onRetry = options.onRetry || (() => {});
    this.onRecovered = options.onRecovered || (() => {});
    this.adminToken = options.adminToken || null;
  }

  /** One request with retries on lost connections; resolves to the decoded JSON (or text for CSV). */
  async request(method, path, body = undefined, { retry = true, admin = false, raw = false } = {}) {
    const headers = { Accept: 'application/json' };
    const init = { method, headers, cache: 'no-store' };
    if (body !== undefined) {
      headers['Content-Type'] = 'application/json';
      init.body = JSON.stringify(body); // built once: every retry sends the same bytes (same attempt id)
    }
    if (admin && this.adminToken) headers.Authorization = `Bearer ${this.adminToken}`;
    let waited = 0;
    for (let tryNumber = 1; ; tryNumber++) {
      let response = null;
      let failure = null;
      try {
        response = await this.fetch(this.base + path, init);
      } catch (err) {
        failure = new ApiError(0, 'connection_lost', 'The connection to the server was lost.', { cause: String(err) });
      }
      let pause = null;
      if (response && response.status === 429) {
        const retryAfter = await errorOf(response);
        failure = retryAfter;
        pause = Math.max(100, Number(retryAfter.detail?.retry_after_ms) || 1000);
      } else if (response && RETRY_STATUS.has(response.status)) {
        failure = await errorOf(response);
      } else if (response) {
        if (tryNumber > 1) this.onRecovered();
        if (!response.ok) throw await errorOf(response);
        if (raw) return response.text();
        return response.status === 204 ? null : response.json();
      }
      if (!retry) throw failure;
      if (pause === null) pause = this.backoff[Math.min(tryNumber - 1, this.backoff.length - 1)];
      if (waited + pause > this.maxWaitMs) throw failure;
      this.onRetry(tryNumber, failure);
      await this.sleep(pause);
      waited += pause;
    }
  }

  // ---- participant ------------------------------------------------------------------------

  experiment() {
    return this.request('GET', '/api/experiment');
  }

  createSession(params, client, kind = 'live') {
    return this.request('POST', '/api/sessions', { params, client, kind });
  }

  resume(token, client) {
    return this.request('POST', `/api/sessions/${encodeURIComponent(token)}/resume`, { client });
  }

  state(token) {
    return this.request('GET', `/api/sessions/${encodeURIComponent(token)}`);
  }

  consent(token, agree) {
    return this.request('POST', `/api/sessions/${encodeURIComponent(token)}/consent`, { agree });
  }

  instructionsRead(token) {
    return this.request('POST', `/api/sessions/${encodeURIComponent(token)}/instructions`, {});
  }

  /**
   * Send a placement: {trial_index, level_id, tool, x, y, client_time_ms, attempt_id}. Retried with
   * the same attempt id until the server answers, so a flaky connection never loses or doubles it.
   */
  place(token, placement) {
    return this.request('POST', `/api/sessions/${encodeURIComponent(token)}/placements`, placement);
  }

  next(token, trialIndex) {
    return this.request('POST', `/api/sessions/${encodeURIComponent(token)}/next`, { trial_index: trialIndex });
  }

  /** One of this session's attempts with its run, re-simulated by the server (shown again after a reload). */
  attemptResult(token, trialIndex, attemptNum) {
    return this.request('GET', `/api/sessions/${encodeURIComponent(token)}/trials/${trialIndex}/attempts/${attemptNum}`,
      undefined, { retry: false });
  }

  events(token, events) {
    return this.request('POST', `/api/sessions/${encodeURIComponent(token)}/events`, { events });
  }

  // ---- experimenter -----------------------------------------------------------------------

  adminSessions() {
    return this.request('GET', '/api/admin/sessions', undefined, { admin: true, retry: false });
  }

  adminSession(sessionId) {
    return this.request('GET', `/api/admin/sessions/${encodeURIComponent(sessionId)}`, undefined, { admin: true, retry: false });
  }

  adminStats(includeTest = false) {
    return this.request('GET', `/api/admin/stats${includeTest ? '?include_test=true' : ''}`, undefined, { admin: true, retry: false });
  }

  adminExport(name) {
    return this.request('GET', `/api/admin/export/${name}`, undefined, { admin: true, retry: false, raw: true });
  }
}

async function errorOf(response) {
  let data = null;
  try {
    data = await response.json();
  } catch {
    data = null;
  }
  const e = data && typeof data === 'object' && data.error ? data.error : null;
  if (e) return new ApiError(response.status, e.code || 'error', e.message || `HTTP ${response.status}`, e.detail || {});
  return new ApiError(response.status, 'http_error', `The server answered ${response.status}.`, {});
}
