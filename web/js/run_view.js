// The view of one run, live or replayed: the top view (reference path, trail, robot, reference
// pose, MPC horizon, and what the scene hooks of web/js/scenes/ add for the plant or controller),
// the charts (tracking errors, inputs, solve time when the run records solve_us, the hooks'
// declared charts, then every other recorded channel grouped by quantity with a picker), the
// event log and, for a stored run, a time scrubber with play/pause. Live frames (hello history,
// samples) and a stored series fill the same arrays, so both go through the same drawing code.
// Every axis is labelled from the server's channel units (channel_meta / channel_units); the
// charts share two cursors (click: A, shift-click: B, with Δt and Δy per chart), the events'
// marks on the time axis, and hovering or clicking a chart shows the top view at that time.

import { TopView } from './canvas_view.js';
import { TimeChart } from './charts.js';
import { chartToolbar, cursorReadout, downloadCanvas } from './chart_tools.js';
import { EVENT_MARKS, nearestIndex } from './chart_marks.js';
import { installThemeToggle } from './chart_theme.js';
import { element } from './param_form.js';
import { formatNumber, formatSeconds, plottable } from './format.js';
import { chartId, groupChannels, sharedUnit, SHOWN_ELSEWHERE, unitsByName, withUnit } from './channel_groups.js';
import { scenesFor } from './scene_hooks.js';
import './scenes/index.js';

// Channel groups charted when a run opens; the picker shows the rest.
const DEFAULT_GROUPS = 6;

const KEPT = ['t', 'x', 'y', 'theta', 'x_ref', 'y_ref', 'theta_ref', 'x_e', 'y_e', 'theta_e', 'u0', 'u1', 'solve_us'];
const MAX_TRAIL = 200000;
const MAX_MARKS = 500; // event marks drawn on the time axis (a chattering solver may fail at every tick)
const INPUT = /^u\d+$/;

// What an axis unit is a quantity of, for an axis title when several channels share it.
const QUANTITY_OF_UNIT = { 'N·m': 'torque', V: 'voltage', N: 'force', 'm/s': 'velocity', 'rad/s': 'angular velocity', m: 'position', rad: 'angle' };

// Series of `channels` with their labels, on the left and right y axes by unit: the first unit
// on the left, the second on the right, a third or more on the left too with every unit in the
// left title. Each axis title carries its unit (from the server's channel table).
export function seriesByUnit(channels, labels, units, title) {
  const order = [];
  for (const c of channels) if (!order.includes(units[c] || '')) order.push(units[c] || '');
  const right = order.length === 2 ? order[1] : null;
  const series = channels.map((c, i) => ({ channel: c, label: withUnit(labels[i], units[c]), scale: right !== null && (units[c] || '') === right ? 'right' : 'left' }));
  const axisTitle = (unitList) => {
    const names = channels.filter((c) => unitList.includes(units[c] || '')).map((c) => labels[channels.indexOf(c)]);
    const base = title || (unitList.length === 1 && QUANTITY_OF_UNIT[unitList[0]] && names.length > 2 ? QUANTITY_OF_UNIT[unitList[0]] : names.join(', '));
    const known = unitList.filter(Boolean);
    return known.length ? `${base} [${known.join(' | ')}]` : base;
  };
  const spec = { series, left: { label: axisTitle(right === null ? order : [order[0]]) } };
  if (right !== null) spec.right = { label: axisTitle([right]) };
  return spec;
}

// The control inputs (u0, u1, ...) with the units the plant declares for them; the names from a
// scene hook's inputLabels(scenario) when one knows them (the manipulator's τ_R, τ_L, τ_1, τ_2),
// else the common ones for [m/s, rad/s] (v, ω), else u0, u1, ...
function inputSpec(scenario, channels, units, scenes) {
  const inputs = channels.filter((c) => INPUT.test(c)).sort((a, b) => Number(a.slice(1)) - Number(b.slice(1)));
  let names = null;
  for (const scene of scenes) {
    if (typeof scene.inputLabels !== 'function') continue;
    try {
      names = scene.inputLabels(scenario, inputs) || names;
    } catch (error) {
      console.warn(`scene ${scene.name}: ${error.message}`);
    }
  }
  const plant = (scenario && scenario.plant) || {};
  if (!names && units.u0 === 'm/s' && units.u1 === 'rad/s') names = ['v', 'ω'];
  if (!names && plant.type === 'diffdrive') names = units.u0 === 'V' ? ['voltage right', 'voltage left'] : ['τ right', 'τ left'];
  const short = inputs.map((c, i) => (names && names[i]) || c);
  const spec = seriesByUnit(inputs, inputs.map((c, i) => (short[i] === c ? c : `${c} = ${short[i]}`)), units, null);
  // Axis titles name the quantity, not "u0 = v": v [m/s], ω [rad/s], torque [N·m].
  const titled = seriesByUnit(inputs, short, units, null);
  return { ...spec, left: titled.left, right: titled.right };
}

