// The sweep and tuning forms of the Sweeps & tuning tab, built from the catalog: a base preset,
// fields picked from its numeric leaves (study_fields.js), ranges, scale, mode, seeds; for a
// tuning the objective metric, its direction and the budget. The form edits a JSON document
// (POST /api/batches or /api/tunings, docs/research-api.md) that stays visible and editable in
// a textarea: a form edit rewrites the text, a valid text edit redraws the form, and keys the
// form has no control for are kept as they are.

import { api } from './api.js';
import { element } from './param_form.js';
import { numericFields, fieldByPointer, defaultRange } from './study_fields.js';
import { metricUnit } from './study_stats.js';

// Objective metrics offered in the picker (any metric pointer may be typed).
export const METRIC_CHOICES = [
  '/errors/position_error/itae', '/errors/position_error/iae', '/errors/position_error/rms', '/errors/position_error/e_max',
  '/errors/position_error/final', '/errors/position_error/settling_time', '/errors/theta_e/rms', '/errors/x_e/rms', '/errors/y_e/rms',
  '/effort', '/chattering_l2',
];
const ALGORITHMS = ['bobyqa', 'cobyla', 'neldermead', 'sbplx', 'direct', 'direct_l', 'crs2'];

// "0.5, 1, 2" -> [0.5, 1, 2]; a token that is not a number (e.g. a decimal comma "1,5" split in
// two is still two numbers, so "1;5" or letters) is reported rather than dropped.
export function parseValueList(text) {
  const tokens = String(text).split(/[\s,]+/).filter(Boolean);
  const values = tokens.map(Number);
  const bad = tokens.filter((t, i) => !Number.isFinite(values[i]));
  return bad.length ? { error: `not a number: ${bad.join(' ')}` } : { values };
}

function numberOrUndefined(input) {
  const text = input.value.trim();
  if (text === '') return undefined;
  const n = Number(text);
  return Number.isFinite(n) ? n : undefined;
}

function labelled(text, control, title = '') {
  return element('label', { class: 'study-field', title }, [element('span', { class: 'muted small', text }), control]);
}

function input(attrs, value) {
  const node = element('input', { type: 'number', step: 'any', ...attrs });
  node.value = value === undefined || value === null ? '' : String(value);
  return node;
}

function select(attrs, options, value) {
  const node = element('select', attrs);
  for (const o of options) node.append(element('option', typeof o === 'string' ? { value: o, text: o } : o));
  if (value !== undefined) node.value = String(value);
  return node;
}

export class StudyForm {
  // kind: 'batch' | 'tuning'; textarea: the JSON view (#batch-json, #tuning-json).
  constructor(kind, { catalog, textarea, example, onError }) {
    this.kind = kind;
    this.catalog = catalog || {};
    this.textarea = textarea;
    this.onError = onError || (() => {});
    this.prefix = kind === 'batch' ? 'sf' : 'tf';
    this.node = element('div', { class: 'study-form', id: `${this.prefix}-form` });
    this.note = element('p', { class: 'muted small', id: `${this.prefix}-json-note` });
    this.presets = [];
    this.fields = [];
    this.fieldsFor = null;
    this.doc = example;
    textarea.addEventListener('input', () => this.readText());
    this.writeText();
  }

  setCatalog(catalog, presets) {
    this.catalog = catalog || {};
    this.presets = presets || [];
    return this.loadFields().then(() => this.render());
  }

  // Replaces the document (the "sweep this field" prefill, a reopened study's spec).
  async setDocument(doc) {
    this.doc = doc;
    this.writeText();
    await this.loadFields();
    this.render();
  }

  document() {
    return this.doc;
  }

  readText() {
    try {
      const parsed = JSON.parse(this.textarea.value);
      if (!parsed || typeof parsed !== 'object' || Array.isArray(parsed)) throw new Error('the document is an object {...}');
      this.doc = parsed;
      this.note.textContent = '';
      this.loadFields().then(() => this.render());
    } catch (error) {
      this.note.textContent = `JSON not valid yet (the form keeps the last valid document): ${error.message}`;
    }
  }

  writeText() {
    this.textarea.value = JSON.stringify(this.doc, null, 2);
    this.note.textContent = '';
  }

  changed() {
    this.writeText();
  }

  base() {
    if (!this.doc.base || typeof this.doc.base !== 'object') this.doc.base = { preset: 'kanayama-circle' };
    return this.doc.base;
  }

  overrides() {
    const base = this.base();
    if (!base.overrides || typeof base.overrides !== 'object') base.overrides = {};
    return base.overrides;
  }

