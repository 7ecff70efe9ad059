// Client-side placement legality and the shapes of a level, for feedback only: the server judges.
//
// The rule is game/legality.py's: a placement is legal when the click lies strictly inside the
// world and no polygon of the tool overlaps or TOUCHES any shape of the initial scene — solid
// objects, container walls, goal regions, container interiors (the polygon of the container's
// points) and forbidden regions. Balls are circles and Segments are capsules (radius width/2),
// as in pymunk. Verdicts are computed from a signed clearance (> 0: a gap; <= 0: touching or
// overlapping) so a test can tell an exact tie from a clear verdict.

/** Shoelace area: positive for counter-clockwise, negative for clockwise (y up). */
export function signedArea(vertices) {
  let total = 0;
  const n = vertices.length;
  for (let i = 0; i < n; i++) {
    const [x1, y1] = vertices[i];
    const [x2, y2] = vertices[(i + 1) % n];
    total += x1 * y2 - x2 * y1;
  }
  return total / 2;
}

export function area(vertices) {
  return Math.abs(signedArea(vertices));
}

/** Area centroid of a simple polygon of either winding (mean of the vertices when degenerate). */
export function centroid(vertices) {
  let a2 = 0;
  let cx = 0;
  let cy = 0;
  const n = vertices.length;
  for (let i = 0; i < n; i++) {
    const [x1, y1] = vertices[i];
    const [x2, y2] = vertices[(i + 1) % n];
    const cross = x1 * y2 - x2 * y1;
    a2 += cross;
    cx += (x1 + x2) * cross;
    cy += (y1 + y2) * cross;
  }
  if (a2 === 0) {
    let sx = 0;
    let sy = 0;
    for (const [x, y] of vertices) {
      sx += x;
      sy += y;
    }
    return [sx / n, sy / n];
  }
  return [cx / (3 * a2), cy / (3 * a2)];
}

/** Area-weighted centroid of several polygons: where a compound body's centre of mass is. */
export function compoundCentroid(polys) {
  let total = 0;
  let cx = 0;
  let cy = 0;
  for (const p of polys) {
    const a = area(p);
    const [x, y] = centroid(p);
    total += a;
    cx += a * x;
    cy += a * y;
  }
  if (total === 0) return centroid(polys.flat());
  return [cx / total, cy / total];
}

export function translate(vertices, dx, dy) {
  return vertices.map(([x, y]) => [x + dx, y + dy]);
}

/** The polygon wound clockwise in the y-up frame (the original game's convention). */
export function clockwise(vertices) {
  const pts = vertices.map(([x, y]) => [Number(x), Number(y)]);
  if (signedArea(pts) > 0) pts.reverse();
  return pts;
}

// Python's float modulo (the result takes the divisor's sign), needed to reproduce the mitre rule.
function pyMod(a, m) {
  const r = a % m;
  return r !== 0 && r < 0 !== m < 0 ? r + m : r;
}

// End-cap offsets perpendicular to the segment's dominant axis (the original snaps caps to an axis).
function axisOffsets(dx, dy, r) {
  const ang = Math.atan2(dy, dx);
  const q = Math.PI / 4;
  if (-3 * q <= ang && ang <= -q) return [[-r, 0], [r, 0]]; // going down
  if (q <= ang && ang <= 3 * q) return [[r, 0], [-r, 0]]; // going up
  if (-q <= ang && ang <= q) return [[0, -r], [0, r]]; // going right
  return [[0, r], [0, -r]]; // going left
}

// Convex hull by monotone chain, counter-clockwise (orders a wall's four corners).
function hull(points) {
  const seen = new Map();
  for (const p of points) seen.set(`${p[0]},${p[1]}`, p);
  const pts = [...seen.values()].sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  if (pts.length <= 2) return pts;
  const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const lower = [];
  for (const p of pts) {
    while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], p) <= 0) lower.pop();
    lower.push(p);
  }
  const upper = [];
  for (const p of [...pts].reverse()) {
    while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], p) <= 0) upper.pop();
    upper.push(p);
  }
  return lower.slice(0, -1).concat(upper.slice(0, -1));
}

/**
 * The wall polygons of a container (same rule as game/geometry.py container_walls): each segment
 * of the open poly-line thickened by ±width/2, joints mitred on the corner bisector's diagonal,
 * square end caps snapped to an axis. Returns clockwise convex polygons.
 */
