// A batch's results in the Sweeps & tuning tab: one row per member (swept values, seed, status,
// chosen metrics; sortable), the seeds of each parameter point grouped with n, mean and the
// 95 % Student-t confidence interval (study_stats.js), and those means plotted with error bars
// against a swept parameter. Computed in the page: the members come from
// GET /api/batches/{id}, their metrics from GET /api/compare?batch=ID&metrics=... (paged by
// 500, the compare route's own bound, so a 10000-member batch is 20 requests), and the
// grouping is a single pass over them.

import { api } from './api.js';
import { element } from './param_form.js';
import { formatNumber, numberOf } from './format.js';
import { errorBars, downloadSvg } from './research_plots.js';
import { sortableTable } from './study_table.js';
import { groupBySweptValues, metricUnit, axisTitle, isNumber } from './study_stats.js';

const DEFAULT_METRICS = ['/errors/position_error/rms', '/errors/position_error/itae', '/effort'];
const PAGE = 500;
const COLORS = ['#1d4ed8', '#dc2626', '#059669', '#d97706', '#7c3aed', '#0891b2', '#be185d', '#4b5563', '#65a30d', '#9333ea'];

// Every numeric leaf of a stored metrics object, as JSON pointers.
export function metricPointers(metrics, prefix = '') {
  const out = [];
  for (const [key, value] of Object.entries(metrics || {})) {
    const pointer = `${prefix}/${key}`;
    if (value && typeof value === 'object' && !Array.isArray(value)) out.push(...metricPointers(value, pointer));
    else if (typeof value === 'number' || numberOf(value) !== null || value === null) out.push(pointer);
  }
  return out;
}

export function sweptPointers(spec) {
  if (!spec) return [];
  if (Array.isArray(spec.parameters) && spec.parameters.length) return spec.parameters.map((p) => p.pointer);
  const keys = new Set();
  for (const point of spec.points || []) for (const key of Object.keys(point)) keys.add(key);
  return [...keys];
}

// "/controller/params/k1" -> "k1", "/plant/params/initial_pose/0" -> "initial_pose/0",
// "/errors/position_error/rms" -> "position_error/rms": enough to tell columns apart.
export function shortPointer(pointer) {
  const parts = String(pointer).split('/').filter(Boolean);
  const params = parts.lastIndexOf('params');
  if (params >= 0 && params < parts.length - 1) return parts.slice(params + 1).join('/');
  return parts.slice(-2).join('/') || pointer;
}

export class BatchResults {
  constructor(root, { units = () => ({}) } = {}) {
    this.root = root;
    this.unitsOf = units; // pointer -> unit of a swept field (from the form's catalog fields)
    this.metrics = [];
    this.available = [];
    this.channelUnits = {};
    this.batchId = null;
    this.loading = null;
  }

  clear() {
    this.batchId = null;
    this.root.replaceChildren();
    delete this.root.dataset.state;
  }

  // Loads (again) the results of a batch (the GET /api/batches/{id} answer with members).
  async show(batch) {
    const fresh = this.batchId !== batch.id;
    this.batchId = batch.id;
    this.batch = batch;
    this.pointers = sweptPointers(batch.spec);
    this.root.dataset.state = 'loading';
    const started = batch.members.find((m) => m.run_id && m.status === 'finished') || batch.members.find((m) => m.run_id);
    if (fresh || !this.available.length) {
      this.available = [];
      this.channelUnits = {};
      if (started) {
        try {
          const run = await api.run(started.run_id);
          this.available = metricPointers(run.metrics);
          this.channelUnits = run.channel_units || {};
        } catch {
          this.available = [];
        }
      }
      if (fresh) this.metrics = DEFAULT_METRICS.filter((m) => !this.available.length || this.available.includes(m));
      if (!this.metrics.length) this.metrics = this.available.slice(0, 3);
    }
    const byRun = await this.fetchMetrics(batch.id, batch.members.filter((m) => m.run_id).length);
    if (this.batchId !== batch.id) return;
    this.rows = batch.members.map((m) => ({
      index: m.index,
      run_id: m.run_id,
      status: m.status,
      seed: m.seed,
      values: m.values || {},
      metrics: byRun.get(m.run_id) || {},
    }));
    this.draw();
    this.root.dataset.state = 'ready';
    this.root.dataset.batch = String(batch.id);
  }