export class RunView {
  constructor(elements) {
    this.el = elements;
    this.view = new TopView(elements.canvas, { legendElement: elements.legend, emptyText: 'Start a run, or open one from the list on the right.' });
    this.el.canvas.addEventListener('followchange', (event) => {
      this.el.follow.checked = event.detail;
    });
    this.el.follow.addEventListener('change', () => this.view.setFollow(this.el.follow.checked));
    this.el.fit.addEventListener('click', () => {
      this.el.follow.checked = false;
      this.view.resetView();
    });
    this.el.scrubber.addEventListener('input', () => {
      this.pause();
      this.showIndex(Number(this.el.scrubber.value));
    });
    this.el.play.addEventListener('click', () => (this.playing ? this.pause() : this.play()));
    // PNG of the top view, beside its fit button.
    const png = element('button', { type: 'button', class: 'small-button', id: 'top-view-png', title: 'save the top view as a PNG image', text: 'PNG' });
    png.addEventListener('click', () => downloadCanvas(this.el.canvas, `run-${(this.run && this.run.id) || 'view'}-top-view`));
    this.el.fit.after(png);
    // The light/dark toggle lives in the top bar; the charts follow it (web/js/chart_theme.js).
    installThemeToggle(document.querySelector('.topbar'));
    this.charts = [];
    this.panels = [];
    this.clear();
  }

  // Cursor A (click) or B (shift-click) at time t, on every chart; the top view goes there.
  pick(t, event) {
    if (event && (event.shiftKey || event.altKey)) this.cursors[1] = t;
    else this.cursors[0] = t;
    this.showCursors();
    const i = nearestIndex(this.data.t, t);
    if (i < 0) return;
    if (!this.el.replay.hidden) {
      this.pause();
      this.el.scrubber.value = String(i);
      this.showIndex(i);
    } else {
      this.updateScene(i);
    }
  }

  clearCursors() {
    this.cursors = [null, null];
    this.showCursors();
  }

  showCursors() {
    const [a, b] = this.cursors;
    for (const entry of this.boxes) {
      entry.chart.setCursors(a, b);
      const text = cursorReadout(entry.chart, a, b);
      entry.readout.textContent = text;
      entry.readout.title = text;
    }
    this.el.charts.dataset.cursors = [a, b].filter(Number.isFinite).length.toString();
  }

  // The top view at the time under the pointer (not while playing); back to the scrubber's
  // time (or the live end) when the pointer leaves.
  hover(t) {
    if (this.playing) return;
    const i = t === null ? null : nearestIndex(this.data.t, t);
    if (i === null || i < 0) this.updateScene(this.replayIndex === null ? undefined : this.replayIndex);
    else this.updateScene(i);
    this.el.canvas.dataset.shownTime = i === null || i < 0 ? '' : String(this.data.t[i]);
  }

  clear() {
    this.pause();
    this.channels = [];
    this.index = {};
    this.data = Object.fromEntries(KEPT.map((k) => [k, []]));
    this.view.clear();
    for (const chart of this.charts) chart.destroy();
    this.charts = [];
    this.boxes = []; // {chart, readout, node}
    this.cursors = [null, null];
    this.marks = [];
    this.extraCharts = []; // {chart, channels}
    for (const panel of this.panels || []) panel.destroy();
    this.panels = [];
    this.scenes = [];
    if (this.el.panels) this.el.panels.replaceChildren();
    this.el.charts.replaceChildren(element('p', { class: 'muted placeholder', text: 'Charts appear when a run starts or is opened.' }));
    this.el.events.replaceChildren();
    this.eventCount = 0;
    this.el.replay.hidden = true;
    this.replayIndex = null;
    this.samples = 0;
    this.lastT = NaN;
  }

