// Time charts on uPlot, with what a user of MATLAB's Simulation Data Inspector or Foxglove
// expects: one chart is a set of series against t [s] on up to two y scales (left and right,
// each with its unit), a live legend, drag-to-zoom on t (double-click resets t and y), wheel on
// a y axis to zoom it and drag on it to pan, a log y scale (toggle; values ≤ 0 are then gaps),
// two cursors (A, B: set by the run view through setCursors) with the time marks of events
// (parameter changes, solver failures), enumerated channels whose legend shows the meaning of
// each code and whose problem codes are flagged with red dots, PNG export and the colours of
// the page's theme (web/js/chart_theme.js). Live samples are appended to plain arrays and drawn
// at most once per animation frame; past `maxPoints` every other point is dropped so that a long
// run stays cheap. The container's data-points attribute tells how many points it holds,
// data-live-series how many series have a value at the last one, data-log whether y is log,
// data-axes the axis titles (JSON).

import uPlot from 'uplot';
import { chartColors, onThemeChange } from './chart_theme.js';
import { EVENT_MARKS, formatChartValue, nearestIndex } from './chart_marks.js';

export const PALETTE = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22'];

const WHEEL_ZOOM = 1.25; // one wheel notch scales the y range by this

// A y axis as wide as its longest tick label plus its title, so that the title never sits on
// the ticks (uPlot's fixed size let "190000" run under "solve time [µs]").
function axisSize(labelSize) {
  return (u, values, axisIdx, cycleNum) => {
    const axis = u.axes[axisIdx];
    if (cycleNum > 1 && axis._size) return axis._size;
    let size = (axis.ticks.size || 10) + (axis.gap || 5);
    const longest = (values || []).reduce((a, v) => (String(v).length > a.length ? String(v) : a), '');
    if (longest) {
      u.ctx.font = axis.font[0];
      size += u.ctx.measureText(longest).width / (window.devicePixelRatio || 1);
    }
    return Math.ceil(size) + labelSize + 4;
  };
}

export class TimeChart {
  // spec: {series: [{label, scale: 'left'|'right', color?, dash?, codes?: {values: {"5": meaning},
  //        flagged: ["5"]}}], left: {label}, right?: {label}, group?: cursor sync key, maxPoints?,
  //        log?: start with a log y scale, onPick?(t, event): a click at time t, onHover?(t|null)}
  constructor(container, spec) {
    this.container = container;
    this.spec = spec;
    this.maxPoints = spec.maxPoints || 20000;
    this.columns = [[], ...spec.series.map(() => [])];
    this.zoomed = false;
    this.pending = false;
    this.log = !!spec.log;
    this.yRanges = {}; // scale key -> [min, max] set by wheel or drag on its axis
    this.cursors = [null, null]; // times of cursors A and B
    this.events = []; // [{t, kind, label}]
    this.hovering = false;
    this.build();
    this.resizeObserver = new ResizeObserver(() => this.fitSize());
    this.resizeObserver.observe(container);
    this.stopTheme = onThemeChange(() => this.rebuild());
    this.fitSize();
    this.publishCount();
  }

  build() {
    this.plot = new uPlot(this.options(), this.drawnColumns(), this.container);
    const over = this.plot.over;
    over.addEventListener('dblclick', () => this.resetZoom());
    // Away from the cursor the legend shows the latest values (the live readout).
    over.addEventListener('mouseenter', () => (this.hovering = true));
    over.addEventListener('mouseleave', () => {
      this.hovering = false;
      if (this.spec.onHover) this.spec.onHover(null);
      setTimeout(() => this.showLatest(), 0);
    });
    over.addEventListener('click', (event) => {
      if (this.plot.select.width > 2 || !this.spec.onPick) return; // the end of a zoom drag
      const t = this.plot.posToVal(event.offsetX, 'x');
      if (Number.isFinite(t)) this.spec.onPick(t, event);
    });
    // Shift + wheel on the plot zooms y as the wheel on an axis does; a plain wheel scrolls the page.
    over.addEventListener('wheel', (event) => {
      if (!event.shiftKey) return;
      event.preventDefault();
      for (const key of this.yScales()) this.zoomY(key, event.offsetY, event.deltaY || event.deltaX);
    }, { passive: false });
    const axes = this.plot.root.querySelectorAll('.u-axis');
    this.plot.axes.forEach((axis, i) => {
      if (!axis.scale || axis.scale === 'x' || !axes[i]) return;
      this.bindAxis(axes[i], axis.scale);
    });
    this.container.dataset.log = String(this.log);
    this.container.dataset.axes = JSON.stringify(this.axisLabels()); // for the page's checks: units on every axis
  }

