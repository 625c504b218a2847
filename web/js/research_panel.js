// The Research tab (docs/research-api.md): start a batch (grid, random, Latin hypercube, list,
// Monte Carlo seeds) and watch its progress; start an automatic tuning and watch its objective
// history and best gains live; one click compares a batch's runs or starts a run with the best
// gains. Polls GET /api/batches/{id} and GET /api/tunings/{id}.

import { api } from './api.js';
import { element } from './param_form.js';
import { lines } from './research_plots.js';

const POLL_MS = 400;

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

function describe(error) {
  if (!error) return '';
  const issues = Array.isArray(error.issues) && error.issues.length > 1 ? ` (+${error.issues.length - 1} more: ${error.issues.slice(1, 4).map((i) => i.message).join('; ')})` : '';
  return (error.describe ? error.describe() : String(error)) + issues;
}

export class ResearchPanel {
  constructor(root, { onCompareBatch, onCompareTuning, onOpenRun } = {}) {
    this.root = root;
    this.onCompareBatch = onCompareBatch || (() => {});
    this.onCompareTuning = onCompareTuning || (() => {});
    this.onOpenRun = onOpenRun || (() => {});
    this.batchId = null;
    this.tuningId = null;
    this.build();
  }

  build() {
    this.batchText = element('textarea', { id: 'batch-json', class: 'mono research-json', rows: 14, spellcheck: 'false', 'aria-label': 'batch document' });
    this.batchText.value = JSON.stringify(EXAMPLE_BATCH, null, 2);
    this.batchProgress = element('progress', { id: 'batch-progress', max: 1, value: 0 });
    this.batchStatus = element('span', { id: 'batch-progress-text', class: 'mono small', text: 'no batch started' });
    this.batchError = element('p', { class: 'error-text', id: 'batch-error' });
    const start = this.button('batch-start', '▶ Start batch', () => this.startBatch(), 'primary');
    this.batchCancel = this.button('batch-cancel', '■ Cancel', () => this.batchId && api.cancelBatch(this.batchId).catch((e) => (this.batchError.textContent = describe(e))), 'danger');
    this.batchCompare = this.button('batch-compare', 'Compare its runs', () => this.batchId && this.onCompareBatch(this.batchId));
    this.batchCancel.disabled = true;
    this.batchCompare.disabled = true;

    this.tuningText = element('textarea', { id: 'tuning-json', class: 'mono research-json', rows: 14, spellcheck: 'false', 'aria-label': 'tuning document' });
    this.tuningText.value = JSON.stringify(EXAMPLE_TUNING, null, 2);
    this.tuningStatus = element('span', { id: 'tuning-status', class: 'mono small', text: 'no tuning started' });
    this.tuningError = element('p', { class: 'error-text', id: 'tuning-error' });
    this.tuningHistory = element('div', { id: 'tuning-history' });
    this.tuningBest = element('div', { id: 'tuning-best', class: 'mono small' });
    const tune = this.button('tuning-start', '▶ Start tuning', () => this.startTuning(), 'primary');
    this.tuningCancel = this.button('tuning-cancel', '■ Cancel', () => this.tuningId && api.cancelTuning(this.tuningId).catch((e) => (this.tuningError.textContent = describe(e))), 'danger');
    this.tuningApply = this.button('tuning-apply', 'Run with the best gains', () => this.applyTuning());
    this.tuningCompare = this.button('tuning-compare', 'Compare its trials', () => this.tuningId && this.onCompareTuning(this.tuningId));
    this.tuningCancel.disabled = true;
    this.tuningApply.disabled = true;
    this.tuningCompare.disabled = true;

    this.root.replaceChildren(
      element('div', { class: 'research-columns' }, [
        element('section', { class: 'research-card', id: 'batch-card' }, [
          element('h3', { text: 'Batch' }),
          element('p', { class: 'muted small', text: 'A base scenario and a grid, random or Latin-hypercube sample, or an explicit list over any parameters; "seeds" repeats every point (Monte Carlo). Every member is a stored run.' }),
          this.batchText,
          element('div', { class: 'run-controls' }, [start, this.batchCancel, this.batchCompare]),
          element('div', { class: 'research-row' }, [this.batchProgress, this.batchStatus]),
          this.batchError,
        ]),
        element('section', { class: 'research-card', id: 'tuning-card' }, [
          element('h3', { text: 'Automatic tuning' }),
          element('p', { class: 'muted small', text: 'Gains with ranges, an objective of metrics (optionally averaged over seeds), an NLopt algorithm (bobyqa, cobyla, neldermead, sbplx, direct, direct_l, crs2) and a budget. Every trial is a stored run.' }),
          this.tuningText,
          element('div', { class: 'run-controls' }, [tune, this.tuningCancel, this.tuningApply, this.tuningCompare]),
          this.tuningStatus,
          this.tuningError,
          this.tuningHistory,
          this.tuningBest,
        ]),
      ]),
    );
  }

