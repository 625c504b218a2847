// Over 500 lines: the one module that owns the page's state and wires every view to it; each view is its own module.
// The dashboard page: wires the scenario form, the run view, live tuning, the run list and the
// compare view to the server (docs/research-api.md). State that outlives a view lives here: the
// catalog, the open run and its socket. The address keeps #run=ID or #compare=ID,ID so a view
// can be reloaded or shared.

import { api, ApiError, isTerminal, withTokenDownload } from './js/api.js';
import { RunSocket } from './js/ws_client.js';
import { ScenarioForm, element, issueRule } from './js/param_form.js';
import { RunView } from './js/run_view.js';
import { unitsByName } from './js/channel_groups.js';
import { TuningPanel } from './js/tuning_panel.js';
import { RunList } from './js/run_list.js';
import { CompareView } from './js/compare_view.js';
import { ResearchPanel } from './js/research_panel.js';
import { installSweepButtons } from './js/study_sweep_hook.js';
import { baseFromForm } from './js/study_fields.js';
import { RunTable } from './js/run_table.js';
import { RunFormExtras } from './js/run_table_form.js';
import { ReproductionsPage } from './js/reproductions.js';

const $ = (id) => document.getElementById(id);

const state = {
  catalog: null,
  presetScenario: null,
  run: null, // the open run (GET /api/runs/{id} shape)
  socket: null,
  reconnects: 0,
};

// --- messages --------------------------------------------------------------------------

function showMessage(kind, title, error) {
  // Errors stay at the top until dismissed; notices go to the corner and fade.
  const box = kind === 'error' || kind === 'warning' ? $('messages') : $('notices');
  const details = [];
  if (error instanceof ApiError || (error && error.code)) {
    if (error.field) details.push(element('span', { class: 'field-ref mono', text: error.field }));
    details.push(element('span', { text: error.message || '' }));
    if (error.hint) details.push(element('span', { class: 'hint', text: `— ${error.hint}` }));
  } else if (error) {
    details.push(element('span', { text: String(error.message || error) }));
  }
  const close = element('button', { type: 'button', class: 'link close', 'aria-label': 'dismiss', text: '✕' });
  const node = element('div', { class: `message ${kind}`, role: kind === 'error' ? 'alert' : 'status' }, [
    element('strong', { text: title }),
    error && error.code ? element('span', { class: 'code mono', text: error.code }) : null,
    ...details,
    close,
  ]);
  if (error && Array.isArray(error.issues) && error.issues.length) {
    const list = element('ul', { class: 'issues' });
    for (const issue of error.issues.slice(0, 12))
      list.append(element('li', {}, [element('span', { class: 'field-ref mono', text: issue.pointer || '(scenario)' }), element('span', { text: ` ${issueRule(issue)}` })]));
    if (error.issues.length > 12) list.append(element('li', { text: `… ${error.issues.length - 12} more` }));
    node.append(list);
  }
  close.addEventListener('click', () => node.remove());
  box.prepend(node);
  while (box.children.length > 4) box.lastChild.remove();
  if (kind !== 'error') setTimeout(() => node.remove(), kind === 'info' ? 3000 : 6000);
  return node;
}

// --- presets and the form ------------------------------------------------------------------

const form = { instance: null };

const BLANK = '__blank__';

// A scenario from the catalog's defaults, for composing one without a preset.
function blankScenario() {
  const pick = (list, preferred) => {
    const names = (state.catalog[list] || []).map((e) => e.name);
    return { type: names.includes(preferred) ? preferred : names[0] || '', params: {} };
  };
  return {
    name: 'custom',
    description: 'Composed in the dashboard from the catalog defaults.',
    plant: pick('plants', 'unicycle'),
    reference: pick('references', 'circle'),
    controller: pick('controllers', 'kanayama'),
    disturbances: [],
    duration: 20,
    dt: 0.001,
    seed: 1,
    realtime_factor: 1,
  };
}

async function loadPreset(name) {
  if (!name) return;
  try {
    const scenario = name === BLANK ? blankScenario() : await api.preset(name);
    state.presetScenario = scenario;
    form.instance.load(scenario);
    formExtras.setSource(name === BLANK ? null : name, name === BLANK ? null : scenario);
    $('preset-summary').textContent = scenario.name || name;
    $('preset-description').textContent = scenario.description || '(no description)';
    $('start-button').disabled = false;
  } catch (error) {
    showMessage('error', `Preset ${name} could not be loaded`, error);
  }
}

