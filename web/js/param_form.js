// The scenario form, generated from the catalog's parameter schemas (GET /api/catalog): plant,
// reference, controller (a cascade shows its outer and inner law, each with its own schema),
// disturbances, and the scenario's own settings. Each input carries the JSON Pointer of the
// value it edits (data-pointer), so that the server's validation issues land on their field.
// Units are shown beside each input; description, range and default form its tooltip.

import { formatNumber } from './format.js';

// The scenario's top-level settings are not in the catalog (they belong to the scenario
// format, sim/scenario.cc); declared here in the catalog's shape so one renderer serves all.
const SIMULATION_FIELDS = [
  { name: 'duration', kind: 'real', default: 30, minimum: 0, exclusive_minimum: true, maximum: 86400, unit: 's', description: 'simulated time' },
  { name: 'dt', kind: 'real', default: 0.001, minimum: 1e-6, maximum: 0.1, unit: 's', description: 'integration step' },
  { name: 'seed', kind: 'integer', default: 1, minimum: 0, unit: '', description: 'random seed (noise, random disturbances); same seed, same run' },
  { name: 'realtime_factor', kind: 'real', default: 0, minimum: 0, maximum: 1000, unit: '×', description: 'pacing: simulated seconds per wall-clock second; 0 = as fast as possible (1 or 2 to watch a run live)' },
];
const NOISE_FIELDS = [
  { name: 'position_std', kind: 'real', default: 0, minimum: 0, unit: 'm', description: 'standard deviation of the measured position' },
  { name: 'heading_std', kind: 'real', default: 0, minimum: 0, unit: 'rad', description: 'standard deviation of the measured heading' },
  { name: 'velocity_std', kind: 'real', default: 0, minimum: 0, unit: 'm/s, rad/s', description: 'standard deviation of measured velocities (dynamic plants)' },
];
const RECORD_FIELDS = [
  { name: 'rate', kind: 'real', default: 0, minimum: 0, unit: 'Hz', description: 'stored sample rate; 0 = one sample per control tick' },
];

function element(tag, attributes = {}, children = []) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (value === undefined || value === null || value === false) continue;
    if (key === 'class') node.className = value;
    else if (key === 'text') node.textContent = value;
    else node.setAttribute(key, value === true ? '' : String(value));
  }
  for (const child of children) if (child) node.append(child);
  return node;
}

export { element };

// An issue (docs/research-api.md "Errors": {pointer, rule, got, message}) without its pointer:
// "must be > 0, got -2".
export function issueRule(issue) {
  return issue.got === null ? issue.rule : `${issue.rule}, got ${issue.got}`;
}

// "range (0, 10] · default 1.2" for tooltips and the tuning panel.
export function describeRange(spec) {
  const parts = [];
  if (spec.minimum !== undefined || spec.maximum !== undefined) {
    const lo = spec.minimum !== undefined ? `${spec.exclusive_minimum ? '(' : '['}${formatNumber(spec.minimum)}` : '(−∞';
    const hi = spec.maximum !== undefined ? `${formatNumber(spec.maximum)}${spec.exclusive_maximum ? ')' : ']'}` : '∞)';
    parts.push(`range ${lo}, ${hi}`);
  }
  if (spec.choices) parts.push(`one of ${spec.choices.join(', ')}`);
  if (spec.length) parts.push(`${spec.length} values`);
  if (spec.default !== undefined && spec.default !== null) parts.push(`default ${JSON.stringify(spec.default)}`);
  else parts.push('required');
  if (spec.tunable) parts.push('tunable while running');
  return parts.join(' · ');
}

function tooltip(spec) {
  return `${spec.name}${spec.unit ? ` [${spec.unit}]` : ''}: ${spec.description || ''}\n${describeRange(spec)}`;
}

function isComponent(value) {
  return value && typeof value === 'object' && !Array.isArray(value) && typeof value.type === 'string';
}

// Reads a number input: a number when it parses, the raw text otherwise (the server then names
// the field and the rule), undefined when empty (the default applies). The inputs are text
// inputs (inputmode decimal), not type=number: a number input hides what was typed (Chromium
// gives "" or drops the comma, so `1,5` became 15 or the default without a word, issue 12).
function readNumber(input) {
  const text = input.value.trim();
  if (text === '') return undefined;
  const value = Number(text);
  return Number.isFinite(value) ? value : text;
}

// What is wrong with a number input's text, or '' (checked as one types and before a start).
export function numberProblem(text, integer = false) {
  const trimmed = text.trim();
  if (trimmed === '') return '';
  if (/^[+-]?(\d+,\d*|\d*,\d+)$/.test(trimmed)) return `decimal comma: write ${trimmed.replace(',', '.')} (with a point), got ${trimmed}`;
  const value = Number(trimmed);
  if (!Number.isFinite(value) || !/^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/.test(trimmed)) return `must be a number, got ${trimmed}`;
  if (integer && !Number.isInteger(value)) return `must be an integer, got ${trimmed}`;
  return '';
}

