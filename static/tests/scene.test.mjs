import { test } from 'node:test';
import assert from 'node:assert/strict';
import { bodyOf, buildScene, cssColor, drawScene, localToWorld, toolBody } from '../js/scene.js';
import { Viewport } from '../js/coords.js';

const base = {
  world: { width: 600, height: 600, gravity: 200, background: 'white' },
  defaults: { density: 1, friction: 0.5, elasticity: 0.5, color: 'black' },
  forbidden: { F: { vertices: [[0, 500], [0, 600], [100, 600], [100, 500]], color: 'grey' } },
  tools: { obj1: [[[-10, -10], [-10, 10], [30, 10], [30, -10]]], obj2: [[[0, 0], [0, 1], [1, 0]]], obj3: [[[0, 0], [0, 1], [1, 0]]] },
  goal: { type: 'SpecificInGoal', goal: 'G', object: 'Ball', duration: 1 },
};

test('colours: file colour first, else by role', () => {
  assert.equal(cssColor('red', 'x'), 'red');
  assert.equal(cssColor([255, 0, 0, 255], 'x'), 'rgba(255, 0, 0, 1)');
  assert.equal(cssColor([0, 128, 0], 'x'), 'rgba(0, 128, 0, 1)');
  assert.equal(cssColor(null, 'x'), 'x');
  const lv = { ...base, objects: {
    Ball: { type: 'Ball', position: [1, 1], radius: 1, color: null, density: null },
    Block: { type: 'Poly', vertices: [[0, 0], [0, 1], [1, 1], [1, 0]], color: null, density: 1 },
    Floor: { type: 'Poly', vertices: [[0, 0], [0, 1], [1, 1], [1, 0]], color: null, density: 0 },
    G: { type: 'Goal', vertices: [[0, 0], [0, 1], [1, 1], [1, 0]], color: null, density: null },
  } };
  const scene = buildScene(lv);
  const fill = Object.fromEntries(scene.bodies.map((b) => [b.name, b.shapes[0].fill]));
  assert.equal(fill.Ball, '#d62728');
  assert.equal(fill.Block, '#1f5fd6');
  assert.equal(fill.Floor, '#000000');
  assert.equal(fill.G, '#2ca02c');
  assert.equal(scene.bodies[0].name, 'G', 'goal regions are drawn first, under everything');
});

test('a dynamic body is centred on its centre of mass, as the engine reports it', () => {
  const lv = { ...base, objects: {} };
  const tri = bodyOf(lv, 'T', { type: 'Poly', vertices: [[0, 0], [0, 3], [3, 0]], density: 1 });
  assert.deepEqual(tri.origin, [1, 1]);
  const cup = bodyOf(lv, 'C', { type: 'Container', points: [[0, 10], [0, 0], [10, 0], [10, 10]], width: 2, density: 1, inner_color: 'green' });
  assert.deepEqual(cup.origin, [5, 5], 'the centroid of the points polygon, not of the walls');
  assert.equal(cup.shapes.length, 4, 'inner region and three walls');
  const stat = bodyOf(lv, 'S', { type: 'Poly', vertices: [[0, 0], [0, 3], [3, 0]], density: 0 });
  assert.deepEqual(stat.origin, [0, 0]);
  assert.deepEqual(stat.shapes[0].vertices, [[0, 0], [0, 3], [3, 0]]);
  const seg = bodyOf(lv, 'Sg', { type: 'Segment', p1: [0, 0], p2: [10, 0], width: 2, density: 1 });
  assert.deepEqual(seg.origin, [5, 0]);
});

test('the placed tool is centred like the engine centres "PLACED"', () => {
  const body = toolBody(base, 'obj1', 100, 200);
  assert.deepEqual(body.origin, [110, 200]);
  assert.deepEqual(body.shapes[0].vertices[0], [-20, -10]);
});

test('local points rotate counter-clockwise in the y-up world', () => {
  const [x, y] = localToWorld([1, 0], [10, 20, Math.PI / 2]);
  assert.ok(Math.abs(x - 10) < 1e-12 && Math.abs(y - 21) < 1e-12);
});

test('drawScene draws through the viewport (recorded on a fake context)', () => {
  const calls = [];
  const ctx = new Proxy({}, {
    get: (t, k) => (k in t ? t[k] : (...args) => calls.push([k, ...args])),
    set: (t, k, v) => { t[k] = v; return true; },
  });
  const lv = { ...base, objects: { Ball: { type: 'Ball', position: [300, 100], radius: 10, density: 1 } } };
  const vp = new Viewport(600, 600, 300, 300);
  drawScene(ctx, vp, buildScene(lv), { Ball: [300, 500, 0] });
  const arc = calls.find((c) => c[0] === 'arc');
  assert.deepEqual(arc.slice(1, 4), [150, 50, 5], 'the ball is drawn at its pose, y flipped, scaled');
  assert.ok(calls.some((c) => c[0] === 'moveTo' && c[1] === 0 && c[2] === 50), 'the forbidden region');
});

test('the instructions example is a well-formed trajectory of the example level', async () => {
  const { DEMO_LEVEL, demoTrajectory } = await import('../js/demo.js');
  const traj = demoTrajectory();
  const n = traj.times.length;
  assert.ok(n > 20);
  for (const flat of Object.values(traj.bodies)) assert.equal(flat.length, 3 * n);
  const scene = buildScene(DEMO_LEVEL);
  assert.deepEqual(scene.bodies.map((b) => b.name).sort(), ['Ball', 'Cup', 'Ground', 'Ledge']);
  // the ball ends inside the cup's points polygon
  const [x, y] = traj.bodies.Ball.slice(-3);
  assert.ok(x > 400 && x < 540 && y > 12 && y < 110, `${x}, ${y}`);
});
