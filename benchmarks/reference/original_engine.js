// Reference run of a Virtual Tools placement in chipmunk-js 6.1.2, the engine the published human
// data were recorded in, with the world built the way the original browser game's loader builds
// it. vtlab's own code, used to check vtlab's FAITHFUL engine (see README.md here); it reads level
// files in the original game's format (vtlab levels export writes them).
// usage: node original_engine.js LEVEL.json TOOL X Y [--steps N] [--every K] [--no-tool] [--dump]
//        [--arbiters N]   (also print every arbiter of the first N sub-steps to stderr)
// prints JSON {names, steps, poses: {name: [[x, y, angle], ...]}, success_time, success_frame}
'use strict';
const fs = require('fs');
const cp = require('chipmunk'); // chipmunk-js 6.1.2 from npm (package.json here)

const SOLID = 100, SENSOR = 101, BLOCKED = 103;

function flat(vs) { const f = []; for (const v of vs) { f.push(v[0], v[1]); } return f; }

// chipmunk's own winding test (clockwise required)
function validCW(verts) {
  const n = verts.length;
  for (let i = 0; i < n; i += 2) {
    const ax = verts[i], ay = verts[i + 1], bx = verts[(i + 2) % n], by = verts[(i + 3) % n];
    const cx = verts[(i + 4) % n], cy = verts[(i + 5) % n];
    if ((bx - ax) * (cy - by) - (by - ay) * (cx - bx) > 0) return false;
  }
  return true;
}
function reversed2d(a) { const r = []; for (let i = a.length - 2; i >= 0; i -= 2) r.push(a[i], a[i + 1]); return r; }

// square end caps snapped to an axis; returns the two offsets [o1, o2] for a segment direction
function capOffsets(ang, x, y, r) {
  const q = Math.PI / 4;
  if (ang <= -q && ang >= -3 * q) return [[x - r, y], [x + r, y]];       // down
  if (ang >= q && ang <= 3 * q) return [[x + r, y], [x - r, y]];         // up
  if (ang >= -q && ang <= q) return [[x, y - r], [x, y + r]];            // right
  return [[x, y + r], [x, y - r]];                                        // left
}
function leftOf(s, e, t) { return (e[0] - s[0]) * (t[1] - s[1]) - (e[1] - s[1]) * (t[0] - s[0]) > 0; }

// container walls: the original's segs2Poly arithmetic (JS % keeps the sign)
function wallPolys(fv, r) {
  const P = []; for (let i = 0; i < fv.length - 1; i += 2) P.push([fv[i], fv[i + 1]]);
  let [prev1, prev2] = capOffsets(Math.atan2(P[1][1] - P[0][1], P[1][0] - P[0][0]), P[0][0], P[0][1], r);
  const out = [];
  let n3, n4;
  for (let i = 1; i < P.length - 1; i++) {
    const p = P[i];
    const am = Math.atan2(P[i - 1][1] - p[1], P[i - 1][0] - p[0]);
    const ap = Math.atan2(P[i + 1][1] - p[1], P[i + 1][0] - p[0]);
    const ai = (am - ap) % (2 * Math.PI);
    let an = (ap + ai / 2) % (2 * Math.PI);
    if (an < 0) an += 2 * Math.PI;
    const ux = Math.cos(an), uy = Math.sin(an);
    const dx = ux >= 0 ? r : -r, dy = uy >= 0 ? r : -r;
    n3 = [p[0] + dx, p[1] + dy]; n4 = [p[0] - dx, p[1] - dy];
    if (leftOf(prev2, n3, n4)) { const t = n4; n4 = n3; n3 = t; }
    out.push([prev1[0], prev1[1], prev2[0], prev2[1], n3[0], n3[1], n4[0], n4[1]]);
    prev1 = n4; prev2 = n3;
  }
  const L = P.length;
  [n3, n4] = capOffsets(Math.atan2(P[L - 2][1] - P[L - 1][1], P[L - 2][0] - P[L - 1][0]), P[L - 1][0], P[L - 1][1], r);
  out.push([prev1[0], prev1[1], prev2[0], prev2[1], n3[0], n3[1], n4[0], n4[1]]);
  return out;
}

