// Time charts on uPlot: one chart is a set of series against t [s] on up to two y scales (left
// and right, each with its unit), a live legend, drag-to-zoom on t (double-click resets) and a
// cursor shared by the charts of one group. Live samples are appended to plain arrays and drawn
// at most once per animation frame; past `maxPoints` every other point is dropped so that a
// long run stays cheap. The container's data-points attribute tells how many points it holds,
// data-live-series how many series have a value at the last one.

import uPlot from 'uplot';

export const PALETTE = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22'];

function formatValue(value) {
  if (value === null || value === undefined || !Number.isFinite(value)) return '—';
  const abs = Math.abs(value);
  if (abs !== 0 && (abs < 1e-3 || abs >= 1e5)) return value.toExponential(2);
  return value.toPrecision(4);
}

export class TimeChart {
  // spec: {series: [{label, scale: 'left'|'right', color?, dash?}], left: {label}, right?: {label},
  //        group?: cursor sync key, maxPoints?}
  constructor(container, spec) {
    this.container = container;
    this.spec = spec;
    this.maxPoints = spec.maxPoints || 20000;
    this.columns = [[], ...spec.series.map(() => [])];
    this.zoomed = false;
    this.pending = false;
    this.plot = new uPlot(this.options(), this.columns, container);
    this.plot.over.addEventListener('dblclick', () => {
      this.zoomed = false;
    });
    // Away from the cursor the legend shows the latest values (the live readout).
    this.hovering = false;
    this.plot.over.addEventListener('mouseenter', () => (this.hovering = true));
    this.plot.over.addEventListener('mouseleave', () => {
      this.hovering = false;
      setTimeout(() => this.showLatest(), 0);
    });
    this.resizeObserver = new ResizeObserver(() => this.fitSize());
    this.resizeObserver.observe(container);
    this.fitSize();
    this.publishCount();
  }

  options() {
    const spec = this.spec;
    const scales = { x: { time: false }, left: {} };
    const axes = [
      { label: 't [s]', labelSize: 14, size: 30, grid: { stroke: '#eef1f5' }, ticks: { stroke: '#d0d6df' } },
      { scale: 'left', label: spec.left.label, labelSize: 16, size: 56, grid: { stroke: '#eef1f5' }, ticks: { stroke: '#d0d6df' }, ...(spec.left.color ? { stroke: spec.left.color } : {}) },
    ];
    if (spec.right) {
      scales.right = {};
      axes.push({ scale: 'right', side: 1, label: spec.right.label, labelSize: 16, size: 56, grid: { show: false }, ticks: { stroke: '#d0d6df' }, ...(spec.right.color ? { stroke: spec.right.color } : {}) });
    }
    const series = [
      { label: 't [s]', value: (u, v) => (v === null || v === undefined ? '—' : v.toFixed(2)) },
      ...spec.series.map((s, i) => ({
        label: s.label,
        scale: s.scale === 'right' && spec.right ? 'right' : 'left',
        stroke: s.color || PALETTE[i % PALETTE.length],
        width: s.width || 1.5,
        dash: s.dash,
        spanGaps: true,
        points: { show: false },
        value: (u, v) => formatValue(v),
      })),
    ];
    return {
      width: 400,
      height: 200,
      scales,
      axes,
      series,
      legend: { live: true },
      cursor: { y: false, drag: { x: true, y: false, setScale: true }, sync: spec.group ? { key: spec.group } : undefined },
      hooks: { setSelect: [(u) => { if (u.select.width > 0) this.zoomed = true; }] },
    };
  }

  fitSize() {
    const width = Math.max(120, this.container.clientWidth);
    const legend = this.plot.root.querySelector('.u-legend');
    const legendHeight = legend ? legend.offsetHeight : 0;
    const height = Math.max(80, this.container.clientHeight - legendHeight - 4);
    if (width !== this.plot.width || height !== this.plot.height) this.plot.setSize({ width, height });
  }

  // Replaces the data: t and one array per series (same length as t).
  setData(t, seriesValues) {
    this.columns = [Array.from(t), ...this.spec.series.map((_, i) => Array.from(seriesValues[i] || []))];
    this.zoomed = false;
    this.redraw();
  }

  append(t, values) {
    if (!Number.isFinite(t)) return;
    const xs = this.columns[0];
    // A sample older than the last one (a reconnect, a replayed history) would fold the line back.
    if (xs.length && t < xs[xs.length - 1]) return;
    xs.push(t);
    for (let i = 0; i < this.spec.series.length; i++) {
      const v = values[i];
      this.columns[i + 1].push(Number.isFinite(v) ? v : null);
    }
    if (xs.length > this.maxPoints) this.columns = this.columns.map((column) => column.filter((_, j) => j % 2 === 0));
    this.redraw();
  }

  clear() {
    this.columns = [[], ...this.spec.series.map(() => [])];
    this.zoomed = false;
    this.redraw();
  }

  // Puts the cursor (and so the legend's readout) at time t, as the replay scrubber moves.
  markTime(t) {
    if (!Number.isFinite(t) || this.hovering) return;
    const left = this.plot.valToPos(t, 'x');
    if (Number.isFinite(left)) this.plot.setCursor({ left, top: 1 });
  }

  showLatest() {
    const n = this.columns[0].length;
    if (!this.hovering && n > 0) this.plot.setLegend({ idx: n - 1 });
  }

  pointCount() {
    return this.columns[0].length;
  }

  // data-points: samples held; data-live-series: series with a finite value at the last sample
  // (a series that never gets data shows up there, not in the point count).
  publishCount() {
    this.container.dataset.points = String(this.pointCount());
    const last = this.columns[0].length - 1;
    this.container.dataset.liveSeries = String(last < 0 ? 0 : this.columns.slice(1).filter((c) => Number.isFinite(c[last])).length);
  }

  redraw() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.plot.setData(this.columns, !this.zoomed);
      this.showLatest();
      this.publishCount();
    });
  }

  destroy() {
    this.resizeObserver.disconnect();
    this.plot.destroy();
  }
}

// Aligns several (t, y) series on the union of their times (uPlot.join), for overlays of runs
// recorded at different rates: returns [t, y1, y2, ...] with nulls where a run has no sample.
export function joinSeries(pairs) {
  if (!pairs.length) return [[]];
  return uPlot.join(pairs.map(([t, y]) => [Array.from(t), Array.from(y)]));
}
