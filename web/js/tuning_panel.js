// Live tuning: a slider (and an exact number box) for each tunable parameter (schema
// "tunable": true) of the running controller; a cascade shows its outer and inner law. A
// change is sent as {"type": "set_params"} through the run's socket (a cascade's changes nest
// under "outer"/"inner") once per adjustment: on release of the pointer, or when the slider has
// been still for COMMIT_IDLE_MS (arrow keys fire a change at every press and while held, which
// would otherwise send dozens). The row shows the server's ack with the simulated time the
// change took effect at ("applied at t = … s"), or its error with the field it names. A run that
// has ended shows the gains in force at its end (its params_changed events over the start). Sliders are logarithmic for positive gains without an upper bound
// (a decade either side of the start value), linear inside a declared range.
// An `external` controller's tunables are not in the catalog: they are the ones its hello
// declares (the run's controller_hello event, handed over by declare()); its changes nest under
// "parameters", as ExternalController::ValidateChanges expects.

import { element, describeRange } from './param_form.js';
import { formatNumber } from './format.js';

const STEPS = 1000;
const COMMIT_IDLE_MS = 300;

// `component` ({type, params}) with a params_changed event's change merged in: a change nests
// under a sub-controller's name (a cascade's "outer"/"inner") as nest() built it.
export function mergeChange(component, change) {
  if (!component || typeof component !== 'object' || !change || typeof change !== 'object') return component;
  const params = { ...(component.params || {}) };
  for (const [key, value] of Object.entries(change)) {
    const sub = params[key];
    if (value && typeof value === 'object' && !Array.isArray(value) && sub && typeof sub === 'object' && sub.type) params[key] = mergeChange(sub, value);
    else params[key] = value;
  }
  return { ...component, params };
}

// The controller in force after the run's params_changed events, and how many there were.
export function finalController(controller, events) {
  const changes = (Array.isArray(events) ? events : []).filter((e) => e && e.kind === 'params_changed' && e.data && e.data.params && typeof e.data.params === 'object');
  changes.sort((a, b) => (a.t || 0) - (b.t || 0));
  return { controller: changes.reduce((c, e) => mergeChange(c, e.data.params), controller), changes: changes.length, lastT: changes.length ? changes[changes.length - 1].t : null };
}

function sliderScale(spec, value) {
  const lo0 = spec.minimum, hi0 = spec.maximum;
  if (Number.isFinite(lo0) && Number.isFinite(hi0) && hi0 > lo0) {
    return { kind: 'linear', lo: lo0, hi: hi0 };
  }
  if (value > 0) {
    let lo = value / 10, hi = value * 10;
    if (Number.isFinite(lo0)) lo = Math.max(lo, lo0 > 0 ? lo0 : lo);
    if (Number.isFinite(hi0)) hi = Math.min(hi, hi0);
    return { kind: 'log', lo, hi };
  }
  // Zero (often "no limit") or negative: a linear span of a unit either side.
  const lo = Number.isFinite(lo0) ? lo0 : value - 1;
  return { kind: 'linear', lo, hi: Number.isFinite(hi0) ? hi0 : Math.max(lo + 1, value + 1) };
}

function toPosition(scale, value) {
  const clamped = Math.min(Math.max(value, scale.lo), scale.hi);
  const fraction = scale.kind === 'log' ? Math.log(clamped / scale.lo) / Math.log(scale.hi / scale.lo) : (clamped - scale.lo) / (scale.hi - scale.lo);
  return Math.round(fraction * STEPS);
}

function fromPosition(scale, position) {
  const fraction = position / STEPS;
  const value = scale.kind === 'log' ? scale.lo * (scale.hi / scale.lo) ** fraction : scale.lo + fraction * (scale.hi - scale.lo);
  return +value.toPrecision(4);
}

// Nests `changes` for a cascade: path ['outer'] + {k1: 2} -> {outer: {k1: 2}}.
function nest(path, changes) {
  return path.reduceRight((inner, key) => ({ [key]: inner }), changes);
}

export class TuningPanel {
  // send(params) -> Promise resolving with the ack frame or rejecting with {code, message, field}
  constructor(container, catalog, send) {
    this.container = container;
    this.catalog = catalog;
    this.send = send;
    this.enabled = false;
    this.declaration = null; // {runId, hello}: the last controller_hello seen
    this.loaded = null; // [controller, live, runId] of the last load(), redone when a hello arrives
    this.showEmpty('Start or open a running run to tune its gains.');
  }

