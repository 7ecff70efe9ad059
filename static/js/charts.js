// Small canvas charts for the dashboard: a line chart and a grouped bar chart, with axes and labels.
//
// Each drawing function returns what it drew, in the canvas's backing-store pixels (the dashboard puts it
// in the canvas's data-drawn attribute, so a test can compare the picture with the data and read the pixels
// back). Pure helpers (ticks, histogram bins) are exported for the unit tests.

const FONT_PX = 12;
const AXIS = '#333333';
const GRID = '#dddddd';

/** Size the backing store to the canvas's CSS box times the device pixel ratio; returns the ratio used. */
export function fitCanvas(canvas, dpr = globalThis.devicePixelRatio || 1) {
  const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
  if (canvas.width !== w) canvas.width = w;
  if (canvas.height !== h) canvas.height = h;
  return dpr;
}

/** About `n` round tick values from 0 to at least `max` (steps of 1, 2, 2.5 or 5 times a power of ten). */
export function niceTicks(max, n = 5) {
  const top = max > 0 ? max : 1;
  const raw = top / n;
  const p = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * p).find((s) => s >= raw) || raw;
  const ticks = [];
  for (let v = 0; v <= top + step * 1e-9; v += step) ticks.push(Number(v.toPrecision(12)));
  if (ticks[ticks.length - 1] < top) ticks.push(Number((ticks[ticks.length - 1] + step).toPrecision(12)));
  return ticks;
}

/**
 * Histogram bins of `values` with `nBins` equal bins from 0 to the largest value (integers get one bin per
 * value when there are few): [{lo, hi, count}]. Empty input gives no bins.
 */
export function histogram(values, { nBins = 8, integers = false } = {}) {
  if (!values.length) return [];
  const max = Math.max(...values);
  if (integers) {
    const width = Math.max(1, Math.ceil((max + 1) / nBins));
    const bins = [];
    for (let lo = 0; lo <= max; lo += width) bins.push({ lo, hi: lo + width - 1, count: 0 });
    for (const v of values) bins[Math.floor(v / width)].count += 1;
    return bins;
  }
  const width = max > 0 ? max / nBins : 1;
  const bins = Array.from({ length: nBins }, (_, i) => ({ lo: i * width, hi: (i + 1) * width, count: 0 }));
  for (const v of values) bins[Math.min(nBins - 1, Math.floor(v / width))].count += 1;
  return bins;
}

