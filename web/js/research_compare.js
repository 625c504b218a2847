// The research half of the compare view (docs/research-api.md): the parameters of the compared
// runs with a "show only differences" switch, any channel overlaid on a time-aligned chart,
// parallel coordinates, a scatter and bars over parameters and metrics, a Monte Carlo band when
// the runs differ by seed, golden-run checks, and exports (CSV, JSON, LaTeX, SVG). Data from
// GET /api/compare, /api/compare/bands, /api/runs/{id}/series and POST /api/runs/{id}/check.

import { api, fetchWithToken } from './api.js';
import { joinSeries } from './charts.js';
import { element } from './param_form.js';
import { bars, band, downloadBlob, downloadSvg, parallelCoordinates, scatter } from './research_plots.js';
import { pageText, sampleIds, sampleNote } from './compare_scale.js';
import { CompareChart } from './compare_chart.js';
import { SeriesCache } from './compare_series.js';
import { distinctColors } from './compare_colors.js';

const CHANNEL_POINTS = 1500;
const DEFAULT_METRICS = ['/errors/position_error/itae', '/errors/position_error/rms', '/effort'];

function shortName(pointer) {
  const parts = pointer.split('/').filter(Boolean);
  return parts.slice(-2).join(' ');
}

function option(value, label, selected = false) {
  const node = element('option', { value, text: label });
  if (selected) node.selected = true;
  return node;
}

export class ResearchCompare {
  // colorOf(id): the compare view's colour of a run (null/undefined: not one of its runs, e.g.
  // a run of another page: then a distinct colour by position); onHighlight(id | null).
  constructor(root, { colorOf = () => null, onHighlight = () => {} } = {}) {
    this.root = root;
    this.colorOf = colorOf;
    this.onHighlight = onHighlight;
    this.comparison = null;
    this.selection = null;
    this.chart = null;
    this.highlighted = null;
  }

  // selection: {ids: '1,2,3'} or {batch: 7} (anything GET /api/compare takes); comparison: its
  // answer when the compare view has it already; series: the view's SeriesCache (compare_series.js);
  // units: channel → unit.
  async show(selection, { comparison = null, series = null, units = {} } = {}) {
    this.seriesCache = series || new SeriesCache(CHANNEL_POINTS);
    this.units = units;
    this.selection = selection;
    this.root.dataset.state = 'loading';
    this.root.dataset.selection = JSON.stringify(selection);
    this.root.replaceChildren(element('p', { class: 'muted', text: 'Loading the comparison…' }));
    try {
      this.comparison = comparison || (await api.compareSelection(selection));
    } catch (error) {
      this.root.replaceChildren(element('p', { class: 'error-text', text: error.describe ? error.describe() : String(error) }));
      return;
    }
    const page = this.comparison.page;
    // Only a selection larger than one page is paged; a small one renders as it always did.
    this.paged = Boolean(page && (page.total > page.returned || page.offset > 0));
    this.pickColors();
    this.labels = this.comparison.runs.map((run) => `#${run.id}`);
    this.render();
  }

  pickColors() {
    const runs = this.comparison.runs;
    const fallback = distinctColors(runs.length);
    this.colors = runs.map((run, i) => this.colorOf(run.id) || fallback[i]);
  }

  // The compare view's colours changed (colour by): redraw what carries them, data kept.
  recolor() {
    if (!this.comparison || this.root.dataset.state !== 'ready') return;
    this.pickColors();
    this.drawParallel(this.axes());
    this.drawScatter(this.root.querySelector('#scatter-x').value, this.root.querySelector('#scatter-y').value);
    this.drawBars(this.root.querySelector('#bars-metric').value);
    const channel = this.root.querySelector('#compare-channel');
    if (channel && channel.value) this.drawChannel(channel.value);
    this.renderParameters(this.parameters.dataset.only === 'true');
  }

  // The run drawn over the others in the SVG plots and the channel chart (null: none).
  highlight(id) {
    this.highlighted = id;
    if (!this.comparison) return;
    const index = this.comparison.runs.findIndex((run) => run.id === id);
    for (const node of this.root.querySelectorAll('svg [data-run]')) {
      const lit = id === null || Number(node.dataset.run) === index;
      node.style.opacity = lit ? '' : '0.12';
      if (lit && id !== null) node.parentNode.append(node); // on top
    }
    if (this.chart) this.chart.highlight(id === null || !this.channelIndex || !this.channelIndex.has(id) ? null : this.channelIndex.get(id));
  }

