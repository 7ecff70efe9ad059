// Drawing a level from its public JSON (level.public_dict() on the server) onto a 2-D canvas.
//
// A level becomes a list of bodies; each body has shapes in LOCAL coordinates around its origin.
// A dynamic body's origin is its centre of mass exactly as game/world.py computes it (area-weighted
// polygon centroid; a container's points-polygon centroid; a ball's centre; a segment's midpoint),
// because a trajectory gives the pose of that point. Static bodies have the origin (0, 0), i.e.
// their shapes are in world coordinates. Colours follow the original game: the file's colour when
// it has one, else by role (red target, green goal, blue movable, black static, grey forbidden).

import { centroid, compoundCentroid, containerWalls, toolPolygons, translate } from './geometry.js';

export const COLORS = {
  target: '#d62728',
  goal: '#2ca02c',
  movable: '#1f5fd6',
  static: '#000000',
  forbidden: 'rgba(128, 128, 128, 0.55)',
  // the participant's own tool: purple, so that it is never mistaken for a blue movable object
  tool: '#9b2fce',
};

/** A level colour (name, [r, g, b] or [r, g, b, a] with 0..255 components) as a CSS colour. */
export function cssColor(color, fallback) {
  if (color === null || color === undefined) return fallback;
  if (typeof color === 'string') return color === 'grey' ? 'grey' : color;
  if (Array.isArray(color) && (color.length === 3 || color.length === 4)) {
    const [r, g, b] = color.map((c) => Math.max(0, Math.min(255, Math.round(Number(c)))));
    const a = color.length === 4 ? Math.max(0, Math.min(1, Number(color[3]) / 255)) : 1;
    return `rgba(${r}, ${g}, ${b}, ${a})`;
  }
  return fallback;
}

/** Names of the objects the goal is about (drawn red when the file gives no colour). */
export function targetNames(level) {
  const g = level.goal || {};
  if (g.type === 'SpecificInGoal') return [g.object];
  if (g.type === 'ManyInGoal' || g.type === 'SpecificTouch') return [...g.objects];
  return [];
}

function density(level, obj) {
  return obj.density === null || obj.density === undefined ? level.defaults.density : obj.density;
}

/** True when the object moves (the server sends a trajectory for it). */
export function isDynamic(level, obj) {
  return obj.type !== 'Goal' && density(level, obj) > 0;
}

function roleColor(level, name, obj, dynamic) {
  if (targetNames(level).includes(name)) return COLORS.target;
  if (obj.type === 'Goal') return COLORS.goal;
  return dynamic ? COLORS.movable : COLORS.static;
}

/** One drawable body: {name, dynamic, origin: [x, y], shapes: [{kind, fill, ...local geometry}]}. */
export function bodyOf(level, name, obj) {
  const dynamic = isDynamic(level, obj);
  const color = cssColor(obj.color, roleColor(level, name, obj, dynamic));
  let origin = [0, 0];
  const shapes = [];
  switch (obj.type) {
    case 'Ball':
      origin = dynamic ? [obj.position[0], obj.position[1]] : [0, 0];
      shapes.push({ kind: 'circle', center: dynamic ? [0, 0] : obj.position, radius: obj.radius, fill: color });
      break;
    case 'Poly':
    case 'Goal':
    case 'Compound': {
      const polys = obj.type === 'Compound' ? obj.polys : [obj.vertices];
      if (dynamic) origin = compoundCentroid(polys);
      const fill = obj.type === 'Goal' ? cssColor(obj.color, COLORS.goal) : color;
      for (const p of polys) shapes.push({ kind: 'polygon', vertices: translate(p, -origin[0], -origin[1]), fill });
      break;
    }
    case 'Segment':
      if (dynamic) origin = [(obj.p1[0] + obj.p2[0]) / 2, (obj.p1[1] + obj.p2[1]) / 2];
      shapes.push({
        kind: 'capsule',
        p1: [obj.p1[0] - origin[0], obj.p1[1] - origin[1]],
        p2: [obj.p2[0] - origin[0], obj.p2[1] - origin[1]],
        radius: obj.width / 2,
        fill: color,
      });
      break;
    case 'Container': {
      if (dynamic) origin = centroid(obj.points);
      const wallColor = cssColor(obj.outer_color, color);
      if (obj.inner_color !== null && obj.inner_color !== undefined) {
        // the inside of the cup is drawn first, under its walls
        shapes.push({ kind: 'polygon', vertices: translate(obj.points, -origin[0], -origin[1]), fill: cssColor(obj.inner_color, COLORS.goal) });
      }
      for (const w of containerWalls(obj.points, obj.width)) {
        shapes.push({ kind: 'polygon', vertices: translate(w, -origin[0], -origin[1]), fill: wallColor });
      }
      break;
    }
    default:
      throw new TypeError(`object ${name}: unknown type ${obj.type}`);
  }
  return { name, dynamic, origin, shapes, region: obj.type === 'Goal' };
}

/** The tool as the body the server adds ("PLACED"): its origin is the centre of mass of its polygons. */
export function toolBody(level, tool, x, y, fill = COLORS.tool) {
  const polys = toolPolygons(level, tool, x, y);
  const origin = compoundCentroid(polys);
  return {
    name: 'PLACED',
    dynamic: true,
    origin,
    shapes: polys.map((p) => ({ kind: 'polygon', vertices: translate(p, -origin[0], -origin[1]), fill })),
  };
}