  button(id, label, onClick, kind = 'secondary') {
    const node = element('button', { type: 'button', id, class: kind, text: label });
    node.addEventListener('click', onClick);
    return node;
  }

  parse(textarea, errorBox) {
    try {
      return JSON.parse(textarea.value);
    } catch (error) {
      errorBox.textContent = `not JSON: ${error.message}`;
      return null;
    }
  }

  async startBatch() {
    this.batchError.textContent = '';
    const document = this.parse(this.batchText, this.batchError);
    if (!document) return;
    try {
      const started = await api.startBatch(document);
      this.watchBatch(started.id);
    } catch (error) {
      this.batchError.textContent = describe(error);
    }
  }

  watchBatch(id) {
    this.batchId = id;
    this.batchCancel.disabled = false;
    this.batchCompare.disabled = false;
    clearTimeout(this.batchTimer);
    const poll = async () => {
      if (this.batchId !== id) return;
      try {
        const batch = await api.batch(id);
        const p = batch.progress;
        this.batchProgress.value = p.fraction;
        const eta = typeof p.eta_seconds === 'number' ? ` · ETA ${p.eta_seconds.toFixed(1)} s` : '';
        this.batchStatus.textContent = `batch #${id} ${batch.status}: ${p.done + p.failed}/${p.total} (${Math.round(100 * p.fraction)} %) · running ${p.running} · failed ${p.failed}${eta}`;
        this.root.dataset.batchStatus = batch.status;
        this.root.dataset.batchFraction = String(p.fraction);
        if (batch.status === 'running') this.batchTimer = setTimeout(poll, POLL_MS);
        else this.batchCancel.disabled = true;
      } catch (error) {
        this.batchError.textContent = describe(error);
      }
    };
    poll();
  }

  async startTuning() {
    this.tuningError.textContent = '';
    const document = this.parse(this.tuningText, this.tuningError);
    if (!document) return;
    try {
      const started = await api.startTuning(document);
      this.watchTuning(started.id);
    } catch (error) {
      this.tuningError.textContent = describe(error);
    }
  }

  watchTuning(id) {
    this.tuningId = id;
    this.tuningCancel.disabled = false;
    this.tuningCompare.disabled = false;
    clearTimeout(this.tuningTimer);
    const poll = async () => {
      if (this.tuningId !== id) return;
      try {
        const tuning = await api.tuning(id);
        const objective = tuning.trials.map((t) => t.objective);
        const best = tuning.trials.map((t) => t.best_so_far);
        this.tuningHistory.replaceChildren(lines([{ values: objective, color: '#94a3b8', label: 'objective' }, { values: best, color: '#1d4ed8', label: 'best so far' }], { title: `tuning #${id}: objective per trial`, yLabel: 'objective' }));
        const improvement = typeof tuning.improvement === 'number' ? ` · ${(100 * tuning.improvement).toFixed(1)} % better than the defaults` : '';
        this.tuningStatus.textContent = `tuning #${id} ${tuning.status}: ${tuning.trials.length} trials${improvement}${tuning.message ? ` (${tuning.message})` : ''}`;
        this.tuningBest.textContent = tuning.best ? `best (trial ${tuning.best.index}, objective ${tuning.best.objective.toPrecision(4)}): ${Object.entries(tuning.best.gains).map(([k, v]) => `${k} = ${+Number(v).toPrecision(4)}`).join(', ')}` : '';
        this.tuningApply.disabled = !tuning.best;
        this.root.dataset.tuningStatus = tuning.status;
        if (tuning.status === 'running') this.tuningTimer = setTimeout(poll, POLL_MS);
        else this.tuningCancel.disabled = true;
      } catch (error) {
        this.tuningError.textContent = describe(error);
      }
    };
    poll();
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
