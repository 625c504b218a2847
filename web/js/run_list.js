// The run list from the store (GET /api/runs, newest first), refreshed every few seconds: id,
// name (wrapped whole, not cut: the Runs tab has the full table), controller, tags, status, the key metrics (RMS and largest position error) and a checkbox
// to pick runs for the compare view. The list endpoint carries no metrics, so a finished run's
// metrics are read once from GET /api/runs/{id} and kept (a finished run no longer changes).

import { api, isTerminal } from './api.js';
import { element } from './param_form.js';
import { formatClock, formatNumber, metricAt } from './format.js';

const REFRESH_MS = 2500;
const PAGE = 50;

export class RunList {
  // handlers: {onOpen(run), onSelectionChange(ids), onError(apiError)}
  constructor(container, handlers) {
    this.container = container;
    this.handlers = handlers;
    this.selected = new Set();
    this.metrics = new Map(); // id -> metrics (terminal runs)
    this.fetching = new Set();
    this.runs = [];
    this.total = 0;
    this.offset = 0;
    this.activeId = null;
    this.filter = { status: '', name: '' };
    this.build();
    this.refresh();
    this.timer = setInterval(() => {
      if (!document.hidden) this.refresh();
    }, REFRESH_MS);
  }

  build() {
    const status = element('select', { 'aria-label': 'filter by status', title: 'filter by status' });
    for (const s of ['', 'running', 'queued', 'finished', 'stopped', 'diverged', 'controller_failed', 'interrupted', 'storage_full', 'timeout', 'controller_timeout'])
      status.append(element('option', { value: s, text: s || 'all statuses' }));
    status.addEventListener('change', () => {
      this.filter.status = status.value;
      this.offset = 0;
      this.refresh();
    });
    const name = element('input', { type: 'search', placeholder: 'name contains…', 'aria-label': 'filter by name' });
    name.addEventListener('input', () => {
      this.filter.name = name.value.trim();
      this.offset = 0;
      this.refresh();
    });
    this.summary = element('span', { class: 'muted small' });
    this.older = element('button', { type: 'button', class: 'link', text: '›', title: 'older runs', 'aria-label': 'older runs' });
    this.newer = element('button', { type: 'button', class: 'link', text: '‹', title: 'newer runs', 'aria-label': 'newer runs' });
    this.older.addEventListener('click', () => {
      this.offset += PAGE;
      this.refresh();
    });
    this.newer.addEventListener('click', () => {
      this.offset = Math.max(0, this.offset - PAGE);
      this.refresh();
    });
    this.compareButton = element('button', { type: 'button', class: 'secondary', id: 'compare-button', disabled: true, text: 'Compare' });
    this.compareButton.addEventListener('click', () => this.handlers.onCompare && this.handlers.onCompare([...this.selected]));
    this.table = element('table', { class: 'runs' });
    const head = element('thead', {}, [
      element('tr', {}, [
        element('th', { class: 'col-select', title: 'select for the compare view', text: '' }),
        element('th', { class: 'col-run', text: 'run' }),
        element('th', { class: 'col-status', text: 'status' }),
        element('th', { class: 'num col-metric', title: 'RMS position error √(x_e² + y_e²) over the run', text: 'RMS [m]' }),
        element('th', { class: 'num col-metric', title: 'largest position error ‖(x_e, y_e)‖', text: 'max [m]' }),
      ]),
    ]);
    this.body = element('tbody');
    this.table.append(head, this.body);
    this.container.replaceChildren(
      element('div', { class: 'run-filters' }, [status, name]),
      element('div', { class: 'table-scroll' }, [this.table]),
      element('div', { class: 'run-footer' }, [this.newer, this.summary, this.older, this.compareButton]),
    );
  }

  setActive(id) {
    this.activeId = id;
    this.render();
  }

