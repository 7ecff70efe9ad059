import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Player, duration, posesAt, settledAt } from '../js/player.js';

const traj = {
  fps: 10,
  times: [0, 0.1, 0.2],
  bodies: { Ball: [0, 100, 0, 10, 90, 0.5, 30, 70, 1.0], PLACED: [5, 5, 0, 5, 4, 0, 5, 3, 0] },
};

test('poses at recorded frames are the recorded poses', () => {
  assert.deepEqual(posesAt(traj, 0).Ball, [0, 100, 0]);
  assert.deepEqual(posesAt(traj, 0.2).Ball, [30, 70, 1]);
  assert.equal(duration(traj), 0.2);
});

test('poses between frames are interpolated linearly', () => {
  const p = posesAt(traj, 0.15).Ball;
  assert.ok(Math.abs(p[0] - 20) < 1e-9 && Math.abs(p[1] - 80) < 1e-9 && Math.abs(p[2] - 0.75) < 1e-9);
  const q = posesAt(traj, 0.025).PLACED;
  assert.ok(Math.abs(q[1] - 4.75) < 1e-9);
});

test('times outside the recording are clamped', () => {
  assert.deepEqual(posesAt(traj, -1).Ball, [0, 100, 0]);
  assert.deepEqual(posesAt(traj, 99).Ball, [30, 70, 1]);
  assert.deepEqual(posesAt({ times: [], bodies: {} }, 1), {});
});

test('a truncated track leaves that body out instead of drawing garbage', () => {
  const bad = { times: [0, 0.1], bodies: { A: [1, 2, 3], B: [1, 2, 3, 4, 5, 6] } };
  assert.deepEqual(Object.keys(posesAt(bad, 0.05)), ['B']);
});

test('the player draws one frame per display refresh and ends after the last frame', () => {
  let now = 0;
  const queue = [];
  const seen = [];
  let ended = 0;
  const player = new Player(traj, {
    onFrame: (poses, t) => seen.push(t),
    onEnd: () => { ended += 1; },
    clock: () => now,
    schedule: (f) => { queue.push(f); return queue.length; },
    cancel: () => {},
  });
  player.play();
  // a 60 Hz display: 16.7 ms per refresh, 0.2 s of game time = 12 refreshes (+ the first frame)
  while (queue.length) {
    now += 1000 / 60;
    queue.shift()();
  }
  assert.equal(ended, 1);
  assert.equal(seen[0], 0);
  assert.equal(seen[seen.length - 1], 0.2);
  assert.ok(seen.length >= 13 && seen.length <= 14, `frames: ${seen.length}`);
  for (let i = 1; i < seen.length; i++) assert.ok(seen[i] > seen[i - 1]);
});

test('stop() ends playback without calling onEnd', () => {
  let ended = false;
  const queue = [];
  const player = new Player(traj, { onFrame: () => {}, onEnd: () => { ended = true; }, clock: () => 0, schedule: (f) => queue.push(f), cancel: () => {} });
  player.play();
  player.stop();
  while (queue.length) queue.shift()();
  assert.equal(ended, false);
  assert.equal(player.playing, false);
});

test('a run has settled once no body moves any more until the end', () => {
  const times = [0, 0.1, 0.2, 0.3, 0.4, 0.5];
  const moving = { times, bodies: { A: [0, 10, 0, 0, 8, 0, 0, 6, 0, 0, 5, 0, 0, 5, 0, 0, 5, 0], B: Array(18).fill(1) } };
  assert.equal(settledAt(moving), 0.3);
  const wobble = { times, bodies: { A: [0, 5, 0, 0, 5, 0, 0, 5, 0, 0, 5, 0, 0, 5, 0.2, 0, 5, 0] } };
  assert.equal(settledAt(wobble), 0.5, 'a rotation late in the run counts');
  const still = { times, bodies: { A: Array(18).fill(2) } };
  assert.equal(settledAt(still), 0.1);
});

test('endAt stops the playback early and still calls onEnd', () => {
  let now = 0;
  let ended = 0;
  let last = null;
  const traj = { times: [0, 1, 2, 3], bodies: { A: [0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0] } };
  const queue = [];
  const p = new Player(traj, { onFrame: (poses, t) => { last = t; }, onEnd: () => { ended += 1; }, endAt: 1.5,
    clock: () => now, schedule: (f) => queue.push(f), cancel: () => {} });
  p.play();
  while (queue.length) { now += 100; queue.shift()(); }
  assert.equal(ended, 1);
  assert.equal(last, 1.5);
});