async function initPresets() {
  const select = $('preset-select');
  let presets = [];
  try {
    const answer = await api.presets();
    presets = Array.isArray(answer.presets) ? answer.presets : [];
  } catch (error) {
    showMessage('error', 'Presets are not available', error);
  }
  select.replaceChildren();
  for (const preset of presets) {
    select.append(element('option', { value: preset.name, text: preset.name, title: `${preset.plant || ''} · ${preset.controller || ''}\n${preset.description || ''}` }));
  }
  select.append(element('option', { value: BLANK, text: '(blank: catalog defaults)' }));
  const wanted = presets.find((p) => p.name === 'rmpc-kinematic') ? 'rmpc-kinematic' : presets.length ? presets[0].name : BLANK;
  select.value = wanted;
  select.addEventListener('change', () => loadPreset(select.value));
  await loadPreset(wanted);
}

// --- the open run ------------------------------------------------------------------------

let runView;
let tuning;
let runList;
let compareView;
let research;
let runTable;
let formExtras;
let reproductions;

function closeSocket() {
  if (state.socket) state.socket.close();
  state.socket = null;
}

function setRunHeader(run, extra = '') {
  $('edit-run-button').hidden = !run;
  if (!run) {
    $('run-title').textContent = 'No run open';
    $('run-meta').replaceChildren();
    return;
  }
  $('run-title').textContent = `#${run.id} ${run.name || run.preset || ''}`;
  const meta = [element('span', { class: `badge status-${run.status}`, id: 'run-status', text: run.status, title: run.message || '' }), element('span', { class: 'muted', text: ` ${run.controller || ''}` })];
  if (run.message && isTerminal(run.status)) meta.push(element('span', { class: 'muted small', text: ` · ${run.message}` }));
  if (extra) meta.push(element('span', { class: 'muted small', text: ` · ${extra}` }));
  if (isTerminal(run.status)) {
    meta.push(withTokenDownload(element('a', { class: 'small export', href: `/api/runs/${run.id}/series?format=csv`, download: `wmrlab-run-${run.id}.csv`, title: 'every recorded channel as CSV', text: 'CSV' })));
    meta.push(withTokenDownload(element('a', { class: 'small export', href: `/api/runs/${run.id}/export`, download: `wmrlab-run-${run.id}.json`, title: 'the run, its manifest, events and every sample as one JSON document', text: 'JSON' })));
    meta.push(...researchButtons(run));
  }
  $('run-meta').replaceChildren(...meta);
  document.body.dataset.runStatus = run.status;
  document.body.dataset.runId = String(run.id);
  $('stop-button').disabled = isTerminal(run.status);
}

function controllerOf(run) {
  return run && run.scenario && run.scenario.controller;
}

// A run that still runs: the socket sends its history, then samples until the status frame.
function openLive(id) {
  closeSocket();
  state.reconnects = 0;
  Object.assign(stream, { dropped: 0, badFrames: 0, lastBad: '' });
  showStreamNote();
  connect(id);
}

// What the stream lost: frames the server dropped for this (slow) viewer, frames we could not read.
const stream = { dropped: 0, badFrames: 0, lastBad: '' };

function showStreamNote() {
  const parts = [];
  if (stream.dropped > 0) parts.push(`${stream.dropped} frames dropped by the server for this viewer`);
  if (stream.badFrames > 0) parts.push(`${stream.badFrames} unreadable frame(s) ignored (last: ${stream.lastBad})`);
  $('dropped').textContent = parts.length ? `· ${parts.join(' · ')}` : '';
}