  // Sets up the views for a run: its channels decide which charts exist; units ({name: unit},
  // by default the stored run's channel_units) label the generic charts' axes.
  reset(run, channels, units = unitsByName(run && run.channels, run && run.channel_units)) {
    this.clear();
    this.run = run;
    this.channels = channels;
    this.units = units || {};
    this.index = Object.fromEntries(channels.map((name, i) => [name, i]));
    this.el.charts.replaceChildren();
    this.meta = (run && run.channel_meta && typeof run.channel_meta === 'object') ? run.channel_meta : {};
    for (const [name, entry] of Object.entries(this.meta)) if (!this.units[name] && entry && entry.unit) this.units[name] = entry.unit;
    const box = (id, title) => {
      const node = element('div', { class: 'chart' }, [element('div', { class: 'chart-head' }, [element('span', { class: 'chart-title', text: title })])]);
      const body = element('div', { class: 'chart-body', id }); // TimeChart publishes data-points here
      node.append(body);
      this.el.charts.append(node);
      return body;
    };
    // A chart in a box made by box(): cursors, hover and marks wired, toolbar and readout added.
    this.chartIn = (body, title, spec) => {
      const chart = new TimeChart(body, {
        ...spec,
        series: spec.series.map((s) => (s.channel && this.codesOf(s.channel) ? { ...s, codes: this.codesOf(s.channel) } : s)),
        group: 'run',
        onPick: (t, event) => this.pick(t, event),
        onHover: (t) => this.hover(t),
      });
      const head = body.parentElement.querySelector('.chart-head');
      const readout = element('span', { class: 'chart-readout mono' });
      readout.addEventListener('click', () => this.clearCursors());
      head.append(readout, chartToolbar(chart, title));
      this.boxes.push({ chart, readout, node: body.parentElement });
      chart.setEvents(this.marks);
      return chart;
    };
    const has = (name) => name in this.index;
    this.hasReference = has('x_ref') && has('y_ref');
    this.errorChart = null;
    this.inputChart = null;
    this.solveChart = null;
    if (has('x_e') || has('y_e') || has('theta_e')) {
      const u = (name, fallback) => this.units[name] || fallback;
      this.errorChart = this.chartIn(box('chart-errors', 'Tracking errors (robot frame)'), 'Tracking errors (robot frame)', {
        series: [
          { label: withUnit('x_e', u('x_e', 'm')), scale: 'left', color: '#1f77b4' },
          { label: withUnit('y_e', u('y_e', 'm')), scale: 'left', color: '#d62728' },
          { label: withUnit('θ_e', u('theta_e', 'rad')), scale: 'right', color: '#2ca02c', dash: [5, 3] },
        ],
        left: { label: withUnit('x_e, y_e', u('x_e', 'm')) },
        right: { label: withUnit('θ_e', u('theta_e', 'rad')), color: '#2ca02c' },
      });
      this.charts.push(this.errorChart);
    }
    for (const name of channels) if (!(name in this.data)) this.data[name] = [];
    this.scenes = scenesFor(run && run.scenario, channels);
    this.inputChannels = channels.filter((c) => INPUT.test(c));
    if (this.inputChannels.length) {
      const spec = inputSpec(run && run.scenario, channels, this.units, this.scenes);
      this.inputChannels = spec.series.map((s) => s.channel);
      this.inputChart = this.chartIn(box('chart-inputs', 'Control inputs'), 'Control inputs', {
        ...spec,
        series: spec.series.map((s, i) => ({ ...s, color: ['#9467bd', '#ff7f0e', '#8c564b', '#e377c2', '#17becf', '#bcbd22'][i % 6] })),
      });
      this.charts.push(this.inputChart);
    }
    if (has('solve_us')) {
      // Log by default: the first solve (cold start, often 100× the others) would flatten the rest.
      const unit = this.units.solve_us || 'µs';
      this.solveChart = this.chartIn(box('chart-solve', 'MPC solve time'), 'MPC solve time', {
        series: [{ label: withUnit('solve time', unit), scale: 'left', color: '#17becf' }],
        left: { label: withUnit('solve time', unit) },
        log: true,
      });
      this.charts.push(this.solveChart);
    }
    this.addExtraCharts(run, channels, box);
    for (const scene of this.scenes) {
      if (!scene.panel || !this.el.panels) continue;
      const container = element('div', { class: 'scene-panel', 'data-scene': scene.name });
      this.el.panels.append(container);
      try {
        scene.panel.create(container, run && run.scenario);
        this.panels.push(scene.panel);
      } catch (error) {
        console.warn(`scene ${scene.name}: ${error.message}`);
      }
    }
    this.el.charts.dataset.run = run && run.id !== undefined ? String(run.id) : '';
    this.el.charts.dataset.replay = 'false';
    if (!this.charts.length) this.el.charts.replaceChildren(element('p', { class: 'muted placeholder', text: `This run records no channel to chart (channels: ${channels.join(', ') || 'none'}).` }));
    this.el.charts.dataset.count = String(this.charts.length);
  }

