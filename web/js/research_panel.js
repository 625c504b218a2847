// The Sweeps & tuning tab (docs/research-api.md "Batches", "Tunings"): the stored sweeps and
// tunings listed and reopened (study_list.js; share links #batch=ID&view=study, #tuning=ID);
// a sweep form and a tuning form built from the catalog with their JSON documents beside them
// (study_form.js); a running study's progress, polled; a batch's results table and its seeds
// grouped per parameter point with 95 % confidence intervals (study_results.js); a tuning's
// trials, history, slices, contour and gain importance (study_tuning_view.js). One click
// compares a study's runs or starts a run with a tuning's best gains.

import { api } from './api.js';
import { element } from './param_form.js';
import { StudyForm, sweepDocument } from './study_form.js';
import { StudyList } from './study_list.js';
import { BatchResults } from './study_results.js';
import { TuningView } from './study_tuning_view.js';
import { fieldByPointer } from './study_fields.js';

const POLL_MS = 400;
// Results of a running batch are re-read at most this often per 500 members (they page
// through compare).
const RESULTS_MS = 2000;

const EXAMPLE_BATCH = {
  name: 'kanayama k1 x k2',
  base: { preset: 'kanayama-circle', overrides: { '/duration': 5 } },
  mode: 'grid',
  parameters: [
    { pointer: '/controller/params/k1', values: [0.5, 1, 2] },
    { pointer: '/controller/params/k2', min: 2, max: 8, steps: 3 },
  ],
};

const EXAMPLE_TUNING = {
  name: 'kanayama on the circle',
  base: { preset: 'kanayama-circle', overrides: { '/duration': 6, '/record/rate': 10 } },
  gains: [
    { pointer: '/controller/params/k1', min: 0.2, max: 6 },
    { pointer: '/controller/params/k2', min: 0.5, max: 20 },
    { pointer: '/controller/params/k3', min: 0.5, max: 8 },
  ],
  objective: { terms: [{ metric: '/errors/position_error/itae', weight: 1 }, { metric: '/effort', weight: 0.001 }] },
  algorithm: 'bobyqa',
  budget: { trials: 25 },
  seed: 1,
};

// One line: the code and every issue (each issue's message already names its pointer), or the
// error's own description.
function describe(error) {
  if (!error) return '';
  if (Array.isArray(error.issues) && error.issues.length) {
    const shown = error.issues.slice(0, 6).map((i) => i.message || `${i.pointer || ''} ${i.rule || ''}`.trim());
    return `${error.code || 'invalid'}: ${shown.join('; ')}${error.issues.length > 6 ? `; +${error.issues.length - 6} more` : ''}`;
  }
  return error.describe ? error.describe() : String(error.message || error);
}

const clone = (value) => JSON.parse(JSON.stringify(value));

export class ResearchPanel {
  // onHash(hash): the page's address should name what the tab shows (a share link).
  constructor(root, { onCompareBatch, onCompareTuning, onOpenRun, onHash } = {}) {
    this.root = root;
    this.onCompareBatch = onCompareBatch || (() => {});
    this.onCompareTuning = onCompareTuning || (() => {});
    this.onOpenRun = onOpenRun || (() => {});
    this.onHash = onHash || (() => {});
    this.batchId = null;
    this.tuningId = null;
    this.build();
    this.ready = this.init();
  }

  async init() {
    let catalog = {}, presets = [];
    try {
      [catalog, presets] = await Promise.all([api.catalog(), api.presets().then((a) => a.presets || [])]);
    } catch (error) {
      this.batchError.textContent = `the catalog could not be loaded: ${describe(error)}`;
    }
    await Promise.all([this.batchForm.setCatalog(catalog, presets), this.tuningForm.setCatalog(catalog, presets), this.list.refresh()]);
    this.root.dataset.formsReady = 'true';
  }