function connect(id) {
  const socket = new RunSocket(id, {
    onHello(frame) {
      const run = frame.run && typeof frame.run === 'object' ? frame.run : { id, status: 'running' };
      if (!frame.channels.length && !isTerminal(run.status) && state.reconnects < 40) {
        // Queued: the channel layout exists once the run starts. Ask again shortly.
        state.run = run;
        setRunHeader(run, 'waiting for the run to start');
        state.reconnects += 1;
        socket.close();
        setTimeout(() => {
          if (state.run && state.run.id === id && !state.socket) connect(id);
        }, 500);
        return;
      }
      state.reconnects = 0;
      state.run = run;
      runView.reset(run, frame.channels, unitsByName(frame.channels, frame.channel_units));
      const history = frame.history && frame.history.values;
      if (history && typeof history === 'object') runView.loadColumns(history);
      setRunHeader(run, frame.history && frame.history.downsampled ? 'history downsampled' : '');
      tuning.load(controllerOf(run), !isTerminal(run.status), id);
      awaitDeclaration(id, run);
      runList.setActive(id);
    },
    onSample(frame) {
      runView.addSample(frame);
      if (Number.isFinite(frame.dropped) && frame.dropped !== stream.dropped) {
        stream.dropped = frame.dropped;
        showStreamNote();
      }
      if (state.run && state.run.status !== 'running') {
        state.run.status = 'running';
        setRunHeader(state.run);
      }
    },
    onEvent(frame) {
      runView.addEvent(frame);
      if (frame.kind === 'controller_hello') tuning.declare(id, frame.data);
    },
    onStatus(frame) {
      if (!state.run) state.run = { id };
      Object.assign(state.run, { status: frame.status, message: frame.message, end_time: frame.end_time, metrics: frame.metrics });
      setRunHeader(state.run, runView.summary(frame.metrics));
      tuning.setLive(false);
      runList.refresh();
      // The stored series has every sample; the live stream was decimated to the viewer's rate.
      replayStored(id, { afterStatus: true });
    },
    onRemoteError(frame) {
      if (frame.request_id) return; // a set_params answer: the tuning row shows it
      showMessage('error', `Run #${id}`, frame.error || {});
    },
    onBadFrame(reason) {
      stream.badFrames = socket.badFrames;
      stream.lastBad = reason;
      showStreamNote();
    },
    onClose({ code, reason, clean }) {
      if (state.socket !== socket) return;
      state.socket = null;
      tuning.setLive(false);
      if (clean) return;
      // Lost before the status frame: the run may still go on (server restart, network).
      api
        .run(id)
        .then((run) => {
          if (isTerminal(run.status)) return replayStored(id, { afterStatus: true });
          if (state.reconnects++ < 5) {
            showMessage('warning', `Connection to run #${id} lost (${code}${reason ? `: ${reason}` : ''}); reconnecting`);
            setTimeout(() => {
              if (state.run && state.run.id === id && !state.socket) connect(id);
            }, 1000 * state.reconnects);
          } else {
            showMessage('error', `Run #${id}: the connection keeps failing`, { code: `ws_${code}`, message: reason || 'closed' });
          }
        })
        .catch((error) => showMessage('error', `Run #${id}: the connection closed and the run could not be read`, error));
    },
  });
  state.socket = socket;
}

// Event replay and promotion of a stored run (docs/research-api.md).
function researchButtons(run) {
  const button = (id, text, title, onClick) => {
    const node = element('button', { type: 'button', class: 'small-button', id, title, text });
    node.addEventListener('click', onClick);
    return node;
  };
  return [
    button('rerun-button', 'Re-run with same edits', 'run the stored scenario again, replaying its live gain changes at the same ticks (same samples)', async () => {
      try {
        const started = await api.rerun(run.id, true);
        openRun({ id: started.id, status: started.status });
      } catch (error) {
        showMessage('error', `Run #${run.id} could not be re-run`, error);
      }
    }),
    button('promote-button', 'Promote gains', 'save the scenario with the gains in force at the end as a new preset', async () => {
      const name = window.prompt('Name of the new preset (letters, digits, -, _, .)', `${run.preset || 'run'}-${run.id}`);
      if (!name) return;
      try {
        await api.promote(run.id, name);
        showMessage('info', `Preset ${name} saved from run #${run.id}`);
        const select = $('preset-select');
        select.insertBefore(element('option', { value: name, text: name, title: `promoted from run #${run.id}` }), select.lastElementChild);
      } catch (error) {
        showMessage('error', `Run #${run.id} could not be promoted`, error);
      }
    }),
  ];
}

