// The compare view's run table: one row per run with its name, the scenario parameters that
// vary and the headline metrics (each header with its unit), sorted by a click on a header
// (again: the other way; values that are absent or NaN always last), narrowed by a filter box,
// the best (lowest) value of each metric marked ★. A click on a row highlights its run.

import { element } from './param_form.js';
import { formatNumber } from './format.js';

function compareValues(a, b) {
  const missing = (v) => v === null || v === undefined || (typeof v === 'number' && !Number.isFinite(v));
  if (missing(a) || missing(b)) return missing(a) - missing(b);
  if (typeof a === 'number' && typeof b === 'number') return a - b;
  return String(a).localeCompare(String(b), 'en', { numeric: true });
}

export class CompareTable {
  constructor(box, { onHighlight = () => {} } = {}) {
    this.box = box;
    this.onHighlight = onHighlight;
    this.sort = { key: 'run', order: 'asc' };
    this.filterText = '';
    this.highlighted = null;
  }

  // model: compare_model.js's; colors: Map id → colour.
  show(model, colors) {
    this.model = model;
    this.colors = colors;
    const keys = [
      { key: 'run', label: 'run', value: (run) => run.id, numeric: true },
      { key: 'name', label: 'name', value: (run) => run.detail.name || run.detail.preset || '' },
      ...model.columns.map((c) => ({ key: c.pointer, label: `${c.label}${c.unit ? ` [${c.unit}]` : ''}`, title: `${c.pointer}${c.description ? `: ${c.description}` : ''}${c.kind === 'metric' ? '; lower is better' : ''}`, value: (run) => c.byId.get(run.id), numeric: c.numeric, metric: c.kind === 'metric' })),
    ];
    this.keys = keys;
    this.best = new Map();
    for (const k of keys.filter((k) => k.metric)) {
      const finite = model.runs.map((run) => k.value(run)).filter((v) => Number.isFinite(v)); // NaN is never best
      if (finite.length > 1) this.best.set(k.key, Math.min(...finite.map(Math.abs)));
    }
    const filter = element('input', { type: 'search', id: 'compare-table-filter', placeholder: 'filter rows (words or numbers in any cell)', 'aria-label': 'filter the run table' });
    filter.value = this.filterText;
    filter.addEventListener('input', () => {
      this.filterText = filter.value;
      this.renderBody();
    });
    this.note = element('span', { class: 'muted small', id: 'compare-table-count' });
    this.head = element('tr');
    this.body = element('tbody');
    this.table = element('table', { class: 'metrics compare-run-table', id: 'compare-run-table' }, [element('thead', {}, [this.head]), this.body]);
    this.box.replaceChildren(
      element('div', { class: 'research-row' }, [filter, this.note]),
      element('div', { class: 'compare-run-table-wrap' }, [this.table]),
      element('p', { class: 'muted small', text: 'Click a header to sort (again: the other way), a row to highlight its run in every plot. ★ marks the best (lowest) value of each metric; hover a header for its definition.' }),
    );
    this.renderHead();
    this.renderBody();
  }

  renderHead() {
    this.head.replaceChildren(...this.keys.map((k) => {
      const sorted = this.sort.key === k.key ? this.sort.order : null;
      const th = element('th', { class: k.numeric && k.key !== 'run' ? 'num sortable' : 'sortable', title: k.title || `sort by ${k.label}`, 'data-key': k.key, 'aria-sort': sorted ? (sorted === 'asc' ? 'ascending' : 'descending') : 'none', text: `${k.label}${sorted ? (sorted === 'asc' ? ' ▲' : ' ▼') : ''}` });
      th.addEventListener('click', () => {
        this.sort = { key: k.key, order: this.sort.key === k.key && this.sort.order === 'asc' ? 'desc' : 'asc' };
        this.renderHead();
        this.renderBody();
      });
      return th;
    }));
    this.table.dataset.sortKey = this.sort.key;
    this.table.dataset.sortOrder = this.sort.order;
  }

  cellText(k, run) {
    const v = k.value(run);
    if (v === null || v === undefined) return '—';
    return typeof v === 'number' ? formatNumber(v, 4) : String(v);
  }

  renderBody() {
    const key = this.keys.find((k) => k.key === this.sort.key) || this.keys[0];
    const sign = this.sort.order === 'desc' ? -1 : 1;
    const missing = (v) => v === null || v === undefined || (typeof v === 'number' && !Number.isFinite(v));
    const rows = this.model.runs.slice().sort((a, b) => {
      const va = key.value(a), vb = key.value(b);
      // Missing values stay last whichever the order.
      if (missing(va) || missing(vb)) return compareValues(va, vb) || a.id - b.id;
      return sign * compareValues(va, vb) || a.id - b.id;
    });
    const words = this.filterText.toLowerCase().split(/\s+/).filter(Boolean);
    const out = [];
    for (const run of rows) {
      const texts = this.keys.map((k) => (k.key === 'run' ? `#${run.id}` : this.cellText(k, run)));
      const haystack = texts.join(' ').toLowerCase();
      if (!words.every((w) => haystack.includes(w))) continue;
      const cells = this.keys.map((k, i) => {
        if (k.key === 'run')
          return element('td', { class: 'run-cell' }, [element('span', { class: 'swatch', style: `background:${this.colors.get(run.id)}` }), element('span', { text: texts[i] }), element('span', { class: 'muted', text: `${run.detail.controller || ''} · ${run.detail.status}` })]);
        const v = k.value(run);
        const isBest = k.metric && Number.isFinite(v) && this.best.has(k.key) && Math.abs(v) === this.best.get(k.key);
        return element('td', { class: `${k.numeric ? 'num' : ''}${isBest ? ' best' : ''}`, title: isBest ? 'best in this column' : '', text: texts[i] });
      });
      const tr = element('tr', { 'data-run': String(run.id) }, cells);
      if (run.id === this.highlighted) tr.classList.add('highlighted');
      tr.addEventListener('click', () => this.onHighlight(this.highlighted === run.id ? null : run.id));
      out.push(tr);
    }
    this.body.replaceChildren(...out);
    this.note.textContent = out.length === rows.length ? `${rows.length} runs` : `${out.length} of ${rows.length} runs`;
    this.table.dataset.rows = String(out.length);
  }

  setHighlight(id) {
    this.highlighted = id;
    if (!this.body) return;
    for (const tr of this.body.children) tr.classList.toggle('highlighted', Number(tr.dataset.run) === id);
  }
}
