// The Runs tab (issue 12 "Runs"): every stored run in a table in the manner of MLflow's — name,
// tags, status, preset, controller, created, and the parameters and metrics picked as columns
// — filtered by the run query (GET /api/runs?filter=, server/research/run_query.h), sorted by
// clicking a header (server side, so over every run, not the page), paged, with rename, tags,
// note and delete inline, "edit this run" and ticks for the compare view.

import { api } from './api.js';
import { element } from './param_form.js';
import { formatClock, formatNumber } from './format.js';
import { parseTags } from './run_table_form.js';

const PAGE = 50;
const BASE_COLUMNS = [
  { key: 'id', label: 'id', sort: 'id' },
  { key: 'name', label: 'name', sort: 'name' },
  { key: 'tags', label: 'tags' },
  { key: 'status', label: 'status', sort: 'status' },
  { key: 'preset', label: 'preset', sort: 'preset' },
  { key: 'controller', label: 'controller', sort: 'controller' },
  { key: 'created', label: 'created', sort: 'created' },
];
// Columns shown before the user picks any: the position error everyone looks at first.
const DEFAULT_PICKED = ['/errors/position_error/rms', '/errors/position_error/e_max'];
const STORAGE_KEY = 'wmrlab.runTable.columns';

// The metric pointers of a metrics tree (numeric leaves), for the column picker.
export function metricPointers(tree, prefix = '', out = []) {
  if (tree === null || typeof tree !== 'object') return out;
  for (const [key, value] of Object.entries(tree)) {
    const at = `${prefix}/${key}`;
    if (value !== null && typeof value === 'object' && !Array.isArray(value)) metricPointers(value, at, out);
    else if (typeof value === 'number' || value === 'NaN' || value === null) out.push(at);
  }
  return out;
}

// "at character 17: ..." -> 16 (0-based), or -1.
export function queryErrorPosition(error) {
  if (error && Number.isInteger(error.position)) return error.position;
  const match = /at character (\d+)/.exec((error && error.message) || '');
  return match ? Number(match[1]) - 1 : -1;
}