// A finished run from the store, through the same views, with the replay scrubber.
// afterStatus: called when the live stream ended. The server sends the final status frame only
// once the store has committed the run's end (server/live/run_manager.h), so one read finds it.
async function replayStored(id, { afterStatus = false } = {}) {
  try {
    const run = await api.run(id);
    if (state.run && state.run.id !== id && afterStatus) return; // the user opened another run meanwhile
    if (!afterStatus) closeSocket();
    if (!isTerminal(run.status)) {
      if (afterStatus) return; // the live view stays; the list will show the status when stored
      openLive(id);
      return;
    }
    const channels = Array.isArray(run.channels) ? run.channels : [];
    // Every channel: the generic charts show whatever the run recorded.
    const wanted = channels.includes('t') || !channels.length ? channels : ['t', ...channels];
    const series = wanted.length ? await api.series(id, wanted, 4000) : { values: {} };
    if (state.run && state.run.id !== id && afterStatus) return;
    state.run = run;
    runView.reset(run, wanted);
    runView.loadColumns(series.values || {});
    runView.enableReplay();
    for (const event of Array.isArray(run.events) ? run.events : []) runView.addEvent(event);
    if (!Array.isArray(run.events)) {
      api.events(id).then((answer) => (answer.events || []).forEach((e) => runView.addEvent(e))).catch(() => {});
    }
    setRunHeader(run, [runView.summary(run.metrics), series.downsampled ? `${series.window_samples || ''} samples shown as min/max` : ''].filter(Boolean).join(' · '));
    const hello = (Array.isArray(run.events) ? run.events : []).find((e) => e && e.kind === 'controller_hello');
    if (hello) tuning.declare(id, hello.data);
    tuning.load(controllerOf(run), false, id, run.events); // charts8: the gains in force at the end
    if (!hello) awaitDeclaration(id, run);
    runList.setActive(id);
  } catch (error) {
    showMessage('error', `Run #${id} could not be opened`, error);
  }
}

// An external controller's tunables are the ones its hello declares (the controller_hello
// event). It may come after the run starts (a live event frame brings it then) or before this
// page opened the run (the store has it): asked for a few times, half a second apart.
const DECLARATION_POLLS = 20;
async function awaitDeclaration(id, run) {
  const controller = controllerOf(run);
  if (!controller || controller.type !== 'external') return;
  for (let attempt = 0; attempt < DECLARATION_POLLS; attempt++) {
    if (!state.run || state.run.id !== id || tuning.declaredFor(id)) return;
    try {
      const answer = await api.events(id, { kind: 'controller_hello', limit: 1 });
      const hello = (answer.events || [])[0];
      if (hello) return tuning.declare(id, hello.data);
    } catch {
      // The next attempt asks again; the live event frame may bring the hello meanwhile.
    }
    if (isTerminal(state.run.status)) return;
    await new Promise((resolve) => setTimeout(resolve, 500));
  }
}

function openRun(run) {
  showTab('live');
  setHash(`run=${run.id}`);
  if (isTerminal(run.status)) replayStored(run.id);
  else {
    state.run = run;
    setRunHeader(run);
    runView.clear();
    openLive(run.id);
  }
}

async function startRun() {
  form.instance.clearIssues();
  // preset + the overrides changed, the labels; or the fields to fix (js/run_table_form.js)
  const prepared = formExtras.request();
  if (!prepared.body) {
    if (prepared.issues.length) showMessage('error', 'Fix the marked fields first', { code: 'invalid_input', message: 'marked in the form:', issues: prepared.issues });
    return;
  }
  const scenario = prepared.scenario;
  $('start-button').disabled = true;
  try {
    const answer = await api.startRun(prepared.body);
    showMessage('info', `Run #${answer.id} ${answer.status || 'started'}`);
    const run = { id: answer.id, status: answer.status || 'queued', name: prepared.body.name || scenario.name, controller: scenario.controller && scenario.controller.type, scenario };
    openRun(run);
    runList.refresh();
  } catch (error) {
    if (error.issues && error.issues.length) {
      const unmatched = form.instance.showIssues(error.issues);
      // The banner lists the issues (their joined text would repeat them); the fields show them too.
      showMessage('error', `The scenario was refused (${error.issues.length} problem${error.issues.length > 1 ? 's' : ''})`, { code: error.code, message: unmatched.length ? `${unmatched.length} not shown in the form:` : 'marked in the form:', issues: unmatched.length ? unmatched : error.issues });
    } else {
      if (error.field) form.instance.showIssues([{ pointer: error.field, message: error.message }]);
      showMessage('error', 'The run could not be started', error);
    }
  } finally {
    $('start-button').disabled = false;
  }
}