// Shows (or clears) a number input's problem beside it, as the server's issues are shown.
function markNumber(input) {
  const problem = numberProblem(input.value, input.dataset.integer === 'true');
  const row = input.closest('.field') || input.parentElement;
  for (const old of row.querySelectorAll('.issue.local')) old.remove();
  input.classList.toggle('invalid', Boolean(problem));
  if (problem) row.append(element('div', { class: 'issue local', text: problem, title: input.dataset.pointer || '' }));
  return problem;
}

// One field. Returns {node, read()} where read() gives the value or undefined (= leave out).
function renderField(spec, value, pointer, onChange) {
  const current = value !== undefined ? value : spec.default;
  const id = `f${pointer.replace(/[^a-zA-Z0-9]/g, '_')}`;
  const label = element('label', { for: id, title: tooltip(spec) }, [
    element('span', { class: 'name', text: spec.name }),
    spec.tunable ? element('span', { class: 'tunable-mark', title: 'tunable while running', text: '⟳' }) : null,
  ]);
  const unit = element('span', { class: 'unit', text: spec.unit || '' });
  let control;
  let read;
  const numberAttributes = (s) => ({
    type: 'text',
    inputmode: 'decimal',
    'data-number': 'true',
    'data-integer': s.kind === 'integer' ? 'true' : undefined,
    'data-min': s.minimum !== undefined && !s.exclusive_minimum ? s.minimum : undefined,
    'data-max': s.maximum !== undefined && !s.exclusive_maximum ? s.maximum : undefined,
  });
  switch (spec.kind) {
    case 'real':
    case 'integer': {
      control = element('input', { id, ...numberAttributes(spec), 'data-pointer': pointer, title: tooltip(spec) });
      control.addEventListener('input', () => markNumber(control));
      control.value = current === undefined || current === null ? '' : String(current);
      read = () => readNumber(control);
      break;
    }
    case 'boolean': {
      control = element('input', { id, type: 'checkbox', 'data-pointer': pointer, title: tooltip(spec) });
      control.checked = Boolean(current);
      read = () => control.checked;
      break;
    }
    case 'choice': {
      control = element('select', { id, 'data-pointer': pointer, title: tooltip(spec) });
      for (const choice of spec.choices || []) control.append(element('option', { value: choice, text: choice }));
      control.value = current ?? '';
      read = () => control.value;
      break;
    }
    case 'string': {
      control = element('input', { id, type: 'text', 'data-pointer': pointer, title: tooltip(spec) });
      control.value = current ?? '';
      read = () => control.value;
      break;
    }
    case 'real_array': {
      const values = Array.isArray(current) ? current : [];
      if (spec.length > 0) {
        control = element('span', { class: 'array', 'data-pointer': pointer });
        const inputs = [];
        for (let i = 0; i < spec.length; i++) {
          const input = element('input', { ...numberAttributes(spec), 'data-pointer': `${pointer}/${i}`, title: `${tooltip(spec)}\nelement ${i}`, id: i === 0 ? id : undefined });
          input.addEventListener('input', () => markNumber(input));
          input.value = values[i] === undefined ? '' : String(values[i]);
          inputs.push(input);
          control.append(input);
        }
        read = () => {
          const out = inputs.map(readNumber);
          return out.every((v) => v === undefined) ? undefined : out;
        };
      } else {
        control = element('input', { id, type: 'text', 'data-pointer': pointer, title: `${tooltip(spec)}\ncomma-separated numbers`, placeholder: 'a, b, c' });
        control.value = values.join(', ');
        read = () => {
          const text = control.value.trim();
          if (!text) return spec.default === null ? [] : undefined;
          return text.split(',').map((part) => {
            const v = Number(part.trim());
            return Number.isFinite(v) && part.trim() !== '' ? v : part.trim();
          });
        };
      }
      break;
    }
    default: {
      // table, object and anything new: edited as JSON.
      control = element('textarea', { id, rows: 3, 'data-pointer': pointer, title: `${tooltip(spec)}\nJSON`, spellcheck: 'false' });
      control.value = current === undefined || current === null ? '' : JSON.stringify(current);
      read = () => {
        const text = control.value.trim();
        if (!text) return undefined;
        try {
          return JSON.parse(text);
        } catch {
          return text; // the server reports it with the field
        }
      };
    }
  }
  control.addEventListener('change', onChange);
  const row = element('div', { class: `field kind-${spec.kind}` }, [label, control, unit]);
  return { node: row, read };
}