  async loadFields() {
    const preset = this.base().preset;
    if (!preset && this.base().scenario) {
      this.fields = numericFields(this.base().scenario, this.catalog);
      this.fieldsFor = null;
      return;
    }
    if (!preset || preset === this.fieldsFor) return;
    try {
      const scenario = await api.preset(preset);
      this.fields = numericFields(scenario, this.catalog);
      this.fieldsFor = preset;
    } catch (error) {
      this.fields = [];
      this.fieldsFor = null;
      this.onError(error);
    }
  }

  fieldOptions(current) {
    const options = this.fields.map((f) => ({ value: f.pointer, text: `${f.label}${f.unit ? ` [${f.unit}]` : ''}${f.absent ? ' (default)' : ''}` }));
    if (current && !this.fields.some((f) => f.pointer === current)) options.unshift({ value: current, text: current });
    return options;
  }

  // A field the preset does not set gets its catalog default as a base override, so the
  // batch's pointer names a value of the base scenario.
  pickField(pointer) {
    const field = fieldByPointer(this.fields, pointer);
    if (field && field.absent && !(pointer in this.overrides())) this.overrides()[pointer] = field.value;
    return field;
  }

  render() {
    const id = (name) => `${this.prefix}-${name}`;
    const base = this.base();
    const presetNames = this.presets.map((p) => p.name);
    if (base.preset && !presetNames.includes(base.preset)) presetNames.unshift(base.preset);
    const preset = select({ id: id('preset'), 'aria-label': 'base preset' }, presetNames, base.preset);
    preset.addEventListener('change', async () => {
      base.preset = preset.value;
      delete base.scenario;
      this.changed();
      await this.loadFields();
      this.render();
    });
    const name = element('input', { type: 'text', id: id('name'), maxlength: 200 });
    name.value = this.doc.name || '';
    name.addEventListener('input', () => {
      if (name.value) this.doc.name = name.value;
      else delete this.doc.name;
      this.changed();
    });
    const duration = input({ id: id('duration'), min: 0, 'aria-label': 'duration override' }, this.overrides()['/duration']);
    duration.addEventListener('input', () => {
      const v = numberOrUndefined(duration);
      if (v === undefined) delete this.overrides()['/duration'];
      else this.overrides()['/duration'] = v;
      this.changed();
    });
    const head = element('div', { class: 'study-form-row' }, [
      labelled('name', name),
      labelled('base preset', preset),
      labelled('duration [s] (blank: preset’s)', duration),
    ]);
    const body = this.kind === 'batch' ? this.renderBatch(id) : this.renderTuning(id);
    this.node.replaceChildren(head, ...body, this.note);
  }

  // --- batch ---------------------------------------------------------------------------------

