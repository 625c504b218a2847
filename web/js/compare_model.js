// What the compare view's legend, run table and colouring share: per run its label and name,
// the scenario parameters that vary over the compared runs (each with its unit from the
// catalog's schemas) and the headline metrics (format.js's KEY_METRICS, each with its unit),
// every value keyed by run id. Built once per comparison from the runs' details
// (GET /api/runs/{id}) and GET /api/compare's parameter table.

import { KEY_METRICS, metricAt, numberOf } from './format.js';

// The scenario's own fields are not in the catalog (sim/scenario.cc declares them; param_form.js
// shows the same units beside its inputs).
const SCENARIO_UNITS = {
  '/duration': 's', '/dt': 's', '/seed': '', '/realtime_factor': '×', '/record/rate': 'Hz',
  '/sensor_noise/position_std': 'm', '/sensor_noise/heading_std': 'rad', '/sensor_noise/velocity_std': 'm/s, rad/s',
};
const SECTIONS = { plant: 'plants', controller: 'controllers', reference: 'references', disturbances: 'disturbances' };

// The unit of a scenario leaf: the schema of the component whose `params` hold it (a cascade's
// inner law, a disturbance of the list: the nearest object with a `type` along the pointer).
export function parameterUnit(catalog, scenario, pointer) {
  if (Object.prototype.hasOwnProperty.call(SCENARIO_UNITS, pointer)) return SCENARIO_UNITS[pointer];
  const parts = pointer.split('/').slice(1).map((p) => p.replace(/~1/g, '/').replace(/~0/g, '~'));
  const list = catalog && catalog[SECTIONS[parts[0]]];
  if (!Array.isArray(list) || !scenario) return '';
  let node = scenario, typed = null;
  for (let i = 0; i < parts.length; i++) {
    if (node && typeof node === 'object' && typeof node.type === 'string') typed = node;
    if (parts[i] === 'params' && typed && i + 1 < parts.length) {
      const entry = list.find((e) => e.name === typed.type);
      const spec = entry && (entry.parameters || []).find((p) => p.name === parts[i + 1]);
      if (spec) return spec.unit || '';
    }
    node = node && typeof node === 'object' ? node[parts[i]] : undefined;
  }
  return '';
}

// A pointer's last part ("/controller/params/k1" → "k1"), or its last `depth` parts without
// "params" ("/controller/params/outer/params/k1" at depth 2 → "outer k1").
export function shortPointer(pointer, depth = 1) {
  const parts = pointer.split('/').filter(Boolean).filter((p) => p !== 'params');
  return parts.slice(-depth).join(' ');
}

export function runLabel(run) {
  return `#${run.id} ${run.detail.name || run.detail.preset || ''}`.trim();
}

function valueText(v) {
  if (v === null || v === undefined) return null;
  return typeof v === 'number' ? v : typeof v === 'string' ? numberOf(v) ?? v : JSON.stringify(v);
}

// runs: [{id, detail, color}] as the compare view loaded them; comparison: the GET /api/compare
// answer for the same ids (or null when it failed: then no parameter columns).
export function buildModel(runs, comparison, catalog) {
  const parameters = [];
  if (comparison && Array.isArray(comparison.parameters)) {
    const order = (comparison.runs || []).map((r) => r.id);
    const scenario = runs[0] && runs[0].detail.scenario;
    for (const p of comparison.parameters) {
      if (!p.differs) continue;
      const byId = new Map(order.map((id, i) => [id, valueText(p.values[i])]));
      parameters.push({ kind: 'parameter', pointer: p.pointer, label: shortPointer(p.pointer), unit: parameterUnit(catalog, scenario, p.pointer), numeric: Boolean(p.numeric), byId });
    }
  }
  // Two parameters of one name (a plant's and a controller's `period`) keep their parents.
  for (const p of parameters)
    if (parameters.some((q) => q !== p && shortPointer(q.pointer) === shortPointer(p.pointer))) p.label = shortPointer(p.pointer, 3);
  const metrics = [];
  for (const m of KEY_METRICS) {
    const byId = new Map(runs.map((run) => [run.id, metricAt(run.detail.metrics, m.path)]));
    if ([...byId.values()].some((v) => typeof v === 'number'))
      metrics.push({ kind: 'metric', pointer: `/${m.path.join('/')}`, label: m.label, unit: m.unit, description: m.description, numeric: true, byId });
  }
  return { runs, parameters, metrics, columns: [...parameters, ...metrics] };
}

// "k1 = 2 (unitless)"-style readout of one column for one run.
export function columnValueText(column, id, format) {
  const v = column.byId.get(id);
  if (v === null || v === undefined) return '—';
  return typeof v === 'number' ? `${format(v)}${column.unit ? ` ${column.unit}` : ''}` : String(v);
}