function build(level, tool, px, py) {
  const w = level.world;
  const def = w.defaults || {};
  const D = { density: def.density !== undefined ? def.density : 1, elasticity: def.elasticity !== undefined ? def.elasticity : 0.5,
    friction: def.friction !== undefined ? def.friction : 0.5 };
  const space = new cp.Space();
  space.gravity = new cp.v(0, -w.gravity);
  const objs = Object.assign({}, w.objects);
  if (tool !== null) {
    objs.PLACED = { type: 'Compound', color: 'blue', density: 1,
      polys: level.tools[tool].map(poly => poly.map(v => [v[0] + px, v[1] + py])) };
  }
  const bodies = {};      // dynamic bodies by name, in insertion order
  const shapeOwner = new Map();
  const sensors = {};     // name -> sensor shape (goal / container interior)
  const add = (name, sh, e, f, ct) => {
    if (e !== undefined) sh.setElasticity(e);
    if (f !== undefined) sh.setFriction(f);
    sh.setCollisionType(ct); sh.name = name; shapeOwner.set(sh, name); return sh;
  };
  for (const name of Object.keys(objs)) {
    const o = objs[name];
    const rho = o.density !== undefined ? o.density : D.density;
    const e = o.elasticity !== undefined ? o.elasticity : D.elasticity;
    const f = o.friction !== undefined ? o.friction : D.friction;
    let body = null;
    if (o.type === 'Poly') {
      const fv = flat(o.vertices);
      const loc = cp.centroidForPoly(fv);
      cp.recenterPoly(fv);
      const mass = rho * cp.areaForPoly(fv);
      const mom = cp.momentForPoly(mass, fv, cp.vzero);
      if (mass === 0) {
        space.addShape(add(name, new cp.PolyShape(space.staticBody, fv, loc), e, f, SOLID));
      } else {
        body = new cp.Body(mass, mom);
        const s = add(name, new cp.PolyShape(body, fv, cp.vzero), e, f, SOLID);
        body.setPos(new cp.v(loc.x, loc.y));
        space.addBody(body);
        space.addShape(s);
      }
    } else if (o.type === 'Ball') {
      const r = o.radius;
      const mass = rho * (Math.PI * r * r);
      const mom = cp.momentForCircle(mass, 0, r, cp.vzero);
      const p = new cp.v(o.position[0], o.position[1]);
      if (mass === 0) {
        space.addShape(add(name, new cp.CircleShape(space.staticBody, r, p), e, f, SOLID));
      } else {
        body = new cp.Body(mass, mom);
        const s = add(name, new cp.CircleShape(body, r, cp.vzero), e, f, SOLID);
        body.setPos(p);
        space.addBody(body);
        space.addShape(s);
      }
    } else if (o.type === 'Segment') {
      let a = new cp.v(o.p1[0], o.p1[1]), b = new cp.v(o.p2[0], o.p2[1]);
      const r = o.width / 2;
      const mass = rho * cp.areaForSegment(a, b, r);
      const mom = cp.momentForSegment(mass, a, b);
      if (mass === 0) {
        space.addShape(add(name, new cp.SegmentShape(space.staticBody, a, b, r), e, f, SOLID));
      } else {
        body = new cp.Body(mass, mom);
        const pos = new cp.v((a.x + b.x) / 2, (a.y + b.y) / 2);
        a = cp.v.sub(a, pos); b = cp.v.sub(b, pos);
        const s = add(name, new cp.SegmentShape(body, a, b, r), e, f, SOLID);
        body.setPos(pos);
        space.addBody(body);
        space.addShape(s);
      }
    } else if (o.type === 'Container') {
      const r = o.width / 2;
      let fv = flat(o.points);
      const loc = cp.centroidForPoly(fv);
      if (rho !== 0) cp.recenterPoly(fv);
      const seg = []; for (let i = 0; i < fv.length - 1; i += 2) seg.push(new cp.v(fv[i], fv[i + 1]));
      let area = Math.PI * r * r, mom = 0;
      for (let i = 0; i < seg.length - 1; i++) {
        const la = 2 * r * cp.v.dist(seg[i], seg[i + 1]);
        area += la;
        mom += cp.momentForSegment(la * rho, seg[i], seg[i + 1]);
      }
      const mass = rho * area;
      let ub;
      if (mass === 0) { ub = space.staticBody; } else { body = ub = new cp.Body(mass, mom); space.addBody(body); }
      for (const pv of wallPolys(fv, r)) space.addShape(add(name, new cp.PolyShape(ub, pv, cp.vzero), e, f, SOLID));
      if (!validCW(fv)) fv = reversed2d(fv);
      const s = new cp.PolyShape(ub, fv, cp.vzero);
      s.sensor = true;
      space.addShape(add(name, s, undefined, undefined, SENSOR));
      sensors[name] = s;
      if (mass !== 0) body.setPos(loc);
    } else if (o.type === 'Compound') {
      if (rho === 0) {
        for (const poly of o.polys) space.addShape(add(name, new cp.PolyShape(space.staticBody, flat(poly), cp.vzero), e, f, SOLID));
      } else {
        const cents = [], fl = [], areas = [];
        for (const poly of o.polys) {
          const fv = flat(poly);
          cents.push(cp.centroidForPoly(fv));
          cp.recenterPoly(fv);
          fl.push(fv);
          areas.push(cp.areaForPoly(fv));
        }
        let gx = 0, gy = 0, area = 0;
        for (let i = 0; i < cents.length; i++) { gx += cents[i].x * areas[i]; gy += cents[i].y * areas[i]; area += areas[i]; }
        gx /= area; gy /= area;
        const shapes = [];
        let mom = 0;
        for (let i = 0; i < fl.length; i++) {
          const off = new cp.v(cents[i].x - gx, cents[i].y - gy);
          mom += cp.momentForPoly(rho * areas[i], fl[i], off);
          shapes.push(new cp.PolyShape(null, fl[i], off));
        }
        body = new cp.Body(area * rho, mom);
        for (const s of shapes) { s.setBody(body); space.addShape(add(name, s, e, f, SOLID)); }
        body.setPos(new cp.v(gx, gy));
        space.addBody(body);
      }
    } else if (o.type === 'Goal') {
      const s = new cp.PolyShape(space.staticBody, flat(o.vertices), cp.vzero);
      s.sensor = true;
      space.addShape(add(name, s, undefined, undefined, SENSOR));
      sensors[name] = s;
    } else {
      throw new Error('unknown object type ' + o.type);
    }
    if (body !== null) {
      const v = o.velocity || [0, 0];
      body.setVel(new cp.v(v[0], v[1]));
      bodies[name] = body;
    }
  }
  for (const name of Object.keys(w.blocks || {})) {
    const s = new cp.PolyShape(space.staticBody, flat(w.blocks[name].vertices), cp.vzero);
    s.sensor = true;
    space.addShape(add(name, s, undefined, undefined, BLOCKED));
  }
  return { space, bodies, sensors, objs };
}