  metric(pointer) {
    return this.comparison.metrics.find((m) => m.pointer === pointer);
  }

  render() {
    const c = this.comparison;
    const onlyDifferences = element('input', { type: 'checkbox', id: 'compare-only-differences' });
    onlyDifferences.checked = true;
    const toolbar = element('div', { class: 'research-toolbar' }, [
      element('label', { title: 'hide the parameters every run shares' }, [onlyDifferences, document.createTextNode(' show only differences')]),
      this.button('export-csv', 'CSV', 'the metric table with the differing parameters', () => this.exportText('csv', 'text/csv', 'comparison.csv')),
      this.button('export-json', 'JSON', 'the whole comparison', () => downloadBlob(JSON.stringify(c, null, 2), 'application/json', 'comparison.json')),
      this.button('export-latex', 'LaTeX', 'the metric table as a tabular, best per column in bold', () => this.exportText('latex', 'application/x-tex', 'comparison.tex')),
      this.button('export-svg', 'SVG', 'the plots below', () => this.exportSvgs()),
      this.button('set-golden', 'Set first as golden', 'mark the first run as its preset\'s baseline', () => this.setGolden()),
      this.button('check-golden', 'Check vs golden', 'check every run against its preset\'s golden run', () => this.checkAll()),
      element('span', { class: 'muted small', id: 'golden-note', text: c.baseline ? `golden: #${c.baseline.run_id} (${c.baseline.preset})` : 'no golden run for these runs' }),
    ]);
    this.parameters = element('div', { class: 'compare-parameters', id: 'compare-parameters' });
    this.checks = element('div', { class: 'compare-checks', id: 'compare-checks' });
    this.renderParameters(true);
    onlyDifferences.addEventListener('change', () => this.renderParameters(onlyDifferences.checked));

    const channelSelect = element('select', { id: 'compare-channel', 'aria-label': 'channel to overlay' });
    for (const name of c.common_channels.filter((n) => n !== 't')) channelSelect.append(option(name, name, name === 'x_e'));
    this.channelBox = element('div', { class: 'chart-body research-chart', id: 'compare-channel-chart' });
    channelSelect.addEventListener('change', () => this.drawChannel(channelSelect.value));
    const bandButton = this.button('compare-band', 'Monte Carlo band', 'mean and 95 % confidence band of the channel over the runs', () => this.drawBand(channelSelect.value));
    this.bandBox = element('div', { class: 'research-band', id: 'compare-band-plot' });

    const numericAxes = this.axes();
    const xSelect = element('select', { id: 'scatter-x', 'aria-label': 'scatter x' });
    const ySelect = element('select', { id: 'scatter-y', 'aria-label': 'scatter y' });
    const barSelect = element('select', { id: 'bars-metric', 'aria-label': 'metric for the bars' });
    const firstParameter = numericAxes.find((a) => a.kind === 'parameter');
    for (const axis of numericAxes) {
      xSelect.append(option(axis.pointer, axis.label, firstParameter ? axis === firstParameter : false));
      ySelect.append(option(axis.pointer, axis.label, axis.pointer === DEFAULT_METRICS[0]));
    }
    for (const m of c.metrics) barSelect.append(option(m.pointer, shortName(m.pointer), m.pointer === DEFAULT_METRICS[0]));
    this.plots = element('div', { class: 'research-plots', id: 'compare-plots' });
    this.scatterBox = element('div', { id: 'compare-scatter' });
    this.barsBox = element('div', { id: 'compare-bars' });
    const redraw = () => {
      this.drawScatter(xSelect.value, ySelect.value);
      this.drawBars(barSelect.value);
    };
    for (const select of [xSelect, ySelect, barSelect]) select.addEventListener('change', redraw);

    this.root.replaceChildren(
      ...(this.paged ? [this.pager()] : []),
      toolbar,
      this.checks,
      element('h3', { text: 'Parameters' }),
      this.parameters,
      element('div', { class: 'research-row' }, [element('label', {}, [document.createTextNode('Channel '), channelSelect]), bandButton]),
      ...(this.paged ? [this.channelNote = element('p', { class: 'muted small', id: 'compare-channel-note' })] : []),
      this.channelBox,
      this.bandBox,
      element('h3', { text: 'Parameters and metrics' }),
      this.plots,
      element('div', { class: 'research-row' }, [
        element('label', {}, [document.createTextNode('scatter x '), xSelect]),
        element('label', {}, [document.createTextNode(' y '), ySelect]),
        element('label', {}, [document.createTextNode(' bars '), barSelect]),
      ]),
      element('div', { class: 'research-pair' }, [this.scatterBox, this.barsBox]),
    );
    this.drawParallel(numericAxes);
    redraw();
    if (channelSelect.value) this.drawChannel(channelSelect.value);
    this.root.dataset.state = 'ready';
  }