  // Rebuilt with the same data: a log toggle or a theme change (uPlot fixes both at creation).
  rebuild() {
    const xs = this.plot.scales.x;
    const span = this.zoomed && Number.isFinite(xs.min) ? [xs.min, xs.max] : null;
    this.plot.destroy();
    this.build();
    this.fitSize(true);
    // The new legend is laid out for its values only once drawn: measure it again then.
    requestAnimationFrame(() => this.fitSize(true));
    if (span) this.plot.setScale('x', { min: span[0], max: span[1] });
    this.showLatest();
  }

  yScales() {
    return this.spec.right ? ['left', 'right'] : ['left'];
  }

  // Wheel: zoom about the pointer; drag: pan. Both fix the axis's range until resetZoom.
  bindAxis(node, key) {
    node.style.cursor = 'ns-resize';
    node.title = 'wheel: zoom this axis · drag: pan · double-click the plot: reset';
    node.addEventListener('wheel', (event) => {
      event.preventDefault();
      const top = event.clientY - this.plot.over.getBoundingClientRect().top;
      this.zoomY(key, top, event.deltaY);
    }, { passive: false });
    node.addEventListener('pointerdown', (event) => {
      const scale = this.plot.scales[key];
      if (!Number.isFinite(scale.min) || !Number.isFinite(scale.max)) return;
      event.preventDefault();
      node.setPointerCapture(event.pointerId);
      const start = { y: event.clientY, min: this.toLinear(scale.min), max: this.toLinear(scale.max) };
      const move = (e) => {
        const span = start.max - start.min;
        const shift = ((e.clientY - start.y) / Math.max(1, this.plot.bbox.height / (window.devicePixelRatio || 1))) * span;
        this.setY(key, this.fromLinear(start.min + shift), this.fromLinear(start.max + shift));
      };
      const up = () => {
        node.removeEventListener('pointermove', move);
        node.removeEventListener('pointerup', up);
      };
      node.addEventListener('pointermove', move);
      node.addEventListener('pointerup', up);
    });
  }

  toLinear(v) {
    return this.log ? Math.log10(v) : v;
  }

  fromLinear(v) {
    return this.log ? 10 ** v : v;
  }

  zoomY(key, top, delta) {
    const scale = this.plot.scales[key];
    if (!Number.isFinite(scale.min) || !Number.isFinite(scale.max) || !delta) return;
    const at = this.toLinear(this.plot.posToVal(top, key));
    const factor = delta > 0 ? WHEEL_ZOOM : 1 / WHEEL_ZOOM;
    const min = this.toLinear(scale.min), max = this.toLinear(scale.max);
    const centre = Number.isFinite(at) ? at : (min + max) / 2;
    this.setY(key, this.fromLinear(centre - (centre - min) * factor), this.fromLinear(centre + (max - centre) * factor));
  }

  setY(key, min, max) {
    if (!(Number.isFinite(min) && Number.isFinite(max) && max > min)) return;
    this.yRanges[key] = [min, max];
    this.plot.setScale(key, { min, max });
    this.container.dataset.yZoomed = 'true';
  }

  resetZoom() {
    this.yRanges = {};
    this.zoomed = false;
    delete this.container.dataset.yZoomed;
    this.plot.setData(this.drawnColumns(), true);
    this.showLatest();
  }

  setLog(log) {
    if (this.log === !!log) return;
    this.log = !!log;
    this.yRanges = {};
    delete this.container.dataset.yZoomed;
    this.rebuild();
  }

  // The y range of scale `key`: the one the user set, else the data's padded.
  range(key) {
    return (u, min, max) => {
      if (this.yRanges[key]) return this.yRanges[key];
      if (min === null || max === null || !Number.isFinite(min) || !Number.isFinite(max)) return this.log ? [0.1, 10] : [0, 1];
      if (this.log) return uPlot.rangeLog(min, max, 10, true);
      return uPlot.rangeNum(min, max, 0.1, true);
    };
  }

  options() {
    const spec = this.spec;
    const colors = chartColors();
    const yScale = (key) => ({ range: this.range(key), ...(this.log ? { distr: 3, log: 10 } : {}) });
    const scales = { x: { time: false }, left: yScale('left') };
    const axisStyle = { stroke: colors.text, grid: { stroke: colors.grid }, ticks: { stroke: colors.ticks } };
    const axes = [
      { ...axisStyle, label: 't [s]', labelSize: 14, size: 30 },
      { ...axisStyle, scale: 'left', label: spec.left.label, labelSize: 16, size: axisSize(16), ...(spec.left.color ? { stroke: spec.left.color } : {}) },
    ];
    if (spec.right) {
      scales.right = yScale('right');
      axes.push({ ...axisStyle, scale: 'right', side: 1, label: spec.right.label, labelSize: 16, size: axisSize(16), grid: { show: false }, ...(spec.right.color ? { stroke: spec.right.color } : {}) });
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
        value: (u, v) => formatChartValue(v, s.codes),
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
      hooks: {
        setSelect: [(u) => { if (u.select.width > 0) this.zoomed = true; }],
        setCursor: [(u) => {
          if (!this.hovering || !this.spec.onHover) return;
          const i = u.cursor.idx;
          if (i !== null && i !== undefined) this.spec.onHover(u.data[0][i]);
        }],
        draw: [(u) => this.drawMarks(u)],
      },
    };
  }

