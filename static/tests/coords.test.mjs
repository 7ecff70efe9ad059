import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Viewport, clientToCanvas, clientToWorld, fitSize, worldToClient } from '../js/coords.js';

const close = (a, b, eps = 1e-9) => assert.ok(Math.abs(a - b) <= eps, `${a} != ${b}`);

test('world y-up maps to canvas y-down: the origin is the bottom-left corner', () => {
  const vp = new Viewport(600, 600, 300, 300);
  assert.deepEqual(vp.toCanvas(0, 0), [0, 300]);
  assert.deepEqual(vp.toCanvas(600, 600), [300, 0]);
  assert.deepEqual(vp.toCanvas(300, 150), [150, 225]);
  assert.equal(vp.length(100), 50);
  assert.equal(vp.angle(0.5), -0.5);
});

test('toWorld inverts toCanvas, also letterboxed', () => {
  for (const [pw, ph] of [[600, 600], [1000, 600], [400, 900], [123, 77]]) {
    const vp = new Viewport(600, 600, pw, ph);
    for (const [x, y] of [[0, 0], [600, 600], [12.5, 587.25], [300, 1]]) {
      const [px, py] = vp.toCanvas(x, y);
      const [wx, wy] = vp.toWorld(px, py);
      close(wx, x);
      close(wy, y);
    }
  }
});

test('a wide pixel area centres the world horizontally', () => {
  const vp = new Viewport(600, 600, 1000, 600);
  assert.equal(vp.scale, 1);
  assert.equal(vp.offsetX, 200);
  assert.equal(vp.offsetY, 0);
  assert.deepEqual(vp.toCanvas(0, 600), [200, 0]);
});

test('non-square worlds keep their aspect ratio', () => {
  const vp = new Viewport(800, 400, 400, 400);
  assert.equal(vp.scale, 0.5);
  assert.deepEqual(vp.toCanvas(0, 400), [0, 100]);
  assert.deepEqual(vp.toCanvas(800, 0), [400, 300]);
});

test('client (CSS) pixels map through the device pixel ratio', () => {
  // a 300x300 CSS canvas at (10, 20) with a 600x600 backing store (devicePixelRatio 2)
  const rect = { left: 10, top: 20, width: 300, height: 300 };
  assert.deepEqual(clientToCanvas(160, 170, rect, 600, 600), [300, 300]);
  const vp = new Viewport(600, 600, 600, 600);
  assert.deepEqual(clientToWorld(10, 20, rect, vp), [0, 600]);
  assert.deepEqual(clientToWorld(310, 320, rect, vp), [600, 0]);
  const [cx, cy] = worldToClient(120, 450, rect, vp);
  const [x, y] = clientToWorld(cx, cy, rect, vp);
  close(x, 120);
  close(y, 450);
});

test('fitSize keeps the aspect ratio within the available space', () => {
  assert.deepEqual(fitSize(600, 600, 1000, 500, 1), { cssWidth: 500, cssHeight: 500, pixelWidth: 500, pixelHeight: 500 });
  assert.deepEqual(fitSize(600, 600, 300, 900, 2), { cssWidth: 300, cssHeight: 300, pixelWidth: 600, pixelHeight: 600 });
  const s = fitSize(800, 400, 500, 500, 1.5);
  assert.equal(s.cssWidth / s.cssHeight, 2);
  assert.equal(s.pixelWidth, 750);
  assert.equal(fitSize(600, 600, 0, 0, 1).pixelWidth, 1, 'never a zero-size canvas');
  assert.equal(fitSize(600, 600, 100, 100, NaN).pixelWidth, 100, 'a bad devicePixelRatio counts as 1');
});

test('a zero-sized world is refused', () => {
  assert.throws(() => new Viewport(0, 600, 10, 10), RangeError);
});