// goal conditions as the original's PGCond_* (clock = frame clock, advanced before the sub-steps)
function attachGoal(world, gcond) {
  const clock = { time: 0 };
  const { space, bodies, sensors } = world;
  const posOf = name => { const b = bodies[name]; return b ? b.p : null; };
  const pointIn = (gname, name) => {
    const s = sensors[gname]; const p = posOf(name);
    return s !== undefined && p !== null && s.pointQuery(p) !== undefined;
  };
  let cond = null;
  if (gcond && gcond.type === 'SpecificInGoal') {
    let tin = 0;
    cond = { begin(o, g) { if (g === gcond.goal && o === gcond.obj) tin = clock.time; },
      end(o, g) { if (g === gcond.goal && o === gcond.obj && !pointIn(g, o)) tin = 0; },
      remaining() { return tin === 0 ? null : Math.max(gcond.duration - (clock.time - tin), 0); } };
  } else if (gcond && gcond.type === 'ManyInGoal') {
    let tin = 0; const ins = [];
    cond = { begin(o, g) { if (g === gcond.goal && gcond.objlist.indexOf(o) !== -1 && ins.indexOf(o) === -1) { ins.push(o); if (ins.length === 1) tin = clock.time; } },
      end(o, g) { const i = ins.indexOf(o); if (g === gcond.goal && i !== -1) { ins.splice(i, 1); if (ins.length === 0) tin = 0; } },
      remaining() { return tin === 0 ? null : Math.max(gcond.duration - (clock.time - tin), 0); } };
  } else if (gcond && gcond.type === 'AnyInGoal') {
    const ins = {}; const excl = gcond.exclusions || [];
    cond = { begin(o, g) { if (g === gcond.goal && !(o in ins) && excl.indexOf(o) === -1) ins[o] = clock.time; },
      end(o, g) { if (g === gcond.goal && (o in ins) && !pointIn(g, o)) delete ins[o]; },
      remaining() { const k = Object.keys(ins); if (k.length === 0) return null; let m = clock.time; for (const n of k) if (ins[n] < m) m = ins[n]; return Math.max(gcond.duration - (clock.time - m), 0); } };
  } else if (gcond && gcond.type === 'SpecificTouch') {
    let tin = 0; const a = gcond.goal, b = gcond.obj;
    const hit = (o1, o2) => (o1 === a && o2 === b) || (o1 === b && o2 === a);
    cond = { touchBegin(o1, o2) { if (hit(o1, o2)) tin = clock.time; }, touchEnd(o1, o2) { if (hit(o1, o2)) tin = 0; },
      remaining() { return tin === 0 ? null : Math.max(gcond.duration - (clock.time - tin), 0); } };
  }
  const names = arb => { const s = arb.getShapes(); return [s[0].name, s[1].name]; };
  const ss = [arb => { const n = names(arb); if (cond && cond.touchBegin) cond.touchBegin(n[0], n[1]); return true; },
    null, null, arb => { const n = names(arb); if (cond && cond.touchEnd) cond.touchEnd(n[0], n[1]); }];
  const sg = [arb => { const n = names(arb); if (cond && cond.begin) cond.begin(n[0], n[1]); return false; },
    null, null, arb => { const n = names(arb); if (cond && cond.end) cond.end(n[0], n[1]); }];
  space.addCollisionHandler(SOLID, SOLID, ...ss);
  space.addCollisionHandler(SOLID, SENSOR, ...sg);
  return { clock, won: () => cond !== null && cond.remaining() === 0, supported: cond !== null };
}

