// Compare view: the selected runs' XY paths overlaid on one top view, their position errors
// ‖(x_e, y_e)‖ overlaid on one chart, and a metric table (one row per run) in which the best
// value of each column is marked. Data from GET /api/runs/{id} (scenario, metrics) and
// GET /api/runs/{id}/series; the scenario differences from GET /api/compare when it answers.

import { api } from './api.js';
import { TopView } from './canvas_view.js';
import { TimeChart, joinSeries, PALETTE } from './charts.js';
import { element } from './param_form.js';
import { KEY_METRICS, formatNumber, metricAt } from './format.js';
import { ResearchCompare } from './research_compare.js';
import { COMPARE_PAGE, aggregateSelection, aggregateTable, sampleIds, sampleNote } from './compare_scale.js';

const SERIES_POINTS = 3000;

function positionError(xe, ye) {
  const n = Math.min(xe.length, ye.length);
  const out = new Array(n);
  for (let i = 0; i < n; i++) out[i] = Math.hypot(xe[i], ye[i]);
  return out;
}

export class CompareView {
  constructor(root, { onError } = {}) {
    this.root = root;
    this.onError = onError || (() => {});
    this.canvas = root.querySelector('#compare-canvas');
    this.chartBox = root.querySelector('#compare-chart');
    this.tableBox = root.querySelector('#compare-table');
    this.differencesBox = root.querySelector('#compare-differences');
    this.view = new TopView(this.canvas, { legendElement: root.querySelector('#compare-legend') });
    this.chart = null;
    this.research = new ResearchCompare(root.querySelector('#compare-research'));
  }

  // `selection`: what GET /api/compare is asked (default {ids}); a batch or tuning passes its own.
  // A batch or tuning of more than one compare page (COMPARE_PAGE runs) is drawn from a
  // deterministic sample, its metrics summarised over every member, and its research half paged.
  async show(ids, selection = null) {
    const large = selection !== null && ids.length > COMPARE_PAGE;
    const total = ids.length;
    if (large) ids = sampleIds(ids);
    const points = ids.length > 10 ? 500 : SERIES_POINTS;
    this.root.dataset.state = 'loading';
    this.root.dataset.members = String(total);
    this.showSampleNote(large ? `Paths, position errors and the table below: ${sampleNote(ids.length, total)}.` : null);
    this.tableBox.replaceChildren(element('p', { class: 'muted', text: large ? `Loading a sample of ${ids.length} of ${total} runs…` : `Loading runs ${ids.join(', ')}…` }));
    const aggregates = large ? this.showAggregates(selection, total) : (this.aggregatesBox().replaceChildren(), null);
    let runs;
    try {
      runs = await Promise.all(
        ids.map(async (id) => {
          const detail = await api.run(id);
          const available = new Set(detail.channels || []);
          const wanted = ['t', 'x', 'y', 'x_ref', 'y_ref', 'x_e', 'y_e'].filter((c) => available.has(c));
          let series = { values: {} };
          if (wanted.length) series = await api.series(id, wanted, points);
          return { id, detail, values: series.values || {} };
        }),
      );
    } catch (error) {
      this.root.dataset.state = 'error';
      this.tableBox.replaceChildren(element('p', { class: 'error-text', text: error.describe ? error.describe() : String(error) }));
      this.onError(error);
      return;
    }
    runs.forEach((run, i) => (run.color = PALETTE[i % PALETTE.length]));
    this.drawPaths(runs);
    this.drawErrors(runs);
    this.drawTable(runs);
    this.loadDifferences(ids);
    await Promise.all([this.research.show(selection || { ids: ids.join(',') }), aggregates]);
    this.root.dataset.state = 'ready';
    this.root.dataset.runs = ids.join(',');
  }

  showSampleNote(text) {
    let note = this.root.querySelector('#compare-sample-note');
    if (!note) {
      note = element('p', { class: 'muted small', id: 'compare-sample-note' });
      this.root.querySelector('.compare-top').before(note);
    }
    note.hidden = !text;
    note.textContent = text || '';
  }

  aggregatesBox() {
    let box = this.root.querySelector('#compare-aggregates');
    if (!box) {
      box = element('div', { class: 'compare-aggregates', id: 'compare-aggregates' });
      this.tableBox.after(box);
    }
    return box;
  }

  // Statistics of every metric over all `total` members, paged from the server (bounded:
  // ⌈total / COMPARE_PAGE⌉ requests, two at a time).
  async showAggregates(selection, total) {
    const box = this.aggregatesBox();
    box.dataset.state = 'loading';
    const status = element('p', { class: 'muted', text: `Summarising all ${total} runs…` });
    box.replaceChildren(element('h3', { text: `Metrics over all ${total.toLocaleString('en-US')} runs` }), status);
    try {
      const result = await aggregateSelection(selection, total, (done, pages) => (status.textContent = `Summarising all ${total} runs… page ${done} of ${pages}`));
      status.textContent = `min, median, mean and max of each metric over the ${result.runs} stored runs (each in its metric's unit, as in the sampled table above); NaN and absent values are counted apart.`;
      box.append(aggregateTable(result));
      box.dataset.runs = String(result.runs);
      box.dataset.state = 'ready';
    } catch (error) {
      box.dataset.state = 'error';
      status.className = 'error-text';
      status.textContent = error.describe ? error.describe() : String(error);
    }
  }