  renderBatch(id) {
    const doc = this.doc;
    if (!Array.isArray(doc.parameters)) doc.parameters = doc.points ? [] : [];
    const mode = select({ id: id('mode'), 'aria-label': 'sampling mode' }, ['grid', 'random', 'lhs', ...(doc.mode === 'list' ? ['list'] : [])], doc.mode || 'grid');
    mode.addEventListener('change', () => {
      doc.mode = mode.value;
      if (doc.mode !== 'grid' && doc.samples === undefined) doc.samples = 10;
      // Random and Latin-hypercube sampling draw from a range: a list becomes its span, and
      // steps (a grid's) go; a grid needs steps on every range.
      for (const p of doc.parameters) {
        if (doc.mode === 'grid') {
          delete doc.samples; // the server refuses samples on a grid
          if (!Array.isArray(p.values) && p.steps === undefined) p.steps = 3;
        } else {
          if (Array.isArray(p.values)) {
            const finite = p.values.filter(Number.isFinite);
            Object.assign(p, finite.length ? { min: Math.min(...finite), max: Math.max(...finite) } : { min: 0, max: 1 });
            delete p.values;
          }
          delete p.steps;
        }
      }
      this.changed();
      this.render();
    });
    const sampled = doc.mode === 'random' || doc.mode === 'lhs';
    const samples = input({ id: id('samples'), min: 1, step: 1, 'aria-label': 'samples' }, doc.samples);
    samples.addEventListener('input', () => this.setNumber(doc, 'samples', samples));
    const seed = input({ id: id('seed'), min: 0, step: 1, 'aria-label': 'sampling seed' }, doc.seed);
    seed.addEventListener('input', () => this.setNumber(doc, 'seed', seed));
    const seeds = doc.seeds && !Array.isArray(doc.seeds) && typeof doc.seeds === 'object' ? doc.seeds : null;
    const seedsFirst = input({ id: id('seeds-first'), min: 0, step: 1, 'aria-label': 'first seed' }, seeds ? seeds.first : Array.isArray(doc.seeds) ? '' : '');
    const seedsCount = input({ id: id('seeds-count'), min: 1, step: 1, 'aria-label': 'seeds per point' }, seeds ? seeds.count : Array.isArray(doc.seeds) ? doc.seeds.length : '');
    const writeSeeds = () => {
      const count = numberOrUndefined(seedsCount);
      if (!count) delete doc.seeds;
      else doc.seeds = { first: numberOrUndefined(seedsFirst) ?? 1, count };
      this.changed();
    };
    seedsFirst.addEventListener('input', writeSeeds);
    seedsCount.addEventListener('input', writeSeeds);
    const rows = doc.parameters.map((p, i) => this.parameterRow(p, i, doc.mode || 'grid'));
    const add = element('button', { type: 'button', class: 'small-button', id: id('add-param'), text: '+ field' });
    add.addEventListener('click', () => {
      const used = new Set(doc.parameters.map((p) => p.pointer));
      const field = this.fields.find((f) => !used.has(f.pointer)) || this.fields[0];
      if (!field) return;
      this.pickField(field.pointer);
      doc.parameters.push({ pointer: field.pointer, ...defaultRange(field), ...(doc.mode === 'grid' || !doc.mode ? { steps: 3 } : {}) });
      this.changed();
      this.render();
    });
    const members = this.memberCount();
    return [
      element('div', { class: 'study-form-row' }, [
        labelled('mode', mode, 'grid: every combination; random: uniform samples; lhs: Latin hypercube'),
        sampled ? labelled('samples', samples) : null,
        sampled ? labelled('sampling seed', seed) : null,
        labelled('first seed', seedsFirst, 'Monte Carlo replicates: every point runs once per seed (sets /seed)'),
        labelled('seeds per point', seedsCount),
      ]),
      element('div', { class: 'study-params', id: id('params') }, rows),
      element('div', { class: 'study-form-row' }, [add, element('span', { class: 'muted small', id: id('members'), text: members ? `${members} runs` : doc.mode === 'list' ? 'explicit points (edit them in the JSON)' : '' })]),
    ];
  }

  memberCount() {
    const doc = this.doc;
    const seeds = Array.isArray(doc.seeds) ? doc.seeds.length : doc.seeds && doc.seeds.count ? doc.seeds.count : 1;
    if (doc.mode === 'random' || doc.mode === 'lhs') return (doc.samples || 0) * seeds;
    if (doc.mode === 'list') return 0;
    return (doc.parameters || []).reduce((n, p) => n * (Array.isArray(p.values) ? p.values.length : p.steps || 0), 1) * seeds;
  }

  setNumber(target, key, node) {
    const v = numberOrUndefined(node);
    if (v === undefined) delete target[key];
    else target[key] = v;
    this.changed();
  }

