// The experimenter dashboard: the token, the refresh loop and the exports. The live monitor is in
// admin-live.js, the pictures of the study in admin-study.js.
//
// Every request carries the experimenter token (kept in sessionStorage, so it is gone when the tab closes).
// Everything refreshes every few seconds while the tab is visible.

import { Api, ApiError } from './api.js';
import { LiveSessions } from './admin-live.js';
import { StudyView } from './admin-study.js';

const TOKEN_KEY = 'vtlab.adminToken';
const REFRESH_MS = 3000;
const $ = (sel) => document.querySelector(sel);
const api = new Api();
let timer = null;
let busy = false;

function say(text) {
  $('#admin-status').textContent = text;
}

const live = new LiveSessions({ api, root: $('#live'), dialog: $('#detail'), say });
const study = new StudyView({ api, root: $('#dashboard'), say });

async function refresh() {
  if (busy) return; // a slow answer: skip a beat rather than pile requests up
  busy = true;
  try {
    await Promise.all([live.refresh(), study.refresh($('#include-test').checked)]);
    $('#updated').textContent = `updated ${new Date().toLocaleTimeString()}`;
    $('#dashboard').dataset.refreshed = String(Date.now());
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
  } finally {
    busy = false;
  }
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
  timer = setInterval(() => {
    if (document.visibilityState === 'visible') refresh();
  }, REFRESH_MS);
}

$('#login').addEventListener('submit', (e) => {
  e.preventDefault();
  connect($('#token').value.trim());
});
$('#include-test').addEventListener('change', refresh);
for (const b of document.querySelectorAll('[data-export]')) b.addEventListener('click', () => download(b.dataset.export));
const saved = sessionStorage.getItem(TOKEN_KEY);
if (saved) connect(saved);