  build() {
    this.batchText = element('textarea', { id: 'batch-json', class: 'mono research-json', rows: 12, spellcheck: 'false', 'aria-label': 'batch document' });
    this.batchForm = new StudyForm('batch', { textarea: this.batchText, example: clone(EXAMPLE_BATCH), onError: (e) => (this.batchError.textContent = describe(e)) });
    this.batchProgress = element('progress', { id: 'batch-progress', max: 1, value: 0 });
    this.batchStatus = element('span', { id: 'batch-progress-text', class: 'mono small', text: 'no batch open' });
    this.batchError = element('p', { class: 'error-text', id: 'batch-error' });
    const start = this.button('batch-start', '▶ Start sweep', () => this.startBatch(), 'primary');
    this.batchCancel = this.button('batch-cancel', '■ Cancel', () => this.batchId && api.cancelBatch(this.batchId).catch((e) => (this.batchError.textContent = describe(e))), 'danger');
    this.batchCompare = this.button('batch-compare', 'Compare its runs', () => this.batchId && this.onCompareBatch(this.batchId));
    this.batchCancel.disabled = true;
    this.batchCompare.disabled = true;

    this.tuningText = element('textarea', { id: 'tuning-json', class: 'mono research-json', rows: 12, spellcheck: 'false', 'aria-label': 'tuning document' });
    this.tuningForm = new StudyForm('tuning', { textarea: this.tuningText, example: clone(EXAMPLE_TUNING), onError: (e) => (this.tuningError.textContent = describe(e)) });
    this.tuningStatus = element('span', { id: 'tuning-status', class: 'mono small', text: 'no tuning open' });
    this.tuningError = element('p', { class: 'error-text', id: 'tuning-error' });
    this.tuningBest = element('div', { id: 'tuning-best', class: 'mono small' });
    const tune = this.button('tuning-start', '▶ Start tuning', () => this.startTuning(), 'primary');
    this.tuningCancel = this.button('tuning-cancel', '■ Cancel', () => this.tuningId && api.cancelTuning(this.tuningId).catch((e) => (this.tuningError.textContent = describe(e))), 'danger');
    this.tuningApply = this.button('tuning-apply', 'Run with the best gains', () => this.applyTuning());
    this.tuningCompare = this.button('tuning-compare', 'Compare its trials', () => this.tuningId && this.onCompareTuning(this.tuningId));
    this.tuningCancel.disabled = true;
    this.tuningApply.disabled = true;
    this.tuningCompare.disabled = true;

    const listBox = element('div', { id: 'study-list', class: 'research-card' });
    this.list = new StudyList(listBox, { onOpen: (kind, id) => (kind === 'batch' ? this.openBatch(id) : this.openTuning(id)), onError: (e) => (this.batchError.textContent = describe(e)) });
    const unitsFrom = (form) => (pointer) => (fieldByPointer(form.fields, pointer) || {}).unit || '';
    this.results = new BatchResults(element('div', { id: 'batch-results', class: 'study-results' }), { units: unitsFrom(this.batchForm) });
    this.tuningView = new TuningView(element('div', { id: 'tuning-results', class: 'study-results' }), { units: unitsFrom(this.tuningForm) });
    // The tuning history lives in the results; #tuning-history stays as its container's name.
    this.tuningHistory = this.tuningView.root;
    this.tuningView.root.id = 'tuning-history';

    const jsonBox = (textarea, note, what) => element('details', { class: 'study-json', open: true }, [element('summary', { class: 'small', text: `${what} as JSON (edit either side)` }), textarea, note]);
    this.root.replaceChildren(
      listBox,
      element('div', { class: 'research-columns' }, [
        element('section', { class: 'research-card', id: 'batch-card' }, [
          element('h3', { text: 'Sweep (batch)' }),
          element('p', { class: 'muted small', text: 'A base preset and a grid, random or Latin-hypercube sample over any numeric fields; "seeds per point" repeats every point (Monte Carlo). Every member is a stored run.' }),
          this.batchForm.node,
          jsonBox(this.batchText, this.batchForm.note, 'the batch'),
          element('div', { class: 'run-controls' }, [start, this.batchCancel, this.batchCompare]),
          element('div', { class: 'research-row' }, [this.batchProgress, this.batchStatus]),
          this.batchError,
        ]),
        element('section', { class: 'research-card', id: 'tuning-card' }, [
          element('h3', { text: 'Automatic tuning' }),
          element('p', { class: 'muted small', text: 'Gains with ranges, an objective metric (averaged over seeds) to minimise or maximise, an NLopt algorithm and a budget. Every trial is a stored run.' }),
          this.tuningForm.node,
          jsonBox(this.tuningText, this.tuningForm.note, 'the tuning'),
          element('div', { class: 'run-controls' }, [tune, this.tuningCancel, this.tuningApply, this.tuningCompare]),
          this.tuningStatus,
          this.tuningError,
          this.tuningBest,
        ]),
      ]),
      element('section', { class: 'research-card', id: 'study-results' }, [this.results.root, this.tuningView.root]),
    );
  }

  button(id, label, onClick, kind = 'secondary') {
    const node = element('button', { type: 'button', id, class: kind, text: label });
    node.addEventListener('click', onClick);
    return node;
  }

  // "Sweep this field" from the run form: the sweep form with that field of that preset
  // (base {preset}) or of the form's whole scenario (base {scenario}: no preset chosen).
  async sweepField(base, pointer, value) {
    await this.ready;
    await this.batchForm.setDocument(sweepDocument(base, pointer, value, null));
    const field = fieldByPointer(this.batchForm.fields, pointer);
    if (field) await this.batchForm.setDocument(sweepDocument(base, pointer, value, { ...field, value }));
    this.root.querySelector('#batch-card').scrollIntoView({ block: 'start' });
  }

  async startBatch() {
    this.batchError.textContent = '';
    try {
      const started = await api.startBatch(this.batchForm.document());
      this.openBatch(started.id);
      this.list.refresh();
    } catch (error) {
      this.batchError.textContent = describe(error);
    }
  }