export function containerWalls(points, width) {
  const r = width / 2;
  const pts = points.map(([x, y]) => [Number(x), Number(y)]);
  const [o1, o2] = axisOffsets(pts[1][0] - pts[0][0], pts[1][1] - pts[0][1], r);
  let prev1 = [pts[0][0] + o1[0], pts[0][1] + o1[1]];
  let prev2 = [pts[0][0] + o2[0], pts[0][1] + o2[1]];
  const walls = [];
  for (let i = 1; i < pts.length - 1; i++) {
    const [px, py] = pts[i];
    const am = Math.atan2(pts[i - 1][1] - py, pts[i - 1][0] - px);
    const ap = Math.atan2(pts[i + 1][1] - py, pts[i + 1][0] - px);
    const bis = ap + pyMod(am - ap, 2 * Math.PI) / 2;
    const sx = Math.cos(bis) >= 0 ? r : -r;
    const sy = Math.sin(bis) >= 0 ? r : -r;
    const a = [px + sx, py + sy];
    const b = [px - sx, py - sy];
    walls.push(clockwise(hull([prev1, prev2, a, b])));
    prev1 = a; // each wall shares its mitre edge with the next one
    prev2 = b;
  }
  const last = pts[pts.length - 1];
  const before = pts[pts.length - 2];
  const [e1, e2] = axisOffsets(before[0] - last[0], before[1] - last[1], r);
  walls.push(clockwise(hull([prev1, prev2, [last[0] + e1[0], last[1] + e1[1]], [last[0] + e2[0], last[1] + e2[1]]])));
  return walls;
}

// ---- signed clearance between a convex polygon and a convex point set ----------------------

function edgesOf(pts) {
  if (pts.length < 2) return [];
  if (pts.length === 2) return [[pts[0], pts[1]]];
  return pts.map((p, i) => [p, pts[(i + 1) % pts.length]]);
}

function pointSegmentDistance(p, a, b) {
  const dx = b[0] - a[0];
  const dy = b[1] - a[1];
  const len2 = dx * dx + dy * dy;
  let t = len2 > 0 ? ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2 : 0;
  t = Math.max(0, Math.min(1, t));
  return Math.hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy));
}

/**
 * Signed clearance between convex point sets `a` and `b` (each a polygon, a segment [p1, p2] or a
 * single point [p]): the exact distance when they are apart, 0 when they touch, and minus the
 * smallest separating-axis penetration when they overlap.
 */
export function convexClearance(a, b) {
  let maxGap = -Infinity;
  for (const [p, q] of [...edgesOf(a), ...edgesOf(b)]) {
    const ex = q[0] - p[0];
    const ey = q[1] - p[1];
    const len = Math.hypot(ex, ey);
    if (len === 0) continue;
    const nx = -ey / len;
    const ny = ex / len;
    let minA = Infinity;
    let maxA = -Infinity;
    let minB = Infinity;
    let maxB = -Infinity;
    for (const v of a) {
      const d = v[0] * nx + v[1] * ny;
      if (d < minA) minA = d;
      if (d > maxA) maxA = d;
    }
    for (const v of b) {
      const d = v[0] * nx + v[1] * ny;
      if (d < minB) minB = d;
      if (d > maxB) maxB = d;
    }
    const gap = Math.max(minB - maxA, minA - maxB);
    if (gap > maxGap) maxGap = gap;
  }
  if (maxGap <= 0) return maxGap;
  // apart: for disjoint convex sets the distance is reached between a vertex and an edge
  let best = Infinity;
  for (const v of a) for (const [p, q] of edgesOf(b)) best = Math.min(best, pointSegmentDistance(v, p, q));
  for (const v of b) for (const [p, q] of edgesOf(a)) best = Math.min(best, pointSegmentDistance(v, p, q));
  if (a.length === 1 && b.length === 1) best = Math.hypot(a[0][0] - b[0][0], a[0][1] - b[0][1]);
  return best;
}

/** Signed clearance between a convex polygon and one scene shape (see sceneShapes). */
export function shapeClearance(poly, shape) {
  if (shape.kind === 'circle') return convexClearance(poly, [shape.center]) - shape.radius;
  if (shape.kind === 'capsule') return convexClearance(poly, [shape.p1, shape.p2]) - shape.radius;
  return convexClearance(poly, shape.vertices);
}

