import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Paradata, clientInfo } from '../js/paradata.js';

test('client info reads the browser facts the server records', () => {
  const win = {
    navigator: { userAgent: 'UA', language: 'de-CH' },
    screen: { width: 1920, height: 1080 },
    innerWidth: 1200,
    innerHeight: 800,
    devicePixelRatio: 2,
  };
  const info = clientInfo(win);
  assert.deepEqual({ ...info, timezone: null }, {
    user_agent: 'UA', screen_width: 1920, screen_height: 1080, window_width: 1200, window_height: 800,
    device_pixel_ratio: 2, language: 'de-CH', timezone: null,
  });
  assert.equal(typeof info.timezone, 'string');
});

test('events carry the client clock and the level time; failed sends are kept for the next flush', async () => {
  const sent = [];
  let fail = true;
  const p = new Paradata({
    send: async (events) => { if (fail) throw new Error('offline'); sent.push(...events); },
    levelTime: () => 1234.4,
    now: () => 42,
  });
  p.record('blur');
  p.record('visibility', { state: 'hidden' });
  await p.flush();
  assert.equal(p.queue.length, 2, 'kept after a failed send');
  fail = false;
  await p.flush();
  assert.deepEqual(sent, [
    { type: 'blur', client_time_ms: 42, data: {}, level_time_ms: 1234 },
    { type: 'visibility', client_time_ms: 42, data: { state: 'hidden' }, level_time_ms: 1234 },
  ]);
  assert.equal(p.queue.length, 0);
});

test('batches hold at most 100 events; the beacon drains everything on page hide', async () => {
  const batches = [];
  const p = new Paradata({ send: async (e) => batches.push(e.length), beacon: (e) => { batches.push(-e.length); return true; } });
  for (let i = 0; i < 250; i++) p.record('focus');
  await p.flush();
  assert.deepEqual(batches, [100]);
  p.flushNow();
  assert.deepEqual(batches, [100, -100, -50]);
  assert.equal(p.queue.length, 0);
  p.record('focus');
  assert.equal('level_time_ms' in p.queue[0], false, 'no level running: no level time');
});
