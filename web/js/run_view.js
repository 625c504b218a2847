// The view of one run, live or replayed: the top view (reference path, trail, robot, reference
// pose, MPC horizon, and what the scene hooks of web/js/scenes/ add for the plant or controller),
// the charts (tracking errors, inputs, solve time when the run records solve_us, the hooks'
// declared charts, then every other recorded channel grouped by quantity with a picker), the
// event log and, for a stored run, a time scrubber with play/pause. Live frames (hello history,
// samples) and a stored series fill the same arrays, so both go through the same drawing code.

import { TopView } from './canvas_view.js';
import { TimeChart } from './charts.js';
import { element } from './param_form.js';
import { formatNumber, formatSeconds, plottable } from './format.js';
import { chartId, groupChannels, sharedUnit, SHOWN_ELSEWHERE, unitsByName, withUnit } from './channel_groups.js';
import { scenesFor } from './scene_hooks.js';
import './scenes/index.js';

// Channel groups charted when a run opens; the picker shows the rest.
const DEFAULT_GROUPS = 6;

const KEPT = ['t', 'x', 'y', 'theta', 'x_ref', 'y_ref', 'theta_ref', 'x_e', 'y_e', 'theta_e', 'u0', 'u1', 'solve_us'];
const MAX_TRAIL = 200000;

// Units of the inputs by plant (docs/models.md, "Plants"): the unicycle takes [v, ω]; the diffdrive wheel
// torques, or voltages when it models its motors.
function inputSpec(scenario) {
  const plant = (scenario && scenario.plant) || {};
  if (plant.type === 'diffdrive') {
    const motors = plant.params && plant.params.motors;
    const unit = motors ? 'V' : 'N·m';
    const name = motors ? 'voltage' : 'τ';
    return {
      series: [
        { label: `u0 = ${name} right [${unit}]`, scale: 'left' },
        { label: `u1 = ${name} left [${unit}]`, scale: 'left' },
      ],
      left: { label: `${motors ? 'wheel voltage' : 'wheel torque'} [${unit}]` },
    };
  }
  return {
    series: [
      { label: 'u0 = v [m/s]', scale: 'left' },
      { label: 'u1 = ω [rad/s]', scale: 'right' },
    ],
    left: { label: 'v [m/s]', color: '#9467bd' },
    right: { label: 'ω [rad/s]', color: '#ff7f0e' },
  };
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
    this.charts = [];
    this.panels = [];
    this.clear();
  }

  clear() {
    this.pause();
    this.channels = [];
    this.index = {};
    this.data = Object.fromEntries(KEPT.map((k) => [k, []]));
    this.view.clear();
    for (const chart of this.charts) chart.destroy();
    this.charts = [];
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
    const box = (id, title) => {
      const node = element('div', { class: 'chart' }, [element('div', { class: 'chart-title', text: title })]);
      const body = element('div', { class: 'chart-body', id }); // TimeChart publishes data-points here
      node.append(body);
      this.el.charts.append(node);
      return body;
    };
    const has = (name) => name in this.index;
    this.hasReference = has('x_ref') && has('y_ref');
    this.errorChart = null;
    this.inputChart = null;
    this.solveChart = null;
    if (has('x_e') || has('y_e') || has('theta_e')) {
      this.errorChart = new TimeChart(box('chart-errors', 'Tracking errors (robot frame)'), {
        series: [
          { label: 'x_e [m]', scale: 'left', color: '#1f77b4' },
          { label: 'y_e [m]', scale: 'left', color: '#d62728' },
          { label: 'θ_e [rad]', scale: 'right', color: '#2ca02c', dash: [5, 3] },
        ],
        left: { label: 'x_e, y_e [m]' },
        right: { label: 'θ_e [rad]', color: '#2ca02c' },
        group: 'run',
      });
      this.charts.push(this.errorChart);
    }
    if (has('u0') || has('u1')) {
      const spec = inputSpec(run && run.scenario);
      this.inputChart = new TimeChart(box('chart-inputs', 'Control inputs'), {
        ...spec,
        series: spec.series.map((s, i) => ({ ...s, color: ['#9467bd', '#ff7f0e'][i] })),
        group: 'run',
      });
      this.charts.push(this.inputChart);
    }
    if (has('solve_us')) {
      this.solveChart = new TimeChart(box('chart-solve', 'MPC solve time'), {
        series: [{ label: 'solve time [µs]', scale: 'left', color: '#17becf' }],
        left: { label: 'solve time [µs]' },
        group: 'run',
      });
      this.charts.push(this.solveChart);
    }
    for (const name of channels) if (!(name in this.data)) this.data[name] = [];
    this.scenes = scenesFor(run && run.scenario, channels);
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
    const claimed = new Set(SHOWN_ELSEWHERE);
    for (const spec of declared) for (const s of spec.series) claimed.add(s.channel);
    const groups = groupChannels(channels, claimed);
    const make = (key, title, spec, visible) => {
      const body = box(chartId(key), title);
      const node = body.parentElement;
      node.dataset.group = key;
      node.hidden = !visible;
      const chart = new TimeChart(body, { ...spec, group: 'run' });
      const entry = { key, title, chart, node, channels: spec.series.map((s) => s.channel) };
      this.extraCharts.push(entry);
      this.charts.push(chart);
      return entry;
    };
    for (const spec of declared) make(spec.key, spec.title, spec, true);
    groups.forEach((group, i) =>
      make(group.key, group.title, {
        series: group.channels.map((c) => ({ channel: c, label: withUnit(c, this.units[c]), scale: 'left' })),
        left: { label: withUnit(group.key.startsWith('*_') ? group.title : group.key, sharedUnit(group.channels, this.units)) },
      }, i < DEFAULT_GROUPS),
    );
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
    if (this.inputChart) this.inputChart.setData(t, [this.data.u0, this.data.u1]);
    if (this.solveChart) this.solveChart.setData(t, [this.data.solve_us]);
    for (const extra of this.extraCharts) extra.chart.setData(t, extra.channels.map((c) => this.data[c]));
    this.updateScene();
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
    if (this.inputChart) this.inputChart.append(t, [value('u0'), value('u1')]);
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

  addEvent(frame) {
    this.eventCount += 1;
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