function bbox(pts, pad = 0) {
  let x0 = Infinity;
  let y0 = Infinity;
  let x1 = -Infinity;
  let y1 = -Infinity;
  for (const [x, y] of pts) {
    x0 = Math.min(x0, x);
    y0 = Math.min(y0, y);
    x1 = Math.max(x1, x);
    y1 = Math.max(y1, y);
  }
  return [x0 - pad, y0 - pad, x1 + pad, y1 + pad];
}

function shapeBox(shape) {
  if (shape.kind === 'circle') return bbox([shape.center], shape.radius);
  if (shape.kind === 'capsule') return bbox([shape.p1, shape.p2], shape.radius);
  return bbox(shape.vertices);
}

/**
 * Every shape of the level's initial scene that a tool may not overlap or touch:
 * [{name, kind: 'polygon'|'circle'|'capsule', vertices | center+radius | p1+p2+radius, box}].
 */
export function sceneShapes(level) {
  const shapes = [];
  const poly = (name, vertices) => shapes.push({ name, kind: 'polygon', vertices });
  for (const [name, obj] of Object.entries(level.objects)) {
    switch (obj.type) {
      case 'Ball':
        shapes.push({ name, kind: 'circle', center: obj.position, radius: obj.radius });
        break;
      case 'Poly':
      case 'Goal':
        poly(name, obj.vertices);
        break;
      case 'Compound':
        for (const p of obj.polys) poly(name, p);
        break;
      case 'Segment':
        shapes.push({ name, kind: 'capsule', p1: obj.p1, p2: obj.p2, radius: obj.width / 2 });
        break;
      case 'Container':
        for (const w of containerWalls(obj.points, obj.width)) poly(name, w);
        poly(name, obj.points); // the inside of the cup
        break;
      default:
        throw new TypeError(`object ${name}: unknown type ${obj.type}`);
    }
  }
  for (const [name, region] of Object.entries(level.forbidden || {})) poly(name, region.vertices);
  for (const s of shapes) s.box = shapeBox(s);
  return shapes;
}

/** The tool's polygons in world coordinates for a click at (x, y). */
export function toolPolygons(level, tool, x, y) {
  return level.tools[tool].map((p) => translate(p, x, y));
}

const fmt = (v) => String(Number(v.toPrecision(6)));

/**
 * Whether `tool` may be placed with its origin at (x, y): {legal, reason, hits, clearance}.
 * `clearance` is the smallest signed clearance to any scene shape (Infinity when none is near);
 * pass `shapes` (from sceneShapes) to avoid rebuilding them on every pointer move.
 */
export function checkPlacement(level, tool, x, y, shapes = sceneShapes(level)) {
  if (!Object.hasOwn(level.tools, tool)) {
    return { legal: false, reason: `unknown tool ${tool}`, hits: [], clearance: -Infinity };
  }
  if (!(Number.isFinite(x) && Number.isFinite(y))) {
    return { legal: false, reason: 'the position must be finite numbers', hits: [], clearance: -Infinity };
  }
  const { width, height } = level.world;
  if (!(x > 0 && x < width && y > 0 && y < height)) {
    return { legal: false, reason: `the click (${fmt(x)}, ${fmt(y)}) is outside the world`, hits: [], clearance: -Infinity };
  }
  const hits = [];
  let clearance = Infinity;
  for (const poly of toolPolygons(level, tool, x, y)) {
    const [px0, py0, px1, py1] = bbox(poly);
    for (const shape of shapes) {
      const [sx0, sy0, sx1, sy1] = shape.box;
      // boxes more than a unit apart cannot touch; the margin keeps the clearance exact near ties
      if (px0 > sx1 + 1 || sx0 > px1 + 1 || py0 > sy1 + 1 || sy0 > py1 + 1) continue;
      const c = shapeClearance(poly, shape);
      if (c < clearance) clearance = c;
      if (c <= 0 && !hits.includes(shape.name)) hits.push(shape.name);
    }
  }
  if (hits.length) {
    return { legal: false, reason: `the tool would overlap or touch ${hits.join(', ')}`, hits, clearance };
  }
  return { legal: true, reason: null, hits, clearance };
}
