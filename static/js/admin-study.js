// The dashboard's pictures of the study: per level every placement on the scene (colour by tool, successes
// ringed), first placements apart, a heat map, the model's predicted first placements; the solution curve,
// solve times, attempts per participant and the pair balance.
//
// Every picture is drawn from the server's JSON (/api/admin/dashboard/*, /api/levels/{id}/predictions) and
// leaves what it drew in its canvas's data-drawn attribute (backing-store pixels).

import { drawBarChart, drawLineChart, histogram } from './charts.js';
import { SUCCESS_RING, drawHeatMap, drawPlacementMap, toolColors } from './placement-maps.js';

const LEVEL_COLOR = '#d62728';
const ALL_COLOR = '#555555';
const PAIR_COLORS = ['#1f77b4', '#ff7f0e'];
const PREDICTION_N = 20;
const POLL_MS = 2000;

function cell(row, value, num = false) {
  const td = document.createElement('td');
  td.textContent = value === null || value === undefined ? '' : String(value);
  if (num) td.className = 'num';
  row.append(td);
  return td;
}

function keep(canvas, drawn) {
  canvas.dataset.drawn = JSON.stringify(drawn);
  return drawn;
}

/** A number with two significant digits at most, no trailing zeros (bin edges). */
export function short(v) {
  return String(Number(v.toPrecision(2)));
}

/** Two samples binned alike (the bins of both together): [{label, values: [count in a, count in b]}]. */
export function pairedBins(a, b, { nBins = 8, integers = false, scale = 1, unit = '' } = {}) {
  const bins = histogram([...a, ...b], { nBins, integers });
  if (!bins.length) return [];
  const width = bins[0].hi - bins[0].lo + (integers ? 1 : 0);
  const at = (v) => Math.min(bins.length - 1, Math.floor(v / width));
  const counts = [a, b].map((values) => {
    const c = bins.map(() => 0);
    for (const v of values) c[at(v)] += 1;
    return c;
  });
  return bins.map((bin, i) => ({
    label: integers ? (bin.hi > bin.lo ? `${bin.lo}–${bin.hi}` : String(bin.lo)) : `≤ ${short(bin.hi / scale)}${unit}`,
    values: [counts[0][i], counts[1][i]],
  }));
}

/** The level to show first: the trial level with the most attempts, else the practice level, else the first. */
export function busiestLevel(levels) {
  const byAttempts = (list) => list.filter((l) => l.attempts > 0).sort((a, b) => b.attempts - a.attempts)[0];
  return (byAttempts(levels.filter((l) => !l.practice)) || byAttempts(levels) || levels[0])?.level_id ?? null;
}

export class StudyView {
  /** @param {object} o {api, root: the dashboard element, say(text)} */
  constructor({ api, root, say }) {
    this.api = api;
    this.root = root;
    this.say = say;
    this.levelId = null;
    this.includeTest = false;
    this.summary = null;
    this.picture = null;
    this.predictionFor = null; // the level whose prediction is asked for or shown
    this.pollTimer = null;
    root.querySelector('#predict').addEventListener('click', () => this.predict());
  }

  get(path) {
    return this.api.request('GET', path, undefined, { admin: true, retry: false });
  }

  async refresh(includeTest) {
    this.includeTest = includeTest;
    const flag = includeTest ? '?include_test=true' : '';
    const [stats, summary] = await Promise.all([this.api.adminStats(includeTest), this.get(`/api/admin/dashboard/summary${flag}`)]);
    this.summary = summary;
    this.levelStats(stats, summary);
    if (!this.levelId) this.levelId = busiestLevel(summary.levels);
    if (this.levelId) this.picture = await this.get(`/api/admin/dashboard/levels/${encodeURIComponent(this.levelId)}${flag}`);
    this.draw();
  }

  levelStats(stats, summary) {
    const byId = Object.fromEntries(stats.map((l) => [l.level_id, l]));
    this.root.querySelector('#stats tbody').replaceChildren(...summary.levels.map((lv) => {
      const l = byId[lv.level_id] || { participants: 0, attempts: 0, solved: 0, solve_rate: null };
      const tr = document.createElement('tr');
      tr.dataset.levelId = lv.level_id;
      tr.classList.toggle('selected', lv.level_id === this.levelId);
      const b = document.createElement('button');
      b.type = 'button';
      b.textContent = lv.level_id + (lv.practice ? ' (practice)' : '');
      b.addEventListener('click', () => this.select(lv.level_id));
      cell(tr, '').append(b);
      cell(tr, l.participants, true);
      cell(tr, l.attempts, true);
      cell(tr, l.solved, true);
      cell(tr, l.solve_rate === null || l.solve_rate === undefined ? '' : `${Math.round(100 * l.solve_rate)} %`, true);
      cell(tr, l.median_solve_time_ms ? (l.median_solve_time_ms / 1000).toFixed(1) : '', true);
      cell(tr, l.median_attempts_to_solve ?? '', true);
      return tr;
    }));
  }

  async select(levelId) {
    this.levelId = levelId;
    for (const tr of this.root.querySelectorAll('#stats tbody tr')) tr.classList.toggle('selected', tr.dataset.levelId === levelId);
    try {
      await this.refresh(this.includeTest);
    } catch (err) {
      this.say(`Cannot load level ${levelId}: ${err.message}`);
    }
  }

