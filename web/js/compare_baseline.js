// Difference to baseline (the Simulation Data Inspector's core view): pick a baseline run (by
// default the preset's golden run, else the first compared run) and any channel; every run's
// compared − baseline is plotted over time with the tolerance band the golden check applies
// (POST /api/runs/{id}/check: a sample passes within [lo − allowed, hi + allowed], lo/hi the
// baseline's min/max over [t − time, t + time], allowed = abs + rel · max(|lo|, |hi|)), and a
// pass/fail list per channel per run comes from that route, a few requests at a time.

import { api } from './api.js';
import { element } from './param_form.js';
import { formatNumber } from './format.js';
import { CompareChart } from './compare_chart.js';
import { mapLimited } from './compare_scale.js';

const CHECK_CONCURRENCY = 4;
const BAND_FILL = 'rgba(34, 197, 94, 0.14)';

// Linear interpolation of (ts, vs) at the sorted times `at`; null outside ts or across a gap.
export function resample(ts, vs, at) {
  const out = new Array(at.length).fill(null);
  let j = 0;
  for (let i = 0; i < at.length; i++) {
    const t = at[i];
    while (j + 1 < ts.length && ts[j + 1] < t) j++;
    if (!ts.length || t < ts[0] || t > ts[ts.length - 1]) continue;
    const exact = ts[j] === t ? j : j + 1 < ts.length && ts[j + 1] === t ? j + 1 : -1;
    if (exact >= 0 || j + 1 >= ts.length) {
      out[i] = exact >= 0 ? vs[exact] ?? null : null;
      continue;
    }
    const a = vs[j], b = vs[j + 1];
    if (a === null || b === null || a === undefined || b === undefined) continue;
    const f = (t - ts[j]) / (ts[j + 1] - ts[j]);
    out[i] = a + (b - a) * f;
  }
  return out;
}

// The tolerance band around 0 of compared − baseline at the baseline's samples (the check
// route's rule, on the plotted, possibly thinned samples).
export function toleranceBand(ts, base, { abs, rel, time }) {
  const upper = new Array(ts.length).fill(null), lower = new Array(ts.length).fill(null);
  let from = 0, to = 0;
  for (let i = 0; i < ts.length; i++) {
    if (base[i] === null) continue;
    while (ts[from] < ts[i] - time) from++;
    while (to + 1 < ts.length && ts[to + 1] <= ts[i] + time) to++;
    let lo = Infinity, hi = -Infinity;
    for (let k = from; k <= to; k++) {
      if (base[k] === null) continue;
      lo = Math.min(lo, base[k]);
      hi = Math.max(hi, base[k]);
    }
    const allowed = abs + rel * Math.max(Math.abs(lo), Math.abs(hi));
    upper[i] = hi + allowed - base[i];
    lower[i] = lo - allowed - base[i];
  }
  return { upper, lower };
}

function readTolerance(input, field) {
  const text = input.value.trim();
  const value = text === '' ? NaN : Number(text); // "1,5" is refused, not read as 15
  if (!Number.isFinite(value) || value < 0) throw new Error(`${field} = "${input.value}": a tolerance is a number ≥ 0`);
  return value;
}

export class BaselineView {
  constructor(root, { colorOf = () => '#1f77b4' } = {}) {
    this.root = root;
    this.colorOf = colorOf;
    this.series = null; // the compare view's SeriesCache
    this.chart = null;
    this.highlighted = null;
  }

