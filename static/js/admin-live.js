// The dashboard's live monitor: sessions filtered and paged on the server, each with its current level,
// time left and last activity; a session's attempts and a replay of any of them in a dialog.

import { Viewport } from './coords.js';
import { buildScene, drawScene, toolBody } from './scene.js';
import { Player } from './player.js';
import { ApiError } from './api.js';
import { formatRemaining } from './game.js';

const IDLE_MS = 60_000; // a session quiet for longer is flagged in the table

/** "12 s", "4 min", "2 h" ago. */
export function formatAgo(ms) {
  const s = Math.max(0, Math.round(ms / 1000));
  if (s < 90) return `${s} s ago`;
  if (s < 90 * 60) return `${Math.round(s / 60)} min ago`;
  if (s < 48 * 3600) return `${Math.round(s / 3600)} h ago`;
  return `${Math.round(s / 86400)} d ago`;
}

/** The query string of the filter form and the page: empty fields are left out. */
export function sessionQuery(fields, offset) {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(fields)) if (v !== '' && v !== null && v !== undefined) q.set(k, String(v));
  q.set('offset', String(offset));
  return q.toString();
}

function cell(row, value, cls = '') {
  const td = document.createElement('td');
  td.textContent = value === null || value === undefined ? '' : String(value);
  if (cls) td.className = cls;
  row.append(td);
  return td;
}

export class LiveSessions {
  /** @param {object} o {api, root: the #live section, dialog: the #detail dialog, say(text)} */
  constructor({ api, root, dialog, say }) {
    this.api = api;
    this.root = root;
    this.dialog = dialog;
    this.say = say;
    this.offset = 0;
    this.player = null;
    this.form = root.querySelector('#filters');
    this.form.addEventListener('input', () => {
      this.offset = 0;
      this.refresh();
    });
    this.form.addEventListener('submit', (e) => e.preventDefault());
    root.querySelector('#page-prev').addEventListener('click', () => this.page(-1));
    root.querySelector('#page-next').addEventListener('click', () => this.page(1));
    dialog.addEventListener('close', () => this.player?.stop());
  }

  fields() {
    return Object.fromEntries(new FormData(this.form).entries());
  }

  page(direction) {
    const limit = Number(this.fields().limit) || 25;
    this.offset = Math.max(0, this.offset + direction * limit);
    this.refresh();
  }

  async refresh() {
    const query = sessionQuery(this.fields(), this.offset);
    const data = await this.api.request('GET', `/api/admin/dashboard/sessions?${query}`, undefined, { admin: true, retry: false });
    if (query !== sessionQuery(this.fields(), this.offset)) return; // the filters changed meanwhile
    if (data.total && this.offset >= data.total) {
      this.offset = Math.max(0, Math.floor((data.total - 1) / data.limit) * data.limit);
      await this.refresh();
      return;
    }
    this.render(data);
  }

  render(data) {
    const body = this.root.querySelector('#sessions tbody');
    body.replaceChildren(...data.sessions.map((s) => this.row(s)));
    const first = data.total ? data.offset + 1 : 0;
    const last = data.offset + data.sessions.length;
    const info = this.root.querySelector('#page-info');
    info.textContent = data.total ? `${first}–${last} of ${data.total}` : 'no sessions match';
    info.dataset.total = String(data.total);
    this.root.querySelector('#page-prev').disabled = data.offset === 0;
    this.root.querySelector('#page-next').disabled = last >= data.total;
  }

  row(s) {
    const tr = document.createElement('tr');
    tr.dataset.sessionId = s.session_id;
    tr.dataset.phase = s.phase;
    const b = document.createElement('button');
    b.type = 'button';
    b.textContent = s.session_id;
    b.addEventListener('click', () => this.detail(s.session_id));
    cell(tr, '').append(b);
    cell(tr, s.kind);
    cell(tr, s.status);
    cell(tr, s.phase);
    let level = '';
    if (s.current_level_id) {
      const where = s.practice ? 'practice' : `${s.current_trial_order} / ${s.n_trials}`;
      level = `${where}: ${s.current_level_id} (${s.current_attempts} tries)`;
    }
    cell(tr, level).dataset.role = 'level';
    cell(tr, s.remaining_ms === null ? '' : formatRemaining(s.remaining_ms), 'num').dataset.role = 'time-left';
    const ago = cell(tr, formatAgo(s.idle_ms), s.status === 'active' && s.idle_ms > IDLE_MS ? 'idle' : '');
    ago.dataset.role = 'last-activity';
    ago.title = s.last_activity_at;
    cell(tr, s.attempts, 'num');
    cell(tr, s.solved, 'num');
    cell(tr, s.recruiter_id ? `${s.recruiter}: ${s.recruiter_id}` : '');
    cell(tr, (s.created_at || '').replace('T', ' ').slice(0, 19));
    return tr;
  }

  /** A session's attempts, in a dialog over the page (so it opens where the experimenter is looking). */
  async detail(sessionId) {
    const d = this.dialog;
    d.querySelector('[data-role=session-id]').textContent = sessionId;
    const rows = d.querySelector('[data-role=attempts]');
    rows.replaceChildren();
    d.querySelector('#replay-caption').textContent = 'Choose an attempt to replay it.';
    if (!d.open) d.showModal();
    try {
      const s = await this.api.adminSession(sessionId);
      rows.replaceChildren(...s.trials.flatMap((t) => t.attempts.map((a) => {
        const tr = document.createElement('tr');
        cell(tr, t.practice ? 'practice' : t.trial_order, 'num');
        cell(tr, t.level_id);
        cell(tr, a.attempt_num, 'num');
        cell(tr, a.tool);
        cell(tr, a.x.toFixed(1), 'num');
        cell(tr, a.y.toFixed(1), 'num');
        cell(tr, Math.round(a.client_time_ms), 'num');
        cell(tr, a.outcome);
        const b = document.createElement('button');
        b.type = 'button';
        b.textContent = 'replay';
        b.addEventListener('click', () => this.replay(sessionId, t.index, a.attempt_num));
        cell(tr, '').append(b);
        return tr;
      })));
    } catch (err) {
      this.say(`Cannot load session ${sessionId}: ${err.message}`);
    }
  }

  async replay(sessionId, trialIndex, attemptNum) {
    const caption = this.dialog.querySelector('#replay-caption');
    this.player?.stop();
    let data;
    try {
      data = await this.api.request('GET',
        `/api/admin/sessions/${encodeURIComponent(sessionId)}/trials/${trialIndex}/attempts/${attemptNum}/replay`,
        undefined, { admin: true, retry: false });
    } catch (err) {
      caption.textContent = `Cannot replay: ${err instanceof ApiError ? err.message : err}`;
      return;
    }
    const canvas = this.dialog.querySelector('#replay');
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
    this.player = new Player(traj, { onFrame: (poses) => drawScene(ctx, vp, scene, poses, [tool]) });
    this.player.play();
  }
}