  async refresh() {
    if (this.loading) return;
    this.loading = true;
    try {
      const page = await api.listRuns({ limit: PAGE, offset: this.offset, status: this.filter.status, name: this.filter.name });
      this.runs = Array.isArray(page.runs) ? page.runs : [];
      this.total = Number(page.total) || 0;
      this.render();
      this.loadMetrics();
      this.container.classList.remove('stale');
    } catch (error) {
      this.container.classList.add('stale');
      if (this.handlers.onError) this.handlers.onError(error);
    } finally {
      this.loading = false;
    }
  }

  async loadMetrics() {
    for (const run of this.runs) {
      if (run.metrics) this.metrics.set(run.id, run.metrics);
      if (!isTerminal(run.status) || this.metrics.has(run.id) || this.fetching.has(run.id)) continue;
      this.fetching.add(run.id);
      api
        .run(run.id)
        .then((detail) => {
          this.metrics.set(run.id, detail.metrics || {});
          this.render();
        })
        .catch(() => {})
        .finally(() => this.fetching.delete(run.id));
    }
  }

  render() {
    const rows = this.runs.map((run) => {
      const metrics = this.metrics.get(run.id);
      const checkbox = element('input', { type: 'checkbox', 'aria-label': `select run ${run.id} for comparison`, 'data-run': run.id });
      checkbox.checked = this.selected.has(run.id);
      checkbox.addEventListener('click', (event) => event.stopPropagation());
      checkbox.addEventListener('change', () => {
        if (checkbox.checked) this.selected.add(run.id);
        else this.selected.delete(run.id);
        this.updateSelection();
      });
      const rms = metricAt(metrics, ['errors', 'position_error', 'rms']);
      const emax = metricAt(metrics, ['errors', 'position_error', 'e_max']);
      const title = [run.preset ? `preset ${run.preset}` : '', `controller ${run.controller}`, `created ${formatClock(run.created_at_ms)}`, run.message || '']
        .filter(Boolean)
        .join('\n');
      const tr = element('tr', { 'data-run': run.id, class: run.id === this.activeId ? 'active' : '', title }, [
        element('td', {}, [checkbox]),
        element('td', { class: 'name' }, [
          element('div', {}, [element('span', { class: 'id', text: `#${run.id} ` }), element('span', { text: run.name || run.preset || '(unnamed)' })]),
          element('div', { class: 'muted small', text: `${run.controller} · ${formatClock(run.created_at_ms)}${run.tags && run.tags.length ? ` · ${run.tags.join(' ')}` : ''}` }),
        ]),
        element('td', {}, [element('span', { class: `badge status-${run.status}`, text: run.status, title: run.message || run.status })]),
        element('td', { class: 'num', text: rms === undefined ? (isTerminal(run.status) ? '…' : '') : formatNumber(rms, 3) }),
        element('td', { class: 'num', text: emax === undefined ? '' : formatNumber(emax, 3) }),
      ]);
      tr.addEventListener('click', () => this.handlers.onOpen && this.handlers.onOpen(run));
      return tr;
    });
    if (!rows.length) rows.push(element('tr', {}, [element('td', { colspan: 5, class: 'muted', text: this.filter.status || this.filter.name ? 'No run matches.' : 'No runs yet: pick a preset and press Start.' })]));
    this.body.replaceChildren(...rows);
    const last = Math.min(this.offset + this.runs.length, this.total);
    this.summary.textContent = this.total ? `${this.offset + 1}–${last} of ${this.total}` : '';
    this.newer.disabled = this.offset === 0;
    this.older.disabled = last >= this.total;
    this.updateSelection();
  }

  updateSelection() {
    const n = this.selected.size;
    this.compareButton.disabled = n < 2;
    this.compareButton.textContent = n ? `Compare ${n}` : 'Compare';
    this.compareButton.title = n < 2 ? 'tick two or more runs to compare them' : `compare runs ${[...this.selected].map((id) => `#${id}`).join(', ')}`;
    if (this.handlers.onSelectionChange) this.handlers.onSelectionChange([...this.selected]);
  }

  select(ids) {
    this.selected = new Set(ids);
    this.render();
  }
}
