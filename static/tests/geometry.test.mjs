import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  area, centroid, checkPlacement, clockwise, compoundCentroid, containerWalls, convexClearance, sceneShapes, signedArea,
} from '../js/geometry.js';

const square = (x0, y0, s) => [[x0, y0], [x0, y0 + s], [x0 + s, y0 + s], [x0 + s, y0]];

function level(objects, { forbidden = {}, tools } = {}) {
  return {
    world: { width: 600, height: 600, gravity: 200, background: 'white' },
    defaults: { density: 1, friction: 0.5, elasticity: 0.5, color: 'black' },
    objects,
    forbidden,
    tools: tools || { obj1: [[[-10, -10], [-10, 10], [10, 10], [10, -10]]], obj2: [[[0, 0], [0, 5], [5, 0]]], obj3: [[[-1, -1], [-1, 1], [1, 1], [1, -1]]] },
    goal: { type: 'SpecificInGoal', goal: 'G', object: 'B', duration: 1 },
  };
}

test('areas and centroids of either winding', () => {
  const sq = square(0, 0, 2);
  assert.equal(signedArea(sq), -4, 'clockwise in y-up is negative');
  assert.equal(area([...sq].reverse()), 4);
  assert.deepEqual(centroid(sq), [1, 1]);
  assert.deepEqual(centroid([...sq].reverse()), [1, 1]);
  assert.deepEqual(clockwise([...sq].reverse()), sq);
  // a 2x2 square and a 2x1 rectangle: the heavier square pulls the centre towards it
  const c = compoundCentroid([square(0, 0, 2), [[2, 0], [2, 1], [4, 1], [4, 0]]]);
  assert.ok(Math.abs(c[0] - (4 * 1 + 2 * 3) / 6) < 1e-12);
  assert.ok(Math.abs(c[1] - (4 * 1 + 2 * 0.5) / 6) < 1e-12);
});

test('container walls of a U cup: square caps, mitred corners (same numbers as game/geometry.py)', () => {
  const walls = containerWalls([[0, 100], [0, 0], [100, 0], [100, 100]], 10);
  assert.equal(walls.length, 3);
  const sorted = walls.map((w) => [...w].map((p) => p.join(',')).sort());
  assert.deepEqual(sorted[0], ['-5,-5', '-5,100', '5,100', '5,5'].sort());
  assert.deepEqual(sorted[1], ['-5,-5', '105,-5', '5,5', '95,5'].sort());
  assert.deepEqual(sorted[2], ['105,-5', '105,100', '95,100', '95,5'].sort());
  for (const w of walls) assert.ok(signedArea(w) < 0, 'clockwise');
});

test('clearance: exact distance apart, 0 touching, negative overlapping', () => {
  const a = square(0, 0, 10);
  assert.equal(convexClearance(a, square(13, 0, 10)), 3);
  assert.equal(convexClearance(a, square(13, 14, 10)), 5, 'corner to corner is Euclidean');
  assert.equal(convexClearance(a, square(10, 0, 10)), 0, 'sharing an edge touches');
  assert.equal(convexClearance(a, square(10, 10, 10)), 0, 'sharing a corner touches');
  assert.ok(convexClearance(a, square(8, 0, 10)) < 0);
  assert.equal(convexClearance(a, [[5, 15]]), 5, 'a point');
  assert.equal(convexClearance(a, [[15, 5], [15, 20]]), 5, 'a segment');
  assert.ok(convexClearance(a, [[5, 5]]) < 0, 'a point inside');
});

test('placement: outside the world, overlapping, touching and clear', () => {
  const lv = level({ Box: { type: 'Poly', vertices: square(100, 100, 50), density: 0 } });
  assert.equal(checkPlacement(lv, 'obj1', 0, 300).legal, false, 'on the border is outside');
  assert.equal(checkPlacement(lv, 'obj1', 300, 600).legal, false);
  assert.match(checkPlacement(lv, 'obj1', -5, 300).reason, /outside the world/);
  assert.equal(checkPlacement(lv, 'obj1', 0.001, 300).legal, true, 'the tool may stick out; only the click must be inside');
  assert.deepEqual(checkPlacement(lv, 'obj1', 120, 120).hits, ['Box']);
  assert.equal(checkPlacement(lv, 'obj1', 90, 120).legal, false, 'touching the left edge');
  assert.equal(checkPlacement(lv, 'obj1', 89.999, 120).legal, true);
  assert.equal(checkPlacement(lv, 'nope', 300, 300).legal, false);
  assert.equal(checkPlacement(lv, 'obj1', NaN, 300).legal, false);
});

test('balls are circles and segments capsules', () => {
  const lv = level({
    B: { type: 'Ball', position: [300, 300], radius: 20 },
    S: { type: 'Segment', p1: [100, 500], p2: [200, 500], width: 10, density: 0 },
  });
  // obj1 is a 20x20 square: its corner at (310, 310) is 14.1 from the centre, inside the ball
  assert.equal(checkPlacement(lv, 'obj1', 320, 320).legal, false);
  // its corner at (315, 315) is 21.2 from the centre: clear of a radius-20 ball
  assert.equal(checkPlacement(lv, 'obj1', 325, 325).legal, true);
  assert.ok(Math.abs(checkPlacement(lv, 'obj1', 330, 300).clearance) < 1e-12, 'touching the ball');
  // the capsule's round cap reaches 5 beyond p2
  assert.equal(checkPlacement(lv, 'obj1', 214.9, 500).legal, false);
  assert.equal(checkPlacement(lv, 'obj1', 215.1, 500).legal, true);
  assert.equal(checkPlacement(lv, 'obj1', 150, 515.1).legal, true);
  assert.equal(checkPlacement(lv, 'obj1', 150, 514.9).legal, false);
});

test('goal regions, container interiors and forbidden regions block placement too', () => {
  const lv = level(
    {
      G: { type: 'Goal', vertices: square(400, 10, 50) },
      C: { type: 'Container', points: [[100, 200], [100, 100], [200, 100], [200, 200]], width: 6, density: 0 },
    },
    { forbidden: { F: { vertices: square(300, 400, 100), color: 'grey' } } },
  );
  assert.deepEqual(checkPlacement(lv, 'obj3', 425, 30).hits, ['G']);
  assert.deepEqual(checkPlacement(lv, 'obj3', 150, 150).hits, ['C'], 'inside the cup');
  assert.deepEqual(checkPlacement(lv, 'obj3', 350, 450).hits, ['F']);
  assert.equal(checkPlacement(lv, 'obj3', 150, 250).legal, true, 'above the cup');
  const names = new Set(sceneShapes(lv).map((s) => s.name));
  assert.deepEqual([...names].sort(), ['C', 'F', 'G']);
  assert.equal(sceneShapes(lv).filter((s) => s.name === 'C').length, 4, 'three walls and the interior');
});

test('a compound tool is illegal when any of its polygons hits', () => {
  const tools = {
    obj1: [[[0, 0], [0, 10], [10, 10], [10, 0]], [[50, 0], [50, 10], [60, 10], [60, 0]]],
    obj2: [[[0, 0], [0, 5], [5, 0]]],
    obj3: [[[0, 0], [0, 5], [5, 0]]],
  };
  const lv = level({ Box: { type: 'Poly', vertices: square(100, 100, 20), density: 0 } }, { tools });
  assert.equal(checkPlacement(lv, 'obj1', 55, 105).legal, false, 'second polygon overlaps');
  assert.equal(checkPlacement(lv, 'obj1', 75, 105).legal, true, 'the gap between the two polygons straddles the box');
});