// bodies (mass, moment, position) and every shape in insertion order (owner, kind, body-local geometry)
function dump(world) {
  const bodies = {};
  for (const n of Object.keys(world.bodies)) { const b = world.bodies[n]; bodies[n] = { m: b.m, i: b.i, p: [b.p.x, b.p.y] }; }
  const shapes = [];
  const collect = s => {
    const d = { name: s.name, sensor: !!s.sensor, static: s.body.isStatic(), ctype: s.collision_type, e: s.e, u: s.u };
    if (s.type === 'poly') d.verts = s.verts.slice(); else if (s.type === 'circle') { d.r = s.r; d.c = [s.c.x, s.c.y]; }
    else { d.a = [s.a.x, s.a.y]; d.b = [s.b.x, s.b.y]; d.r = s.r; }
    shapes.push([s.hashid, d]);
  };
  world.space.staticShapes.each(collect);
  world.space.activeShapes.each(collect);
  shapes.sort((x, y) => x[0] - y[0]);
  process.stdout.write(JSON.stringify({ bodies, body_order: world.space.bodies.map(b => Object.keys(world.bodies).find(n => world.bodies[n] === b)), shapes: shapes.map(x => x[1]) }) + '\n');
}

function main() {
  const argv = process.argv.slice(2);
  const pos = []; let steps = 2200, every = 1, noTool = false, arbSteps = 0;
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === '--steps') steps = parseInt(argv[++i], 10);
    else if (argv[i] === '--every') every = parseInt(argv[++i], 10);
    else if (argv[i] === '--no-tool') noTool = true;
    else if (argv[i] === '--dump') {}
    else if (argv[i] === '--arbiters') arbSteps = parseInt(argv[++i], 10);
    else pos.push(argv[i]);
  }
  const level = JSON.parse(fs.readFileSync(pos[0], 'utf8'));
  const tool = noTool ? null : pos[1];
  const world = build(level, tool, noTool ? 0 : parseFloat(pos[2]), noTool ? 0 : parseFloat(pos[3]));
  if (argv.indexOf('--dump') !== -1) { dump(world); return; }
  const goal = attachGoal(world, level.world.gcond);
  const bts = 0.01, frame = 0.1;
  const nsteps = Math.floor(frame / bts), rem = bts % frame; // the original's remainder bug: 10 + 1 steps
  const names = Object.keys(world.bodies);
  const poses = {}; for (const n of names) poses[n] = [];
  const rec = [];
  const record = k => { rec.push(k); for (const n of names) { const b = world.bodies[n]; poses[n].push([b.p.x, b.p.y, b.a]); } };
  record(0);
  let k = 0, t = 0, frames = 0, successTime = null, successFrame = null;
  while (k < steps) {
    goal.clock.time += frame;
    for (let i = 0; i <= nsteps && k < steps; i++) {
      world.space.step(i < nsteps ? bts : rem);
      k++;
      if (k <= arbSteps) {
        const out = world.space.arbiters.map(a => [a.a.name, a.b.name, a.a.hashid, a.b.hashid, a.state,
          a.contacts.map(c => [c.p.x, c.p.y, c.n.x, c.n.y, c.dist, c.hash, c.jnAcc, c.jtAcc])]);
        process.stderr.write(JSON.stringify({step: k, arbiters: out}) + '\n');
      }
      if (k % every === 0) record(k);
    }
    t += frame; frames++;
    if (successTime === null && goal.won()) { successTime = t; successFrame = frames; }
  }
  process.stdout.write(JSON.stringify({ level: pos[0], tool, x: noTool ? null : parseFloat(pos[2]), y: noTool ? null : parseFloat(pos[3]),
    substeps_per_frame: nsteps + 1, names, steps: rec, poses,
    goal_supported: goal.supported, success_time: successTime, success_frame: successFrame }) + '\n');
}

main();