  // run id -> {metric pointer: number}, over every compare page of the batch.
  async fetchMetrics(id, started) {
    const out = new Map();
    if (!started || !this.metrics.length) return out;
    for (let offset = 0; ; offset += PAGE) {
      let answer;
      try {
        answer = await api.compareSelection({ batch: id, metrics: this.metrics.join(','), limit: PAGE, offset });
      } catch {
        break; // no stored run yet in this page: nothing more to read
      }
      answer.runs.forEach((run, i) => {
        const values = {};
        for (const m of answer.metrics) values[m.pointer] = numberOf(m.values[i]) ?? undefined;
        out.set(run.id, values);
      });
      if (!answer.page || offset + PAGE >= answer.page.total) break;
    }
    return out;
  }

  unit(pointer) {
    return metricUnit(pointer, this.channelUnits);
  }

  draw() {
    const pointers = this.pointers;
    const fieldUnit = (p) => this.unitsOf(p) || '';
    const metricPicker = element('select', { id: 'batch-results-metrics', multiple: true, size: Math.min(6, Math.max(3, this.available.length)), 'aria-label': 'metrics shown', title: 'metrics shown (ctrl-click for several)' });
    for (const m of this.available.length ? this.available : this.metrics) metricPicker.append(element('option', { value: m, text: `${m}${this.unit(m) ? ` [${this.unit(m)}]` : ''}`, selected: this.metrics.includes(m) }));
    metricPicker.addEventListener('change', () => {
      this.metrics = [...metricPicker.selectedOptions].map((o) => o.value).slice(0, 12);
      if (this.batch) this.show(this.batch);
    });

    const columns = [
      { key: 'index', label: '#', value: (r) => r.index },
      { key: 'run', label: 'run', value: (r) => r.run_id ?? NaN, format: (r) => (r.run_id ? element('a', { href: `#run=${r.run_id}`, text: `#${r.run_id}` }) : '—') },
      ...pointers.map((p) => ({ key: `v:${p}`, label: `${shortPointer(p)}${fieldUnit(p) ? ` [${fieldUnit(p)}]` : ''}`, title: p, value: (r) => r.values[p], format: (r) => formatNumber(r.values[p]) })),
      { key: 'seed', label: 'seed', value: (r) => r.seed },
      { key: 'status', label: 'status', value: (r) => r.status, format: (r) => element('span', { class: `badge status-${r.status}`, text: r.status }) },
      ...this.metrics.map((m) => ({ key: `m:${m}`, label: `${shortPointer(m)}${this.unit(m) ? ` [${this.unit(m)}]` : ''}`, title: m, value: (r) => r.metrics[m], format: (r) => formatNumber(r.metrics[m]) })),
    ];
    const members = sortableTable(columns, this.rows, { id: 'batch-results-table', pageSize: 100, rowAttributes: (r) => ({ 'data-run': r.run_id ?? '', 'data-status': r.status }) });

    // Seeds grouped per parameter point: finished members only (a diverged run's metrics are
    // not a sample of the same distribution); NaN and absent values are counted apart.
    const finished = this.rows.filter((r) => r.status === 'finished');
    const groups = groupBySweptValues(finished, pointers, this.metrics);
    const groupColumns = [
      ...pointers.map((p) => ({ key: `v:${p}`, label: `${shortPointer(p)}${fieldUnit(p) ? ` [${fieldUnit(p)}]` : ''}`, title: p, value: (g) => g.values[p], format: (g) => formatNumber(g.values[p]) })),
      { key: 'n', label: 'n', title: 'finished seeds in the group', value: (g) => g.count },
      ...this.metrics.flatMap((m) => {
        const u = this.unit(m) ? ` [${this.unit(m)}]` : '';
        return [
          { key: `mean:${m}`, label: `${shortPointer(m)} mean${u}`, title: `${m}: mean over the seeds`, value: (g) => g.stats[m].mean, format: (g) => formatNumber(g.stats[m].mean) },
          { key: `ci:${m}`, label: `± 95 % CI${u}`, title: `${m}: half-width of the 95 % confidence interval of the mean, t(0.975, n−1)·s/√n`, value: (g) => g.stats[m].half, format: (g) => (isNumber(g.stats[m].half) ? `± ${formatNumber(g.stats[m].half)}` : g.stats[m].n === 1 ? 'n = 1' : '—') },
        ];
      }),
    ];
    const grouped = sortableTable(groupColumns, groups, { id: 'batch-groups-table', pageSize: 100, rowAttributes: (g) => ({ 'data-n': g.count }) });
    const excluded = this.rows.length - finished.length;

    this.root.replaceChildren(
      element('h4', { text: `Results of batch #${this.batch.id}: ${this.rows.length} members` }),
      element('div', { class: 'study-form-row' }, [element('label', { class: 'study-field' }, [element('span', { class: 'muted small', text: 'metrics' }), metricPicker])]),
      members,
      element('h4', { text: 'Seeds grouped per parameter point: mean and 95 % confidence interval (Student t)' }),
      element('p', { class: 'muted small', text: `Over the finished members only${excluded ? ` (${excluded} not finished left out)` : ''}; the interval is mean ± t(0.975, n−1)·s/√n with s the sample standard deviation; a point with one seed has none.` }),
      grouped,
      this.plotBlock(groups),
    );
  }

