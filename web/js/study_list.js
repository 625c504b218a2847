// The stored sweeps (batches) and tunings, newest first, paged (GET /api/batches,
// GET /api/tunings with ?limit&offset): status, progress and when each was created. A click
// reopens one in the Sweeps & tuning tab, so a study survives a reload. While one of the
// listed studies runs, the list refreshes itself every few seconds.

import { api } from './api.js';
import { element } from './param_form.js';
import { formatClock } from './format.js';

const PAGE = 10;
const REFRESH_MS = 2000;

function progressText(kind, item) {
  if (kind === 'batch') {
    const p = item.progress || {};
    return `${(p.done || 0) + (p.failed || 0)}/${p.total ?? '?'} runs${p.failed ? ` (${p.failed} failed)` : ''}`;
  }
  const budget = item.spec && item.spec.budget && item.spec.budget.trials;
  return `${item.trial_count ?? 0}${budget ? `/${budget}` : ''} trials`;
}

function fraction(kind, item) {
  if (kind === 'batch') return (item.progress && item.progress.fraction) || 0;
  const budget = item.spec && item.spec.budget && item.spec.budget.trials;
  return budget ? Math.min(1, (item.trial_count || 0) / budget) : item.status === 'running' ? 0 : 1;
}

class StudyListSection {
  constructor(kind, { onOpen, onError }) {
    this.kind = kind;
    this.onOpen = onOpen;
    this.onError = onError;
    this.offset = 0;
    this.items = [];
    this.activeId = null;
    const plural = kind === 'batch' ? 'batches' : 'tunings';
    this.list = element('ol', { class: 'study-list', id: `${kind}-list` });
    this.older = element('button', { type: 'button', class: 'small-button', text: 'older ›', id: `${kind}-list-older` });
    this.newer = element('button', { type: 'button', class: 'small-button', text: '‹ newer', id: `${kind}-list-newer` });
    this.older.addEventListener('click', () => { this.offset += PAGE; this.refresh(); });
    this.newer.addEventListener('click', () => { this.offset = Math.max(0, this.offset - PAGE); this.refresh(); });
    this.empty = element('p', { class: 'muted small', text: `no ${plural} stored yet` });
    this.node = element('section', { class: 'study-list-section' }, [
      element('h4', { text: kind === 'batch' ? 'Sweeps (batches)' : 'Tunings' }),
      this.list,
      element('div', { class: 'study-pager' }, [this.newer, this.older]),
    ]);
  }

  async refresh() {
    try {
      const answer = this.kind === 'batch' ? await api.listBatches(PAGE, this.offset) : await api.listTunings(PAGE, this.offset);
      this.items = this.kind === 'batch' ? answer.batches : answer.tunings;
      if (!this.items.length && this.offset > 0) {
        this.offset = Math.max(0, this.offset - PAGE);
        return this.refresh();
      }
      this.draw();
    } catch (error) {
      this.onError(error);
    }
    return this.items;
  }

  draw() {
    this.list.replaceChildren();
    if (!this.items.length) this.list.append(element('li', {}, [this.empty]));
    for (const item of this.items) {
      const bar = element('progress', { max: 1, value: fraction(this.kind, item) });
      const row = element('li', { class: `study-item${item.id === this.activeId ? ' active' : ''}`, 'data-id': item.id, 'data-status': item.status, tabindex: 0, role: 'button', title: `open ${this.kind} #${item.id}` }, [
        element('span', { class: 'mono', text: `#${item.id}` }),
        element('span', { class: 'study-name', text: item.name || '(unnamed)' }),
        element('span', { class: `badge status-${item.status}`, text: item.status }),
        bar,
        element('span', { class: 'muted small', text: progressText(this.kind, item) }),
        element('span', { class: 'muted small', text: formatClock(item.created_at_ms), title: Number.isFinite(item.created_at_ms) ? new Date(item.created_at_ms).toISOString() : '' }),
      ]);
      const open = () => this.onOpen(this.kind, item.id);
      row.addEventListener('click', open);
      row.addEventListener('keydown', (event) => event.key === 'Enter' && open());
      this.list.append(row);
    }
    this.newer.disabled = this.offset === 0;
    this.older.disabled = this.items.length < PAGE;
  }

  running() {
    return this.items.some((item) => item.status === 'running');
  }
}

export class StudyList {
  constructor(root, { onOpen, onError = () => {} }) {
    this.root = root;
    this.batches = new StudyListSection('batch', { onOpen, onError });
    this.tunings = new StudyListSection('tuning', { onOpen, onError });
    const reload = element('button', { type: 'button', class: 'small-button', id: 'study-list-refresh', text: '↻ refresh' });
    reload.addEventListener('click', () => this.refresh());
    root.replaceChildren(element('div', { class: 'study-list-head' }, [element('h3', { text: 'Stored sweeps and tunings' }), reload]), element('div', { class: 'research-columns' }, [this.batches.node, this.tunings.node]));
  }

  async refresh() {
    clearTimeout(this.timer);
    await Promise.all([this.batches.refresh(), this.tunings.refresh()]);
    this.root.dataset.ready = 'true';
    if (this.batches.running() || this.tunings.running()) this.timer = setTimeout(() => this.refresh(), REFRESH_MS);
  }

  setActive(kind, id) {
    this.batches.activeId = kind === 'batch' ? id : null;
    this.tunings.activeId = kind === 'tuning' ? id : null;
    this.batches.draw();
    this.tunings.draw();
  }
}