  // runs: [{id, label, detail}] of the compare view; comparison: GET /api/compare's answer
  // (common_channels, baseline); series: the view's SeriesCache.
  // units: channel → unit (channel_groups.js's unitsByName of a run's channel_units).
  show(runs, comparison, series, units = {}) {
    this.runs = runs;
    this.series = series;
    this.units = units;
    this.reports = null;
    const golden = comparison && comparison.baseline ? comparison.baseline.run_id : null;
    const ids = runs.map((r) => r.id);
    this.baselineSelect = element('select', { id: 'compare-baseline', 'aria-label': 'baseline run' });
    if (golden !== null && !ids.includes(golden)) this.baselineSelect.append(element('option', { value: String(golden), text: `#${golden} (golden of ${comparison.baseline.preset}, not compared)` }));
    for (const run of runs) this.baselineSelect.append(element('option', { value: String(run.id), text: `${run.label}${run.id === golden ? ` (golden of ${comparison.baseline.preset})` : ''}` }));
    this.baselineSelect.value = String(golden !== null ? golden : ids[0]);
    const channels = ((comparison && comparison.common_channels) || ['x_e']).filter((c) => c !== 't' && !/solve_us/.test(c));
    this.channelSelect = element('select', { id: 'compare-diff-channel', 'aria-label': 'channel of the difference plot' });
    for (const c of channels) this.channelSelect.append(element('option', { value: c, text: c }));
    this.channelSelect.value = channels.includes('x_e') ? 'x_e' : channels[0] || '';
    const input = (id, value, title) => element('input', { id, type: 'text', inputmode: 'decimal', value, title, size: '7', class: 'compare-tolerance' });
    this.absInput = input('compare-tol-abs', '0.001', 'absolute tolerance, in the channel\'s unit');
    this.relInput = input('compare-tol-rel', '0', 'relative tolerance (a fraction of the baseline\'s magnitude, unitless)');
    this.timeInput = input('compare-tol-time', '0', 'time tolerance [s]: a sample may match the baseline anywhere within ± this');
    this.scopeSelect = element('select', { id: 'compare-check-scope', 'aria-label': 'channels the check covers' }, [
      element('option', { value: 'all', text: 'every channel and metric' }),
      element('option', { value: 'channel', text: 'the plotted channel only' }),
    ]);
    const checkButton = element('button', { type: 'button', class: 'small-button', id: 'compare-check-run', text: 'Check every run', title: `POST /api/runs/{id}/check against the baseline with these tolerances, ${CHECK_CONCURRENCY} requests at a time` });
    checkButton.addEventListener('click', () => this.checkAll());
    this.note = element('p', { class: 'muted small', id: 'compare-diff-note' });
    this.chartBox = element('div', { class: 'chart-body research-chart', id: 'compare-diff-chart' });
    this.results = element('div', { class: 'compare-check-results', id: 'compare-check-results' });
    for (const control of [this.baselineSelect, this.channelSelect, this.absInput, this.relInput, this.timeInput]) control.addEventListener('change', () => this.draw());
    this.root.replaceChildren(
      element('h3', { text: 'Difference to baseline' }),
      element('div', { class: 'research-row' }, [
        element('label', {}, [document.createTextNode('baseline '), this.baselineSelect]),
        element('label', {}, [document.createTextNode('channel '), this.channelSelect]),
        element('label', {}, [document.createTextNode('abs '), this.absInput, element('span', { class: 'unit', id: 'compare-tol-abs-unit', text: '' })]),
        element('label', {}, [document.createTextNode('rel '), this.relInput]),
        element('label', {}, [document.createTextNode('time '), this.timeInput, element('span', { class: 'unit', text: 's' })]),
        element('label', {}, [document.createTextNode('check '), this.scopeSelect]),
        checkButton,
      ]),
      this.note,
      this.chartBox,
      this.results,
    );
    return this.draw();
  }

  tolerance() {
    return { abs: readTolerance(this.absInput, 'abs'), rel: readTolerance(this.relInput, 'rel'), time: readTolerance(this.timeInput, 'time') };
  }

  async draw() {
    const channel = this.channelSelect.value;
    const baseline = Number(this.baselineSelect.value);
    this.root.dataset.state = 'loading';
    let tolerance;
    try {
      tolerance = this.tolerance();
    } catch (error) {
      this.note.className = 'error-text';
      this.note.textContent = error.message;
      this.root.dataset.state = 'error';
      return;
    }
    // The channel of every run, and of a baseline outside the compared runs (fetched once).
    await this.series.load([...new Set([baseline, ...this.runs.map((r) => r.id)])], [channel]);
    const base = this.series.channel(baseline, channel);
    const unit = this.units[channel] || '';
    this.root.querySelector('#compare-tol-abs-unit').textContent = unit;
    if (!base) {
      this.note.className = 'error-text';
      this.note.textContent = `The baseline #${baseline} has no channel ${channel}.`;
      this.root.dataset.state = 'error';
      return;
    }
    const { upper, lower } = toleranceBand(base.t, base.v, tolerance);
    const series = [
      { label: 'tolerance +', color: '#16a34a', dash: [4, 3], scale: 'left', width: 1 },
      { label: 'tolerance −', color: '#16a34a', dash: [4, 3], scale: 'left', width: 1 },
    ];
    const columns = [upper, lower];
    this.seriesIndex = new Map();
    let outside = 0;
    for (const run of this.runs) {
      const data = this.series.channel(run.id, channel);
      if (!data) continue;
      const compared = resample(data.t, data.v, base.t);
      const diff = compared.map((v, i) => (v === null || base.v[i] === null ? null : v - base.v[i]));
      if (diff.some((d, i) => d !== null && upper[i] !== null && (d > upper[i] || d < lower[i]))) outside++;
      this.seriesIndex.set(run.id, series.length);
      series.push({ label: run.label, color: this.colorOf(run.id), scale: 'left', width: run.id === baseline ? 2.5 : 1.5 });
      columns.push(diff);
    }
    if (this.chart) this.chart.destroy();
    this.chartBox.replaceChildren();
    const axisLabel = `${channel} − baseline${unit ? ` [${unit}]` : ''}`;
    this.chart = new CompareChart(this.chartBox, { series, left: { label: axisLabel }, maxPoints: 1e6, bands: [{ series: [0, 1], fill: BAND_FILL }] });
    this.chartBox.dataset.axisLabel = axisLabel; // uPlot draws it on the canvas
    this.chart.setData(base.t, columns);
    this.highlight(this.highlighted);
    const plotted = this.seriesIndex.size;
    this.note.className = 'muted small';
    this.note.textContent = `${channel} of ${plotted} runs minus the baseline #${baseline}, on the baseline's plotted samples; green: the tolerance band (abs ${formatNumber(tolerance.abs)}${unit ? ` ${unit}` : ''}, rel ${formatNumber(tolerance.rel)}, time ± ${formatNumber(tolerance.time)} s). ${outside} of ${plotted} runs leave it at a plotted sample; "Check every run" asks the server, which checks every stored sample.`;
    this.chartBox.dataset.channel = channel;
    this.chartBox.dataset.baseline = String(baseline);
    this.chartBox.dataset.runs = String(plotted);
    this.chartBox.dataset.outside = String(outside);
    this.root.dataset.state = 'ready';
  }

