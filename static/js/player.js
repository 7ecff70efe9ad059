// Playing a trajectory the server returned, smoothly at the display's refresh rate.
//
// A trajectory (game/simulate.py Trajectory.to_json) has `times` (game seconds, one per recorded
// frame, 0.1 s apart by default) and `bodies`: name -> flat [x, y, angle, x, y, angle, ...]. The
// display refreshes at 60-144 Hz, so poses between two recorded frames are interpolated linearly
// (position and angle: the engine's angles are continuous, not wrapped, so no shortest-arc fix is
// needed). Game time is shown 1:1 with wall time, as in the original experiment.

/** Number of recorded frames. */
export function frameCount(trajectory) {
  return trajectory.times.length;
}

/** Duration in game seconds (time of the last frame). */
export function duration(trajectory) {
  const t = trajectory.times;
  return t.length ? t[t.length - 1] : 0;
}

/**
 * The game time from which nothing moves any more (no body's position changes by more than `eps`
 * world units, nor its angle by more than `eps` / 100 radians, up to the last frame): a failed run
 * shows nothing new after it, so playback can end there instead of running the full 20 s.
 */
export function settledAt(trajectory, eps = 0.05) {
  const times = trajectory.times;
  const n = times.length;
  if (n === 0) return 0;
  let last = 0; // the last frame index at which some body still differs from its final pose
  for (const flat of Object.values(trajectory.bodies)) {
    if (flat.length < 3 * n) continue;
    const [fx, fy, fa] = [flat[3 * n - 3], flat[3 * n - 2], flat[3 * n - 1]];
    for (let k = n - 1; k > last; k--) {
      const i = 3 * k;
      if (Math.abs(flat[i] - fx) > eps || Math.abs(flat[i + 1] - fy) > eps || Math.abs(flat[i + 2] - fa) > eps / 100) {
        last = k;
        break;
      }
    }
  }
  return times[Math.min(n - 1, last + 1)];
}

// Index k with times[k] <= t < times[k+1] (binary search; times are increasing).
function frameBefore(times, t) {
  let lo = 0;
  let hi = times.length - 1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (times[mid] <= t) lo = mid;
    else hi = mid - 1;
  }
  return lo;
}

/** Every body's pose [x, y, angle] at game time t (clamped to the recorded span). */
export function posesAt(trajectory, t) {
  const times = trajectory.times;
  const poses = {};
  if (!times.length) return poses;
  const k = frameBefore(times, Math.max(times[0], Math.min(t, times[times.length - 1])));
  const k2 = Math.min(k + 1, times.length - 1);
  const span = times[k2] - times[k];
  const f = span > 0 ? Math.max(0, Math.min(1, (t - times[k]) / span)) : 0;
  for (const [name, flat] of Object.entries(trajectory.bodies)) {
    const i = 3 * k;
    const j = 3 * k2;
    if (flat.length < j + 3) continue; // a malformed or truncated track: leave the body where it starts
    poses[name] = [
      flat[i] + (flat[j] - flat[i]) * f,
      flat[i + 1] + (flat[j + 1] - flat[i + 1]) * f,
      flat[i + 2] + (flat[j + 2] - flat[i + 2]) * f,
    ];
  }
  return poses;
}

/**
 * Plays a trajectory: calls onFrame(poses, t) once per display frame and onEnd() after the last
 * recorded frame (or at `endAt`). `clock` and `schedule`/`cancel` default to performance.now and
 * requestAnimationFrame, and can be replaced in tests.
 */
export class Player {
  constructor(trajectory, { onFrame, onEnd = () => {}, speed = 1, clock, schedule, cancel, endAt } = {}) {
    this.trajectory = trajectory;
    // `endAt` (game seconds) ends the playback early, e.g. once the scene has settled
    this.endAt = endAt === undefined ? duration(trajectory) : Math.min(endAt, duration(trajectory));
    this.onFrame = onFrame;
    this.onEnd = onEnd;
    this.speed = speed;
    this.clock = clock || (() => performance.now());
    this.schedule = schedule || ((f) => requestAnimationFrame(f));
    this.cancel = cancel || ((id) => cancelAnimationFrame(id));
    this.handle = null;
    this.playing = false;
    this.frames = 0; // display frames drawn, for measuring smoothness
  }

  /** Start from the beginning. */
  play() {
    this.stop();
    this.playing = true;
    this.start = this.clock();
    this.frames = 0;
    const end = this.endAt;
    const tick = () => {
      if (!this.playing) return;
      const t = Math.min(end, ((this.clock() - this.start) / 1000) * this.speed);
      this.frames += 1;
      this.onFrame(posesAt(this.trajectory, t), t);
      if (t >= end) {
        this.playing = false;
        this.handle = null;
        this.onEnd();
        return;
      }
      this.handle = this.schedule(tick);
    };
    tick();
  }

  /** Stop without calling onEnd (e.g. the participant pressed Reset). */
  stop() {
    this.playing = false;
    if (this.handle !== null) this.cancel(this.handle);
    this.handle = null;
  }
}