  // "runs 501–1,000 of 10,000" with previous/next: one GET /api/compare page at a time.
  pager() {
    const { offset, limit, returned, total } = this.comparison.page;
    const go = (to) => this.show({ ...this.selection, offset: to, limit }, { units: this.units });
    const previous = this.button('compare-page-prev', '‹ previous', `the previous ${limit} runs`, () => go(Math.max(0, offset - limit)));
    const next = this.button('compare-page-next', 'next ›', `the next ${limit} runs`, () => go(offset + limit));
    previous.disabled = offset === 0;
    next.disabled = offset + returned >= total;
    const text = element('span', { id: 'compare-page-text', text: `${pageText(offset, returned, total)}: the table and plots below show this page` });
    return element('div', { class: 'research-toolbar', id: 'compare-pager', 'data-offset': String(offset), 'data-total': String(total) }, [previous, text, next]);
  }

  button(id, label, title, onClick) {
    const node = element('button', { type: 'button', class: 'small-button', id, title, text: label });
    node.addEventListener('click', onClick);
    return node;
  }

  renderParameters(onlyDifferences) {
    const c = this.comparison;
    const rows = c.parameters.filter((p) => !onlyDifferences || p.differs);
    const table = element('table', { class: 'metrics parameters-table' });
    table.append(element('thead', {}, [element('tr', {}, [element('th', { text: 'parameter' }), ...c.runs.map((run, i) => element('th', { class: 'num', style: `color:${this.colors[i]}`, text: `#${run.id}` }))])]));
    const body = element('tbody');
    for (const p of rows) {
      body.append(element('tr', { 'data-pointer': p.pointer, 'data-differs': String(p.differs) }, [
        element('td', { class: 'mono', text: p.pointer }),
        ...p.values.map((v) => element('td', { class: 'num mono', text: v === null || v === undefined ? '—' : JSON.stringify(v) })),
      ]));
    }
    table.append(body);
    this.parameters.dataset.only = String(onlyDifferences);
    this.parameters.replaceChildren(
      table,
      element('p', { class: 'muted small', text: `${rows.length} of ${c.parameters.length} parameters shown${onlyDifferences ? ' (only those that differ)' : ''}` }),
    );
  }

  // Numeric axes: the parameters that differ, then the default metrics (and any that differ).
  axes() {
    const c = this.comparison;
    const axes = [];
    for (const p of c.parameters)
      if (p.numeric && p.differs) axes.push({ kind: 'parameter', pointer: p.pointer, label: shortName(p.pointer), values: p.values });
    const metrics = c.metrics.filter((m) => DEFAULT_METRICS.includes(m.pointer));
    for (const m of metrics) axes.push({ kind: 'metric', pointer: m.pointer, label: shortName(m.pointer), values: m.values });
    return axes;
  }

  valuesOf(pointer) {
    const axis = this.axes().find((a) => a.pointer === pointer);
    if (axis) return axis.values;
    const m = this.metric(pointer);
    return m ? m.values : [];
  }

  drawParallel(axes) {
    const page = this.comparison.page;
    const over = this.paged ? `${pageText(page.offset, page.returned, page.total)}` : `${this.comparison.runs.length} runs`;
    this.parallel = parallelCoordinates(axes, this.colors, { title: `Parallel coordinates over ${over}` });
    this.parallel.id = 'compare-parallel';
    this.plots.replaceChildren(this.parallel);
    this.clickable(this.parallel);
  }

  // A click on a run's line, dot or bar highlights it everywhere (again: releases it).
  clickable(svg) {
    svg.addEventListener('click', (event) => {
      const node = event.target.closest('[data-run]');
      const run = node && this.comparison.runs[Number(node.dataset.run)];
      if (run) this.onHighlight(this.highlighted === run.id ? null : run.id);
    });
    if (this.highlighted !== null) queueMicrotask(() => this.highlight(this.highlighted));
  }

