// One level on screen: scene, tool panel drawn to scale, ghost, placement, replay, reset, timer, next.
//
// The server is the judge: the ghost's legality is computed here only for feedback, a placement
// is sent with a fresh attempt id (kept in localStorage until answered, so a reload resends it
// instead of losing it), and the timer shows the server's remaining time. "Next level" is enabled
// when the level is solved or the time is up; the server refuses it otherwise. The outcome of a run
// is shown (and Next enabled) only when its animation has ended; a reload shows the last run's end
// state again (re-simulated by the server), unless it had been reset.

import { Viewport, clientToWorld, fitSize } from './coords.js';
import { chooseLayout, toolExtent } from './layout.js';
import { checkPlacement, sceneShapes } from './geometry.js';
import { buildScene, drawGhost, drawScene, toolBody } from './scene.js';
import { ToolPanel } from './tool-panel.js';
import { Player, posesAt, duration, settledAt } from './player.js';
import { ApiError, newAttemptId } from './api.js';

const PENDING_KEY = 'vtlab.pendingPlacement';
const RESET_KEY = 'vtlab.resetAfter'; // {token, trial_index, attempts}: the last run was reset before a reload
const SETTLE_MARGIN_S = 0.5; // playback goes on this long after the scene has come to rest

const MESSAGES = {
  choose: 'Choose a tool, then click in the scene to place it.',
  solved: 'Solved! Press "Next level" to go on.',
  timeUp: 'Time is up for this level. Press "Next level" to go on.',
  watching: 'Watch what happens… (Reset stops the run so you can try again.)',
};

function storage(key, value) {
  try {
    if (value === undefined) return JSON.parse(localStorage.getItem(key) || 'null');
    if (value === null) localStorage.removeItem(key);
    else localStorage.setItem(key, JSON.stringify(value));
  } catch {
    // private mode without storage, or a corrupt entry: nothing kept
  }
  return null;
}