  showEmpty(text) {
    this.container.replaceChildren(element('p', { class: 'muted', text }));
    this.rows = [];
  }

  controllerEntry(type) {
    return (this.catalog.controllers || []).find((c) => c.name === type);
  }

  // The data of run `runId`'s controller_hello event (name, parameters: the declared schema,
  // params: the values in force at the start); the panel is rebuilt with its tunables.
  declare(runId, hello) {
    if (!hello || typeof hello !== 'object' || !Array.isArray(hello.parameters)) return;
    if (this.declaration && this.declaration.runId === runId) return;
    this.declaration = { runId, hello };
    if (this.loaded && this.loaded[2] === runId) this.load(...this.loaded);
  }

  declaredFor(runId) {
    return this.declaration && this.declaration.runId === runId ? this.declaration.hello : null;
  }

  // controller: the run's {type, params}; live: whether changes can be sent now; runId: whose
  // controller_hello (declare()) an external controller's tunables come from; events: the run's
  // events, whose params_changed ones give the gains in force at the end (a run that has ended).
  load(controller, live, runId, events) {
    this.loaded = [controller, live, runId, events];
    this.container.replaceChildren();
    let final = null;
    if (!live && Array.isArray(events)) {
      final = finalController(controller, events);
      controller = final.controller;
    }
    this.rows = [];
    const groups = [];
    let awaitingHello = false;
    const collect = (component, path, title) => {
      if (!component || typeof component !== 'object') return;
      if (component.type === 'external') {
        const hello = this.declaredFor(runId);
        if (!hello) {
          awaitingHello = true;
          return;
        }
        const tunables = hello.parameters.filter((p) => p && p.tunable && (p.kind === 'real' || p.kind === 'integer'));
        const params = hello.params && typeof hello.params === 'object' ? hello.params : {};
        if (tunables.length) groups.push({ title: `${title} (${hello.name || 'external'}${hello.version ? ` ${hello.version}` : ''})`, type: component.type, path: [...path, 'parameters'], params, tunables });
        return;
      }
      const entry = this.controllerEntry(component.type);
      if (!entry) return;
      const params = component.params || {};
      const tunables = entry.parameters.filter((p) => p.tunable && (p.kind === 'real' || p.kind === 'integer' || p.kind === 'real_array'));
      if (tunables.length) groups.push({ title, type: component.type, path, params, tunables });
      for (const spec of entry.parameters) {
        if (spec.kind === 'object' && params[spec.name] && typeof params[spec.name] === 'object' && params[spec.name].type)
          collect(params[spec.name], [...path, spec.name], `${spec.name}: ${params[spec.name].type}`);
      }
    };
    collect(controller, [], controller ? controller.type : '');
    if (!groups.length && awaitingHello) {
      this.showEmpty(live ? 'Waiting for the external controller\'s hello: its declared tunable parameters appear here.' : 'The external controller sent no hello: it declared no parameters.');
      return;
    }
    if (!groups.length) {
      this.showEmpty(controller ? `${controller.type} declares no tunable parameters.` : 'No controller.');
      return;
    }
    if (final && final.changes) {
      this.container.append(element('p', { class: 'muted small tuning-final', id: 'tuning-final', text: `Gains in force at the end: ${final.changes} change${final.changes === 1 ? '' : 's'} during the run, the last at t = ${Number.isFinite(final.lastT) ? final.lastT.toFixed(2) : '?'} s.` }));
    }
    for (const group of groups) {
      const box = element('div', { class: 'tuning-group' }, [element('h3', { text: group.title })]);
      for (const spec of group.tunables) {
        const current = group.params[spec.name] !== undefined ? group.params[spec.name] : spec.default;
        if (spec.kind === 'real_array') {
          const values = Array.isArray(current) ? [...current] : [];
          values.forEach((v, i) => box.append(this.row(spec, group.path, v, { index: i, array: values })));
        } else {
          box.append(this.row(spec, group.path, Number(current)));
        }
      }
      this.container.append(box);
    }
    this.setLive(live);
  }

  setLive(live) {
    this.enabled = live;
    if (this.loaded) this.loaded[1] = live;
    for (const row of this.rows) {
      row.slider.disabled = !live;
      row.number.disabled = !live;
    }
    this.container.classList.toggle('disabled', !live);
  }