  drawScatter(xPointer, yPointer) {
    this.scatterPlot = scatter(this.valuesOf(xPointer), this.valuesOf(yPointer), this.colors, this.labels, { xLabel: shortName(xPointer), yLabel: shortName(yPointer), title: 'Scatter' });
    this.scatterBox.replaceChildren(this.scatterPlot);
    this.clickable(this.scatterPlot);
  }

  drawBars(pointer) {
    const m = this.metric(pointer);
    if (!m) return;
    this.barsPlot = bars(m.values, this.colors, this.labels, { title: `${shortName(pointer)} per run (best outlined)`, best: m.best });
    this.barsBox.replaceChildren(this.barsPlot);
    this.clickable(this.barsPlot);
  }

  // A paged selection overlays a deterministic sample of the page's runs (one series request each).
  async drawChannel(channel) {
    const all = this.comparison.runs;
    const indices = this.paged ? sampleIds(all.map((_, i) => i)) : all.map((_, i) => i);
    // From the compare view's samples (fetched once per run and channel, a few at a time).
    await this.seriesCache.load(indices.map((i) => all[i].id), [channel]);
    const pairs = [], series = [];
    this.channelIndex = new Map();
    for (const i of indices) {
      const data = this.seriesCache.channel(all[i].id, channel);
      if (!data) continue;
      this.channelIndex.set(all[i].id, series.length);
      pairs.push([data.t, data.v]);
      series.push({ label: this.labels[i], color: this.colors[i], scale: 'left' });
    }
    this.channelBox.dataset.sample = this.paged ? `${indices.length} of ${all.length}` : '';
    if (this.paged) this.channelNote.textContent = `Channel overlay: ${sampleNote(indices.length, all.length)} of this page.`;
    if (this.chart) this.chart.destroy();
    this.channelBox.replaceChildren();
    const unit = this.units[channel];
    this.chart = new CompareChart(this.channelBox, { series, left: { label: unit ? `${channel} [${unit}]` : channel }, maxPoints: 1e6 });
    if (pairs.length) {
      const joined = joinSeries(pairs);
      this.chart.setData(joined[0], joined.slice(1));
    }
    this.channelBox.dataset.channel = channel;
    if (this.highlighted !== null) this.highlight(this.highlighted);
  }

  async drawBand(channel) {
    try {
      const answer = await api.bands(this.selection, channel, 200);
      this.bandPlot = band(answer);
      this.bandBox.replaceChildren(this.bandPlot);
    } catch (error) {
      this.bandBox.replaceChildren(element('p', { class: 'error-text', text: error.describe ? error.describe() : String(error) }));
    }
  }

  async exportText(format, type, filename) {
    const response = await fetchWithToken(`/api/compare${api.compareQuery({ ...this.selection, format })}`);
    downloadBlob(await response.text(), type, filename);
  }

  exportSvgs() {
    for (const [plot, name] of [[this.parallel, 'parallel'], [this.scatterPlot, 'scatter'], [this.barsPlot, 'bars'], [this.bandPlot, 'band']])
      if (plot) downloadSvg(plot, `comparison-${name}.svg`);
  }

  async setGolden() {
    const run = this.comparison.runs[0];
    if (!run.preset) {
      this.checks.replaceChildren(element('p', { class: 'error-text', text: `#${run.id} was not made from a preset` }));
      return;
    }
    try {
      await api.setGolden(run.preset, run.id);
      this.root.querySelector('#golden-note').textContent = `golden: #${run.id} (${run.preset})`;
    } catch (error) {
      this.checks.replaceChildren(element('p', { class: 'error-text', text: error.describe() }));
    }
  }

  async checkAll() {
    const rows = [];
    for (const run of this.comparison.runs) {
      try {
        const report = await api.check(run.id, {});
        const first = report.channels.find((ch) => !ch.pass);
        const where = first && first.first_violation ? ` first: ${first.channel} at t = ${first.first_violation.t} s` : '';
        rows.push(element('li', { class: report.pass ? 'pass' : 'fail', 'data-run': run.id, text: `#${run.id} vs #${report.baseline}: ${report.pass ? 'pass' : `FAIL (${report.failed_channels.length} channels, ${report.failed_metrics.length} metrics)${where}`}` }));
      } catch (error) {
        rows.push(element('li', { class: 'fail', 'data-run': run.id, text: `#${run.id}: ${error.describe ? error.describe() : error}` }));
      }
    }
    this.checks.replaceChildren(element('ul', { class: 'check-list' }, rows));
  }
}
