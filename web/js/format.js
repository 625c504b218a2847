// Number, time and metric formatting shared by the views.

export function formatNumber(value, digits = 4) {
  if (value === null || value === undefined) return '—';
  if (typeof value !== 'number' || !Number.isFinite(value)) return String(value);
  const abs = Math.abs(value);
  if (abs === 0) return '0';
  if (abs < 1e-3 || abs >= 1e6) return value.toExponential(Math.max(1, digits - 2));
  return String(+value.toPrecision(digits));
}

export function formatClock(ms) {
  if (!Number.isFinite(ms)) return '—';
  const date = new Date(ms);
  const today = new Date();
  const time = date.toLocaleTimeString([], { hour: '2-digit', minute: '2-digit', second: '2-digit', hour12: false });
  if (date.toDateString() === today.toDateString()) return time;
  return `${date.toLocaleDateString([], { month: 'short', day: 'numeric' })} ${time}`;
}

export function formatSeconds(seconds) {
  if (!Number.isFinite(seconds)) return '—';
  return `${seconds.toFixed(seconds < 10 ? 2 : 1)} s`;
}

// The server writes a number that is not finite (a diverged run's metric or sample) as the
// string "NaN", "Infinity" or "-Infinity" (docs/research-api.md, "Non-finite numbers"): this
// reads such a value back as the number, any other number as itself, anything else as null.
const NON_FINITE = { NaN: NaN, Infinity: Infinity, '-Infinity': -Infinity };
export function numberOf(value) {
  if (typeof value === 'number') return value;
  if (typeof value === 'string' && Object.prototype.hasOwnProperty.call(NON_FINITE, value)) return NON_FINITE[value];
  return null;
}

// A column ready to plot: finite numbers kept, everything else (non-finite, absent) a gap (null).
export function plottable(column) {
  if (!Array.isArray(column)) return [];
  return column.map((v) => {
    const n = numberOf(v);
    return n !== null && Number.isFinite(n) ? n : null;
  });
}

// Reads metrics.errors.position_error.rms and similar paths without throwing: a number (NaN or
// ±Infinity for a metric that diverged), null when stored as null, undefined when absent.
export function metricAt(metrics, path) {
  let node = metrics;
  for (const key of path) {
    if (!node || typeof node !== 'object') return undefined;
    node = node[key];
  }
  if (node === null) return null;
  const n = numberOf(node);
  return n === null ? undefined : n;
}

// The headline metrics of a run: name, path into the metrics JSON, unit, and which way is better.
export const KEY_METRICS = [
  { id: 'rms', label: 'RMS ‖e_p‖', unit: 'm', path: ['errors', 'position_error', 'rms'], description: 'root mean square of the position error √(x_e² + y_e²)' },
  { id: 'emax', label: 'max ‖e_p‖', unit: 'm', path: ['errors', 'position_error', 'e_max'], description: 'largest position error' },
  { id: 'iae', label: 'IAE ‖e_p‖', unit: 'm·s', path: ['errors', 'position_error', 'iae'], description: 'integral of the absolute position error' },
  { id: 'final', label: 'final ‖e_p‖', unit: 'm', path: ['errors', 'position_error', 'final'], description: 'position error at the end' },
  { id: 'settle', label: 'settling', unit: 's', path: ['errors', 'position_error', 'settling_time'], description: 'time after which the position error stays in its band (— : never)' },
  { id: 'theta_rms', label: 'RMS θ_e', unit: 'rad', path: ['errors', 'theta_e', 'rms'], description: 'root mean square of the heading error' },
  { id: 'effort', label: 'effort ∫uᵀu', unit: '', path: ['effort'], description: 'control effort ∫uᵀu dt (units of the plant inputs² · s)' },
  { id: 'chatter', label: 'chattering', unit: '', path: ['chattering_l2'], description: 'chattering L²: ∫(u − ū)ᵀ(u − ū) dt / T' },
  { id: 'solve_med', label: 'solve median', unit: 'µs', path: ['solver', 'solve_us_median'], description: 'median solve time of the MPC' },
  { id: 'solve_p99', label: 'solve p99', unit: 'µs', path: ['solver', 'solve_us_p99'], description: '99th percentile solve time' },
  { id: 'failures', label: 'solver failures', unit: '', path: ['solver', 'failures'], description: 'solves that failed' },
];
