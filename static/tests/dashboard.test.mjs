import { test } from 'node:test';
import assert from 'node:assert/strict';
import { histogram, niceTicks } from '../js/charts.js';
import { densityGrid, heatRGBA, toolColors, TOOL_COLORS } from '../js/placement-maps.js';
import { busiestLevel, pairedBins, short } from '../js/admin-study.js';
import { formatAgo, sessionQuery } from '../js/admin-live.js';
import { COLORS } from '../js/scene.js';

test('ticks are round and reach the maximum', () => {
  assert.deepEqual(niceTicks(1, 4), [0, 0.25, 0.5, 0.75, 1]);
  assert.deepEqual(niceTicks(7, 4), [0, 2, 4, 6, 8]);
  assert.deepEqual(niceTicks(0, 4), [0, 0.25, 0.5, 0.75, 1], 'an empty chart still has an axis');
});

test('histogram bins count every value once', () => {
  const bins = histogram([0, 1, 2, 9.5, 10], { nBins: 5 });
  assert.equal(bins.length, 5);
  assert.deepEqual(bins.map((b) => b.count), [2, 1, 0, 0, 2], 'the maximum falls in the last bin');
  assert.deepEqual(histogram([1, 1, 3], { integers: true, nBins: 8 }).map((b) => [b.lo, b.count]), [[0, 0], [1, 2], [2, 0], [3, 1]]);
  assert.deepEqual(histogram([], {}), []);
});

test('two samples are binned alike', () => {
  const groups = pairedBins([1, 2, 2], [0, 0, 5], { integers: true });
  assert.deepEqual(groups.map((g) => g.label), ['0', '1', '2', '3', '4', '5']);
  assert.deepEqual(groups.map((g) => g.values), [[0, 2], [1, 0], [2, 0], [0, 0], [0, 0], [0, 1]]);
  const times = pairedBins([1000, 8000], [], { nBins: 4, scale: 1000, unit: ' s' });
  assert.deepEqual(times.map((g) => g.label), ['≤ 2 s', '≤ 4 s', '≤ 6 s', '≤ 8 s']);
  assert.deepEqual(times.map((g) => g.values[0]), [1, 0, 0, 1]);
  assert.equal(short(0.01234), '0.012');
});

test('the density peaks at a cluster and is symmetric around a lone point', () => {
  const world = { width: 600, height: 600 };
  const g = densityGrid([{ x: 105, y: 205 }, { x: 105, y: 205 }, { x: 500, y: 500 }], world, { cell: 10, sigma: 20 });
  assert.equal(g.cols, 60);
  assert.equal(g.rows, 60);
  let best = 0;
  g.values.forEach((v, i) => { if (v > g.values[best]) best = i; });
  assert.deepEqual([best % g.cols, Math.floor(best / g.cols)], [10, 20], 'the cell holding (105, 205)');
  assert.ok(Math.abs(g.max - 2) < 1e-9, 'two points on a cell centre');
  const at = (i, j) => g.values[j * g.cols + i];
  assert.ok(Math.abs(at(48, 49) - at(51, 50)) < 1e-9, 'symmetric around (500, 500)');
  assert.equal(at(0, 59), 0, 'nothing beyond three sigma');
});

test('heat colours go from transparent to strong; tools get distinct colours that are not the scene\'s', () => {
  assert.equal(heatRGBA(0)[3], 0);
  assert.equal(heatRGBA(1)[3], 217);
  assert.ok(heatRGBA(1, 'cool')[2] > heatRGBA(1, 'cool')[0], 'the model is drawn in blue');
  assert.deepEqual(toolColors(['obj1', 'obj2', 'obj3']), { obj1: TOOL_COLORS[0], obj2: TOOL_COLORS[1], obj3: TOOL_COLORS[2] });
  assert.equal(new Set(TOOL_COLORS).size, TOOL_COLORS.length);
  for (const c of [COLORS.target, COLORS.goal, COLORS.movable, COLORS.static]) assert.ok(!TOOL_COLORS.includes(c));
});

test('the live monitor says how long ago and asks only for the filters that are set', () => {
  assert.equal(formatAgo(4_400), '4 s ago');
  assert.equal(formatAgo(5 * 60_000), '5 min ago');
  assert.equal(formatAgo(3 * 3600_000), '3 h ago');
  assert.equal(sessionQuery({ status: 'active', kind: '', q: 'a b', limit: '25' }, 50), 'status=active&q=a+b&limit=25&offset=50');
});

test('the level shown first is the busiest trial level', () => {
  const levels = [{ level_id: 'P', practice: true, attempts: 9 }, { level_id: 'A', practice: false, attempts: 2 },
    { level_id: 'B', practice: false, attempts: 5 }];
  assert.equal(busiestLevel(levels), 'B');
  assert.equal(busiestLevel(levels.map((l) => ({ ...l, attempts: l.practice ? 3 : 0 }))), 'P');
  assert.equal(busiestLevel([{ level_id: 'A', practice: false, attempts: 0 }]), 'A');
  assert.equal(busiestLevel([]), null);
});
