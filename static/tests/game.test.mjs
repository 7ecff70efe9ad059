import { test } from 'node:test';
import assert from 'node:assert/strict';
import { formatRemaining } from '../js/game.js';
import { COMPACT_COLUMN_PX, MIN_STACKED_PX, chooseLayout, toolExtent } from '../js/layout.js';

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
  assert.equal(wide.layout, 'stacked');
});

test('a short window (200 % zoom, a phone held sideways) gives the scene its full height, text beside it', () => {
  const world = { width: 600, height: 600 };
  // 200 % zoom of a 1280x800 window: 640x400 CSS pixels
  const zoomed = chooseLayout(640, 400, world, [100, 100], 230, 16);
  assert.equal(zoomed.layout, 'compact');
  assert.equal(600 * zoomed.scale, Math.min(400 - 16 - 8, 640 - 40 - COMPACT_COLUMN_PX));
  const phone = chooseLayout(667, 375, world, [100, 100], 230, 16);
  assert.equal(phone.layout, 'compact');
  assert.equal(600 * phone.scale, 375 - 16 - 8);
  // a desktop window keeps the original arrangement as long as the scene stays large
  const desktop = chooseLayout(1280, 800, world, [100, 100], 230, 16);
  assert.equal(desktop.layout, 'stacked');
  assert.ok(600 * desktop.scale >= MIN_STACKED_PX);
  // a portrait phone is width-limited: moving the text aside would not make the scene larger
  const portrait = chooseLayout(375, 667, world, [100, 100], 230, 16);
  assert.equal(portrait.layout, 'stacked');
  assert.equal(portrait.panel, 'below');
});
