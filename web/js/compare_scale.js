// The compare view of a selection larger than one GET /api/compare page (a 10,000-member batch,
// docs/scale-out.md): a deterministic sample of the runs for the plots that draw one line per
// run, and per-metric statistics over every member, computed here by paging the server's
// compare route (which answers at most COMPARE_PAGE runs per request, server/api/compare_handlers.cc).

import { api } from './api.js';
import { element } from './param_form.js';
import { formatNumber } from './format.js';

export const COMPARE_PAGE = 500;   // kMaxCompareRuns on the server
export const SAMPLE_RUNS = 50;     // lines a chart can still show apart

// Evenly spaced members (the first, then every ⌈M/N⌉-th): the same batch gives the same sample.
export function sampleIds(ids, count = SAMPLE_RUNS) {
  if (ids.length <= count) return ids.slice();
  const out = [];
  for (let i = 0; i < count; i++) out.push(ids[Math.floor((i * ids.length) / count)]);
  return out;
}

export function sampleNote(shown, total) {
  return `a sample of ${shown} of ${total.toLocaleString('en-US')} runs (evenly spaced over the members)`;
}

export function pageText(offset, returned, total) {
  const fmt = (n) => n.toLocaleString('en-US');
  return `runs ${fmt(offset + 1)}–${fmt(offset + returned)} of ${fmt(total)}`;
}

// Every number (and null: a metric that does not apply, or NaN) of a run's metrics object,
// by JSON pointer: the pointers GET /api/compare's metric table uses.
function metricLeaves(node, pointer, out) {
  if (node === null || typeof node === 'number') out.push([pointer, node]);
  else if (node && typeof node === 'object' && !Array.isArray(node))
    for (const [key, value] of Object.entries(node)) metricLeaves(value, `${pointer}/${key.replace(/~/g, '~0').replace(/\//g, '~1')}`, out);
  return out;
}

// Pages through GET /api/compare for `selection` ({batch} or {tuning}); two requests at a time
// so the server's two workers share them. Each run of a page carries its whole metrics object,
// so the route's own metric table is cut to one column (&metrics=/effort: building the full
// table for 500 runs is most of a page's cost, ~0.6 of 0.7 s measured). Returns {runs,
// metrics: [{pointer, count, missing, min, median, mean, max}]}, counting every member.
export async function aggregateSelection(selection, total, onProgress = () => {}) {
  const offsets = [];
  for (let offset = 0; offset < total; offset += COMPARE_PAGE) offsets.push(offset);
  const values = new Map();
  let runs = 0, done = 0;
  const worker = async () => {
    while (offsets.length) {
      const offset = offsets.shift();
      const page = await api.compareSelection({ ...selection, offset, limit: COMPARE_PAGE, metrics: '/effort' });
      runs += page.runs.length;
      for (const run of page.runs) {
        for (const [pointer, v] of metricLeaves(run.metrics || {}, '', [])) {
          if (!values.has(pointer)) values.set(pointer, { finite: [], missing: 0 });
          const entry = values.get(pointer);
          if (Number.isFinite(v)) entry.finite.push(v);
          else entry.missing += 1;
        }
      }
      onProgress(++done, Math.ceil(total / COMPARE_PAGE));
    }
  };
  await Promise.all([worker(), worker()]);
  const metrics = [];
  for (const [pointer, { finite, missing }] of values) {
    finite.sort((a, b) => a - b);
    const n = finite.length;
    // A run without the metric (no solver on a kinematic law) counts as missing too.
    const absent = runs - n - missing;
    const median = n === 0 ? NaN : n % 2 ? finite[(n - 1) / 2] : (finite[n / 2 - 1] + finite[n / 2]) / 2;
    const mean = n === 0 ? NaN : finite.reduce((s, v) => s + v, 0) / n;
    metrics.push({ pointer, count: n, missing: missing + Math.max(0, absent), min: finite[0], median, mean, max: finite[n - 1] });
  }
  metrics.sort((a, b) => a.pointer.localeCompare(b.pointer));
  return { runs, metrics };
}

// The statistics as a table; the units are those of each metric (the run's metric table).
export function aggregateTable(result) {
  const table = element('table', { class: 'metrics', id: 'compare-aggregates-table' });
  table.append(element('thead', {}, [element('tr', {}, ['metric', 'runs', 'missing/NaN', 'min', 'median', 'mean', 'max'].map((h) => element('th', { class: h === 'metric' ? '' : 'num', text: h })))]));
  const body = element('tbody');
  for (const m of result.metrics) {
    const cell = (v) => element('td', { class: 'num mono', text: Number.isFinite(v) ? formatNumber(v, 4) : '—' });
    body.append(element('tr', { 'data-pointer': m.pointer, 'data-count': String(m.count), 'data-min': String(m.min), 'data-max': String(m.max) }, [
      element('td', { class: 'mono', text: m.pointer }),
      element('td', { class: 'num', text: String(m.count) }),
      element('td', { class: 'num', text: String(m.missing) }),
      cell(m.min), cell(m.median), cell(m.mean), cell(m.max),
    ]));
  }
  table.append(body);
  return table;
}

// Runs `task(item, index)` over `items` with at most `limit` in flight (the compare view of 100
// runs asks the server one request per run: details, series, golden checks; never all at
// once). Resolves to the results in the items' order; `onEach(done, total)` after each. A task
// that throws rejects the whole map unless it catches itself.
export async function mapLimited(items, limit, task, onEach = () => {}) {
  const results = new Array(items.length);
  let next = 0, done = 0;
  const worker = async () => {
    while (next < items.length) {
      const i = next++;
      results[i] = await task(items[i], i);
      onEach(++done, items.length);
    }
  };
  await Promise.all(Array.from({ length: Math.min(limit, items.length) }, worker));
  return results;
}
