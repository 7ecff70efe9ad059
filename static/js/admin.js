// The experimenter dashboard: live sessions, per-level statistics, exports, replay of any attempt.
//
// Every request carries the experimenter token (kept in sessionStorage, so it is gone when the
// tab closes). Tables refresh every few seconds. A replay draws the attempt's trajectory with the
// same scene and player code the participants see.

import { Api, ApiError } from './api.js';
import { Viewport } from './coords.js';
import { buildScene, drawScene, toolBody } from './scene.js';
import { Player } from './player.js';

const TOKEN_KEY = 'vtlab.adminToken';
const REFRESH_MS = 3000;
const $ = (sel) => document.querySelector(sel);
const api = new Api();
let timer = null;
let player = null;

function cell(row, value, num = false) {
  const td = document.createElement('td');
  td.textContent = value === null || value === undefined ? '' : String(value);
  if (num) td.className = 'num';
  row.append(td);
  return td;
}

function say(text) {
  $('#admin-status').textContent = text;
}

async function refresh() {
  try {
    const [sessions, stats] = await Promise.all([api.adminSessions(), api.adminStats($('#include-test').checked)]);
    const body = $('#sessions tbody');
    body.replaceChildren(...sessions.map((s) => {
      const tr = document.createElement('tr');
      tr.dataset.sessionId = s.session_id;
      tr.dataset.phase = s.phase;
      const id = cell(tr, '');
      const b = document.createElement('button');
      b.type = 'button';
      b.textContent = s.session_id;
      b.addEventListener('click', () => detail(s.session_id));
      id.append(b);
      cell(tr, s.kind);
      cell(tr, s.status);
      cell(tr, s.phase);
      cell(tr, s.recruiter_id ? `${s.recruiter}: ${s.recruiter_id}` : '');
      cell(tr, `${Math.min(s.current_index, s.n_trials)} / ${s.n_trials}`, true);
      cell(tr, s.attempts, true);
      cell(tr, s.solved, true);
      cell(tr, (s.created_at || '').replace('T', ' ').slice(0, 19));
      return tr;
    }));
    $('#stats tbody').replaceChildren(...stats.map((l) => {
      const tr = document.createElement('tr');
      cell(tr, l.level_id);
      cell(tr, l.participants, true);
      cell(tr, l.attempts, true);
      cell(tr, l.solved, true);
      cell(tr, l.solve_rate === null ? '' : `${Math.round(100 * l.solve_rate)} %`, true);
      cell(tr, l.median_solve_time_ms === null ? '' : (l.median_solve_time_ms / 1000).toFixed(1), true);
      cell(tr, l.median_attempts_to_solve ?? l.median_attempts ?? '', true);
      return tr;
    }));
    $('#updated').textContent = `(updated ${new Date().toLocaleTimeString()})`;
    say('');
  } catch (err) {
    if (err instanceof ApiError && err.code === 'unauthorized') {
      stop();
      sessionStorage.removeItem(TOKEN_KEY);
      $('#dashboard').hidden = true;
      say('The token was not accepted. Enter the experimenter token printed by "vtlab serve" (or VTLAB_ADMIN_TOKEN).');
    } else {
      say(`Cannot refresh: ${err.message}`);
    }
  }
}

async function detail(sessionId) {
  const section = $('#detail');
  section.hidden = false;
  section.querySelector('[data-role=session-id]').textContent = sessionId;
  const rows = section.querySelector('[data-role=attempts]');
  try {
    const s = await api.adminSession(sessionId);
    rows.replaceChildren(...s.trials.flatMap((t) => t.attempts.map((a) => {
      const tr = document.createElement('tr');
      cell(tr, t.practice ? 'practice' : t.trial_order, true);
      cell(tr, t.level_id);
      cell(tr, a.attempt_num, true);
      cell(tr, a.tool);
      cell(tr, a.x.toFixed(1), true);
      cell(tr, a.y.toFixed(1), true);
      cell(tr, Math.round(a.client_time_ms), true);
      cell(tr, a.outcome);
      const b = document.createElement('button');
      b.type = 'button';
      b.textContent = 'replay';
      b.addEventListener('click', () => replay(sessionId, t.index, a.attempt_num));
      cell(tr, '').append(b);
      return tr;
    })));
  } catch (err) {
    say(`Cannot load session ${sessionId}: ${err.message}`);
  }
}

async function replay(sessionId, trialIndex, attemptNum) {
  const caption = $('#replay-caption');
  player?.stop();
  let data;
  try {
    // {level: public level JSON, attempt, result: Result.to_json()} for one logged attempt
    data = await api.request('GET', `/api/admin/sessions/${encodeURIComponent(sessionId)}/trials/${trialIndex}/attempts/${attemptNum}/replay`,
      undefined, { admin: true, retry: false });
  } catch (err) {
    caption.textContent = err instanceof ApiError && err.status === 404 && err.code === 'not_found'
      ? 'This server has no replay endpoint yet (GET /api/admin/sessions/{id}/trials/{index}/attempts/{n}/replay).'
      : `Cannot replay: ${err.message}`;
    return;
  }
  const canvas = $('#replay');
  const ctx = canvas.getContext('2d');
  const level = data.level;
  const scene = buildScene(level);
  const vp = new Viewport(level.world.width, level.world.height, canvas.width, canvas.height);
  const tool = toolBody(level, data.attempt.tool, data.attempt.x, data.attempt.y);
  caption.textContent = `${data.attempt.tool} at (${data.attempt.x.toFixed(1)}, ${data.attempt.y.toFixed(1)}): ${data.attempt.outcome}`;
  const traj = data.result?.trajectory;
  if (!traj) {
    drawScene(ctx, vp, scene, {}, [tool]);
    return;
  }
  player = new Player(traj, { onFrame: (poses) => drawScene(ctx, vp, scene, poses, [tool]) });
  player.play();
}

async function download(name) {
  try {
    const text = await api.adminExport(name);
    const type = name.endsWith('.json') ? 'application/json' : 'text/csv';
    const url = URL.createObjectURL(new Blob([text], { type }));
    const a = document.createElement('a');
    a.href = url;
    a.download = name;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  } catch (err) {
    say(`Export failed: ${err.message}`);
  }
}

function stop() {
  clearInterval(timer);
  timer = null;
}

function connect(token) {
  api.adminToken = token;
  sessionStorage.setItem(TOKEN_KEY, token);
  $('#dashboard').hidden = false;
  stop();
  refresh();
  timer = setInterval(refresh, REFRESH_MS);
}

$('#login').addEventListener('submit', (e) => {
  e.preventDefault();
  connect($('#token').value.trim());
});
$('#include-test').addEventListener('change', refresh);
for (const b of document.querySelectorAll('[data-export]')) b.addEventListener('click', () => download(b.dataset.export));
const saved = sessionStorage.getItem(TOKEN_KEY);
if (saved) connect(saved);
