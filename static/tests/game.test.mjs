import { test } from 'node:test';
import assert from 'node:assert/strict';
import { chooseLayout, formatRemaining, toolExtent } from '../js/game.js';

test('remaining time is shown as m:ss, rounded up', () => {
  assert.equal(formatRemaining(120000), '2:00');
  assert.equal(formatRemaining(119001), '2:00');
  assert.equal(formatRemaining(59000), '0:59');
  assert.equal(formatRemaining(1), '0:01');
  assert.equal(formatRemaining(0), '0:00');
  assert.equal(formatRemaining(-50), '0:00');
});

test('the tool boxes fit the largest tool', () => {
  const level = { tools: { a: [[[-40, -10], [-40, 10], [40, 10], [40, -10]]], b: [[[0, 0], [0, 50], [10, 0]]], c: [[[0, 0], [1, 1], [1, 0]]] } };
  assert.deepEqual(toolExtent(level), [80, 50]);
});

test('the panel goes beside the scene on wide windows and below on narrow ones', () => {
  const world = { width: 600, height: 600 };
  const wide = chooseLayout(1200, 800, world, [100, 100], 150);
  assert.equal(wide.panel, 'side');
  assert.ok(600 * wide.scale <= 800 - 150);
  const narrow = chooseLayout(400, 900, world, [100, 100], 150);
  assert.equal(narrow.panel, 'below');
  assert.ok(600 * narrow.scale <= 400 - 40);
  // 200 % zoom of a 1280x800 window: 640x400 CSS pixels; still laid out, scene smaller
  const zoomed = chooseLayout(640, 400, world, [100, 100], 180);
  assert.ok(zoomed.scale > 0.2 && 600 * zoomed.scale <= 400);
});