  // Event marks, the cursors and the flagged codes, over the plot.
  drawMarks(u) {
    const ctx = u.ctx;
    const { left, top, width, height } = u.bbox;
    const dpr = window.devicePixelRatio || 1;
    const xAt = (t) => Math.round(u.valToPos(t, 'x', true));
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    for (const event of this.events) {
      const style = EVENT_MARKS[event.kind];
      if (!style) continue;
      const x = xAt(event.t);
      if (x < left || x > left + width) continue;
      ctx.strokeStyle = style.color;
      ctx.fillStyle = style.color;
      ctx.lineWidth = dpr;
      ctx.setLineDash([3 * dpr, 3 * dpr]);
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + height);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.beginPath(); // a small flag at the top
      ctx.moveTo(x, top);
      ctx.lineTo(x + 6 * dpr, top + 3 * dpr);
      ctx.lineTo(x, top + 6 * dpr);
      ctx.fill();
    }
    this.spec.series.forEach((s, k) => {
      if (!s.codes || !s.codes.flagged || !s.codes.flagged.length || u.series[k + 1].show === false) return;
      const flagged = new Set(s.codes.flagged.map(Number));
      const ys = u.data[k + 1] || [];
      const scale = u.series[k + 1].scale;
      ctx.fillStyle = '#d62728';
      for (let i = 0; i < ys.length; i++) {
        if (ys[i] === null || !flagged.has(ys[i])) continue;
        const x = u.valToPos(u.data[0][i], 'x', true), y = u.valToPos(ys[i], scale, true);
        ctx.fillRect(x - 2 * dpr, y - 2 * dpr, 4 * dpr, 4 * dpr);
      }
    });
    const colors = chartColors();
    this.cursors.forEach((t, k) => {
      if (!Number.isFinite(t)) return;
      const x = xAt(t);
      ctx.strokeStyle = colors.cursor;
      ctx.fillStyle = colors.cursor;
      ctx.lineWidth = 1.5 * dpr;
      ctx.beginPath();
      ctx.moveTo(x, top);
      ctx.lineTo(x, top + height);
      ctx.stroke();
      ctx.font = `${11 * dpr}px sans-serif`;
      ctx.fillText(k === 0 ? 'A' : 'B', x + 3 * dpr, top + 12 * dpr);
    });
    ctx.restore();
  }

  // The columns as drawn: on a log scale a value ≤ 0 has no place (a gap).
  drawnColumns() {
    if (!this.log) return this.columns;
    return [this.columns[0], ...this.columns.slice(1).map((c) => c.map((v) => (v !== null && v > 0 ? v : null)))];
  }

  fitSize(force = false) {
    // Twice: the legend's height depends on the width (its rows wrap), so it is measured again
    // once the plot has its new width.
    const legend = this.plot.root.querySelector('.u-legend');
    for (let pass = 0; pass < 2; pass++) {
      const width = Math.max(120, this.container.clientWidth);
      const legendHeight = legend ? legend.offsetHeight : 0;
      const height = Math.max(80, this.container.clientHeight - legendHeight - 4);
      if (!(force && pass === 0) && width === this.plot.width && height === this.plot.height) return;
      this.plot.setSize({ width, height });
    }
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

  // Cursors A and B (times in s, or null); redrawn at once.
  setCursors(a, b) {
    this.cursors = [a, b];
    this.plot.redraw(false, false);
  }

  // The events marked on the time axis: [{t, kind}] (kinds drawn: chart_marks.js's EVENT_MARKS).
  setEvents(events) {
    this.events = events;
    this.plot.redraw(false, false);
  }

  // Each series' value at time t (the nearest sample), for the cursor readout.
  valuesAt(t) {
    const i = nearestIndex(this.columns[0], t);
    return this.spec.series.map((s, k) => (i < 0 ? null : this.columns[k + 1][i]));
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

  // The axis titles as drawn, for the page's checks and the PNG's caption.
  axisLabels() {
    return this.plot.axes.map((a) => a.label).filter(Boolean);
  }

  redraw() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.plot.setData(this.drawnColumns(), !this.zoomed);
      this.showLatest();
      this.publishCount();
    });
  }

  destroy() {
    this.resizeObserver.disconnect();
    this.stopTheme();
    this.plot.destroy();
  }
}

// Aligns several (t, y) series on the union of their times (uPlot.join), for overlays of runs
// recorded at different rates: returns [t, y1, y2, ...] with nulls where a run has no sample.
export function joinSeries(pairs) {
  if (!pairs.length) return [[]];
  return uPlot.join(pairs.map(([t, y]) => [Array.from(t), Array.from(y)]));
}