function frame(canvas, dpr, { xLabel, yLabel }) {
  const ctx = canvas.getContext('2d');
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = '#ffffff';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  const f = FONT_PX * dpr;
  const box = { left: 4.2 * f, right: canvas.width - f, top: 2 * f, bottom: canvas.height - 3 * f }; // legend above
  ctx.font = `${f}px system-ui, sans-serif`;
  ctx.fillStyle = AXIS;
  ctx.textAlign = 'center';
  ctx.textBaseline = 'alphabetic';
  if (xLabel) ctx.fillText(xLabel, (box.left + box.right) / 2, canvas.height - 0.4 * f);
  if (yLabel) {
    ctx.save();
    ctx.translate(1.1 * f, (box.top + box.bottom) / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.fillText(yLabel, 0, 0);
    ctx.restore();
  }
  return { ctx, box, f };
}

function yAxis(ctx, box, f, ticks, format) {
  const top = ticks[ticks.length - 1];
  const y = (v) => box.bottom - (v / top) * (box.bottom - box.top);
  ctx.textAlign = 'right';
  ctx.textBaseline = 'middle';
  for (const t of ticks) {
    ctx.strokeStyle = GRID;
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(box.left, y(t));
    ctx.lineTo(box.right, y(t));
    ctx.stroke();
    ctx.fillStyle = AXIS;
    ctx.fillText(format(t), box.left - 0.4 * f, y(t));
  }
  ctx.strokeStyle = AXIS;
  ctx.beginPath();
  ctx.moveTo(box.left, box.top);
  ctx.lineTo(box.left, box.bottom);
  ctx.lineTo(box.right, box.bottom);
  ctx.stroke();
  return y;
}

/**
 * A line chart with markers. `series`: [{name, color, points: [[x, y], ...]}]; x runs over the integers
 * 1..xMax (attempts), y from 0 to yMax. Returns {series: [{name, points: [{x, y, px, py}]}]}.
 */
export function drawLineChart(canvas, { series, xMax, yMax = 1, xLabel, yLabel, yFormat = (v) => String(v) }) {
  const dpr = fitCanvas(canvas);
  const { ctx, box, f } = frame(canvas, dpr, { xLabel, yLabel });
  const ticks = niceTicks(yMax, 4);
  const y = yAxis(ctx, box, f, ticks, yFormat);
  const n = Math.max(1, xMax);
  const x = (k) => box.left + ((k - 0.5) / n) * (box.right - box.left);
  ctx.textAlign = 'center';
  ctx.textBaseline = 'top';
  ctx.fillStyle = AXIS;
  const every = Math.ceil(n / 12);
  for (let k = 1; k <= n; k += every) ctx.fillText(String(k), x(k), box.bottom + 0.3 * f);
  const drawn = [];
  for (const s of series) {
    const pts = s.points.map(([k, v]) => ({ x: k, y: v, px: x(k), py: y(v) }));
    ctx.strokeStyle = s.color;
    ctx.fillStyle = s.color;
    ctx.lineWidth = 2 * dpr;
    ctx.beginPath();
    pts.forEach((p, i) => (i ? ctx.lineTo(p.px, p.py) : ctx.moveTo(p.px, p.py)));
    ctx.stroke();
    for (const p of pts) {
      ctx.beginPath();
      ctx.arc(p.px, p.py, 4 * dpr, 0, 2 * Math.PI);
      ctx.fill();
    }
    drawn.push({ name: s.name, color: s.color, points: pts });
  }
  legend(ctx, box, f, series);
  return { series: drawn };
}

/**
 * Grouped bars. `groups`: [{label, values: [one per series]}]; `series`: [{name, color}]. Returns
 * {bars: [{group, series, value, x, y, w, h}]} (the bar's rectangle in backing-store pixels).
 */
export function drawBarChart(canvas, { groups, series, xLabel, yLabel }) {
  const dpr = fitCanvas(canvas);
  const { ctx, box, f } = frame(canvas, dpr, { xLabel, yLabel });
  const max = Math.max(1, ...groups.flatMap((g) => g.values));
  const ticks = niceTicks(max, 4).filter((t, i, all) => Number.isInteger(t) || i === all.length - 1);
  const y = yAxis(ctx, box, f, ticks, (v) => String(v));
  const slot = (box.right - box.left) / Math.max(1, groups.length);
  const barW = (slot * 0.8) / Math.max(1, series.length);
  const bars = [];
  let labelEnd = -Infinity; // a label that would overlap the one before is left out
  groups.forEach((g, i) => {
    const x0 = box.left + i * slot + slot * 0.1;
    g.values.forEach((v, j) => {
      const rect = { x: x0 + j * barW, y: y(v), w: barW * 0.92, h: box.bottom - y(v) };
      ctx.fillStyle = series[j].color;
      ctx.fillRect(rect.x, rect.y, rect.w, rect.h);
      bars.push({ group: g.label, series: series[j].name, value: v, ...rect });
    });
    const centre = box.left + (i + 0.5) * slot;
    const half = ctx.measureText(g.label).width / 2;
    if (centre - half > labelEnd + 0.5 * f) {
      ctx.fillStyle = AXIS;
      ctx.textAlign = 'center';
      ctx.textBaseline = 'top';
      ctx.fillText(g.label, centre, box.bottom + 0.3 * f);
      labelEnd = centre + half;
    }
  });
  if (series.length > 1) legend(ctx, box, f, series);
  return { bars };
}

function legend(ctx, box, f, series) {
  ctx.textAlign = 'left';
  ctx.textBaseline = 'middle';
  let x = box.left + 0.6 * f;
  for (const s of series) {
    ctx.fillStyle = s.color;
    ctx.fillRect(x, 0.3 * f, 0.9 * f, 0.9 * f);
    ctx.fillStyle = AXIS;
    ctx.fillText(s.name, x + 1.3 * f, 0.75 * f);
    x += 1.3 * f + ctx.measureText(s.name).width + 1.2 * f;
  }
}