  highlight(id) {
    this.highlighted = id;
    if (!this.chart) return;
    this.chart.highlight(id === null || !this.seriesIndex.has(id) ? null : this.seriesIndex.get(id));
  }

  // POST /api/runs/{id}/check for every run but the baseline, CHECK_CONCURRENCY at a time.
  async checkAll() {
    let tolerance;
    try {
      tolerance = this.tolerance();
    } catch (error) {
      this.results.replaceChildren(element('p', { class: 'error-text', text: error.message }));
      return;
    }
    const baseline = Number(this.baselineSelect.value);
    const channel = this.channelSelect.value;
    const body = this.scopeSelect.value === 'channel'
      ? { baseline, default: tolerance, channels: { [channel]: tolerance }, only_listed: true }
      : { baseline, default: tolerance };
    const runs = this.runs.filter((r) => r.id !== baseline);
    this.results.dataset.state = 'checking';
    const status = element('p', { class: 'muted small', id: 'compare-check-status', text: `Checking ${runs.length} runs against #${baseline}…` });
    this.results.replaceChildren(status);
    const reports = await mapLimited(runs, CHECK_CONCURRENCY, (run) => api.check(run.id, body).then((report) => ({ run, report }), (error) => ({ run, error })),
      (done, total) => (status.textContent = `Checking against #${baseline}: ${done} of ${total}…`));
    this.renderChecks(baseline, reports);
  }

  renderChecks(baseline, reports) {
    const channels = [];
    for (const { report } of reports) for (const ch of (report && report.channels) || []) if (!channels.includes(ch.channel)) channels.push(ch.channel);
    const passed = reports.filter((r) => r.report && r.report.pass).length;
    const head = element('tr', {}, [element('th', { text: 'run' }), element('th', { text: 'verdict' }), element('th', { class: 'num', text: 'failed metrics' }), ...channels.map((c) => element('th', { class: 'check-channel', text: c }))]);
    const rows = reports.map(({ run, report, error }) => {
      if (error)
        return element('tr', { 'data-run': String(run.id), 'data-pass': 'error' }, [element('td', { text: run.label }), element('td', { class: 'fail', colspan: String(channels.length + 2), text: error.describe ? error.describe() : String(error) })]);
      const byChannel = new Map(report.channels.map((ch) => [ch.channel, ch]));
      const cells = channels.map((c) => {
        const ch = byChannel.get(c);
        if (!ch) return element('td', { class: 'muted', text: '·', title: `${c} not checked` });
        const v = ch.first_violation;
        const title = ch.pass ? `${c}: pass; ${ch.compared} samples, max error ${formatNumber(ch.max_error)}`
          : `${c}: FAIL; max error ${formatNumber(ch.max_error)}${v ? `; first at t = ${formatNumber(v.t)} s (${v.reason}): ${formatNumber(v.value)} vs ${formatNumber(v.baseline)} ± ${formatNumber(v.allowed)}` : ''}`;
        return element('td', { class: ch.pass ? 'pass' : 'fail', 'data-channel': c, title, text: ch.pass ? '✓' : '✗' });
      });
      return element('tr', { 'data-run': String(run.id), 'data-pass': String(report.pass) }, [
        element('td', { class: 'run-cell' }, [element('span', { class: 'swatch', style: `background:${this.colorOf(run.id)}` }), element('span', { text: run.label })]),
        element('td', { class: report.pass ? 'pass' : 'fail', text: report.pass ? 'pass' : `FAIL (${report.failed_channels.length} channels)` }),
        element('td', { class: 'num', title: report.failed_metrics.join('\n'), text: String(report.failed_metrics.length) }),
        ...cells,
      ]);
    });
    this.results.replaceChildren(
      element('p', { class: 'muted small', id: 'compare-check-status', text: `${passed} of ${reports.length} runs pass against #${baseline} (✓ pass, ✗ fail, hover a cell for its error); the baseline itself is not checked.` }),
      element('div', { class: 'compare-run-table-wrap' }, [element('table', { class: 'metrics check-table', id: 'compare-check-table' }, [element('thead', {}, [head]), element('tbody', {}, rows)])]),
    );
    this.results.dataset.passed = String(passed);
    this.results.dataset.checked = String(reports.length);
    this.results.dataset.state = 'ready';
  }
}
