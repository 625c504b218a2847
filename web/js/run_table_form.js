// The run form's provenance and labels (issue 12 "Runs"): the name, tags and note fields, the
// "Watch live" pacing beside Start, the request the form sends and "edit this run".
//
// Provenance: a form loaded from a preset sends {"preset", "overrides"} with only the values
// that differ from the preset (compared field by field after both went through the same form,
// so a default the preset leaves out is not an override), so that GET /api/runs?preset=...
// finds the run and "Set as golden" works. A form loaded from a run of a preset keeps that
// preset; one composed from the catalog (or from a run of no preset) sends the whole scenario.

import { api } from './api.js';
import { ScenarioForm, element } from './param_form.js';

const TAG_PATTERN = /^[A-Za-z0-9_.:-]{1,64}$/;
const MAX_OVERRIDES = 256; // the server's cap (docs/research-api.md)
export const WATCH_FACTORS = [1, 2, 5];

function escapeToken(key) {
  return String(key).replace(/~/g, '~0').replace(/\//g, '~1');
}

function isPlainObject(value) {
  return value !== null && typeof value === 'object' && !Array.isArray(value);
}

// JSON pointer -> value for every leaf of `current` that differs from `base`; null when a value
// of `base` is missing from `current` (an override cannot remove it: send the whole scenario).
export function leafOverrides(current, base, pointer = '', out = {}) {
  if (isPlainObject(current) && isPlainObject(base)) {
    // A component whose type changed is replaced whole (its parameters are another schema's).
    if (typeof current.type === 'string' && current.type !== base.type) {
      out[pointer] = current;
      return out;
    }
    for (const key of Object.keys(base)) if (!(key in current)) return null;
    for (const [key, value] of Object.entries(current)) {
      const at = `${pointer}/${escapeToken(key)}`;
      if (!(key in base)) out[at] = value;
      else if (leafOverrides(value, base[key], at, out) === null) return null;
    }
    return out;
  }
  if (Array.isArray(current) && Array.isArray(base)) {
    if (current.length !== base.length) {
      out[pointer] = current;
      return out;
    }
    for (let i = 0; i < current.length; i++) if (leafOverrides(current[i], base[i], `${pointer}/${i}`, out) === null) return null;
    return out;
  }
  if (JSON.stringify(current) !== JSON.stringify(base)) {
    if (pointer === '') return null;
    out[pointer] = current;
  }
  return out;
}

function tokens(pointer) {
  return pointer.split('/').slice(1).map((t) => t.replace(/~1/g, '/').replace(/~0/g, '~'));
}

// The server applies overrides to the preset's own JSON, where every parent along a pointer
// must exist (server/scenarios/scenario_overrides.h): an override under a missing parent
// becomes one of the highest missing key, with the form's whole value there.
export function anchorOverrides(overrides, raw, current) {
  const out = {};
  for (const pointer of Object.keys(overrides)) {
    const path = tokens(pointer);
    let node = raw;
    let depth = 0;
    while (depth < path.length - 1 && node !== null && typeof node === 'object' && path[depth] in node) node = node[path[depth++]];
    if (depth === path.length - 1) {
      out[pointer] = overrides[pointer];
      continue;
    }
    const anchor = path.slice(0, depth + 1);
    let value = current;
    for (const key of anchor) value = value[key];
    out[`/${anchor.map(escapeToken).join('/')}`] = value;
  }
  return out;
}

// "a, b c" -> ['a', 'b', 'c'].
export function parseTags(text) {
  return text.split(/[\s,]+/).map((t) => t.trim()).filter(Boolean);
}

export class RunFormExtras {
  // parts: {catalog, form: () => ScenarioForm, labels (a container above the run controls),
  // start (the Start button), presetSelect, onLoaded(scenario) (after "edit this run"),
  // onError(title, error)}
  constructor(parts) {
    this.parts = parts;
    this.preset = null; // the preset the form came from, or null
    this.presetValue = null; // that preset as the form reads it
    this.presetRaw = null; // and its own JSON (what the server applies the overrides to)
    this.build();
  }

  build() {
    const field = (label, control, hint) =>
      element('label', { class: 'label-field' }, [element('span', { class: 'name', text: label }), control, hint ? element('span', { class: 'unit', text: hint }) : null]);
    this.name = element('input', { type: 'text', id: 'run-name', maxlength: 200, placeholder: 'default: the scenario name', 'aria-label': 'run name' });
    this.tags = element('input', { type: 'text', id: 'run-tags', placeholder: 'thesis, ch3', 'aria-label': 'run tags', title: 'tags, separated by commas or spaces: at most 32 of 1–64 characters A–Z a–z 0–9 _ . : -' });
    this.note = element('textarea', { id: 'run-note', rows: 2, maxlength: 10000, placeholder: 'what this run is for', 'aria-label': 'run note' });
    this.source = element('div', { class: 'muted small', id: 'run-source' });
    this.parts.labels.replaceChildren(field('Name', this.name), field('Tags', this.tags), field('Note', this.note), this.source);
    this.tags.addEventListener('input', () => this.markTags());

    // Watch live: the scenario's realtime_factor, shown where it is wanted (presets ship 0).
    this.watch = element('select', { id: 'watch-live', 'aria-label': 'watch live (realtime factor)', title: 'Watch live: simulated seconds per wall-clock second (realtime_factor); off = as fast as possible' });
    this.watch.append(element('option', { value: '0', text: 'off' }));
    for (const f of WATCH_FACTORS) this.watch.append(element('option', { value: String(f), text: `${f}×` }));
    this.watchOther = element('option', { value: 'other', text: 'as in form', hidden: true });
    this.watch.append(this.watchOther);
    this.watch.addEventListener('change', () => this.applyWatch());
    const wrap = element('label', { class: 'watch-live', title: this.watch.title }, [element('span', { text: 'Watch live' }), this.watch]);
    this.parts.start.after(wrap);
  }

  realtimeInput() {
    return document.querySelector('#scenario-form [data-pointer="/realtime_factor"]');
  }

  applyWatch() {
    const input = this.realtimeInput();
    if (input && this.watch.value !== 'other') {
      input.value = this.watch.value;
      input.dispatchEvent(new Event('input'));
    }
  }

  // Mirrors the form's realtime_factor in the select (after a load or an edit of the field).
  syncWatch() {
    const input = this.realtimeInput();
    const value = input ? Number(input.value || 0) : 0;
    const known = [0, ...WATCH_FACTORS].includes(value);
    this.watchOther.hidden = known;
    this.watchOther.textContent = known ? 'as in form' : `${input ? input.value : ''}× (form)`;
    this.watch.value = known ? String(value) : 'other';
    if (input && !input.dataset.watchBound) {
      input.dataset.watchBound = 'true';
      input.addEventListener('input', () => this.syncWatch());
    }
  }

  // The form now shows `scenario`, taken from `preset` (null: not from a preset) whose own
  // JSON is `presetScenario`.
  setSource(preset, presetScenario) {
    this.preset = preset || null;
    this.presetValue = null;
    this.presetRaw = presetScenario || null;
    if (this.preset && presetScenario) {
      const shadow = new ScenarioForm(element('div'), this.parts.catalog);
      shadow.load(presetScenario);
      this.presetValue = shadow.value();
    }
    this.source.textContent = this.preset ? `from preset ${this.preset}: the changed fields are sent as overrides` : 'not from a preset: the whole scenario is sent';
    this.syncWatch();
  }

  markTags() {
    const row = this.tags.closest('label');
    for (const old of row.querySelectorAll('.issue')) old.remove();
    const problem = this.tagProblem();
    this.tags.classList.toggle('invalid', Boolean(problem));
    if (problem) row.append(element('div', { class: 'issue', text: problem }));
    return problem;
  }

  tagProblem() {
    const tags = parseTags(this.tags.value);
    if (tags.length > 32) return `at most 32 tags, got ${tags.length}`;
    const bad = tags.find((t) => !TAG_PATTERN.test(t));
    if (bad) return `tag “${bad}”: 1 to 64 characters of A–Z a–z 0–9 _ . : -`;
    if (new Set(tags).size !== tags.length) return 'a tag is listed twice';
    return '';
  }

  // The body of POST /api/runs, or null when a field of the form is wrong (then marked).
  request() {
    const form = this.parts.form();
    const issues = form.localIssues();
    const tagProblem = this.markTags();
    if (issues.length || tagProblem) return { issues, tagProblem };
    const scenario = form.value();
    const labels = {};
    if (this.name.value.trim()) labels.name = this.name.value.trim();
    const tags = parseTags(this.tags.value);
    if (tags.length) labels.tags = tags;
    if (this.note.value.trim()) labels.note = this.note.value;
    let body = null;
    if (this.preset && this.presetValue) {
      const leaves = leafOverrides(scenario, this.presetValue);
      const overrides = leaves && anchorOverrides(leaves, this.presetRaw, scenario);
      if (overrides && Object.keys(overrides).length <= MAX_OVERRIDES) body = { preset: this.preset, overrides };
    }
    if (!body) body = { scenario };
    return { body: { ...body, ...labels }, scenario };
  }

  // "Edit this run": the run's scenario in the form, its preset kept as the source, its
  // labels in the label fields (rename before starting to tell the two apart).
  async editRun(id) {
    const run = await api.run(id);
    let presetScenario = null;
    if (run.preset) {
      try {
        presetScenario = await api.preset(run.preset);
      } catch {
        presetScenario = null; // a preset gone since: the whole scenario is sent
      }
    }
    const form = this.parts.form();
    form.load(run.scenario);
    const select = this.parts.presetSelect;
    if (select && run.preset && [...select.options].some((o) => o.value === run.preset)) select.value = run.preset;
    this.setSource(presetScenario ? run.preset : null, presetScenario);
    this.name.value = run.name || '';
    this.tags.value = (run.tags || []).join(', ');
    this.note.value = run.note || '';
    this.source.textContent = `editing run #${run.id}${presetScenario ? ` (preset ${run.preset}: its changes are sent as overrides)` : ''}`;
    if (this.parts.onLoaded) this.parts.onLoaded(run);
    return run;
  }
}