  draw() {
    const $ = (sel) => this.root.querySelector(sel);
    const s = this.summary;
    const pic = this.picture;
    const level = pic?.level_id === this.levelId ? pic : null;
    const top = Math.max(1, s.curve.length, level?.curve.length || 0);
    const series = [{ name: 'all levels', color: ALL_COLOR, points: s.curve.map((p) => [p.k, p.share]) }];
    if (level) series.push({ name: this.levelId, color: LEVEL_COLOR, points: level.curve.map((p) => [p.k, p.share]) });
    keep($('#chart-curve'), drawLineChart($('#chart-curve'), {
      series, xMax: top, yMax: 1, xLabel: 'attempts k', yLabel: 'share solved', yFormat: (v) => `${Math.round(100 * v)} %`,
    }));
    const levelTimes = level ? level.participants.filter((p) => p.solve_time_ms !== null).map((p) => p.solve_time_ms) : [];
    const names = [{ name: this.levelId || 'level', color: LEVEL_COLOR }, { name: 'all levels', color: ALL_COLOR }];
    keep($('#chart-times'), drawBarChart($('#chart-times'), {
      groups: pairedBins(levelTimes, s.solve_times_ms, { scale: 1000, unit: ' s' }), series: names,
      xLabel: 'solved within (s)', yLabel: 'participants',
    }));
    const levelAttempts = level ? level.participants.map((p) => p.attempts) : [];
    keep($('#chart-attempts'), drawBarChart($('#chart-attempts'), {
      groups: pairedBins(levelAttempts, s.attempts_per_participant, { integers: true }),
      series: [{ name: 'on this level', color: LEVEL_COLOR }, { name: 'over all levels', color: ALL_COLOR }],
      xLabel: 'attempts', yLabel: 'participants',
    }));
    keep($('#chart-pairs'), drawBarChart($('#chart-pairs'), {
      groups: s.pairs.map((p) => ({ label: p.pair, values: p.members.map((m) => m.sessions) })),
      series: [0, 1].map((i) => ({ name: `member ${'AB'[i]}`, color: PAIR_COLORS[i] })),
      xLabel: 'pair', yLabel: 'live sessions',
    }));
    if (level) this.drawLevel(level);
  }

  drawLevel(pic) {
    const $ = (sel) => this.root.querySelector(sel);
    $('#level-name').textContent = pic.level_id;
    const colors = toolColors(pic.tools);
    this.legend(colors);
    keep($('#pic-all'), drawPlacementMap($('#pic-all'), pic.level, pic.placements, colors));
    keep($('#pic-first'), drawPlacementMap($('#pic-first'), pic.level, pic.placements.filter((p) => p.first), colors));
    keep($('#pic-heat'), drawHeatMap($('#pic-heat'), pic.level, pic.placements));
    if (this.predictionFor !== pic.level_id) {
      this.stopPolling();
      this.predictionFor = null;
      $('#model-status').textContent = '';
      keep($('#pic-model'), drawHeatMap($('#pic-model'), pic.level, [], { ramp: 'cool' }));
    } else if (this.prediction) {
      this.drawPrediction(pic, this.prediction);
    }
  }

  legend(colors) {
    const el = this.root.querySelector('#legend');
    el.replaceChildren(...Object.entries(colors).map(([tool, color]) => {
      const span = document.createElement('span');
      const dot = document.createElement('span');
      dot.className = 'swatch';
      dot.style.background = color;
      span.append(dot, tool);
      return span;
    }), (() => {
      const span = document.createElement('span');
      const dot = document.createElement('span');
      dot.className = 'swatch ring';
      dot.style.borderColor = SUCCESS_RING;
      span.append(dot, 'solved the level');
      return span;
    })());
  }

  stopPolling() {
    clearTimeout(this.pollTimer);
    this.pollTimer = null;
  }

  /** Ask the model for the level's first placements (computed once per level on the server, then cached). */
  async predict() {
    const levelId = this.levelId;
    if (!levelId) return;
    this.stopPolling();
    this.predictionFor = levelId;
    this.prediction = null;
    const status = this.root.querySelector('#model-status');
    status.textContent = 'asking the model…';
    let answer;
    try {
      answer = await this.get(`/api/levels/${encodeURIComponent(levelId)}/predictions?n=${PREDICTION_N}`);
    } catch (err) {
      status.textContent = `not available: ${err.message}`;
      return;
    }
    if (this.predictionFor !== levelId) return;
    if (answer.status === 'pending') {
      status.textContent = 'the model is working on it…';
      this.pollTimer = setTimeout(() => this.predict(), POLL_MS);
      return;
    }
    this.prediction = answer;
    status.textContent = `${answer.variant} model, ${answer.placements.length} placements`;
    if (this.picture?.level_id === levelId) this.drawPrediction(this.picture, answer);
  }

  drawPrediction(pic, answer) {
    const canvas = this.root.querySelector('#pic-model');
    const drawn = drawHeatMap(canvas, pic.level, answer.placements, { ramp: 'cool' });
    keep(canvas, { ...drawn, variant: answer.variant, placements: answer.placements.length });
  }
}
