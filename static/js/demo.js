// The short animated example on the instructions screen: pick a tool, place it, watch the ball go in.
//
// It is an illustration, not physics (the browser never simulates): a hand-made trajectory in
// the same format the server sends, played by the same Player and drawn by the same scene code,
// so the participant sees exactly the look of the real game.

import { Viewport } from './coords.js';
import { buildScene, drawGhost, drawScene, toolBody } from './scene.js';
import { Player } from './player.js';

export const DEMO_LEVEL = {
  world: { width: 600, height: 400, gravity: 200, background: 'white' },
  defaults: { density: 1, friction: 0.5, elasticity: 0.5, color: 'black' },
  objects: {
    Ground: { type: 'Poly', vertices: [[0, 0], [0, 10], [600, 10], [600, 0]], density: 0, color: 'black' },
    Ledge: { type: 'Poly', vertices: [[0, 200], [0, 215], [300, 215], [300, 200]], density: 0, color: 'black' },
    Cup: { type: 'Container', points: [[400, 110], [400, 12], [540, 12], [540, 110]], width: 8, density: 0, inner_color: 'green', color: 'black' },
    Ball: { type: 'Ball', position: [270, 235], radius: 20, density: 1, color: 'red' },
  },
  forbidden: {},
  tools: { obj1: [[[-30, -30], [-30, 30], [30, 30], [30, -30]]] },
  goal: { type: 'SpecificInGoal', goal: 'Cup', object: 'Ball', duration: 1 },
};

/** The illustrative trajectory: the block drops onto the ledge's left of the ball and pushes it over the edge. */
export function demoTrajectory() {
  const times = [];
  const ball = [];
  const block = [];
  const dt = 0.05;
  for (let t = 0; t <= 3.0 + 1e-9; t += dt) {
    times.push(Number(t.toFixed(2)));
    // the block falls from y=330 onto the ledge (top at 215: centre at 245) in 0.5 s, then slides right a little
    const fall = Math.min(t, 0.5);
    const by = Math.max(245, 330 - 0.5 * 680 * fall * fall);
    const bx = 200 + (t > 0.5 ? Math.min(t - 0.5, 0.4) * 60 : 0);
    block.push(bx, by, 0);
    // the ball is nudged at 0.5 s, rolls to the edge (x=300), then flies into the cup and settles
    let x = 270;
    let y = 235;
    if (t > 0.5) {
      const s = t - 0.5;
      x = 270 + 120 * s;
      if (x > 300) {
        const f = (x - 300) / 120;
        y = Math.max(32, 235 - 0.5 * 400 * f * f);
        x = Math.min(x, 470);
      }
    }
    ball.push(x, y, t > 0.5 ? -(x - 270) / 20 : 0);
  }
  return { fps: 1 / dt, times, bodies: { Ball: ball, PLACED: block } };
}

/** Loop the example on a canvas until stop() is called. */
export function runDemo(canvas) {
  const ctx = canvas.getContext('2d');
  const level = DEMO_LEVEL;
  const scene = buildScene(level);
  const vp = () => new Viewport(level.world.width, level.world.height, canvas.width, canvas.height);
  const tool = toolBody(level, 'obj1', 200, 330);
  let stopped = false;
  let player = null;
  let timer = null;
  const cycle = () => {
    if (stopped) return;
    // 1. the ghost glides in from the left (legal, in the tool's colour)
    const start = performance.now();
    const glide = () => {
      if (stopped) return;
      const f = Math.min(1, (performance.now() - start) / 1200);
      drawScene(ctx, vp(), scene);
      drawGhost(ctx, vp(), level, 'obj1', 60 + 140 * f, 330, true);
      if (f < 1) requestAnimationFrame(glide);
      else {
        // 2. placed: play the illustrative trajectory, then pause and start over
        player = new Player(demoTrajectory(), {
          onFrame: (poses) => drawScene(ctx, vp(), scene, poses, [tool]),
          onEnd: () => {
            timer = setTimeout(cycle, 1500);
          },
        });
        player.play();
      }
    };
    glide();
  };
  cycle();
  return {
    stop() {
      stopped = true;
      player?.stop();
      clearTimeout(timer);
    },
  };
}
