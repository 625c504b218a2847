// Groups a run's recorded channels into charts, so that whatever a plant or controller records
// can be plotted without the page knowing it in advance. Channels of one quantity share a chart:
//   components      tau_d_estimate_right, tau_d_estimate_left      -> "tau_d_estimate"
//   estimate / true tau_d_estimate_*, tau_d_true_*                  -> "tau_d"
//                   v, v_d, v_hat, v_ref                            -> "v"
//   namespaces      outer.tube_measure, outer.input_tube            -> "outer"
// What is left alone in its group is gathered by its last word (all the lone *_hat estimates in
// one chart), then in "other". Channels the fixed views already show are left out.

// Trailing words that name a component of a vector quantity.
const COMPONENT = /^(x|y|z|theta|right|left|r|l|v|omega|\d+)$/;
// Trailing words that name a version of a quantity (desired, estimated, true, reference...).
const VERSION = /^(d|hat|est|estimate|true|ref|meas|measured|filtered|cmd)$/;

// The canvas draws these, or the fixed charts (errors, inputs, solve time) do.
export const SHOWN_ELSEWHERE = new Set(['t', 'x', 'y', 'theta', 'x_ref', 'y_ref', 'theta_ref', 'x_e', 'y_e', 'theta_e', 'u0', 'u1', 'solve_us']);

function words(name) {
  return name.split('_').filter(Boolean);
}

// "tau_d_estimate_right" -> "tau_d_estimate"; "look_ahead_error" -> itself.
export function componentStem(name) {
  const w = words(name);
  if (w.length > 1 && COMPONENT.test(w[w.length - 1])) return w.slice(0, -1).join('_');
  return name;
}

// "tau_d_estimate" -> "tau_d"; "v_hat" -> "v"; "v" -> "v".
export function quantityOf(stem) {
  const w = words(stem);
  if (w.length > 1 && VERSION.test(w[w.length - 1])) return w.slice(0, -1).join('_');
  return stem;
}

// channels: names in record order; exclude: names not to chart. Returns
// [{key, title, channels: [...]}] in the order their first channel was recorded.
export function groupChannels(channels, exclude = SHOWN_ELSEWHERE) {
  const byKey = new Map();
  const add = (key, name) => {
    if (!byKey.has(key)) byKey.set(key, []);
    byKey.get(key).push(name);
  };
  for (const name of channels) {
    if (exclude.has(name) || typeof name !== 'string' || !name) continue;
    const dot = name.indexOf('.');
    if (dot > 0) add(name.slice(0, dot), name);
    else add(quantityOf(componentStem(name)), name);
  }
  // A quantity alone (p1_hat, p2_hat, ...) joins the others ending in the same word.
  const merged = new Map();
  const put = (key, names) => {
    if (!merged.has(key)) merged.set(key, []);
    merged.get(key).push(...names);
  };
  const lone = [];
  for (const [key, names] of byKey) {
    if (names.length > 1) put(key, names);
    else lone.push(names[0]);
  }
  const byLastWord = new Map();
  for (const name of lone) {
    const w = words(name);
    const last = w.length > 1 ? w[w.length - 1] : '';
    if (!byLastWord.has(last)) byLastWord.set(last, []);
    byLastWord.get(last).push(name);
  }
  for (const [last, names] of byLastWord) {
    if (names.length > 1 && last) put(`*_${last}`, names);
    else put(names.length === 1 && !merged.has(names[0]) ? names[0] : 'other', names);
  }
  // Keep the order of first appearance.
  const first = (names) => Math.min(...names.map((n) => channels.indexOf(n)));
  return [...merged.entries()]
    .map(([key, names]) => ({ key, title: titleOf(key, names), channels: names.sort((a, b) => channels.indexOf(a) - channels.indexOf(b)) }))
    .sort((a, b) => first(a.channels) - first(b.channels));
}

function titleOf(key, names) {
  if (names.length === 1) return names[0];
  if (key.startsWith('*_')) return `…${key.slice(1)} (${names.length})`;
  return `${key}: ${names.join(', ')}`;
}

// {name: unit} from a run's channel_units (the server sends them next to channels, in the same
// order; "" where unknown). Older runs have none: every unit is then unknown.
export function unitsByName(channels, units) {
  const out = {};
  if (!Array.isArray(channels) || !Array.isArray(units)) return out;
  channels.forEach((name, i) => {
    if (typeof units[i] === 'string' && units[i]) out[name] = units[i];
  });
  return out;
}

// The unit every one of `channels` has, or '' when they differ or one is unknown.
export function sharedUnit(channels, units) {
  const seen = new Set(channels.map((name) => units[name] || ''));
  return seen.size === 1 ? [...seen][0] : '';
}

// "tau_d" + "N·m" -> "tau_d [N·m]"; no unit, no brackets.
export function withUnit(label, unit) {
  return unit ? `${label} [${unit}]` : label;
}

// A DOM-safe id for a group's chart body.
export function chartId(key) {
  return `chart-ch-${key.replace(/[^A-Za-z0-9_-]/g, (c) => (c === '*' ? 'any' : '-'))}`;
}