async function stopRun() {
  if (!state.run) return;
  $('stop-button').disabled = true;
  try {
    await api.stopRun(state.run.id);
    showMessage('info', `Stop requested for run #${state.run.id}`);
  } catch (error) {
    $('stop-button').disabled = false;
    showMessage('error', `Run #${state.run.id} could not be stopped`, error);
  }
}

// Gains go through the socket while it is open; otherwise (a reconnect in progress) PATCH.
function sendParams(params) {
  if (!state.run) return Promise.reject({ code: 'no_run', message: 'no run is open' });
  if (state.socket && state.socket.open) return state.socket.setParams(params);
  return api.setParams(state.run.id, params).catch((error) => {
    throw { code: error.code, message: error.message, field: error.field, hint: error.hint };
  });
}

// --- tabs --------------------------------------------------------------------------------

function showTab(name) {
  for (const tab of document.querySelectorAll('.tab')) {
    const active = tab.dataset.tab === name;
    tab.classList.toggle('active', active);
    tab.setAttribute('aria-selected', String(active));
  }
  $('live-panel').hidden = name !== 'live';
  $('compare-panel').hidden = name !== 'compare';
  $('research-panel').hidden = name !== 'research';
  $('runs-panel').hidden = name !== 'runs';
  if (name === 'runs' && runTable) runTable.show();
  // Reproductions (web/js/reproductions.js): loaded when first shown.
  $('reproductions-panel').hidden = name !== 'reproductions';
  if (name === 'reproductions') reproductions.show();
  // The compare, research, runs and reproductions views have no use for the scenario form and want the width.
  document.querySelector('.layout').classList.toggle('wide', ['compare', 'research', 'runs', 'reproductions'].includes(name));
  document.body.dataset.tab = name;
}

async function compare(ids) {
  if (ids.length < 2) {
    showMessage('warning', 'Select at least two runs to compare');
    return;
  }
  showTab('compare');
  setHash(`compare=${ids.join(',')}`);
  $('compare-hint').textContent = `runs ${ids.map((id) => `#${id}`).join(', ')}`;
  await compareView.show(ids);
}

// A batch's or a tuning's runs, compared (share links #batch=ID, #tuning=ID).
async function compareGroup(kind, id) {
  let ids = [];
  try {
    if (kind === 'batch') ids = (await api.batch(id, true)).members.map((m) => m.run_id).filter(Boolean);
    else ids = (await api.tuning(id)).trials.flatMap((t) => t.run_ids);
  } catch (error) {
    showMessage('error', `The ${kind} could not be loaded`, error);
    return;
  }
  if (!ids.length) {
    showMessage('warning', `The ${kind} has no runs yet`);
    return;
  }
  showTab('compare');
  // #batch=ID is the batch's compare (a shared link of old); a tuning's compare says so, as
  // #tuning=ID opens the tuning in the Sweeps & tuning tab.
  setHash(kind === 'batch' ? `batch=${id}` : `tuning=${id}&view=compare`);
  $('compare-hint').textContent = `${kind} #${id}: ${ids.length} runs`;
  await compareView.show(ids, { [kind]: id });
}

// --- start-up ----------------------------------------------------------------------------