  plotBlock(groups) {
    const box = element('div', { class: 'study-plot', id: 'batch-ci-plot' });
    if (!this.pointers.length || !this.metrics.length) return box;
    const xSelect = element('select', { id: 'batch-ci-x', 'aria-label': 'x parameter' }, this.pointers.map((p) => element('option', { value: p, text: p })));
    const ySelect = element('select', { id: 'batch-ci-metric', 'aria-label': 'metric plotted' }, this.metrics.map((m) => element('option', { value: m, text: m })));
    if (this.plotX && this.pointers.includes(this.plotX)) xSelect.value = this.plotX;
    if (this.plotY && this.metrics.includes(this.plotY)) ySelect.value = this.plotY;
    const logX = element('input', { type: 'checkbox', id: 'batch-ci-logx' });
    const spec = (this.batch.spec.parameters || []).find((p) => p.pointer === xSelect.value);
    logX.checked = this.plotLog ?? (spec ? spec.scale === 'log' : false);
    const save = element('button', { type: 'button', class: 'small-button', text: 'SVG' });
    const holder = element('div');
    const draw = () => {
      this.plotX = xSelect.value;
      this.plotY = ySelect.value;
      this.plotLog = logX.checked;
      const x = xSelect.value, m = ySelect.value;
      // One series per combination of the other swept values (a grid's lines); sampled points
      // (random, lhs) share no other values, so they form one series.
      const sampled = ['random', 'lhs'].includes(this.batch.spec.mode);
      const combos = new Set(groups.map((g) => JSON.stringify(this.pointers.filter((p) => p !== x).map((p) => g.values[p]))));
      const others = sampled || combos.size > COLORS.length ? [] : this.pointers.filter((p) => p !== x);
      const series = new Map();
      for (const g of groups) {
        const key = others.map((p) => `${shortPointer(p)} = ${formatNumber(g.values[p])}`).join(', ');
        if (!series.has(key)) series.set(key, []);
        const s = g.stats[m];
        series.get(key).push({ x: g.values[x], mean: s.mean, lower: s.lower, upper: s.upper, half: s.half, n: s.n });
      }
      const list = [...series.entries()].slice(0, COLORS.length).map(([label, points], i) => ({ label, points, color: COLORS[i], connect: !sampled }));
      const xu = this.unitsOf(x) || '';
      const svg = errorBars(list, {
        title: `${shortPointer(m)}: mean ± 95 % CI over seeds vs ${shortPointer(x)}`,
        xLabel: axisTitle(shortPointer(x), xu),
        yLabel: axisTitle(shortPointer(m), this.unit(m)),
        logX: logX.checked,
      });
      holder.replaceChildren(svg);
      box.dataset.series = String(list.length);
      box.dataset.points = String(list.reduce((n, s) => n + s.points.length, 0));
    };
    for (const control of [xSelect, ySelect, logX]) control.addEventListener('change', draw);
    save.addEventListener('click', () => holder.firstChild && downloadSvg(holder.firstChild, `wmrlab-batch-${this.batch.id}-ci.svg`));
    box.append(
      element('div', { class: 'study-form-row' }, [
        element('label', { class: 'study-field' }, [element('span', { class: 'muted small', text: 'x: swept parameter' }), xSelect]),
        element('label', { class: 'study-field' }, [element('span', { class: 'muted small', text: 'y: metric' }), ySelect]),
        element('label', { class: 'small' }, [logX, document.createTextNode(' log x')]),
        save,
      ]),
      holder,
    );
    draw();
    return box;
  }
}