function columnLabel(pointer) {
  if (pointer.startsWith('params.')) return pointer.slice('params.'.length).replace(/\.params\./g, '.');
  return pointer.replace(/^\/errors\//, '').replace(/^\//, '').replace(/\//g, '.');
}

export class RunTable {
  // handlers: {onOpen(run), onEdit(id), onCompare(ids), onError(title, error), catalog}
  constructor(container, handlers) {
    this.container = container;
    this.handlers = handlers;
    this.offset = 0;
    this.sort = null; // a column's sort key, or null: newest first
    this.ascending = false;
    this.filter = '';
    this.selected = new Set();
    this.editing = null; // the id of the run whose labels are being edited
    this.runs = [];
    this.total = 0;
    try {
      const saved = JSON.parse(localStorage.getItem(STORAGE_KEY) || 'null');
      this.picked = Array.isArray(saved) ? saved.filter((p) => typeof p === 'string').slice(0, 32) : [...DEFAULT_PICKED];
    } catch {
      this.picked = [...DEFAULT_PICKED];
    }
    this.build();
  }

  build() {
    this.query = element('input', { type: 'search', id: 'run-query', class: 'mono', spellcheck: 'false', 'aria-label': 'run query', placeholder: 'controller = kanayama and metrics.errors.position_error.rms < 0.05 and tag = thesis' });
    this.query.addEventListener('keydown', (event) => {
      if (event.key === 'Enter') this.apply();
    });
    const applyButton = element('button', { type: 'button', class: 'secondary', id: 'run-query-apply', text: 'Filter' });
    applyButton.addEventListener('click', () => this.apply());
    this.queryError = element('div', { class: 'query-error', id: 'run-query-error', hidden: true, role: 'alert' });
    const help = element('details', { class: 'query-help small' }, [
      element('summary', { text: 'query syntax' }),
      element('p', { class: 'muted', text: 'Fields: id, name, preset, controller, status, note, tag, created (Unix ms or 2026-12-18), params.<path> (scenario, e.g. params.controller.params.k1), metrics.<path> (e.g. metrics.errors.position_error.rms). Operators: = != < <= > >= ~ (contains). Values: numbers, "quoted" or bare words. Combine with and, or, ( ).' }),
    ]);

    this.columnInput = element('input', { type: 'text', list: 'run-column-options', class: 'mono', id: 'run-column-input', 'aria-label': 'add a column', placeholder: '/errors/position_error/rms or params.controller.params.k1' });
    this.columnOptions = element('datalist', { id: 'run-column-options' });
    const addColumn = element('button', { type: 'button', class: 'small-button', id: 'run-column-add', text: '+ column' });
    const add = () => {
      const value = this.columnInput.value.trim();
      if (value && !this.picked.includes(value) && this.picked.length < 32) {
        this.picked.push(value);
        this.savePicked();
        this.columnInput.value = '';
        this.refresh();
      }
    };
    addColumn.addEventListener('click', add);
    this.columnInput.addEventListener('keydown', (event) => event.key === 'Enter' && add());
    this.chips = element('span', { class: 'column-chips' });

    this.compareButton = element('button', { type: 'button', class: 'secondary', id: 'run-table-compare', disabled: true, text: 'Compare selected' });
    this.compareButton.addEventListener('click', () => this.handlers.onCompare && this.handlers.onCompare([...this.selected]));
    this.summary = element('span', { class: 'muted small', id: 'run-table-summary' });
    this.newer = element('button', { type: 'button', class: 'small-button', id: 'run-table-prev', text: '‹ newer', 'aria-label': 'previous page' });
    this.older = element('button', { type: 'button', class: 'small-button', id: 'run-table-next', text: 'older ›', 'aria-label': 'next page' });
    this.newer.addEventListener('click', () => this.page(-PAGE));
    this.older.addEventListener('click', () => this.page(PAGE));

    this.table = element('table', { class: 'runs run-table', id: 'run-table' });
    this.head = element('thead');
    this.body = element('tbody');
    this.table.append(this.head, this.body);
    this.container.replaceChildren(
      element('div', { class: 'run-bar' }, [element('div', { class: 'run-title', text: 'Runs' }), this.summary]),
      element('div', { class: 'run-query-row' }, [this.query, applyButton]),
      this.queryError,
      help,
      element('div', { class: 'run-columns-row' }, [this.chips, this.columnInput, this.columnOptions, addColumn]),
      element('div', { class: 'table-scroll run-table-scroll' }, [this.table]),
      element('div', { class: 'run-footer' }, [this.newer, this.older, this.compareButton]),
    );
    this.fillColumnOptions();
  }

  savePicked() {
    try {
      localStorage.setItem(STORAGE_KEY, JSON.stringify(this.picked));
    } catch {
      // private mode: the columns last for this page only
    }
  }

  // Suggestions: the controllers' parameters from the catalog, and the metrics of a stored run.
  fillColumnOptions(metrics) {
    const options = new Set();
    for (const controller of (this.handlers.catalog && this.handlers.catalog.controllers) || [])
      for (const parameter of controller.parameters || []) if (parameter.kind === 'real' || parameter.kind === 'integer') options.add(`params.controller.params.${parameter.name}`);
    options.add('params.duration');
    options.add('params.seed');
    for (const pointer of metricPointers(metrics || {})) options.add(pointer);
    this.columnOptions.replaceChildren(...[...options].sort().map((value) => element('option', { value })));
  }

  show() {
    this.refresh();
  }

  apply() {
    this.filter = this.query.value.trim();
    this.offset = 0;
    this.refresh();
  }

  page(delta) {
    this.offset = Math.max(0, this.offset + delta);
    this.refresh();
  }

  async refresh() {
    const params = { limit: PAGE, offset: this.offset };
    if (this.filter) params.filter = this.filter;
    if (this.picked.length) params.metrics = this.picked.join(',');
    if (this.sort) {
      params.sort = this.sort;
      params.order = this.ascending ? 'asc' : 'desc';
    }
    try {
      const page = await api.listRuns(params);
      this.queryError.hidden = true;
      this.query.classList.remove('invalid');
      this.runs = page.runs || [];
      this.total = Number(page.total) || 0;
      this.render();
      if (!this.metricsSampled) {
        const done = this.runs.find((r) => r.status === 'finished');
        if (done) {
          this.metricsSampled = true;
          api.run(done.id).then((detail) => this.fillColumnOptions(detail.metrics)).catch(() => {});
        }
      }
    } catch (error) {
      if (error.code === 'invalid_query') this.showQueryError(error);
      else if (error.field === 'metrics' || error.field === 'sort') this.showQueryError(error, false);
      else if (this.handlers.onError) this.handlers.onError('The run table could not be loaded', error);
    }
  }

  // The message, and the query with the character at fault marked.
  showQueryError(error, atQuery = true) {
    const position = atQuery ? queryErrorPosition(error) : -1;
    const text = this.filter;
    const parts = [element('div', { class: 'message-line', text: `${error.code}: ${error.message}` })];
    if (position >= 0) {
      parts.push(
        element('pre', { class: 'mono query-marked' }, [
          document.createTextNode(text.slice(0, position)),
          element('mark', { class: 'query-fault', text: text.slice(position, position + 1) || ' ' }),
          document.createTextNode(text.slice(position + 1)),
        ]),
        element('pre', { class: 'mono query-caret', text: `${' '.repeat(position)}^` }),
      );
      this.query.focus();
      this.query.setSelectionRange(position, Math.min(text.length, position + 1));
    }
    this.queryError.replaceChildren(...parts);
    this.queryError.hidden = false;
    this.query.classList.add('invalid');
  }

  headerCell(label, sortKey, title) {
    const active = sortKey && this.sort === sortKey;
    const th = element('th', { 'data-sort': sortKey || undefined, title: title || (sortKey ? `sort by ${label}` : label), class: sortKey ? 'sortable' : '' }, [
      element('span', { text: label }),
      active ? element('span', { class: 'sort-mark', text: this.ascending ? ' ▲' : ' ▼' }) : null,
    ]);
    if (sortKey)
      th.addEventListener('click', () => {
        if (this.sort === sortKey) this.ascending = !this.ascending;
        else {
          this.sort = sortKey;
          this.ascending = sortKey === 'name' || sortKey === 'preset' || sortKey === 'controller' || sortKey.startsWith('/') || sortKey.startsWith('metrics.');
        }
        this.offset = 0;
        this.refresh();
      });
    return th;
  }

  renderHead() {
    const cells = [element('th', { class: 'col-select', text: '' })];
    for (const column of BASE_COLUMNS) cells.push(this.headerCell(column.label, column.sort));
    for (const pointer of this.picked) {
      const th = this.headerCell(columnLabel(pointer), pointer, `${pointer} (click to sort)`);
      th.classList.add('num');
      cells.push(th);
    }
    cells.push(element('th', { text: '' }));
    this.head.replaceChildren(element('tr', {}, cells));
    this.chips.replaceChildren(
      ...this.picked.map((pointer) => {
        const remove = element('button', { type: 'button', class: 'link', text: '✕', title: `remove column ${pointer}`, 'aria-label': `remove column ${pointer}` });
        remove.addEventListener('click', () => {
          this.picked = this.picked.filter((p) => p !== pointer);
          if (this.sort === pointer) this.sort = null;
          this.savePicked();
          this.refresh();
        });
        return element('span', { class: 'chip mono', title: pointer }, [element('span', { text: columnLabel(pointer) }), remove]);
      }),
    );
  }

  render() {
    this.renderHead();
    const rows = [];
    for (const run of this.runs) rows.push(this.editing === run.id ? this.editorRow(run) : this.row(run));
    if (!rows.length)
      rows.push(element('tr', {}, [element('td', { colspan: BASE_COLUMNS.length + this.picked.length + 2, class: 'muted', text: this.filter ? 'No run matches the query.' : 'No runs yet.' })]));
    this.body.replaceChildren(...rows);
    const last = Math.min(this.offset + this.runs.length, this.total);
    this.summary.textContent = this.total ? `${this.offset + 1}–${last} of ${this.total} run${this.total === 1 ? '' : 's'}` : '0 runs';
    this.newer.disabled = this.offset === 0;
    this.older.disabled = last >= this.total;
    this.updateSelection();
  }

  row(run) {
    const checkbox = element('input', { type: 'checkbox', 'aria-label': `select run ${run.id}`, 'data-run': run.id });
    checkbox.checked = this.selected.has(run.id);
    checkbox.addEventListener('change', () => {
      if (checkbox.checked) this.selected.add(run.id);
      else this.selected.delete(run.id);
      this.updateSelection();
    });
    const open = element('button', { type: 'button', class: 'link run-name', text: run.name || '(unnamed)', title: `${run.name}${run.note ? `\n\n${run.note}` : ''}\n(open the run)` });
    open.addEventListener('click', () => this.handlers.onOpen && this.handlers.onOpen(run));
    const tags = element('span', { class: 'tags' }, (run.tags || []).map((tag) => element('span', { class: 'tag chip mono', text: tag })));
    const cells = [
      element('td', {}, [checkbox]),
      element('td', { class: 'mono', text: `#${run.id}` }),
      element('td', { class: 'name' }, [open, run.note ? element('div', { class: 'muted small note-preview', text: run.note.length > 80 ? `${run.note.slice(0, 77)}…` : run.note }) : null]),
      element('td', {}, [tags]),
      element('td', {}, [element('span', { class: `badge status-${run.status}`, text: run.status, title: run.message || run.status })]),
      element('td', { text: run.preset || '—' }),
      element('td', { text: run.controller }),
      element('td', { class: 'small', text: formatClock(run.created_at_ms), title: new Date(run.created_at_ms).toISOString() }),
    ];
    const values = run.metric_values || {};
    for (const pointer of this.picked) {
      const value = values[pointer];
      cells.push(element('td', { class: 'num mono', text: typeof value === 'number' ? formatNumber(value, 4) : value === undefined || value === null ? '' : String(value) }));
    }
    const edit = element('button', { type: 'button', class: 'small-button', text: 'Edit', title: 'edit this run: load its scenario into the form', 'data-action': 'edit-run' });
    edit.addEventListener('click', () => this.handlers.onEdit && this.handlers.onEdit(run.id));
    const label = element('button', { type: 'button', class: 'small-button', text: '✎', title: 'rename, tags, note', 'aria-label': `rename run ${run.id}`, 'data-action': 'label' });
    label.addEventListener('click', () => {
      this.editing = run.id;
      this.render();
    });
    const remove = element('button', { type: 'button', class: 'small-button danger', text: 'Delete', title: 'delete this run', 'aria-label': `delete run ${run.id}`, 'data-action': 'delete' });
    remove.addEventListener('click', () => this.remove(run));
    cells.push(element('td', { class: 'row-actions' }, [edit, label, remove]));
    return element('tr', { 'data-run': run.id }, cells);
  }

  editorRow(run) {
    const name = element('input', { type: 'text', class: 'edit-name', value: run.name, maxlength: 200, 'aria-label': 'new name' });
    const tags = element('input', { type: 'text', class: 'edit-tags', value: (run.tags || []).join(', '), 'aria-label': 'tags' });
    const note = element('textarea', { class: 'edit-note', rows: 2, maxlength: 10000, 'aria-label': 'note' });
    note.value = run.note || '';
    const problem = element('div', { class: 'issue', hidden: true });
    const save = element('button', { type: 'button', class: 'primary small-button', text: 'Save', 'data-action': 'save' });
    const cancel = element('button', { type: 'button', class: 'secondary small-button', text: 'Cancel' });
    cancel.addEventListener('click', () => {
      this.editing = null;
      this.render();
    });
    save.addEventListener('click', async () => {
      try {
        await api.patchRun(run.id, { name: name.value.trim(), tags: parseTags(tags.value), note: note.value });
        this.editing = null;
        this.refresh();
      } catch (error) {
        problem.hidden = false;
        problem.textContent = `${error.field || ''} ${error.message}`.trim();
      }
    });
    name.addEventListener('keydown', (event) => event.key === 'Enter' && save.click());
    return element('tr', { 'data-run': run.id, class: 'editing' }, [
      element('td', {}, []),
      element('td', { class: 'mono', text: `#${run.id}` }),
      element('td', { colspan: BASE_COLUMNS.length + this.picked.length }, [
        element('div', { class: 'label-editor' }, [
          element('label', {}, [element('span', { text: 'name ' }), name]),
          element('label', {}, [element('span', { text: 'tags ' }), tags]),
          element('label', {}, [element('span', { text: 'note ' }), note]),
          save,
          cancel,
          problem,
        ]),
      ]),
    ]);
  }

  async remove(run) {
    if (!window.confirm(`Delete run #${run.id} “${run.name}” with its samples, metrics and events? This cannot be undone.`)) return;
    try {
      await api.deleteRun(run.id);
      this.selected.delete(run.id);
      this.refresh();
    } catch (error) {
      if (this.handlers.onError) this.handlers.onError(`Run #${run.id} could not be deleted`, error);
    }
  }

  updateSelection() {
    const n = this.selected.size;
    this.compareButton.disabled = n < 2;
    this.compareButton.textContent = n ? `Compare selected (${n})` : 'Compare selected';
  }
}