async function init() {
  runView = new RunView({
    canvas: $('top-view'),
    legend: $('top-view-legend'),
    follow: $('follow-robot'),
    fit: $('fit-view'),
    charts: $('charts'),
    panels: $('scene-panels'),
    events: $('events'),
    replay: $('replay'),
    scrubber: $('replay-scrubber'),
    play: $('replay-play'),
    speed: $('replay-speed'),
    time: $('run-time'),
  });
  compareView = new CompareView($('compare-panel'), { onError: () => {} });
  research = new ResearchPanel($('research-panel'), {
    onCompareBatch: (id) => compareGroup('batch', id),
    onCompareTuning: (id) => compareGroup('tuning', id),
    onOpenRun: (id) => {
      showTab('live');
      openRun({ id });
    },
    onHash: setHash,
  });
  reproductions = new ReproductionsPage($('reproductions-panel'));
  for (const tab of document.querySelectorAll('.tab')) tab.addEventListener('click', () => showTab(tab.dataset.tab));

  api
    .health()
    .then((health) => {
      const version = typeof health.version === 'string' ? health.version : JSON.stringify(health.version);
      $('server-status').textContent = `server ${version || ''}`;
      $('server-status').classList.add('ok');
    })
    .catch((error) => {
      $('server-status').textContent = 'server unreachable';
      $('server-status').classList.add('bad');
      showMessage('error', 'The server does not answer', error);
    });

  try {
    state.catalog = await api.catalog();
  } catch (error) {
    showMessage('error', 'The catalog could not be loaded; the form cannot be built', error);
    state.catalog = { plants: [], references: [], controllers: [], disturbances: [] };
  }
  form.instance = new ScenarioForm($('scenario-form'), state.catalog);
  tuning = new TuningPanel($('tuning-panel'), state.catalog, sendParams);
  installSweepButtons($('scenario-form'), (pointer, value) => {
    const preset = $('preset-select').value;
    showTab('research');
    research.sweepField(baseFromForm(preset && preset !== BLANK ? preset : '', state.presetScenario, form.instance.value()), pointer, value);
  });
  let lastListError = '';
  runList = new RunList($('run-list'), {
    onOpen: openRun,
    onCompare: compare,
    onError: (error) => {
      const text = error.describe ? error.describe() : String(error);
      if (text !== lastListError) showMessage('error', 'The run list could not be refreshed', error);
      lastListError = text;
    },
  });

  // issue 12 "Runs": the labels, Watch live, "edit this run" and the Runs tab.
  formExtras = new RunFormExtras({
    catalog: state.catalog,
    form: () => form.instance,
    labels: $('run-labels'),
    start: $('start-button'),
    presetSelect: $('preset-select'),
    onLoaded: (run) => {
      state.presetScenario = run.scenario;
      $('preset-summary').textContent = `run #${run.id}: ${run.name}`;
      $('start-button').disabled = false;
      showTab('live');
    },
  });
  const editRun = (id) => formExtras.editRun(id).catch((error) => showMessage('error', `Run #${id} could not be loaded into the form`, error));
  $('edit-run-button').addEventListener('click', () => state.run && editRun(state.run.id));
  runTable = new RunTable($('runs-panel'), {
    catalog: state.catalog,
    onOpen: openRun,
    onEdit: editRun,
    onCompare: compare,
    onError: (title, error) => showMessage('error', title, error),
  });

  $('start-button').addEventListener('click', startRun);
  $('stop-button').addEventListener('click', stopRun);
  $('reset-button').addEventListener('click', () => state.presetScenario && form.instance.load(state.presetScenario));
  $('scenario-form').addEventListener('submit', (event) => {
    event.preventDefault();
    startRun();
  });

  await initPresets();

  openFromHash();
  // A shared link pasted into this tab changes only the hash: open what it names.
  window.addEventListener('hashchange', openFromHash);
  document.body.dataset.ready = 'true';
}

// The URL's hash names a run (#run=7) or a comparison (#compare=3,4,5): a share link. The
// page sets the hash itself as the user opens runs; those changes are not acted on twice.
let ownHash = null;
function setHash(hash) {
  ownHash = `#${hash}`;
  location.hash = hash;
}
function openFromHash() {
  if (location.hash === ownHash) return;
  ownHash = location.hash;
  const hash = new URLSearchParams(location.hash.slice(1));
  if (hash.has('reproductions')) {
    showTab('reproductions');
  } else if (hash.get('run')) {
    const id = Number(hash.get('run'));
    if (Number.isInteger(id) && id > 0) api.run(id).then(openRun).catch((error) => showMessage('error', `Run #${id}`, error));
  } else if (hash.get('batch') || hash.get('tuning')) {
    // #batch=ID: the batch compared; #batch=ID&view=study and #tuning=ID: opened in the
    // Sweeps & tuning tab; #tuning=ID&view=compare: the tuning's trial runs compared.
    const kind = hash.get('batch') ? 'batch' : 'tuning';
    const id = Number(hash.get(kind));
    const inTab = kind === 'batch' ? hash.get('view') === 'study' : hash.get('view') !== 'compare';
    if (!Number.isInteger(id) || id <= 0) return;
    if (!inTab) compareGroup(kind, id);
    else {
      showTab('research');
      if (kind === 'batch') research.openBatch(id);
      else research.openTuning(id);
    }
  } else if (hash.get('compare')) {
    const ids = hash.get('compare').split(',').map(Number).filter((n) => Number.isInteger(n) && n > 0);
    runList.select(ids);
    compare(ids);
  }
}

window.addEventListener('unhandledrejection', (event) => {
  console.error('unhandled', event.reason);
});

init().catch((error) => showMessage('error', 'The dashboard failed to start', error));