// A component {type, params}: a type selector (from the catalog list) and its parameters.
// `kind` names the catalog list: plants, references, controllers, disturbances.
class ComponentForm {
  constructor(catalog, kind, value, pointer, { title, onChange, removable, onRemove, fixedType } = {}) {
    this.catalog = catalog;
    this.kind = kind;
    this.pointer = pointer;
    this.onChange = onChange || (() => {});
    this.node = element('fieldset', { class: `component component-${kind}`, 'data-pointer': pointer });
    const legend = element('legend', {}, [element('span', { text: title })]);
    this.typeSelect = element('select', { class: 'type-select', 'data-pointer': `${pointer}/type`, title: `${title}: type` });
    for (const entry of catalog[kind] || []) this.typeSelect.append(element('option', { value: entry.name, text: entry.name, title: entry.description }));
    if (fixedType) this.typeSelect.disabled = true;
    legend.append(this.typeSelect);
    if (removable) {
      const remove = element('button', { type: 'button', class: 'link remove', title: 'remove this disturbance', text: '✕' });
      remove.addEventListener('click', () => onRemove && onRemove());
      legend.append(remove);
    }
    this.node.append(legend);
    this.description = element('p', { class: 'component-description' });
    this.body = element('div', { class: 'fields' });
    this.node.append(this.description, this.body);
    this.typeSelect.addEventListener('change', () => {
      this.render({ type: this.typeSelect.value, params: {} });
      this.onChange();
    });
    this.render(value);
  }

  entry(type) {
    return (this.catalog[this.kind] || []).find((e) => e.name === type);
  }

  render(value) {
    const type = value && value.type;
    const entry = this.entry(type);
    if (type && !entry) {
      // A preset naming something this server does not know: keep it visible, let the server say so.
      this.typeSelect.append(element('option', { value: type, text: `${type} (unknown)` }));
    }
    this.typeSelect.value = type || '';
    this.type = type;
    this.description.textContent = entry ? entry.description : '';
    this.description.title = entry ? entry.description : '';
    this.body.replaceChildren();
    this.readers = [];
    const params = (value && value.params) || {};
    const specs = entry ? entry.parameters : [];
    for (const spec of specs) {
      const pointer = `${this.pointer}/params/${spec.name}`;
      const given = params[spec.name];
      if (spec.kind === 'object' && !Array.isArray(given) && !Array.isArray(spec.default) && (isComponent(given) || isComponent(spec.default) || this.kind === 'controllers')) {
        // (An array-valued object parameter, e.g. a list of disturbance specs, is edited as JSON.)
        // A nested law (a cascade's outer/inner).
        const nested = new ComponentForm(this.catalog, 'controllers', isComponent(given) ? given : isComponent(spec.default) ? spec.default : { type: this.defaultNested(spec.name), params: {} }, pointer, {
          title: `${spec.name}`,
          onChange: this.onChange,
        });
        nested.node.title = tooltip(spec);
        this.body.append(nested.node);
        this.readers.push([spec.name, () => nested.value()]);
        this.nested = this.nested || {};
        this.nested[spec.name] = nested;
      } else {
        const field = renderField(spec, given, pointer, this.onChange);
        this.body.append(field.node);
        this.readers.push([spec.name, field.read]);
      }
    }
    // Parameters the preset sets that the schema does not know: kept, so the server can say so.
    this.unknown = {};
    for (const [name, v] of Object.entries(params)) if (!specs.some((s) => s.name === name) && entry) this.unknown[name] = v;
    if (!entry && value && value.params) this.unknown = { ...value.params };
  }

  defaultNested(name) {
    const names = (this.catalog.controllers || []).map((c) => c.name);
    if (name === 'inner') return names.find((n) => n.includes('torque')) || names[0];
    return names.find((n) => n === 'kanayama') || names[0];
  }

  value() {
    const params = { ...this.unknown };
    for (const [name, read] of this.readers) {
      const v = read();
      if (v !== undefined) params[name] = v;
    }
    return { type: this.typeSelect.value, params };
  }
}

export class ScenarioForm {
  constructor(container, catalog, { onChange } = {}) {
    this.container = container;
    this.catalog = catalog;
    this.onChange = onChange || (() => {});
  }

