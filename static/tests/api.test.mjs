import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Api, ApiError, newAttemptId } from '../js/api.js';

const json = (status, body) => ({ ok: status >= 200 && status < 300, status, json: async () => body, text: async () => JSON.stringify(body) });

function fakeServer(script) {
  const calls = [];
  const fetch = async (url, init) => {
    calls.push({ url, init });
    const step = script[Math.min(calls.length - 1, script.length - 1)];
    if (step === 'down') throw new TypeError('Failed to fetch');
    return step;
  };
  return { calls, fetch };
}

const instant = { sleep: async () => {}, backoff: [1, 2, 4] };

test('attempt ids are unique and in the alphabet the server accepts', () => {
  const ids = new Set(Array.from({ length: 200 }, newAttemptId));
  assert.equal(ids.size, 200);
  for (const id of ids) assert.match(id, /^[A-Za-z0-9_-]{8,64}$/);
});

test('a lost connection is retried with the very same placement (same attempt id)', async () => {
  const answer = { attempt: { attempt_num: 0 }, replayed: true };
  const srv = fakeServer(['down', 'down', json(503, {}), json(200, answer)]);
  const retries = [];
  let recovered = 0;
  const api = new Api({ fetch: srv.fetch, ...instant, onRetry: (n) => retries.push(n), onRecovered: () => { recovered += 1; } });
  const placement = { trial_index: 1, level_id: 'L', tool: 'obj1', x: 1, y: 2, client_time_ms: 3, attempt_id: newAttemptId() };
  const got = await api.place('tok', placement);
  assert.deepEqual(got, answer);
  assert.equal(srv.calls.length, 4);
  assert.deepEqual(retries, [1, 2, 3]);
  assert.equal(recovered, 1);
  const bodies = srv.calls.map((c) => c.init.body);
  assert.ok(bodies.every((b) => b === bodies[0]), 'every try sends the same bytes');
  assert.equal(JSON.parse(bodies[0]).attempt_id, placement.attempt_id);
  assert.equal(srv.calls[0].url, '/api/sessions/tok/placements');
  assert.equal(srv.calls[0].init.method, 'POST');
});

test('the server error shape becomes an ApiError with code, message and detail', async () => {
  const srv = fakeServer([json(409, { error: { code: 'too_early', message: '83 s left', detail: { remaining_ms: 83000 } } })]);
  const api = new Api({ fetch: srv.fetch, ...instant });
  await assert.rejects(api.next('tok', 1), (err) => {
    assert.ok(err instanceof ApiError);
    assert.equal(err.status, 409);
    assert.equal(err.code, 'too_early');
    assert.equal(err.detail.remaining_ms, 83000);
    return true;
  });
  assert.equal(srv.calls.length, 1, 'a refusal is not retried');
});

test('a non-JSON error answer still gives a readable error', async () => {
  const srv = fakeServer([{ ok: false, status: 500, json: async () => { throw new SyntaxError('x'); } }]);
  const api = new Api({ fetch: srv.fetch, ...instant });
  await assert.rejects(api.state('tok'), (err) => err.code === 'http_error' && /500/.test(err.message));
});

test('rate limiting waits as long as the server asks, then retries', async () => {
  const waits = [];
  const srv = fakeServer([json(429, { error: { code: 'rate_limited', message: 'slow down', detail: { retry_after_ms: 750 } } }), json(200, { ok: 1 })]);
  const api = new Api({ fetch: srv.fetch, sleep: async (ms) => { waits.push(ms); }, backoff: [1] });
  assert.deepEqual(await api.place('tok', { attempt_id: 'abcdefgh' }), { ok: 1 });
  assert.deepEqual(waits, [750]);
});

test('it gives up after maxWaitMs with a connection_lost error', async () => {
  const srv = fakeServer(['down']);
  const api = new Api({ fetch: srv.fetch, sleep: async () => {}, backoff: [100], maxWaitMs: 350 });
  await assert.rejects(api.state('tok'), (err) => err.code === 'connection_lost');
  assert.equal(srv.calls.length, 4, 'three pauses of 100 ms fit in 350 ms');
});

test('experimenter requests carry the bearer token; participant requests do not', async () => {
  const srv = fakeServer([json(200, [])]);
  const api = new Api({ fetch: srv.fetch, ...instant, adminToken: 's3cret-token-value' });
  await api.adminSessions();
  await api.experiment();
  assert.equal(srv.calls[0].init.headers.Authorization, 'Bearer s3cret-token-value');
  assert.equal(srv.calls[1].init.headers.Authorization, undefined);
  assert.equal(srv.calls[0].url, '/api/admin/sessions');
});

test('tokens are escaped into the path', async () => {
  const srv = fakeServer([json(200, {})]);
  const api = new Api({ fetch: srv.fetch, ...instant });
  await api.consent('a/b?c', true);
  assert.equal(srv.calls[0].url, '/api/sessions/a%2Fb%3Fc/consent');
  assert.deepEqual(JSON.parse(srv.calls[0].init.body), { agree: true });
});
