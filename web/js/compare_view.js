// Compare view: the selected runs' XY paths overlaid on one top view, their position errors
// ‖(x_e, y_e)‖ overlaid on one chart, the legend as a searchable list (compare_legend.js: click
// a run to highlight it in every plot, colour by a parameter or metric with a colour bar), one
// sortable table of the varying parameters and the metrics (compare_table.js), the difference
// to a baseline with the tolerance band and the golden check per channel (compare_baseline.js),
// then the research half (research_compare.js). Data from GET /api/runs/{id} (scenario,
// metrics) and GET /api/runs/{id}/series, a few requests at a time, and GET /api/compare.

import { api } from './api.js';
import { TopView } from './canvas_view.js';
import { joinSeries } from './charts.js';
import { element } from './param_form.js';
import { ResearchCompare } from './research_compare.js';
import { COMPARE_PAGE, aggregateSelection, aggregateTable, sampleIds, sampleNote } from './compare_scale.js';
import { SeriesCache } from './compare_series.js';
import { unitsByName } from './channel_groups.js';
import { CompareChart } from './compare_chart.js';
import { CompareLegend, COLOR_BY_RUN } from './compare_legend.js';
import { CompareTable } from './compare_table.js';
import { BaselineView } from './compare_baseline.js';
import { buildModel, runLabel } from './compare_model.js';
import { distinctColors, faint, mapColors } from './compare_colors.js';