/** mm:ss for a number of milliseconds (rounded up, so 0:00 means the time is really up). */
export function formatRemaining(ms) {
  const s = Math.max(0, Math.ceil(ms / 1000));
  return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, '0')}`;
}

export class LevelScreen {
  /**
   * @param {HTMLElement} root the #screen-game element (see index.html)
   * @param {object} options {api, token, trial, paradata, onState(state), onStale()}
   */
  constructor(root, { api, token, trial, paradata, onState, onStale }) {
    this.root = root;
    this.api = api;
    this.token = token;
    this.paradata = paradata;
    this.onState = onState;
    this.onStale = onStale;
    this.el = {
      title: root.querySelector('[data-role=title]'),
      instruction: root.querySelector('[data-role=instruction]'),
      timer: root.querySelector('[data-role=timer]'),
      stage: root.querySelector('[data-role=stage]'),
      canvas: root.querySelector('canvas[data-role=scene]'),
      tools: root.querySelector('[data-role=tools]'),
      status: root.querySelector('[data-role=status]'),
      reset: root.querySelector('[data-role=reset]'),
      next: root.querySelector('[data-role=next]'),
    };
    this.ctx = this.el.canvas.getContext('2d');
    this.tools = new ToolPanel(this.el.tools, (tool) => this.select(tool));
    this.mode = 'ready'; // ready | sending | playing | shown
    this.selected = null;
    this.ghost = null; // {x, y, legal, reason}
    this.poses = {};
    this.placed = null;
    this.player = null;
    this.listeners = [];
    this.setTrial(trial);
    this.bind();
  }

  /** Show a (new) trial from the server's state. */
  setTrial(trial) {
    this.trial = trial;
    this.level = trial.level;
    this.scene = buildScene(this.level);
    this.shapes = sceneShapes(this.level);
    this.extent = toolExtent(this.level);
    this.player?.stop();
    this.syncClock(trial);
    this.verdict(trial);
    this.mode = 'ready';
    this.placed = null;
    this.poses = {};
    this.selected = null;
    this.el.title.textContent = trial.practice ? 'Practice level' : `Level ${trial.trial_order} of ${trial.n_trials}`;
    this.el.instruction.textContent = this.level.instruction || 'Get the red object into the green goal';
    this.tools.build(this.level);
    this.layout();
    this.updateControls();
    this.sayResting();
    if (!this.resendPending()) this.restoreLastRun();
  }

  /** What the page says when nothing is running: what the participant can do now. */
  sayResting() {
    if (this.solved) this.say(MESSAGES.solved, 'success');
    else if (this.remaining() <= 0) this.say(MESSAGES.timeUp, 'warn');
    else this.say(MESSAGES.choose);
  }

  /** Remaining time as the server sees it, counted down locally between answers. */
  syncClock(trial) {
    this.remainingAtSync = trial.remaining_ms;
    this.syncedAt = performance.now();
    this.elapsedAtSync = trial.time_limit_ms - trial.remaining_ms;
  }

  /** Whether the level is solved and may be left, as the server says (shown only when no run is playing). */
  verdict(trial) {
    this.canAdvance = trial.can_advance;
    this.solved = trial.solved;
  }

  remaining() {
    return Math.max(0, this.remainingAtSync - (performance.now() - this.syncedAt));
  }

  /** Client time since the level started (ms): recorded by the server, never trusted. */
  levelTime() {
    return this.elapsedAtSync + (performance.now() - this.syncedAt);
  }

  on(target, type, fn, opts) {
    target.addEventListener(type, fn, opts);
    this.listeners.push([target, type, fn, opts]);
  }

  bind() {
    const c = this.el.canvas;
    this.on(c, 'pointermove', (e) => this.pointer(e));
    this.on(c, 'pointerdown', (e) => {
      if (e.pointerType !== 'mouse') c.setPointerCapture?.(e.pointerId);
      this.pointer(e);
    });
    this.on(c, 'pointerup', (e) => {
      if (e.button !== undefined && e.button > 0) return; // right or middle click
      this.pointer(e);
      this.clickAt(this.ghost ? [this.ghost.x, this.ghost.y] : null);
    });
    this.on(c, 'pointerleave', (e) => {
      if (e.pointerType === 'mouse') {
        this.ghost = null;
        this.draw();
      }
    });
    this.on(c, 'keydown', (e) => this.key(e));
    this.on(this.el.reset, 'click', () => this.reset());
    this.on(this.el.next, 'click', () => this.next());
    this.on(window, 'resize', () => this.layout());
    this.timer = setInterval(() => this.tick(), 200);
    this.tick();
  }

  /** Stop listening (the next screen takes over). */
  destroy() {
    clearInterval(this.timer);
    this.player?.stop();
    for (const [t, type, fn, opts] of this.listeners) t.removeEventListener(type, fn, opts);
    this.listeners = [];
  }

  select(tool) {
    if (this.inputLocked()) return;
    this.selected = this.selected === tool ? null : tool;
    this.tools.press(this.selected);
    if (this.selected) this.paradata?.record('tool_select', { tool: this.selected });
    if (this.ghost) this.updateGhost(this.ghost.x, this.ghost.y);
    this.say(this.selected ? 'Click in the scene to place the tool.' : MESSAGES.choose);
    this.draw();
  }

  /** Fit the scene and the tool panel to the window, keeping the aspect ratio. */
  layout() {
    const dpr = window.devicePixelRatio || 1;
    // measured in the stacked arrangement: everything on the page but the stage (headings, status line,
    // buttons, a connection banner, page padding)
    this.root.dataset.layout = 'stacked';
    this.root.style.height = '';
    const page = document.body.getBoundingClientRect().height;
    const outside = page - this.root.getBoundingClientRect().height;
    const chrome = page - this.el.stage.getBoundingClientRect().height + 24;
    const world = this.level.world;
    const { layout, panel, scale } = chooseLayout(document.documentElement.clientWidth, window.innerHeight, world,
      this.extent, chrome, outside);
    this.root.dataset.layout = layout;
    this.el.stage.dataset.panel = panel;
    const size = fitSize(world.width, world.height, world.width * scale, world.height * scale, dpr);
    const c = this.el.canvas;
    c.style.width = `${size.cssWidth}px`;
    c.style.height = `${size.cssHeight}px`;
    c.width = size.pixelWidth;
    c.height = size.pixelHeight;
    // compact: the grid is as high as the scene (its border included), the column's last row takes the rest
    if (layout === 'compact') this.root.style.height = `${size.cssHeight + c.offsetHeight - c.clientHeight}px`;
    this.viewport = new Viewport(world.width, world.height, size.pixelWidth, size.pixelHeight);
    this.tools.draw(this.extent, scale, dpr);
    this.draw();
  }

  pointer(e) {
    if (!this.viewport) return;
    // the drawing fills the canvas's content box, inside its border
    const c = this.el.canvas;
    const r = c.getBoundingClientRect();
    const box = { left: r.left + c.clientLeft, top: r.top + c.clientTop, width: c.clientWidth, height: c.clientHeight };
    const [x, y] = clientToWorld(e.clientX, e.clientY, box, this.viewport);
    this.updateGhost(x, y);
    this.draw();
  }

  /**
   * Keyboard placement on the focused scene: arrow keys move the ghost (10 units, 1 with Shift),
   * Enter or Space places the tool there.
   */
  key(e) {
    const step = e.shiftKey ? 1 : 10;
    const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, step], ArrowDown: [0, -step] };
    if (!(e.key in moves) && e.key !== 'Enter' && e.key !== ' ') return;
    e.preventDefault();
    if (!this.selected) {
      this.say('Choose a tool first: click one of the three tools.', 'warn');
      return;
    }
    const { width, height } = this.level.world;
    const at = this.ghost ? [this.ghost.x, this.ghost.y] : [width / 2, height / 2];
    if (e.key === 'Enter' || e.key === ' ') {
      this.clickAt(at);
      return;
    }
    const [dx, dy] = moves[e.key];
    const x = Math.min(width, Math.max(0, at[0] + dx));
    const y = Math.min(height, Math.max(0, at[1] + dy));
    this.updateGhost(x, y);
    this.say(`Tool at (${Math.round(x)}, ${Math.round(y)}): ${this.ghost.legal ? 'it can go here; press Enter to place it' : 'it cannot go here'}.`);
    this.draw();
  }

  updateGhost(x, y) {
    if (!this.selected) {
      this.ghost = { x, y, legal: false, reason: null };
      return;
    }
    const v = checkPlacement(this.level, this.selected, x, y, this.shapes);
    this.ghost = { x, y, legal: v.legal, reason: v.reason };
  }

  inputLocked() {
    return this.mode === 'sending' || this.solved || this.remaining() <= 0;
  }

  draw() {
    if (!this.viewport) return;
    drawScene(this.ctx, this.viewport, this.scene, this.poses, this.placed ? [this.placed] : []);
    const showGhost = this.ghost && this.selected && this.mode === 'ready' && !this.inputLocked();
    if (showGhost) drawGhost(this.ctx, this.viewport, this.level, this.selected, this.ghost.x, this.ghost.y, this.ghost.legal);
    this.el.canvas.dataset.ghost = showGhost ? (this.ghost.legal ? 'legal' : 'illegal') : 'none';
    this.el.canvas.dataset.mode = this.mode;
  }

  say(text, kind = 'info') {
    this.el.status.textContent = text;
    this.el.status.dataset.kind = kind;
  }

  tick() {
    const ms = this.remaining();
    this.el.timer.textContent = formatRemaining(ms);
    this.el.timer.dataset.remainingMs = String(Math.round(ms));
    // while a run is sent or playing its outcome is not known on screen: the time-up is shown after it
    if (ms <= 0 && !this.canAdvance && !this.running()) {
      this.canAdvance = true;
      if (!this.solved) this.say(MESSAGES.timeUp, 'warn');
      this.draw();
    }
    this.updateControls();
  }

  running() {
    return this.mode === 'sending' || this.mode === 'playing';
  }

  updateControls() {
    this.el.next.disabled = !this.canAdvance || this.running();
    this.el.reset.disabled = this.mode === 'sending' || (this.mode === 'ready' && !this.placed);
    this.tools.disable(this.inputLocked());
    this.el.canvas.classList.toggle('locked', this.inputLocked());
  }

  async clickAt(point) {
    if (!point || this.mode === 'playing' || this.mode === 'shown') {
      if (this.mode === 'playing' || this.mode === 'shown') this.say('Press Reset to try again.');
      return;
    }
    if (this.inputLocked()) {
      if (this.mode !== 'sending') this.sayResting();
      return;
    }
    if (!this.selected) {
      this.say('Choose a tool first: click one of the three tools.', 'warn');
      return;
    }
    const [x, y] = point;
    const v = checkPlacement(this.level, this.selected, x, y, this.shapes);
    if (!v.legal) {
      this.say(`The tool cannot go there: ${v.reason}.`, 'error');
      this.paradata?.record('other', { kind: 'illegal_click', tool: this.selected, x, y, reason: v.reason });
      return;
    }
    const placement = {
      trial_index: this.trial.index,
      level_id: this.trial.level_id,
      tool: this.selected,
      x,
      y,
      client_time_ms: Math.round(this.levelTime()),
      attempt_id: newAttemptId(),
    };
    await this.send(placement);
  }

  /** A placement that was sent but not answered before the page went away is sent again. */
  resendPending() {
    const pending = storage(PENDING_KEY);
    if (!pending || pending.token !== this.token) return false;
    if (pending.placement?.trial_index !== this.trial.index || this.solved) {
      storage(PENDING_KEY, null);
      return false;
    }
    this.selected = pending.placement.tool;
    this.send(pending.placement);
    return true;
  }

  /**
   * After a reload: the run that solved the level, else the last run unless it was reset, drawn as it
   * ended (the server re-simulates it; the tool is drawn where it was placed until the answer comes).
   */
  async restoreLastRun() {
    const attempts = this.trial.attempts || [];
    if (!attempts.length) return;
    const reset = storage(RESET_KEY);
    const wasReset = reset && reset.token === this.token && reset.trial_index === this.trial.index
      && reset.attempts === attempts.length;
    const attempt = this.solved ? attempts.find((a) => a.outcome === 'solved') : (wasReset ? null : attempts[attempts.length - 1]);
    if (!attempt) return;
    const trialIndex = this.trial.index;
    this.mode = 'shown';
    this.placed = toolBody(this.level, attempt.tool, attempt.x, attempt.y);
    this.el.canvas.dataset.restored = 'pending';
    this.updateControls();
    this.draw();
    let answer = null;
    try {
      answer = await this.api.attemptResult(this.token, trialIndex, attempt.attempt_num);
    } catch {
      answer = null; // the placed tool alone still shows where the last try went
    }
    if (this.trial.index !== trialIndex || this.mode !== 'shown') return; // moved on or reset meanwhile
    const traj = answer?.result?.trajectory;
    if (traj?.times?.length) this.poses = posesAt(traj, duration(traj));
    this.el.canvas.dataset.restored = answer ? `${trialIndex}:${attempt.attempt_num}` : 'failed';
    const outcome = this.solved ? MESSAGES.solved : (this.remaining() <= 0 ? MESSAGES.timeUp : 'Your last try, as it ended: not solved. Press Reset to try again.');
    this.say(outcome, this.solved ? 'success' : 'warn');
    this.updateControls();
    this.draw();
  }

  async send(placement) {
    this.mode = 'sending';
    this.placed = toolBody(this.level, placement.tool, placement.x, placement.y);
    this.poses = {};
    this.ghost = null;
    this.say('Running…');
    this.updateControls();
    this.draw();
    try {
      localStorage.setItem(PENDING_KEY, JSON.stringify({ token: this.token, placement }));
    } catch {
      // private mode without storage: the in-memory retry still keeps the attempt id
    }
    let answer;
    const sentAt = performance.now();
    try {
      answer = await this.api.place(this.token, placement);
      this.roundTripMs = performance.now() - sentAt;
    } catch (err) {
      // a connection that never came back keeps the placement for a resend after a reload
      if (!(err instanceof ApiError && err.code === 'connection_lost')) localStorage.removeItem(PENDING_KEY);
      this.refused(err);
      return;
    }
    localStorage.removeItem(PENDING_KEY);
    this.syncClock(answer.trial);
    this.trial = { ...this.trial, ...answer.trial, level: this.level };
    this.lastOutcome = answer.attempt.outcome;
    this.play(answer.result.trajectory, answer.trial);
  }

  refused(err) {
    this.mode = 'ready';
    this.placed = null;
    const code = err instanceof ApiError ? err.code : 'error';
    if (code === 'illegal_placement') {
      this.say(`The tool cannot go there: ${err.detail?.reason || err.message}.`, 'error');
    } else if (code === 'time_up') {
      this.remainingAtSync = 0;
      this.canAdvance = true;
      this.say(MESSAGES.timeUp, 'warn');
    } else if (code === 'already_solved') {
      this.solved = true;
      this.canAdvance = true;
      this.say('This level is already solved. Press "Next level" to go on.');
    } else if (code === 'wrong_trial' || code === 'wrong_phase') {
      this.onStale?.();
      return;
    } else {
      this.say(`Something went wrong: ${err.message}`, 'error');
    }
    this.updateControls();
    this.draw();
  }

  /** Play a run; `trial` is the server's answer, whose verdict is shown when the animation ends. */
  play(trajectory, trial) {
    this.mode = 'playing';
    this.updateControls();
    this.player = null;
    const startedAt = performance.now();
    const solved = trial.solved && this.lastOutcome === 'solved';
    const finish = () => {
      this.mode = 'shown';
      // for benchmarks/browser_playback.py: how smoothly and how soon the scene played
      this.el.canvas.dataset.lastPlayback = JSON.stringify({
        frames: this.player ? this.player.frames : 0,
        wall_s: (performance.now() - startedAt) / 1000,
        game_s: trajectory?.times?.length ? trajectory.times[trajectory.times.length - 1] : 0,
        round_trip_ms: this.roundTripMs,
      });
      this.verdict(trial);
      if (this.remaining() <= 0) this.canAdvance = true;
      if (solved) {
        this.say(MESSAGES.solved, 'success');
      } else {
        this.say(this.canAdvance ? 'Not solved, and the time is up. Press "Next level".' : 'Not solved. Press Reset to try again.', 'warn');
      }
      this.updateControls();
      this.draw();
    };
    if (!trajectory || !trajectory.times?.length) {
      finish();
      return;
    }
    this.player = new Player(trajectory, {
      onFrame: (poses) => {
        this.poses = poses;
        this.draw();
      },
      onEnd: finish,
      endAt: settledAt(trajectory) + SETTLE_MARGIN_S,
    });
    this.say(MESSAGES.watching);
    this.player.play();
  }

  reset() {
    if (this.mode === 'sending') return;
    const interrupted = this.mode === 'playing';
    this.player?.stop();
    this.mode = 'ready';
    this.placed = null;
    this.poses = {};
    this.paradata?.record('reset');
    storage(RESET_KEY, { token: this.token, trial_index: this.trial.index, attempts: (this.trial.attempts || []).length });
    if (interrupted) this.verdict(this.trial); // the stopped run's outcome is now on screen
    if (this.remaining() <= 0) this.canAdvance = true;
    this.sayResting();
    this.updateControls();
    this.draw();
  }

  async next() {
    if (!this.canAdvance) return;
    this.el.next.disabled = true;
    try {
      const state = await this.api.next(this.token, this.trial.index);
      this.onState(state);
    } catch (err) {
      if (err instanceof ApiError && err.code === 'too_early') {
        this.remainingAtSync = Number(err.detail?.remaining_ms) || this.remaining();
        this.syncedAt = performance.now();
        this.canAdvance = false;
        this.say(`Not yet: ${formatRemaining(this.remainingAtSync)} left on this level, unless you solve it.`, 'warn');
      } else if (err instanceof ApiError && (err.code === 'wrong_trial' || err.code === 'wrong_phase')) {
        this.onStale?.();
      } else {
        this.say(`Something went wrong: ${err.message}`, 'error');
      }
      this.updateControls();
    }
  }
}