  row(spec, path, value, arrayInfo) {
    const name = arrayInfo ? `${spec.name}[${arrayInfo.index}]` : spec.name;
    const scale = sliderScale(spec, Number.isFinite(value) ? value : 0);
    const pointer = ['', 'controller', 'params', ...path.flatMap((p) => (p === 'parameters' ? [p] : [p, 'params'])), spec.name].join('/') + (arrayInfo ? `/${arrayInfo.index}` : '');
    const slider = element('input', { type: 'range', min: 0, max: STEPS, step: 1, 'aria-label': name, 'data-param': [...path, name].join('.'), title: `${spec.description}\n${describeRange(spec)}` });
    slider.value = String(toPosition(scale, value));
    const number = element('input', { type: 'number', step: 'any', class: 'tune-number', 'aria-label': `${name} value` });
    number.value = String(value);
    const status = element('div', { class: 'tune-status' });
    const label = element('label', { class: 'tune-label', title: `${spec.description}\n${describeRange(spec)}` }, [
      element('span', { class: 'name', text: name }),
      element('span', { class: 'unit', text: spec.unit ? `[${spec.unit}]` : '' }),
    ]);
    const rangeText = element('div', { class: 'tune-range', text: `${formatNumber(scale.lo)} … ${formatNumber(scale.hi)}${scale.kind === 'log' ? ' (log)' : ''}` });
    const node = element('div', { class: 'tune-row', 'data-tune-pointer': pointer }, [label, number, slider, rangeText, status]);
    slider.title = `${name}: ${rangeText.textContent}`;
    const row = { spec, slider, number, status, node, accepted: value };
    // A refused value leaves the slider where the controller's value still is.
    row.revert = () => {
      slider.value = String(toPosition(scale, row.accepted));
      if (arrayInfo) arrayInfo.array[arrayInfo.index] = row.accepted;
      sent = row.accepted; // the same value may be tried again
    };
    this.rows.push(row);

    // One change per adjustment: the pointer's release commits, so does COMMIT_IDLE_MS of no
    // movement (keys); nothing is sent when the value is the one last sent.
    let timer = null;
    let sent = value;
    const commitSlider = () => {
      clearTimeout(timer);
      timer = null;
      const v = fromPosition(scale, Number(slider.value));
      if (v === sent) return;
      sent = v;
      commit(v);
    };
    slider.addEventListener('input', () => {
      number.value = String(fromPosition(scale, Number(slider.value)));
      clearTimeout(timer);
      timer = setTimeout(commitSlider, COMMIT_IDLE_MS);
    });
    slider.addEventListener('pointerup', () => setTimeout(commitSlider, 0));
    const commit = (raw) => {
      const v = Number(raw);
      let changes;
      if (arrayInfo) {
        arrayInfo.array[arrayInfo.index] = Number.isFinite(v) ? v : raw;
        changes = { [spec.name]: [...arrayInfo.array] };
      } else {
        changes = { [spec.name]: Number.isFinite(v) ? v : raw };
      }
      this.submit(row, nest(path, changes), Number.isFinite(v) ? v : null);
    };
    slider.addEventListener('change', () => {
      clearTimeout(timer);
      timer = setTimeout(commitSlider, COMMIT_IDLE_MS);
    });
    number.addEventListener('change', () => {
      const v = Number(number.value);
      if (Number.isFinite(v)) slider.value = String(toPosition(scale, v));
      if (Number.isFinite(v)) sent = v;
      commit(number.value);
    });
    return node;
  }

  async submit(row, params, value) {
    row.status.className = 'tune-status pending';
    row.status.textContent = 'sending…';
    row.node.classList.remove('refused');
    try {
      const ack = await this.send(params);
      if (value !== null) row.accepted = value;
      row.status.className = 'tune-status ok';
      row.status.textContent = `✓ applied${ack && Number.isFinite(ack.t) ? ` at t = ${ack.t.toFixed(2)} s` : ''}`;
    } catch (error) {
      const e = error || {};
      row.revert();
      row.status.className = 'tune-status error';
      row.node.classList.add('refused');
      const message = e.message || e.code || 'refused';
      // The server's message often starts with the pointer already.
      const field = e.field && !message.startsWith(e.field) ? `${e.field}: ` : '';
      row.status.textContent = `✗ ${field}${message}`;
      row.status.title = e.hint || '';
    }
  }
}