  // Renders the form for a scenario (a preset's JSON).
  load(scenario) {
    this.base = scenario;
    const change = () => this.onChange();
    this.container.replaceChildren();
    this.plant = new ComponentForm(this.catalog, 'plants', scenario.plant, '/plant', { title: 'Plant', onChange: change });
    this.reference = new ComponentForm(this.catalog, 'references', scenario.reference, '/reference', { title: 'Reference', onChange: change });
    this.controller = new ComponentForm(this.catalog, 'controllers', scenario.controller, '/controller', { title: 'Controller', onChange: change });
    this.container.append(this.plant.node, this.reference.node, this.controller.node);

    this.disturbanceBox = element('div', { class: 'disturbances' });
    const addDisturbance = element('button', { type: 'button', class: 'link', text: '+ disturbance', title: 'add a disturbance' });
    addDisturbance.addEventListener('click', () => {
      const first = (this.catalog.disturbances || [])[0];
      if (first) this.addDisturbance({ type: first.name, params: {} });
      change();
    });
    this.disturbances = [];
    for (const d of scenario.disturbances || []) this.addDisturbance(d);
    this.container.append(this.disturbanceBox, addDisturbance);

    const simulation = element('fieldset', { class: 'component component-simulation' }, [element('legend', { text: 'Simulation' })]);
    const simFields = element('div', { class: 'fields' });
    simulation.append(simFields);
    this.simulationReaders = [];
    for (const spec of SIMULATION_FIELDS) {
      const field = renderField(spec, scenario[spec.name], `/${spec.name}`, change);
      simFields.append(field.node);
      this.simulationReaders.push([spec.name, field.read]);
    }
    for (const spec of RECORD_FIELDS) {
      const field = renderField({ ...spec, name: `record.${spec.name}` }, (scenario.record || {})[spec.name], `/record/${spec.name}`, change);
      simFields.append(field.node);
      this.recordReaders = [[spec.name, field.read]];
    }
    this.noiseReaders = [];
    for (const spec of NOISE_FIELDS) {
      const field = renderField({ ...spec, name: spec.name.replace('_std', ' σ') }, (scenario.sensor_noise || {})[spec.name], `/sensor_noise/${spec.name}`, change);
      simFields.append(field.node);
      this.noiseReaders.push([spec.name, field.read]);
    }
    this.container.append(simulation);
    this.clearIssues();
  }

  addDisturbance(value) {
    const index = this.disturbances.length;
    const form = new ComponentForm(this.catalog, 'disturbances', value, `/disturbances/${index}`, {
      title: `Disturbance ${index + 1}`,
      onChange: () => this.onChange(),
      removable: true,
      onRemove: () => {
        this.disturbances = this.disturbances.filter((d) => d !== form);
        form.node.remove();
        this.onChange();
      },
    });
    this.disturbances.push(form);
    this.disturbanceBox.append(form.node);
  }

  // The edited scenario, ready for POST /api/runs.
  value() {
    const out = {
      name: this.base.name,
      description: this.base.description,
      plant: this.plant.value(),
      reference: this.reference.value(),
      controller: this.controller.value(),
      disturbances: this.disturbances.map((d) => d.value()),
      sensor_noise: {},
      record: { ...(this.base.record || {}) },
    };
    for (const [name, read] of this.simulationReaders) {
      const v = read();
      if (v !== undefined) out[name] = v;
    }
    for (const [name, read] of this.recordReaders) {
      const v = read();
      if (v !== undefined) out.record[name] = v;
    }
    for (const [name, read] of this.noiseReaders) {
      const v = read();
      if (v !== undefined) out.sensor_noise[name] = v;
    }
    if (out.description === undefined) delete out.description;
    if (out.name === undefined) delete out.name;
    return out;
  }

  // The number fields whose text is not a number (a decimal comma, a typo), marked beside each
  // field; as the server's issues: [{pointer, rule, got}]. A start is refused while any is left.
  localIssues() {
    const issues = [];
    for (const input of this.container.querySelectorAll('input[data-number]')) {
      const problem = markNumber(input);
      if (problem) issues.push({ pointer: input.dataset.pointer, rule: problem, got: null, message: `${input.dataset.pointer}: ${problem}` });
    }
    return issues;
  }

  clearIssues() {
    for (const node of this.container.querySelectorAll('.invalid')) node.classList.remove('invalid');
    for (const node of this.container.querySelectorAll('.issue')) node.remove();
  }

  // Marks the inputs the server's issues point at (the longest data-pointer that is a prefix
  // of the issue's pointer) and returns the issues that matched no input.
  showIssues(issues) {
    this.clearIssues();
    const targets = [...this.container.querySelectorAll('[data-pointer]')];
    const unmatched = [];
    for (const issue of issues) {
      const pointer = issue.pointer;
      let best = null;
      for (const node of targets) {
        const p = node.dataset.pointer;
        if ((pointer === p || pointer.startsWith(`${p}/`)) && (!best || p.length > best.dataset.pointer.length)) best = node;
      }
      if (!best) {
        unmatched.push(issue);
        continue;
      }
      best.classList.add('invalid');
      const row = best.closest('.field') || best.closest('fieldset') || best.parentElement;
      // Beside the field the pointer is redundant: the rule and the value given.
      row.append(element('div', { class: 'issue', text: issueRule(issue), title: pointer }));
      if (!this.container.querySelector('.issue.scrolled')) {
        row.scrollIntoView({ block: 'nearest' });
        row.lastChild.classList.add('scrolled');
      }
    }
    return unmatched;
  }
}
