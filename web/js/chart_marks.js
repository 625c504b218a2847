// What the time charts mark and how they print a value: the events drawn on the time axis, an
// enumerated channel's code with its meaning (the server's channel_meta), and the sample nearest
// a time (for the cursors and for moving the top view to a time).

// Event kinds marked on the time axis of every chart of a run (sim/simulator.cc emits them).
export const EVENT_MARKS = {
  params_changed: { color: '#2ca02c', label: 'parameters changed' },
  solver_failed: { color: '#d62728', label: 'solver failed' },
  solver_recovered: { color: '#ff7f0e', label: 'solver recovered' },
};

export function formatNumberShort(value) {
  if (value === null || value === undefined || !Number.isFinite(value)) return '—';
  const abs = Math.abs(value);
  if (abs !== 0 && (abs < 1e-3 || abs >= 1e5)) return value.toExponential(2);
  return value.toPrecision(4);
}

// 5 with codes {values: {"5": "hit max evaluations"}, flagged: ["5"]} -> "5 hit max evaluations ⚠".
export function formatChartValue(value, codes) {
  if (!codes || !codes.values || value === null || value === undefined || !Number.isFinite(value)) return formatNumberShort(value);
  const key = String(Math.round(value));
  const meaning = codes.values[key];
  if (meaning === undefined || Math.round(value) !== value) return formatNumberShort(value);
  const flagged = Array.isArray(codes.flagged) && codes.flagged.includes(key);
  return `${key} ${meaning}${flagged ? ' ⚠' : ''}`;
}

// Index of the sample of `ts` (ascending, may hold nulls at the start) nearest t; -1 when empty.
export function nearestIndex(ts, t) {
  const n = ts.length;
  if (!n || !Number.isFinite(t)) return -1;
  let lo = 0, hi = n - 1;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (ts[mid] === null || ts[mid] < t) lo = mid + 1;
    else hi = mid;
  }
  if (lo > 0 && ts[lo - 1] !== null && Math.abs(ts[lo - 1] - t) <= Math.abs(ts[lo] - t)) return lo - 1;
  return lo;
}
