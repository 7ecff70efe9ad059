// Paradata: facts about the participant's browser and what happens to the page while they play.
//
// Focus, blur, visibility and (debounced) resize events are queued with the client's clock and,
// when a level is running, the time since it started; the queue is sent in batches (at most 100
// events per request, as the server allows) and flushed with sendBeacon when the page is hidden,
// so events are not lost when the participant closes the tab.

/** Browser facts sent when a session starts or resumes (every field optional on the server). */
export function clientInfo(win = globalThis) {
  const nav = win.navigator || {};
  const scr = win.screen || {};
  let timezone = null;
  try {
    timezone = Intl.DateTimeFormat().resolvedOptions().timeZone || null;
  } catch {
    timezone = null;
  }
  return {
    user_agent: nav.userAgent || null,
    screen_width: scr.width ?? null,
    screen_height: scr.height ?? null,
    window_width: win.innerWidth ?? null,
    window_height: win.innerHeight ?? null,
    device_pixel_ratio: win.devicePixelRatio ?? null,
    language: nav.language || null,
    timezone,
  };
}

export class Paradata {
  /**
   * @param {object} options
   * @param {Function} options.send events -> Promise (api.events bound to the token)
   * @param {Function} [options.beacon] events -> boolean: last-chance delivery on page hide
   * @param {Function} [options.levelTime] () -> ms since the current level started, or null
   * @param {Function} [options.now] client clock (Date.now)
   */
  constructor({ send, beacon = null, levelTime = () => null, now = () => Date.now() }) {
    this.send = send;
    this.beacon = beacon;
    this.levelTime = levelTime;
    this.now = now;
    this.queue = [];
    this.sending = null;
  }

  /** Queue one event; type is one the server knows (focus, blur, visibility, resize, reset, ...). */
  record(type, data = {}) {
    const lt = this.levelTime();
    const event = { type, client_time_ms: this.now(), data };
    if (lt !== null && lt !== undefined && Number.isFinite(lt)) event.level_time_ms = Math.max(0, Math.round(lt));
    this.queue.push(event);
    if (this.queue.length > 1000) this.queue.splice(0, this.queue.length - 1000); // never grow without bound
  }

  /** Send what is queued; failed batches go back to the front of the queue for the next flush. */
  async flush() {
    if (this.sending) return this.sending;
    if (!this.queue.length) return undefined;
    const batch = this.queue.splice(0, 100);
    this.sending = (async () => {
      try {
        await this.send(batch);
      } catch {
        this.queue.unshift(...batch);
      } finally {
        this.sending = null;
      }
    })();
    return this.sending;
  }

  /** Page going away: hand everything queued to the browser's beacon. */
  flushNow() {
    if (!this.queue.length || !this.beacon) return;
    while (this.queue.length) {
      const batch = this.queue.splice(0, 100);
      if (!this.beacon(batch)) {
        this.queue.unshift(...batch);
        return;
      }
    }
  }

  /** Listen to the window: focus, blur, visibility, resize (debounced); flush every `intervalMs`. */
  attach(win = globalThis, doc = globalThis.document, intervalMs = 3000) {
    let resizeTimer = null;
    win.addEventListener('focus', () => this.record('focus'));
    win.addEventListener('blur', () => this.record('blur'));
    doc.addEventListener('visibilitychange', () => {
      this.record('visibility', { state: doc.visibilityState });
      if (doc.visibilityState === 'hidden') this.flushNow();
    });
    win.addEventListener('resize', () => {
      clearTimeout(resizeTimer);
      resizeTimer = setTimeout(() => this.record('resize', { width: win.innerWidth, height: win.innerHeight }), 300);
    });
    win.addEventListener('pagehide', () => this.flushNow());
    this.timer = setInterval(() => this.flush(), intervalMs);
  }
}