  // The hooks' declared charts, then one chart per group of the remaining channels; the first
  // DEFAULT_GROUPS groups are shown, a row of toggles above them shows or hides any group.
  addExtraCharts(run, channels, box) {
    const declared = [];
    for (const scene of this.scenes) {
      if (typeof scene.charts !== 'function') continue;
      try {
        for (const spec of scene.charts(channels, run && run.scenario) || []) {
          const series = (spec.series || []).filter((s) => channels.includes(s.channel));
          if (series.length) declared.push({ ...spec, series });
        }
      } catch (error) {
        console.warn(`scene ${scene.name}: ${error.message}`);
      }
    }
    const claimed = new Set([...SHOWN_ELSEWHERE, ...(this.inputChannels || [])]);
    for (const spec of declared) for (const s of spec.series) claimed.add(s.channel);
    const groups = groupChannels(channels, claimed);
    const make = (key, title, spec, visible) => {
      const body = box(chartId(key), title);
      const node = body.parentElement;
      node.dataset.group = key;
      node.hidden = !visible;
      const chart = this.chartIn(body, title, spec);
      const entry = { key, title, chart, node, channels: spec.series.map((s) => s.channel) };
      this.extraCharts.push(entry);
      this.charts.push(chart);
      return entry;
    };
    for (const spec of declared) make(spec.key, spec.title, this.withAxisUnits(spec), true);
    groups.forEach((group, i) => {
      const shared = sharedUnit(group.channels, this.units);
      const title = group.key.startsWith('*_') ? group.title : group.key;
      const spec = shared || group.channels.length === 1
        ? { series: group.channels.map((c) => ({ channel: c, label: withUnit(c, this.units[c]), scale: 'left' })), left: { label: withUnit(title, shared || this.units[group.channels[0]]) } }
        : seriesByUnit(group.channels, group.channels, this.units, null);
      make(group.key, group.title, spec, i < DEFAULT_GROUPS);
    });
    if (!groups.length) return;
    // The picker: one toggle per group, above the extra charts.
    const picker = element('div', { class: 'channel-picker', id: 'channel-picker' }, [element('span', { class: 'muted small', text: 'channels:' })]);
    for (const entry of this.extraCharts.slice(declared.length)) {
      const input = element('input', { type: 'checkbox', 'data-group': entry.key });
      input.checked = !entry.node.hidden;
      input.addEventListener('change', () => {
        entry.node.hidden = !input.checked;
        if (input.checked) entry.chart.fitSize();
      });
      picker.append(element('label', { class: 'small', title: entry.channels.join(', ') }, [input, document.createTextNode(` ${entry.key}`)]));
    }
    const firstExtra = this.extraCharts[declared.length];
    this.el.charts.insertBefore(picker, firstExtra.node);
  }

  // Fills from {name: [values]} (hello history or the series endpoint).
  loadColumns(values) {
    const get = (name) => (Array.isArray(values[name]) ? plottable(values[name]) : []); // "NaN" strings become gaps
    const t = get('t');
    const n = t.length;
    for (const name of new Set([...KEPT, ...this.channels])) {
      const column = get(name);
      this.data[name] = column.length === n ? column.slice() : new Array(n).fill(null);
    }
    this.samples = n;
    this.lastT = n ? t[n - 1] : NaN;
    if (this.errorChart) this.errorChart.setData(t, [this.data.x_e, this.data.y_e, this.data.theta_e]);
    if (this.inputChart) this.inputChart.setData(t, this.inputChannels.map((c) => this.data[c]));
    if (this.solveChart) this.solveChart.setData(t, [this.data.solve_us]);
    for (const extra of this.extraCharts) extra.chart.setData(t, extra.channels.map((c) => this.data[c]));
    this.showFlagged();
    this.updateScene();
  }