  parameterRow(parameter, index, mode) {
    const doc = this.doc;
    const listed = Array.isArray(parameter.values);
    const field = select({ class: 'sf-field', 'aria-label': `field ${index + 1}` }, this.fieldOptions(parameter.pointer), parameter.pointer);
    field.addEventListener('change', () => {
      const picked = this.pickField(field.value);
      parameter.pointer = field.value;
      if (picked && !listed) Object.assign(parameter, defaultRange(picked));
      this.changed();
      this.render();
    });
    const how = select({ class: 'sf-how', 'aria-label': 'range or list' }, mode === 'grid' ? ['range', 'values'] : ['range'], listed ? 'values' : 'range');
    how.addEventListener('change', () => {
      if (how.value === 'values') {
        const { min = 0, max = 1 } = parameter;
        parameter.values = [min, max];
        for (const k of ['min', 'max', 'steps', 'scale']) delete parameter[k];
      } else {
        const range = defaultRange(fieldByPointer(this.fields, parameter.pointer));
        delete parameter.values;
        Object.assign(parameter, range, mode === 'grid' ? { steps: 3 } : {});
      }
      this.changed();
      this.render();
    });
    const remove = element('button', { type: 'button', class: 'link sf-remove', text: '✕', title: 'remove this field' });
    remove.addEventListener('click', () => {
      doc.parameters.splice(index, 1);
      this.changed();
      this.render();
    });
    const unit = (fieldByPointer(this.fields, parameter.pointer) || {}).unit || '';
    const cells = [labelled('field', field), labelled('as', how)];
    if (listed) {
      const values = element('input', { type: 'text', class: 'sf-values', 'aria-label': 'values', placeholder: '0.5, 1, 2' });
      values.value = parameter.values.join(', ');
      const error = element('span', { class: 'error-text small' });
      values.addEventListener('input', () => {
        const parsed = parseValueList(values.value);
        error.textContent = parsed.error || '';
        if (!parsed.error) {
          parameter.values = parsed.values;
          this.changed();
        }
      });
      cells.push(labelled(`values${unit ? ` [${unit}]` : ''}`, values), error);
    } else {
      const min = input({ class: 'sf-min', 'aria-label': 'min' }, parameter.min);
      const max = input({ class: 'sf-max', 'aria-label': 'max' }, parameter.max);
      min.addEventListener('input', () => this.setNumber(parameter, 'min', min));
      max.addEventListener('input', () => this.setNumber(parameter, 'max', max));
      cells.push(labelled(`min${unit ? ` [${unit}]` : ''}`, min), labelled(`max${unit ? ` [${unit}]` : ''}`, max));
      if (mode === 'grid') {
        const steps = input({ class: 'sf-steps', min: 1, step: 1, 'aria-label': 'steps' }, parameter.steps);
        steps.addEventListener('input', () => this.setNumber(parameter, 'steps', steps));
        cells.push(labelled('steps', steps));
      }
      const scale = select({ class: 'sf-scale', 'aria-label': 'scale' }, ['linear', 'log'], parameter.scale || 'linear');
      scale.addEventListener('change', () => {
        if (scale.value === 'linear') delete parameter.scale;
        else parameter.scale = scale.value;
        this.changed();
      });
      cells.push(labelled('scale', scale));
    }
    cells.push(remove);
    return element('div', { class: 'study-form-row sf-param', 'data-field': parameter.pointer }, cells);
  }

  // --- tuning --------------------------------------------------------------------------------

  renderTuning(id) {
    const doc = this.doc;
    if (!Array.isArray(doc.gains)) doc.gains = [];
    if (!doc.objective || typeof doc.objective !== 'object') doc.objective = { terms: [{ metric: METRIC_CHOICES[0], weight: 1 }] };
    if (!Array.isArray(doc.objective.terms) || !doc.objective.terms.length) doc.objective.terms = [{ metric: METRIC_CHOICES[0], weight: 1 }];
    const term = doc.objective.terms[0];
    const rows = doc.gains.map((g, i) => this.gainRow(g, i));
    const add = element('button', { type: 'button', class: 'small-button', id: id('add-gain'), text: '+ gain' });
    add.addEventListener('click', () => {
      const used = new Set(doc.gains.map((g) => g.pointer));
      const field = this.fields.find((f) => !used.has(f.pointer) && f.pointer.startsWith('/controller/')) || this.fields.find((f) => !used.has(f.pointer));
      if (!field) return;
      this.pickField(field.pointer);
      doc.gains.push({ pointer: field.pointer, ...defaultRange(field) });
      this.changed();
      this.render();
    });
    const listId = id('metrics');
    const datalist = element('datalist', { id: listId }, METRIC_CHOICES.map((m) => element('option', { value: m })));
    const metric = element('input', { type: 'text', id: id('metric'), list: listId, 'aria-label': 'objective metric', size: 30 });
    metric.value = term.metric || '';
    metric.addEventListener('input', () => {
      term.metric = metric.value.trim();
      this.changed();
    });
    const weight = Number.isFinite(term.weight) ? term.weight : 1;
    const direction = select({ id: id('direction'), 'aria-label': 'direction' }, [{ value: 'minimize', text: 'minimise' }, { value: 'maximize', text: 'maximise' }], weight < 0 ? 'maximize' : 'minimize');
    const magnitude = input({ id: id('weight'), min: 0, 'aria-label': 'weight' }, Math.abs(weight));
    // The server always minimises Σ weight · metric: maximising a metric is a negative weight.
    const writeTerm = () => {
      const w = numberOrUndefined(magnitude) ?? 1;
      term.weight = direction.value === 'maximize' ? -Math.abs(w) : Math.abs(w);
      this.changed();
    };
    direction.addEventListener('change', writeTerm);
    magnitude.addEventListener('input', writeTerm);
    const seeds = element('input', { type: 'text', id: id('seeds'), 'aria-label': 'objective seeds', placeholder: "preset's seed", size: 10 });
    seeds.value = Array.isArray(doc.objective.seeds) ? doc.objective.seeds.join(', ') : '';
    seeds.addEventListener('input', () => {
      const parsed = parseValueList(seeds.value);
      if (parsed.error) return;
      if (parsed.values.length) doc.objective.seeds = parsed.values;
      else delete doc.objective.seeds;
      this.changed();
    });
    const algorithm = select({ id: id('algorithm'), 'aria-label': 'algorithm' }, ALGORITHMS, doc.algorithm || 'bobyqa');
    algorithm.addEventListener('change', () => {
      doc.algorithm = algorithm.value;
      this.changed();
    });
    if (!doc.budget || typeof doc.budget !== 'object') doc.budget = { trials: 20 };
    const trials = input({ id: id('trials'), min: 1, step: 1, 'aria-label': 'budget trials' }, doc.budget.trials);
    trials.addEventListener('input', () => this.setNumber(doc.budget, 'trials', trials));
    const seconds = input({ id: id('seconds'), min: 0, 'aria-label': 'budget seconds' }, doc.budget.seconds);
    seconds.addEventListener('input', () => this.setNumber(doc.budget, 'seconds', seconds));
    const unit = metricUnit(term.metric);
    const more = doc.objective.terms.length > 1 ? element('span', { class: 'muted small', text: `+ ${doc.objective.terms.length - 1} more term(s) in the JSON` }) : null;
    return [
      element('div', { class: 'study-params', id: id('gains') }, rows),
      element('div', { class: 'study-form-row' }, [add]),
      element('div', { class: 'study-form-row' }, [
        labelled('objective metric', metric),
        datalist,
        labelled('direction', direction),
        labelled(`weight${unit ? ` [1/(${unit})]` : ''}`, magnitude),
        more,
      ]),
      element('div', { class: 'study-form-row' }, [
        labelled('seeds (averaged)', seeds),
        labelled('algorithm', algorithm),
        labelled('budget: trials', trials),
        labelled('budget: seconds', seconds),
      ]),
    ];
  }