const SERIES_POINTS = 3000;
const PATH_CHANNELS = ['t', 'x', 'y', 'x_e', 'y_e'];
const REFERENCE_CHANNELS = ['x_ref', 'y_ref'];
let catalogPromise = null; // the catalog (parameter units), asked once per page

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
    // No legend on the canvas: the legend list beside it names every run.
    this.view = new TopView(this.canvas, { legend: false });
    this.chart = null;
    this.colors = new Map(); // run id → colour, shared by every plot of the view
    this.colorBy = COLOR_BY_RUN;
    this.highlighted = null;
    const colorOf = (id) => this.colors.get(id) || '#9aa3af';
    this.research = new ResearchCompare(root.querySelector('#compare-research'), { colorOf, onHighlight: (id) => this.highlight(id) });
    this.legend = new CompareLegend(root.querySelector('#compare-runs-legend'), { onHighlight: (id) => this.highlight(id), onColorBy: (key) => this.setColorBy(key) });
    this.table = new CompareTable(this.tableBox, { onHighlight: (id) => this.highlight(id) });
    this.baseline = new BaselineView(root.querySelector('#compare-baseline-view'), { colorOf });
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
    if (!catalogPromise) catalogPromise = api.catalog().catch(() => null);
    // One GET /api/compare serves the legend, the table, the differences and (unless the
    // selection is paged) the research half; the first run's detail adds its scenario (units).
    const shared = !large;
    const request = shared && selection ? api.compareSelection(selection) : api.compare(ids);
    this.series = new SeriesCache(points);
    let runs, comparison;
    try {
      // The samples are asked as soon as the first run says its channels (the others of a batch
      // have the same; GET /api/compare/series names what a run lacks, and on a server without
      // it a failed per-run request is asked again below with the run's own channels).
      // The reference is drawn once unless it differs between the runs: only the first run's
      // is asked until the comparison says so.
      const firstPromise = api.run(ids[0]);
      const early = firstPromise.then(async (first) => {
        const has = () => new Set(first.channels || []);
        await Promise.all([this.series.load([ids[0]], [...PATH_CHANNELS, ...REFERENCE_CHANNELS], has), this.series.load(ids.slice(1), PATH_CHANNELS, has)]);
      }).catch(() => {});
      const [answer, first] = await Promise.all([request, firstPromise, early]);
      comparison = answer;
      this.referenceDiffers = (comparison.differences || []).some((d) => d.pointer.startsWith('/reference'));
      const byId = new Map(answer.runs.map((run) => [run.id, run]));
      runs = ids.filter((id) => byId.has(id)).map((id) => ({ id, detail: id === first.id ? { ...byId.get(id), ...first } : byId.get(id) }));
      const channels = [...PATH_CHANNELS, ...(this.referenceDiffers ? REFERENCE_CHANNELS : [])];
      await this.series.load(runs.map((run) => run.id), channels, (id) => new Set(byId.get(id).channels || []));
      if (runs.length) await this.series.load([runs[0].id], REFERENCE_CHANNELS, (id) => new Set(byId.get(id).channels || []));
      for (const run of runs) run.values = this.series.values(run.id);
    } catch (error) {
      this.root.dataset.state = 'error';
      this.tableBox.replaceChildren(element('p', { class: 'error-text', text: error.describe ? error.describe() : String(error) }));
      this.onError(error);
      return;
    }
    for (const run of runs) run.label = runLabel(run);
    const catalog = await catalogPromise;
    this.runs = runs;
    this.model = buildModel(runs, comparison, catalog);
    // A new comparison starts with no run highlighted, in every part of the view.
    this.highlighted = this.legend.highlighted = this.table.highlighted = this.baseline.highlighted = this.research.highlighted = null;
    this.root.dataset.highlighted = '';
    // A colour-by pointer this comparison lacks falls back to distinct colours.
    if (!this.model.columns.some((c) => c.numeric && c.pointer === this.colorBy)) this.colorBy = COLOR_BY_RUN;
    this.computeColors();
    this.drawPaths(runs);
    this.drawErrors(runs);
    this.legend.show(this.model, this.colors, this.colorBy, this.scale);
    this.table.show(this.model, this.colors);
    this.drawDifferences(ids, comparison);
    // Channel units from the first run (GET /api/runs/{id} channel_units; a batch shares them).
    const units = runs.length ? unitsByName(runs[0].detail.channels, runs[0].detail.channel_units) : {};
    const research = this.research.show(selection || { ids: ids.join(',') }, { comparison: shared ? comparison : null, series: this.series, units });
    await Promise.all([research, aggregates, this.baseline.show(runs, comparison, this.series, units)]);
    this.root.dataset.state = 'ready';
    this.root.dataset.runs = ids.join(',');
  }

  // Distinct colours by run, or a parameter's or metric's value on the sequential map.
  computeColors() {
    const runs = this.runs;
    const column = this.model.columns.find((c) => c.pointer === this.colorBy);
    if (column) {
      this.scale = mapColors(runs.map((run) => { const v = column.byId.get(run.id); return typeof v === 'number' ? v : null; }));
      this.colors = new Map(runs.map((run, i) => [run.id, this.scale.colors[i]]));
    } else {
      this.scale = null;
      const colors = distinctColors(runs.length);
      this.colors = new Map(runs.map((run, i) => [run.id, colors[i]]));
    }
    for (const run of runs) run.color = this.colors.get(run.id);
    this.root.dataset.colorBy = this.colorBy;
  }

  setColorBy(key) {
    this.colorBy = key;
    this.computeColors();
    this.drawPaths(this.runs);
    this.drawErrors(this.runs);
    this.legend.show(this.model, this.colors, this.colorBy, this.scale);
    this.table.show(this.model, this.colors);
    this.baseline.draw();
    this.research.recolor();
  }

  // One run drawn over the others (which fade) in every plot of the view; null: none.
  highlight(id) {
    this.highlighted = id;
    this.root.dataset.highlighted = id === null ? '' : String(id);
    this.legend.setHighlight(id);
    this.table.setHighlight(id);
    this.drawPaths(this.runs);
    if (this.chart) this.chart.highlight(id === null ? null : this.errorIndex.get(id));
    this.baseline.highlight(id);
    this.research.highlight(id);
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

  drawPaths(runs) {
    const paths = [];
    // References first, under the robots' paths; a reference shared by all runs is drawn once.
    // (GET /api/compare's differences say whether any /reference leaf differs.)
    for (const run of runs) {
      const v = run.values;
      if (!v.x_ref || !v.y_ref) continue;
      paths.push({ label: this.referenceDiffers ? `reference #${run.id}` : 'reference', color: '#9aa3af', width: 1.5, dash: [6, 4], x: v.x_ref, y: v.y_ref });
      if (!this.referenceDiffers) break;
    }
    // A highlighted run is drawn last and wide, over the others made faint.
    const lit = this.highlighted;
    const ordered = lit === null ? runs : [...runs.filter((r) => r.id !== lit), ...runs.filter((r) => r.id === lit)];
    for (const run of ordered) {
      const v = run.values;
      const color = lit === null || run.id === lit ? run.color : faint(run.color);
      if (v.x && v.y) paths.push({ label: run.label, color, width: run.id === lit ? 3.5 : runs.length > 20 ? 1.25 : 2, x: v.x, y: v.y, startMarker: true });
    }
    const robots = runs
      .filter((run) => run.values.x && run.values.x.length)
      .map((run) => {
        const n = run.values.x.length - 1;
        const xs = run.values.x, ys = run.values.y;
        const theta = n > 0 ? Math.atan2(ys[n] - ys[n - 1], xs[n] - xs[n - 1]) : 0;
        return { x: xs[n], y: ys[n], theta, color: lit === null || run.id === lit ? run.color : faint(run.color) };
      });
    this.view.clear();
    this.view.setPaths(paths);
    this.view.setRobots(robots);
  }

  drawErrors(runs) {
    const pairs = [];
    const series = [];
    this.errorIndex = new Map();
    for (const run of runs) {
      const v = run.values;
      if (!v.t || !v.x_e || !v.y_e) continue;
      if (!run.error) run.error = positionError(v.x_e, v.y_e);
      this.errorIndex.set(run.id, series.length);
      pairs.push([v.t, run.error]);
      series.push({ label: run.label, color: run.color, scale: 'left' });
    }
    if (this.chart) this.chart.destroy();
    this.chartBox.replaceChildren();
    this.chart = new CompareChart(this.chartBox, { series, left: { label: '‖e_p‖ = √(x_e² + y_e²) [m]' }, maxPoints: 1e6 });
    if (pairs.length) {
      const joined = joinSeries(pairs);
      this.chart.setData(joined[0], joined.slice(1));
    }
    if (this.highlighted !== null && this.errorIndex.has(this.highlighted)) this.chart.highlight(this.errorIndex.get(this.highlighted));
  }

  // The scenario leaves that differ, one column per run (the first 40 leaves, 50 runs at most:
  // the run table above holds every varying numeric parameter of every run).
  drawDifferences(ids, answer) {
    this.differencesBox.replaceChildren();
    if (!answer) return;
    const differences = Array.isArray(answer && answer.differences) ? answer.differences : [];
    if (!differences.length) {
      this.differencesBox.append(element('p', { class: 'muted small', text: 'The scenarios are identical.' }));
      return;
    }
    const table = element('table', { class: 'differences' });
    const shown = ids.slice(0, 50);
    table.append(element('thead', {}, [element('tr', {}, [element('th', { text: 'scenario difference' }), ...shown.map((id) => element('th', { text: `#${id}` }))])]));
    const body = element('tbody');
    for (const d of differences.slice(0, 40)) {
      body.append(element('tr', {}, [element('td', { class: 'mono', text: d.pointer }), ...(d.values || []).slice(0, shown.length).map((v) => element('td', { class: 'mono', text: v === undefined ? '—' : JSON.stringify(v) }))]));
    }
    table.append(body);
    this.differencesBox.append(table);
    if (ids.length > shown.length) this.differencesBox.append(element('p', { class: 'muted small', text: `The first ${shown.length} of ${ids.length} runs; the run table above has every run's varying parameters.` }));
  }
}