  // Beside the title of a chart of enumerated channels: how many samples carry a flagged code
  // (a solver that hit its evaluation limit or failed), by meaning.
  showFlagged() {
    for (const entry of this.extraCharts) {
      const head = entry.node.querySelector('.chart-head');
      const counts = new Map();
      for (const channel of entry.channels) {
        const codes = this.codesOf(channel);
        if (!codes || !codes.flagged.length) continue;
        const flagged = new Set(codes.flagged.map(Number));
        for (const v of this.data[channel] || []) if (v !== null && flagged.has(v)) {
          const key = `${channel} ${codes.values[String(v)]}`;
          counts.set(key, (counts.get(key) || 0) + 1);
        }
      }
      let badge = head.querySelector('.chart-flagged');
      if (!counts.size) {
        if (badge) badge.remove();
        continue;
      }
      if (!badge) {
        badge = element('span', { class: 'chart-flagged' });
        head.querySelector('.chart-title').after(badge);
      }
      const text = [...counts].map(([k, n]) => `${k}: ${n}`).join(' · ');
      badge.textContent = `⚠ ${text}`;
      badge.title = `samples recorded with a code that signals a problem (red marks on the chart): ${text}`;
      entry.node.dataset.flagged = String([...counts.values()].reduce((a, b) => a + b, 0));
    }
  }

  // A live sample: values in the order of the hello frame's channels.
  addSample(frame) {
    const values = frame.values;
    const value = (name) => {
      const i = this.index[name];
      const v = i === undefined ? null : values[i];
      return typeof v === 'number' && Number.isFinite(v) ? v : null;
    };
    const t = Number.isFinite(frame.t) ? frame.t : value('t');
    if (!Number.isFinite(t) || t < this.lastT) return; // stale or repeated
    this.lastT = t;
    for (const name in this.data) {
      const column = this.data[name];
      column.push(name === 't' ? t : value(name));
      if (column.length > MAX_TRAIL) column.splice(0, column.length - MAX_TRAIL);
    }
    this.samples += 1;
    if (this.errorChart) this.errorChart.append(t, [value('x_e'), value('y_e'), value('theta_e')]);
    if (this.inputChart) this.inputChart.append(t, this.inputChannels.map(value));
    if (this.solveChart) this.solveChart.append(t, [value('solve_us')]);
    for (const extra of this.extraCharts) extra.chart.append(t, extra.channels.map(value));
    if ('horizon' in frame) this.view.setHorizon(Array.isArray(frame.horizon) ? frame.horizon.filter((p) => Array.isArray(p) && p.length >= 2) : null);
    this.updateScene();
  }

  updateScene(upTo) {
    const d = this.data;
    const n = upTo === undefined ? d.t.length : upTo + 1;
    const paths = [];
    if (this.hasReference) paths.push({ label: 'reference path', color: '#9aa3af', width: 1.5, dash: [6, 4], x: d.x_ref, y: d.y_ref });
    paths.push({ label: 'robot trail', color: '#1f77b4', width: 2, x: d.x, y: d.y, count: n, startMarker: true });
    const robots = [];
    const i = n - 1;
    if (i >= 0) {
      if (d.x_ref[i] !== null) robots.push({ x: d.x_ref[i], y: d.y_ref[i], theta: d.theta_ref[i], color: '#6b7280', ghost: true, label: 'reference pose' });
      robots.push({ x: d.x[i], y: d.y[i], theta: d.theta[i], color: '#1f77b4', label: 'robot' });
    }
    for (const scene of this.scenes) {
      if (typeof scene.scene !== 'function') continue;
      try {
        const extra = scene.scene(d, n, this.run && this.run.scenario) || {};
        paths.push(...(extra.paths || []));
        robots.push(...(extra.robots || []));
      } catch (error) {
        console.warn(`scene ${scene.name}: ${error.message}`);
      }
    }
    for (const panel of this.panels) {
      try {
        panel.update(d, n);
      } catch (error) {
        console.warn(`scene panel: ${error.message}`);
      }
    }
    this.view.setPaths(paths);
    this.view.setRobots(robots);
    this.el.time.textContent = i >= 0 && Number.isFinite(d.t[i]) ? `t = ${formatSeconds(d.t[i])}` : '';
  }

