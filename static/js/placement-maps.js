// A level's placements drawn on its scene: one marker per placement (colour by tool, successes ringed),
// and a heat map (a Gaussian kernel density of placements over the scene).
//
// The scene is drawn with the participant page's own code, faded, so the markers stand out. Every function
// returns what it drew in backing-store pixels, for the canvas's data-drawn attribute.

import { Viewport } from './coords.js';
import { buildScene, drawScene } from './scene.js';
import { fitCanvas } from './charts.js';

/** Marker colours by tool, in the level's tool order (none of them a colour of the scene's roles). */
export const TOOL_COLORS = ['#ff7f0e', '#00a6c8', '#9b2fce', '#8c564b', '#e377c2'];
export const SUCCESS_RING = '#111111';
const MARKER_PX = 5; // CSS px radius

export function toolColors(tools) {
  return Object.fromEntries(tools.map((t, i) => [t, TOOL_COLORS[i % TOOL_COLORS.length]]));
}

function fadedScene(canvas, level) {
  const dpr = fitCanvas(canvas);
  const ctx = canvas.getContext('2d');
  const vp = new Viewport(level.world.width, level.world.height, canvas.width, canvas.height);
  drawScene(ctx, vp, buildScene(level));
  ctx.save();
  ctx.fillStyle = 'rgba(255, 255, 255, 0.6)';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.restore();
  return { ctx, vp, dpr };
}

/**
 * Markers for `points` ([{tool, x, y, solved}]) over the faded scene. A solving placement gets a dark
 * ring. Returns [{tool, x, y, solved, px, py}].
 */
export function drawPlacementMap(canvas, level, points, colors) {
  const { ctx, vp, dpr } = fadedScene(canvas, level);
  const r = MARKER_PX * dpr;
  const drawn = [];
  // failures first, so that a success on the same spot stays visible
  for (const p of [...points.filter((q) => !q.solved), ...points.filter((q) => q.solved)]) {
    const [px, py] = vp.toCanvas(p.x, p.y);
    ctx.beginPath();
    ctx.arc(px, py, r, 0, 2 * Math.PI);
    ctx.fillStyle = colors[p.tool] || '#777777';
    ctx.fill();
    if (p.solved) {
      ctx.beginPath();
      ctx.arc(px, py, r + 1.5 * dpr, 0, 2 * Math.PI);
      ctx.strokeStyle = SUCCESS_RING;
      ctx.lineWidth = 2 * dpr;
      ctx.stroke();
    }
    drawn.push({ tool: p.tool, x: p.x, y: p.y, solved: Boolean(p.solved), px, py });
  }
  return drawn;
}

/**
 * Kernel density of points on a grid of `cell`-unit cells over the world: {cols, rows, cell, values, max}
 * (values row-major from the bottom-left cell, y up; a Gaussian kernel of `sigma` world units).
 */
export function densityGrid(points, world, { cell = 10, sigma = 25 } = {}) {
  const cols = Math.ceil(world.width / cell);
  const rows = Math.ceil(world.height / cell);
  const values = new Float64Array(cols * rows);
  const reach = Math.ceil((3 * sigma) / cell);
  for (const p of points) {
    const ci = Math.floor(p.x / cell);
    const cj = Math.floor(p.y / cell);
    for (let j = Math.max(0, cj - reach); j <= Math.min(rows - 1, cj + reach); j++) {
      for (let i = Math.max(0, ci - reach); i <= Math.min(cols - 1, ci + reach); i++) {
        const dx = (i + 0.5) * cell - p.x;
        const dy = (j + 0.5) * cell - p.y;
        values[j * cols + i] += Math.exp(-(dx * dx + dy * dy) / (2 * sigma * sigma));
      }
    }
  }
  let max = 0;
  for (const v of values) max = Math.max(max, v);
  return { cols, rows, cell, values, max };
}

/** The heat colour of a density share in [0, 1] as [r, g, b, a] (0..255): transparent to strong. */
export function heatRGBA(share, ramp = 'warm') {
  const s = Math.max(0, Math.min(1, share));
  const a = Math.round(255 * 0.85 * s);
  if (ramp === 'cool') return [Math.round(40 * (1 - s)), Math.round(90 + 60 * (1 - s)), 220, a];
  return [Math.round(230 - 20 * s), Math.round(200 * (1 - s)), 0, a];
}

/**
 * The heat map of `points` over the faded scene. Returns {n, max, peak: {x, y, px, py}} (the densest cell's
 * centre), or {n: 0} with the scene alone when there are no points.
 */
export function drawHeatMap(canvas, level, points, { ramp = 'warm', cell = 5, sigma = 25 } = {}) {
  const { ctx, vp } = fadedScene(canvas, level);
  if (!points.length) return { n: 0 };
  const grid = densityGrid(points, level.world, { cell, sigma });
  // one pixel per cell, scaled up smoothly onto the scene
  const off = document.createElement('canvas');
  off.width = grid.cols;
  off.height = grid.rows;
  const img = off.getContext('2d').createImageData(grid.cols, grid.rows);
  let best = 0;
  for (let j = 0; j < grid.rows; j++) {
    for (let i = 0; i < grid.cols; i++) {
      const v = grid.values[j * grid.cols + i];
      if (v > grid.values[best]) best = j * grid.cols + i;
      const k = 4 * ((grid.rows - 1 - j) * grid.cols + i); // image rows run top-down, the world's y up
      img.data.set(heatRGBA(v / grid.max, ramp), k);
    }
  }
  off.getContext('2d').putImageData(img, 0, 0);
  const [x0, y0] = vp.toCanvas(0, grid.rows * cell);
  ctx.imageSmoothingEnabled = true;
  ctx.drawImage(off, x0, y0, vp.length(grid.cols * cell), vp.length(grid.rows * cell));
  const x = ((best % grid.cols) + 0.5) * cell;
  const y = (Math.floor(best / grid.cols) + 0.5) * cell;
  const [px, py] = vp.toCanvas(x, y);
  return { n: points.length, max: grid.max, peak: { x, y, px, py } };
}