  gainRow(gain, index) {
    const doc = this.doc;
    const field = select({ class: 'tf-field', 'aria-label': `gain ${index + 1}` }, this.fieldOptions(gain.pointer), gain.pointer);
    field.addEventListener('change', () => {
      const picked = this.pickField(field.value);
      gain.pointer = field.value;
      if (picked) Object.assign(gain, defaultRange(picked));
      delete gain.initial;
      this.changed();
      this.render();
    });
    const unit = (fieldByPointer(this.fields, gain.pointer) || {}).unit || '';
    const u = unit ? ` [${unit}]` : '';
    const min = input({ class: 'tf-min', 'aria-label': 'min' }, gain.min);
    const max = input({ class: 'tf-max', 'aria-label': 'max' }, gain.max);
    const initial = input({ class: 'tf-initial', 'aria-label': 'initial', placeholder: 'preset’s' }, gain.initial);
    min.addEventListener('input', () => this.setNumber(gain, 'min', min));
    max.addEventListener('input', () => this.setNumber(gain, 'max', max));
    initial.addEventListener('input', () => this.setNumber(gain, 'initial', initial));
    const remove = element('button', { type: 'button', class: 'link tf-remove', text: '✕', title: 'remove this gain' });
    remove.addEventListener('click', () => {
      doc.gains.splice(index, 1);
      this.changed();
      this.render();
    });
    return element('div', { class: 'study-form-row tf-gain', 'data-field': gain.pointer }, [
      labelled('gain', field), labelled(`min${u}`, min), labelled(`max${u}`, max), labelled(`initial${u}`, initial), remove,
    ]);
  }
}

// The document "sweep this field" opens: one field of the run form's scenario (base: the
// preset with the form's changes as overrides, or the whole scenario: study_fields.js
// baseFromForm), 3 values around its current value, 2 seeds.
export function sweepDocument(base, pointer, value, field) {
  const range = defaultRange(field || { value });
  const overrides = { ...(base.overrides || {}) };
  delete overrides[pointer]; // the swept field's own value is the sweep's
  return {
    name: `sweep ${pointer.split('/').pop()}${base.preset ? ` (${base.preset})` : ''}`,
    base: base.preset ? { preset: base.preset, overrides } : { scenario: base.scenario },
    mode: 'grid',
    parameters: [{ pointer, ...range, steps: 3 }],
    seeds: { first: 1, count: 2 },
  };
}