  // A scene hook's chart with a unit in every axis title: a title without "[…]" gets the unit
  // its channels share on that axis (the server's channel table); a title that is the unit
  // alone ("m/s") becomes "value [m/s]".
  withAxisUnits(spec) {
    const fix = (axis, scale) => {
      if (!axis || /\[[^\]]+\]/.test(axis.label || '')) return axis;
      const channels = spec.series.filter((s) => (s.scale === 'right' ? 'right' : 'left') === scale).map((s) => s.channel);
      const unit = sharedUnit(channels, this.units);
      if (!unit) return axis;
      return { ...axis, label: axis.label === unit ? `value [${unit}]` : withUnit(axis.label || 'value', unit) };
    };
    return { ...spec, left: fix(spec.left, 'left'), ...(spec.right ? { right: fix(spec.right, 'right') } : {}) };
  }

  // The meanings of an enumerated channel's codes (channel_meta.values, .flagged), or null.
  codesOf(channel) {
    const entry = this.meta && this.meta[channel];
    return entry && entry.values && typeof entry.values === 'object' && Object.keys(entry.values).length ? { values: entry.values, flagged: Array.isArray(entry.flagged) ? entry.flagged : [] } : null;
  }

  addEvent(frame) {
    this.eventCount += 1;
    if (EVENT_MARKS[frame.kind] && Number.isFinite(frame.t) && this.marks.length < MAX_MARKS) {
      this.marks.push({ t: frame.t, kind: frame.kind });
      for (const entry of this.boxes) entry.chart.setEvents(this.marks);
      this.el.charts.dataset.marks = String(this.marks.length);
    }
    const data = frame.data && typeof frame.data === 'object' ? frame.data : {};
    const summary = frame.kind === 'params_changed' ? JSON.stringify(data.params || data) : JSON.stringify(data);
    const item = element('li', { class: `event event-${frame.kind}` }, [
      element('span', { class: 'event-t', text: Number.isFinite(frame.t) ? `${frame.t.toFixed(2)} s` : '' }),
      element('span', { class: 'event-kind', text: frame.kind || 'event' }),
      element('span', { class: 'event-data mono', text: summary.length > 160 ? `${summary.slice(0, 160)}…` : summary, title: summary }),
    ]);
    this.el.events.prepend(item);
    while (this.el.events.children.length > 200) this.el.events.lastChild.remove();
    this.el.events.dataset.count = String(this.eventCount);
  }

  // A stored run: the scrubber walks the robot along its recorded path.
  enableReplay() {
    const n = this.data.t.length;
    if (n < 2) return;
    this.el.replay.hidden = false;
    this.el.charts.dataset.replay = 'true'; // the stored series is in the charts
    this.el.scrubber.min = '0';
    this.el.scrubber.max = String(n - 1);
    this.el.scrubber.value = String(n - 1);
    this.replayIndex = n - 1;
  }

  showIndex(i) {
    this.replayIndex = i;
    this.view.setHorizon(null);
    this.updateScene(i);
    for (const chart of this.charts) chart.markTime(this.data.t[i]);
  }

  play() {
    const n = this.data.t.length;
    if (n < 2) return;
    if (this.replayIndex === null || this.replayIndex >= n - 1) this.replayIndex = 0;
    this.playing = true;
    this.el.play.textContent = '❚❚';
    const t = this.data.t;
    const speed = Number(this.el.speed.value) || 1;
    let wallStart = performance.now();
    let simStart = t[this.replayIndex];
    const step = (now) => {
      if (!this.playing) return;
      const target = simStart + ((now - wallStart) / 1000) * speed;
      let i = this.replayIndex;
      while (i < n - 1 && t[i + 1] <= target) i++;
      this.el.scrubber.value = String(i);
      this.showIndex(i);
      if (i >= n - 1) {
        this.pause();
        return;
      }
      this.frame = requestAnimationFrame(step);
    };
    this.el.speed.onchange = () => {
      wallStart = performance.now();
      simStart = t[this.replayIndex];
    };
    this.frame = requestAnimationFrame(step);
  }

  pause() {
    this.playing = false;
    if (this.frame) cancelAnimationFrame(this.frame);
    this.frame = null;
    if (this.el.play) this.el.play.textContent = '▶';
  }

  summary(metrics) {
    const p = metrics && metrics.errors && metrics.errors.position_error;
    if (!p) return '';
    return `RMS ‖e_p‖ ${formatNumber(p.rms, 3)} m · max ${formatNumber(p.e_max, 3)} m · final ${formatNumber(p.final, 3)} m`;
  }
}
