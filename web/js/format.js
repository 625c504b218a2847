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

// Reads metrics.errors.position_error.rms and similar paths without throwing.
export function metricAt(metrics, path) {
  let node = metrics;
  for (const key of path) {
    if (!node || typeof node !== 'object') return undefined;
    node = node[key];
  }
  return typeof node === 'number' && Number.isFinite(node) ? node : node === null ? null : undefined;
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