  label(run) {
    return `#${run.id} ${run.detail.name || run.detail.preset || ''}`.trim();
  }

  drawPaths(runs) {
    const paths = [];
    // References first, under the robots' paths; a reference shared by all runs is drawn once.
    const seen = new Set();
    for (const run of runs) {
      const v = run.values;
      if (!v.x_ref || !v.y_ref) continue;
      const key = JSON.stringify(run.detail.scenario && run.detail.scenario.reference);
      if (seen.has(key)) continue;
      seen.add(key);
      paths.push({ label: seen.size === 1 ? 'reference' : `reference #${run.id}`, color: '#9aa3af', width: 1.5, dash: [6, 4], x: v.x_ref, y: v.y_ref });
    }
    for (const run of runs) {
      const v = run.values;
      if (v.x && v.y) paths.push({ label: this.label(run), color: run.color, width: 2, x: v.x, y: v.y, startMarker: true });
    }
    const robots = runs
      .filter((run) => run.values.x && run.values.x.length)
      .map((run) => {
        const n = run.values.x.length - 1;
        const xs = run.values.x, ys = run.values.y;
        const theta = n > 0 ? Math.atan2(ys[n] - ys[n - 1], xs[n] - xs[n - 1]) : 0;
        return { x: xs[n], y: ys[n], theta, color: run.color };
      });
    this.view.clear();
    this.view.setPaths(paths);
    this.view.setRobots(robots);
  }

  drawErrors(runs) {
    const pairs = [];
    const series = [];
    for (const run of runs) {
      const v = run.values;
      if (!v.t || !v.x_e || !v.y_e) continue;
      pairs.push([v.t, positionError(v.x_e, v.y_e)]);
      series.push({ label: this.label(run), color: run.color, scale: 'left' });
    }
    if (this.chart) this.chart.destroy();
    this.chartBox.replaceChildren();
    this.chart = new TimeChart(this.chartBox, { series, left: { label: '‖e_p‖ = √(x_e² + y_e²) [m]' }, maxPoints: 1e6 });
    if (pairs.length) {
      const joined = joinSeries(pairs);
      this.chart.setData(joined[0], joined.slice(1));
    }
  }

  drawTable(runs) {
    // Columns every run lacks (no solver on a kinematic law) are left out.
    const columns = KEY_METRICS.filter((m) => runs.some((run) => typeof metricAt(run.detail.metrics, m.path) === 'number'));
    const best = new Map();
    for (const m of columns) {
      const values = runs.map((run) => metricAt(run.detail.metrics, m.path)).filter((v) => Number.isFinite(v)); // NaN is never best
      if (values.length > 1) best.set(m.id, Math.min(...values.map(Math.abs)));
    }
    const table = element('table', { class: 'metrics' });
    table.append(
      element('thead', {}, [
        element('tr', {}, [
          element('th', { text: 'run' }),
          ...columns.map((m) => element('th', { class: 'num', title: `${m.description}; lower is better`, text: m.unit ? `${m.label} [${m.unit}]` : m.label })),
        ]),
      ]),
    );
    const body = element('tbody');
    for (const run of runs) {
      const cells = columns.map((m) => {
        const v = metricAt(run.detail.metrics, m.path);
        const isBest = Number.isFinite(v) && best.has(m.id) && Math.abs(v) === best.get(m.id);
        return element('td', { class: `num${isBest ? ' best' : ''}`, title: isBest ? 'best in this column' : '', text: typeof v === 'number' ? formatNumber(v, 3) : '—' });
      });
      body.append(
        element('tr', {}, [
          element('td', { class: 'run-cell' }, [
            element('span', { class: 'swatch', style: `background:${run.color}` }),
            element('span', { text: this.label(run) }),
            element('span', { class: 'muted', text: `${run.detail.controller || ''} · ${run.detail.status}` }),
          ]),
          ...cells,
        ]),
      );
    }
    table.append(body);
    this.tableBox.replaceChildren(table, element('p', { class: 'muted small', text: '★ marks the best (lowest) value of each column; hover a header for its definition.' }));
  }

  async loadDifferences(ids) {
    this.differencesBox.replaceChildren();
    let answer;
    try {
      answer = await api.compare(ids);
    } catch {
      return; // optional: older servers have no /api/compare
    }
    const differences = Array.isArray(answer && answer.differences) ? answer.differences : [];
    if (!differences.length) {
      this.differencesBox.append(element('p', { class: 'muted small', text: 'The scenarios are identical.' }));
      return;
    }
    const table = element('table', { class: 'differences' });
    table.append(element('thead', {}, [element('tr', {}, [element('th', { text: 'scenario difference' }), ...ids.map((id) => element('th', { text: `#${id}` }))])]));
    const body = element('tbody');
    for (const d of differences.slice(0, 40)) {
      body.append(element('tr', {}, [element('td', { class: 'mono', text: d.pointer }), ...(d.values || []).map((v) => element('td', { class: 'mono', text: v === undefined ? '—' : JSON.stringify(v) }))]));
    }
    table.append(body);
    this.differencesBox.append(table);
  }
}