  // Shows a stored or running batch: its progress (polled while it runs) and its results.
  async openBatch(id) {
    this.batchId = id;
    this.batchCancel.disabled = false;
    this.batchCompare.disabled = false;
    this.list.setActive('batch', id);
    this.onHash(`batch=${id}&view=study`);
    for (const key of ['openBatch', 'batchStatus', 'batchFraction']) delete this.root.dataset[key];
    this.tuningView.clear();
    this.results.clear();
    clearTimeout(this.batchTimer);
    let lastResults = 0, lastDone = -1, first = true;
    const poll = async () => {
      if (this.batchId !== id) return;
      try {
        const batch = await api.batch(id);
        if (this.batchId !== id) return;
        if (first) {
          first = false;
          this.root.dataset.openBatch = String(id);
          if (batch.spec) await this.batchForm.setDocument(clone(batch.spec));
        }
        const p = batch.progress;
        this.batchProgress.value = p.fraction;
        const eta = typeof p.eta_seconds === 'number' ? ` · ETA ${p.eta_seconds.toFixed(1)} s` : '';
        this.batchStatus.textContent = `batch #${id} ${batch.status}: ${p.done + p.failed}/${p.total} (${Math.round(100 * p.fraction)} %) · running ${p.running} · failed ${p.failed}${eta}`;
        this.root.dataset.batchStatus = batch.status;
        this.root.dataset.batchFraction = String(p.fraction);
        const running = batch.status === 'running';
        const done = p.done + p.failed;
        // A large batch's results are several compare pages: re-read them less often.
        const every = RESULTS_MS * Math.max(1, Math.ceil(p.total / 500));
        if (done !== lastDone && (!running || Date.now() - lastResults > every)) {
          lastDone = done;
          lastResults = Date.now();
          await this.results.show(await api.batch(id, true));
        }
        if (running) this.batchTimer = setTimeout(poll, POLL_MS);
        else {
          this.batchCancel.disabled = true;
          this.list.refresh();
        }
      } catch (error) {
        this.batchError.textContent = describe(error);
      }
    };
    await poll();
  }

  async startTuning() {
    this.tuningError.textContent = '';
    try {
      const started = await api.startTuning(this.tuningForm.document());
      this.openTuning(started.id);
      this.list.refresh();
    } catch (error) {
      this.tuningError.textContent = describe(error);
    }
  }

  async openTuning(id) {
    this.tuningId = id;
    this.tuningCancel.disabled = false;
    this.tuningCompare.disabled = false;
    this.list.setActive('tuning', id);
    this.onHash(`tuning=${id}`);
    for (const key of ['openTuning', 'tuningStatus']) delete this.root.dataset[key];
    this.results.clear();
    this.tuningView.clear();
    clearTimeout(this.tuningTimer);
    let shown = '', first = true;
    const poll = async () => {
      if (this.tuningId !== id) return;
      try {
        const tuning = await api.tuning(id);
        if (this.tuningId !== id) return;
        if (first) {
          first = false;
          this.root.dataset.openTuning = String(id);
          if (tuning.spec) await this.tuningForm.setDocument(clone(tuning.spec));
        }
        const improvement = typeof tuning.improvement === 'number' ? ` · ${(100 * tuning.improvement).toFixed(1)} % better than the initial gains` : '';
        this.tuningStatus.textContent = `tuning #${id} ${tuning.status}: ${tuning.trials.length} trials${improvement}${tuning.message ? ` (${tuning.message})` : ''}`;
        const unit = (p) => (fieldByPointer(this.tuningForm.fields, p) || {}).unit || '';
        this.tuningBest.textContent = tuning.best ? `best (trial ${tuning.best.index}, objective ${tuning.best.objective.toPrecision(4)}): ${Object.entries(tuning.best.gains).map(([k, v]) => `${k} = ${+Number(v).toPrecision(4)}${unit(k) ? ` ${unit(k)}` : ''}`).join(', ')}` : '';
        this.tuningApply.disabled = !tuning.best;
        // Redrawn when something changed, so a sort or a contour pick survives the polling.
        const state = `${tuning.status}:${tuning.trials.length}`;
        if (state !== shown) {
          shown = state;
          this.tuningView.show(tuning);
        }
        this.root.dataset.tuningStatus = tuning.status;
        if (tuning.status === 'running') this.tuningTimer = setTimeout(poll, POLL_MS);
        else {
          this.tuningCancel.disabled = true;
          this.list.refresh();
        }
      } catch (error) {
        this.tuningError.textContent = describe(error);
      }
    };
    await poll();
  }

  async applyTuning() {
    if (!this.tuningId) return;
    try {
      const run = await api.applyTuning(this.tuningId);
      this.onOpenRun(run.id);
    } catch (error) {
      this.tuningError.textContent = describe(error);
    }
  }
}