/** Everything to draw for a level: goal regions first, then solid bodies in file order, forbidden regions on top. */
export function buildScene(level) {
  const bodies = Object.entries(level.objects).map(([name, obj]) => bodyOf(level, name, obj));
  const forbidden = Object.entries(level.forbidden || {}).map(([name, f]) => ({
    name,
    vertices: f.vertices,
    fill: f.color === 'grey' || f.color === undefined ? COLORS.forbidden : cssColor(f.color, COLORS.forbidden),
  }));
  return {
    width: level.world.width,
    height: level.world.height,
    background: cssColor(level.world.background, '#ffffff'),
    bodies: [...bodies.filter((b) => b.region), ...bodies.filter((b) => !b.region)],
    forbidden,
  };
}

/** A local point of a body at pose [x, y, angle] (angle counter-clockwise, y up) in world coordinates. */
export function localToWorld([lx, ly], pose) {
  const [x, y, a] = pose;
  const c = Math.cos(a);
  const s = Math.sin(a);
  return [x + lx * c - ly * s, y + lx * s + ly * c];
}

function tracePolygon(ctx, viewport, vertices, pose) {
  ctx.beginPath();
  vertices.forEach((v, i) => {
    const [wx, wy] = localToWorld(v, pose);
    const [px, py] = viewport.toCanvas(wx, wy);
    if (i === 0) ctx.moveTo(px, py);
    else ctx.lineTo(px, py);
  });
  ctx.closePath();
}

/** Draw one body at a pose (defaults to where it starts). */
export function drawBody(ctx, viewport, body, pose = [body.origin[0], body.origin[1], 0], alpha = 1) {
  ctx.save();
  ctx.globalAlpha = alpha;
  for (const shape of body.shapes) {
    ctx.fillStyle = shape.fill;
    ctx.strokeStyle = shape.fill;
    if (shape.kind === 'polygon') {
      tracePolygon(ctx, viewport, shape.vertices, pose);
      ctx.fill();
      // a hairline in the same colour closes the anti-aliasing seams between a compound's parts
      ctx.lineWidth = 1;
      ctx.stroke();
    } else if (shape.kind === 'circle') {
      const [wx, wy] = localToWorld(shape.center, pose);
      const [px, py] = viewport.toCanvas(wx, wy);
      ctx.beginPath();
      ctx.arc(px, py, viewport.length(shape.radius), 0, 2 * Math.PI);
      ctx.fill();
    } else if (shape.kind === 'capsule') {
      const a = viewport.toCanvas(...localToWorld(shape.p1, pose));
      const b = viewport.toCanvas(...localToWorld(shape.p2, pose));
      ctx.lineWidth = viewport.length(2 * shape.radius);
      ctx.lineCap = 'round';
      ctx.beginPath();
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(b[0], b[1]);
      ctx.stroke();
    }
  }
  ctx.restore();
}

/**
 * Draw the scene. `poses` maps body names to [x, y, angle] (from a trajectory); bodies without a
 * pose are drawn where they start. `extra` bodies (the placed tool) are drawn last.
 */
export function drawScene(ctx, viewport, scene, poses = {}, extra = []) {
  ctx.save();
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, viewport.pixelWidth, viewport.pixelHeight);
  ctx.fillStyle = scene.background;
  const [x0, y0] = viewport.toCanvas(0, scene.height);
  ctx.fillRect(x0, y0, viewport.length(scene.width), viewport.length(scene.height));
  for (const region of scene.forbidden) {
    ctx.fillStyle = region.fill;
    tracePolygon(ctx, viewport, region.vertices, [0, 0, 0]);
    ctx.fill();
  }
  for (const body of scene.bodies) {
    const pose = body.dynamic ? poses[body.name] : undefined;
    drawBody(ctx, viewport, body, pose || [body.origin[0], body.origin[1], 0]);
  }
  for (const body of extra) drawBody(ctx, viewport, body, poses[body.name] || [body.origin[0], body.origin[1], 0]);
  ctx.restore();
}

/**
 * The ghost of a tool under the pointer: translucent blue where it may go, red and crossed out
 * where it may not (overlap, forbidden region, outside the world).
 */
export function drawGhost(ctx, viewport, level, tool, x, y, legal) {
  const body = toolBody(level, tool, x, y, legal ? COLORS.tool : COLORS.target);
  drawBody(ctx, viewport, body, undefined, legal ? 0.45 : 0.35);
  if (!legal) {
    // a cross over the tool's extent: visible without relying on colour alone
    const pts = body.shapes.flatMap((s) => s.vertices.map((v) => localToWorld(v, [body.origin[0], body.origin[1], 0])));
    const xs = pts.map((p) => p[0]);
    const ys = pts.map((p) => p[1]);
    const a = viewport.toCanvas(Math.min(...xs), Math.min(...ys));
    const b = viewport.toCanvas(Math.max(...xs), Math.max(...ys));
    ctx.save();
    ctx.strokeStyle = COLORS.target;
    ctx.lineWidth = Math.max(2, viewport.length(2));
    ctx.beginPath();
    ctx.moveTo(a[0], a[1]);
    ctx.lineTo(b[0], b[1]);
    ctx.moveTo(a[0], b[1]);
    ctx.lineTo(b[0], a[1]);
    ctx.stroke();
    ctx.restore();
  }
}
