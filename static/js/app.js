// The participant page: one screen per phase of the session, all state on the server.
//
// consent -> instructions (with the animated example) -> practice -> trials -> debrief. On every
// load the page resumes the stored session (a reload lands exactly where the participant was) or
// starts a new one with the recruiter's query parameters, verbatim.

import { Api, ApiError } from './api.js';
import { Paradata, clientInfo } from './paradata.js';
import { LevelScreen } from './game.js';
import { runDemo } from './demo.js';

const TOKEN_KEY = 'vtlab.token';
const $ = (sel) => document.querySelector(sel);

const connection = $('#connection');
const api = new Api({
  // the banner takes room on the page: the level screen is laid out again so that Next stays in view
  onRetry: () => {
    if (!connection.hidden) return;
    connection.hidden = false;
    levelScreen?.layout();
  },
  onRecovered: () => {
    connection.hidden = true;
    levelScreen?.layout();
  },
});

let token = null;
let paradata = null;
let levelScreen = null;
let demo = null;

function show(id) {
  for (const s of document.querySelectorAll('main > section')) s.hidden = s.id !== id;
  const heading = document.querySelector(`#${id} h1, #${id} h2`);
  heading?.focus({ preventScroll: true });
  document.body.dataset.screen = id;
}

function paragraphs(el, text) {
  el.replaceChildren(...String(text || '').split(/\n\s*\n/).filter((p) => p.trim()).map((p) => {
    const node = document.createElement('p');
    node.textContent = p.trim();
    return node;
  }));
}

function fail(message) {
  $('#message-text').textContent = message;
  show('screen-message');
}

function describe(err) {
  if (err instanceof ApiError) {
    if (err.code === 'connection_lost') return 'The server cannot be reached. Please check your connection and reload the page.';
    return err.message;
  }
  return String(err && err.message ? err.message : err);
}

function startParadata() {
  if (paradata) return;
  paradata = new Paradata({
    send: (events) => api.events(token, events),
    beacon: (events) => {
      const blob = new Blob([JSON.stringify({ events })], { type: 'application/json' });
      return navigator.sendBeacon?.(`/api/sessions/${encodeURIComponent(token)}/events`, blob) ?? false;
    },
    levelTime: () => (levelScreen ? levelScreen.levelTime() : null),
  });
  paradata.attach(window, document);
}

/** Draw whatever phase the server says the session is in. */
function render(state) {
  demo?.stop();
  demo = null;
  if (state.phase !== 'practice' && state.phase !== 'trials') {
    levelScreen?.destroy();
    levelScreen = null;
  }
  switch (state.phase) {
    case 'consent':
      show('screen-consent');
      break;
    case 'instructions': {
      show('screen-instructions');
      demo = runDemo($('#demo'));
      break;
    }
    case 'practice':
    case 'trials': {
      const trial = state.trial;
      show('screen-game');
      if (levelScreen && levelScreen.trial.index === trial.index) {
        levelScreen.setTrial(trial);
      } else {
        levelScreen?.destroy();
        levelScreen = new LevelScreen($('#screen-game'), {
          api,
          token,
          trial,
          paradata,
          onState: render,
          onStale: refresh,
        });
      }
      break;
    }
    case 'done':
      debrief(state.completion);
      break;
    case 'declined':
      $('#message-text').textContent = 'You chose not to take part. Thank you; you can close this page.';
      if (state.completion?.code) $('#message-text').textContent += ` Your code: ${state.completion.code}`;
      show('screen-message');
      break;
    default:
      fail(`Unexpected session phase ${state.phase}.`);
  }
}

function debrief(completion) {
  const code = completion?.code || '';
  $('#completion-code').textContent = code;
  const link = $('#completion-link');
  const form = $('#mturk-form');
  link.hidden = !completion?.redirect_url;
  if (completion?.redirect_url) link.href = completion.redirect_url;
  form.hidden = !completion?.mturk;
  if (completion?.mturk) {
    form.action = completion.mturk.submit_url;
    form.elements.assignmentId.value = completion.mturk.assignment_id;
  }
  show('screen-debrief');
}

async function refresh() {
  try {
    render(await api.state(token));
  } catch (err) {
    fail(describe(err));
  }
}

async function start() {
  let experiment;
  try {
    experiment = await api.experiment();
  } catch (err) {
    fail(describe(err));
    return;
  }
  document.title = experiment.title;
  for (const el of document.querySelectorAll('[data-role=experiment-title]')) el.textContent = experiment.title;
  paragraphs($('#consent-text'), experiment.consent);
  paragraphs($('#instructions-text'), experiment.instructions);

  const params = Object.fromEntries(new URLSearchParams(location.search));
  const kind = params.vtlab_kind === 'test' || params.vtlab_kind === 'pilot' ? params.vtlab_kind : 'live';
  delete params.vtlab_kind;
  token = localStorage.getItem(TOKEN_KEY);
  let state = null;
  if (token) {
    try {
      state = await api.resume(token, clientInfo());
    } catch (err) {
      if (!(err instanceof ApiError && err.code === 'unknown_session')) {
        fail(describe(err));
        return;
      }
      localStorage.removeItem(TOKEN_KEY);
      token = null;
    }
  }
  if (!token) {
    try {
      const created = await api.createSession(params, clientInfo(), kind);
      token = created.token;
      localStorage.setItem(TOKEN_KEY, token);
      state = created.state;
    } catch (err) {
      if (err instanceof ApiError && err.code === 'mturk_preview') {
        $('#message-text').textContent = `${experiment.title}: accept the HIT to begin. ${experiment.instructions}`;
        show('screen-message');
      } else if (err instanceof ApiError && err.code === 'already_participated') {
        fail('You have already taken part in this study, so you cannot take part again. Thank you!');
      } else {
        fail(describe(err));
      }
      return;
    }
  }
  startParadata();
  render(state);
}

async function act(button, call) {
  button.disabled = true;
  try {
    render(await call());
  } catch (err) {
    if (err instanceof ApiError && err.code === 'wrong_phase') await refresh();
    else fail(describe(err));
  } finally {
    button.disabled = false;
  }
}

$('#consent-agree').addEventListener('click', (e) => act(e.currentTarget, () => api.consent(token, true)));
$('#consent-decline').addEventListener('click', (e) => act(e.currentTarget, () => api.consent(token, false)));
$('#instructions-done').addEventListener('click', (e) => act(e.currentTarget, () => api.instructionsRead(token)));

start();
