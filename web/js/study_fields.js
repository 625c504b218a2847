// The fields a sweep or a tuning can vary: every numeric leaf of a base scenario (a preset's
// JSON), named by its JSON pointer and described from the catalog (GET /api/catalog: the
// component's parameter schema gives the unit and the declared range). Parameters the catalog
// declares but the preset leaves at their default are offered too, with `absent: true`: the
// form then puts their default into base.overrides, because a batch's pointers must name a
// value of the base scenario (docs/research-api.md "Batches").

const SIMULATION_UNITS = { duration: 's', dt: 's', realtime_factor: '', seed: '' };
// Not swept by the form: the seed has its own "seeds" control, the rest are not physics.
const SKIPPED = new Set(['/seed', '/realtime_factor', '/record/rate']);

function escapeToken(key) {
  return String(key).replace(/~/g, '~0').replace(/\//g, '~1');
}

function componentSpecs(catalog, kind, type) {
  const entry = ((catalog && catalog[kind]) || []).find((c) => c.name === type);
  return entry && Array.isArray(entry.parameters) ? entry.parameters : [];
}

function numericKind(spec) {
  return spec && (spec.kind === 'real' || spec.kind === 'integer');
}

// [{pointer, label, unit, minimum, maximum, integer, value, absent}] in scenario order.
export function numericFields(scenario, catalog) {
  const out = [];
  const seen = new Set();
  const push = (field) => {
    if (SKIPPED.has(field.pointer) || seen.has(field.pointer)) return;
    seen.add(field.pointer);
    out.push(field);
  };
  const component = (kind, node, base, label) => {
    if (!node || typeof node !== 'object') return;
    const specs = componentSpecs(catalog, kind, node.type);
    const params = node.params && typeof node.params === 'object' ? node.params : {};
    const describe = (name) => specs.find((s) => s.name === name) || {};
    for (const [name, value] of Object.entries(params)) {
      const spec = describe(name);
      const pointer = `${base}/params/${escapeToken(name)}`;
      const common = { unit: spec.unit || '', minimum: spec.minimum, maximum: spec.maximum, integer: spec.kind === 'integer' };
      if (typeof value === 'number') push({ pointer, label: `${label} ${name}`, value, ...common });
      else if (Array.isArray(value))
        value.forEach((v, i) => typeof v === 'number' && push({ pointer: `${pointer}/${i}`, label: `${label} ${name}[${i}]`, value: v, ...common }));
      // A nested law (a cascade's outer and inner controller) has its own schema.
      else if (value && typeof value === 'object' && typeof value.type === 'string') component(kind, value, pointer, `${label} ${name}`);
    }
    for (const spec of specs)
      if (numericKind(spec) && !(spec.name in params) && typeof spec.default === 'number')
        push({ pointer: `${base}/params/${escapeToken(spec.name)}`, label: `${label} ${spec.name}`, value: spec.default, unit: spec.unit || '', minimum: spec.minimum, maximum: spec.maximum, integer: spec.kind === 'integer', absent: true });
  };
  component('controllers', scenario.controller, '/controller', 'controller');
  component('plants', scenario.plant, '/plant', 'plant');
  component('references', scenario.reference, '/reference', 'reference');
  (scenario.disturbances || []).forEach((d, i) => component('disturbances', d, `/disturbances/${i}`, `disturbance ${i + 1}`));
  for (const [name, value] of Object.entries(scenario.sensor_noise || {}))
    if (typeof value === 'number') push({ pointer: `/sensor_noise/${escapeToken(name)}`, label: `sensor noise ${name}`, value, unit: name.startsWith('heading') ? 'rad' : name.startsWith('velocity') ? 'm/s' : 'm', minimum: 0 });
  for (const [name, unit] of Object.entries(SIMULATION_UNITS))
    if (typeof scenario[name] === 'number') push({ pointer: `/${name}`, label: name, value: scenario[name], unit });
  return out;
}

export function fieldByPointer(fields, pointer) {
  return fields.find((f) => f.pointer === pointer) || null;
}

// A starting range around a field's value, inside its declared bounds.
export function defaultRange(field) {
  const v = Number(field && field.value);
  let min = v ? v / 2 : 0, max = v ? v * 2 : 1;
  if (min > max) [min, max] = [max, min];
  if (field && typeof field.minimum === 'number') min = Math.max(min, field.minimum);
  if (field && typeof field.maximum === 'number') max = Math.min(max, field.maximum);
  if (!(max > min)) max = min + 1;
  const round = (x) => +x.toPrecision(4);
  return { min: round(min), max: round(max) };
}

// Every scalar of a scenario by its pointer (array elements too: the form fills in catalog
// defaults beside the preset's values, which compare equal element by element).
function leaves(node, pointer, out) {
  if (Array.isArray(node)) node.forEach((value, i) => leaves(value, `${pointer}/${i}`, out));
  else if (node && typeof node === 'object') for (const [key, value] of Object.entries(node)) leaves(value, `${pointer}/${escapeToken(key)}`, out);
  else out.set(pointer, node);
  return out;
}

// The base of a sweep started from the run form: the preset plus the values the form changed
// (as overrides, so the batch keeps the preset's name), or the form's whole scenario when its
// structure differs from the preset's (another plant, reference or controller type, other
// disturbances) or no preset is chosen.
export function baseFromForm(preset, presetScenario, formScenario) {
  if (!preset || !presetScenario) return { scenario: formScenario };
  const type = (s, key) => s[key] && s[key].type;
  const sameShape = ['plant', 'reference', 'controller'].every((k) => type(presetScenario, k) === type(formScenario, k))
    && (presetScenario.disturbances || []).length === (formScenario.disturbances || []).length
    && JSON.stringify((presetScenario.disturbances || []).map((d) => d.type)) === JSON.stringify((formScenario.disturbances || []).map((d) => d.type));
  if (!sameShape) return { scenario: formScenario };
  const before = leaves(presetScenario, '', new Map());
  const overrides = {};
  for (const [pointer, value] of leaves(formScenario, '', new Map()))
    if (before.has(pointer) && JSON.stringify(before.get(pointer)) !== JSON.stringify(value) && !['/name', '/description'].includes(pointer)) overrides[pointer] = value;
  return { preset, overrides };
}
