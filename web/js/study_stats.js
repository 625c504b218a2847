// The statistics of the Sweeps & tuning tab, computed in the page from data the server already
// returns (members of GET /api/batches/{id}, metrics of GET /api/compare?batch=ID, trials of
// GET /api/tunings/{id}): seeds grouped per parameter value with mean and a 95 % Student-t
// confidence interval, and |Spearman rank correlation| as a parameter importance. Pure
// functions, no DOM, so a test can call them from the page.

// Two-sided 95 % quantile t_{0.975, ν} for ν = 1..30 (scipy.stats.t.ppf(0.975, ν), to 6 decimals).
const T975 = [12.706205, 4.302653, 3.182446, 2.776445, 2.570582, 2.446912, 2.364624, 2.306004, 2.262157, 2.228139, 2.200985, 2.178813, 2.160369, 2.144787, 2.13145, 2.119905, 2.109816, 2.100922, 2.093024, 2.085963, 2.079614, 2.073873, 2.068658, 2.063899, 2.059539, 2.055529, 2.051831, 2.048407, 2.04523, 2.042272];

// t_{0.975, ν}: the table up to 30 degrees of freedom, above it the Cornish-Fisher expansion
// around the normal quantile (error below 1e-4 for ν > 30).
export function studentT975(dof) {
  if (!(dof >= 1)) return NaN;
  const nu = Math.floor(dof);
  if (nu <= 30) return T975[nu - 1];
  const z = 1.959963984540054;
  const z3 = z ** 3, z5 = z ** 5, z7 = z ** 7;
  return z + (z3 + z) / (4 * nu) + (5 * z5 + 16 * z3 + 3 * z) / (96 * nu ** 2) + (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * nu ** 3);
}

export function isNumber(value) {
  return typeof value === 'number' && Number.isFinite(value);
}

// n, mean, sample standard deviation and the 95 % CI half-width of the finite values (others are
// counted in `excluded`: NaN, ±Infinity and absent metrics are not averaged in).
export function summarize(values) {
  const finite = values.filter(isNumber);
  const n = finite.length;
  const out = { n, excluded: values.length - n, mean: NaN, sd: NaN, half: NaN, lower: NaN, upper: NaN };
  if (!n) return out;
  out.mean = finite.reduce((a, b) => a + b, 0) / n;
  if (n > 1) {
    out.sd = Math.sqrt(finite.reduce((a, v) => a + (v - out.mean) ** 2, 0) / (n - 1));
    out.half = (studentT975(n - 1) * out.sd) / Math.sqrt(n);
    out.lower = out.mean - out.half;
    out.upper = out.mean + out.half;
  }
  return out;
}

// rows: [{values: {pointer: number}, metrics: {pointer: number|...}}]. One group per distinct
// combination of the swept values (the seeds of one point), in first-seen order.
export function groupBySweptValues(rows, pointers, metricPointers) {
  const groups = new Map();
  for (const row of rows) {
    const key = JSON.stringify(pointers.map((p) => (row.values || {})[p] ?? null));
    if (!groups.has(key)) groups.set(key, { values: Object.fromEntries(pointers.map((p) => [p, (row.values || {})[p] ?? null])), rows: [] });
    groups.get(key).rows.push(row);
  }
  return [...groups.values()].map((group) => ({
    values: group.values,
    count: group.rows.length,
    stats: Object.fromEntries(metricPointers.map((m) => [m, summarize(group.rows.map((r) => r.metrics[m]))])),
  }));
}

// Ranks with ties sharing their mean rank (1-based).
function ranks(values) {
  const order = values.map((v, i) => [v, i]).sort((a, b) => a[0] - b[0]);
  const out = new Array(values.length);
  for (let i = 0; i < order.length; ) {
    let j = i;
    while (j + 1 < order.length && order[j + 1][0] === order[i][0]) j++;
    for (let k = i; k <= j; k++) out[order[k][1]] = (i + j) / 2 + 1;
    i = j + 1;
  }
  return out;
}

// Spearman's ρ over the pairs where both are finite; NaN with fewer than 3 pairs or a constant side.
export function spearman(xs, ys) {
  const pairs = xs.map((x, i) => [x, ys[i]]).filter(([x, y]) => isNumber(x) && isNumber(y));
  if (pairs.length < 3) return NaN;
  const rx = ranks(pairs.map((p) => p[0])), ry = ranks(pairs.map((p) => p[1]));
  const mean = (pairs.length + 1) / 2;
  let sxy = 0, sxx = 0, syy = 0;
  for (let i = 0; i < pairs.length; i++) {
    sxy += (rx[i] - mean) * (ry[i] - mean);
    sxx += (rx[i] - mean) ** 2;
    syy += (ry[i] - mean) ** 2;
  }
  return sxx > 0 && syy > 0 ? sxy / Math.sqrt(sxx * syy) : NaN;
}

// Importance of each gain for the objective: |ρ_Spearman(gain, objective)| over the finished
// trials (a monotone effect scores near 1, none near 0; it misses a U-shaped effect, which the
// slice plot shows).
export function importance(trials, pointers) {
  const scored = trials.filter((t) => t.status === 'finished' && isNumber(t.objective));
  return pointers.map((pointer) => {
    const rho = spearman(scored.map((t) => Number(t.gains[pointer])), scored.map((t) => t.objective));
    return { pointer, rho, importance: Math.abs(rho), n: scored.length };
  });
}

// Units of a stored metric (sim/metrics.h, docs/models.md "Metrics"), given the unit of the
// channel an error metric is about. `channelUnits`: name -> unit from a member run's
// channel_units (GET /api/runs/{id}); without it the tracking errors' own units are assumed.
const ERROR_UNITS = { position_error: 'm', x_e: 'm', y_e: 'm', theta_e: 'rad' };
export function metricUnit(pointer, channelUnits = {}) {
  const parts = String(pointer).split('/').filter(Boolean);
  const power = (u, text) => (u ? text(u) : '');
  if (parts[0] === 'errors' && parts.length === 3) {
    const u = channelUnits[parts[1]] || ERROR_UNITS[parts[1]] || '';
    switch (parts[2]) {
      case 'iae': return power(u, (x) => `${x}·s`);
      case 'ise': return power(u, (x) => `${x}²·s`);
      case 'itae': return power(u, (x) => `${x}·s²`);
      case 's2': return power(u, (x) => `${x}²`);
      case 'settling_time': return 's';
      default: return u;
    }
  }
  if (parts[0] === 'effort' || parts.at(-1) === 'effort') return 'input²·s';
  if (parts[0] === 'chattering_l2' || parts.at(-1) === 'chattering_l2') return 'input²';
  if (parts[0] === 'duration') return 's';
  if (parts.at(-1) && /_us(_|$)/.test(parts.at(-1))) return 'µs';
  return '';
}

// "name [unit]" for an axis title; a unitless quantity says so rather than showing nothing.
export function axisTitle(name, unit) {
  return `${name} [${unit || '1'}]`;
}
