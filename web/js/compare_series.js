// The samples of the compared runs, asked once per view: the paths, the position errors, the
// channel overlay and the difference to baseline all read one run's channels from here. They
// come from GET /api/compare/series, RUNS_PER_REQUEST runs an answer, a few answers in flight
// (under load the number of requests, not the reads, was the cost of a 100-run compare:
// bench/bench_compare_open.mjs); a server without that route is asked GET /api/runs/{id}/series
// per run. Every run is thinned to the same number of points.

import { api, fetchWithToken } from './api.js';
import { plottable } from './format.js';
import { mapLimited } from './compare_scale.js';

const RUNS_PER_REQUEST = 25;
const CONCURRENCY = 3;         // answers in flight (the server has two I/O threads by default)
const SINGLE_CONCURRENCY = 6;  // per-run requests in flight (a browser's per-host limit)
const MAX_VALUES = 2000000;    // runs x columns x max_points the route answers at most

// One GET /api/compare/series: {id: values} of `ids`, or throws (older server, a run gone...).
async function fetchMany(ids, channels, points) {
  const search = new URLSearchParams({ ids: ids.join(','), channels: channels.join(','), max_points: String(points) });
  const response = await fetchWithToken(`/api/compare/series?${search}`, { headers: { Accept: 'application/json' } });
  if (!response.ok) throw new Error(`GET /api/compare/series: HTTP ${response.status}`);
  const answer = await response.json();
  const out = new Map();
  for (const run of answer.runs || []) {
    const values = {};
    for (const [name, column] of Object.entries(run.values || {})) values[name] = plottable(column);
    out.set(run.id, { values, missing: run.missing || [] });
  }
  return out;
}

export class SeriesCache {
  constructor(points) {
    this.points = points;
    this.runs = new Map(); // id → {values: {t, channel: [...]}, asked: Set of channels}
  }

  // Fetches the `channels` (those each run recorded: available(id) → Set, or all) of `ids` that
  // are not here yet.
  async load(ids, channels, available = () => null) {
    const missing = new Map(); // the wanted channels' key → ids
    for (const id of ids) {
      const entry = this.runs.get(id);
      const has = available(id);
      const wanted = channels.filter((c) => c !== 't' && (!has || has.has(c)) && !(entry && entry.asked.has(c)));
      if (!wanted.length) continue;
      const key = wanted.join(',');
      if (!missing.has(key)) missing.set(key, []);
      missing.get(key).push(id);
    }
    const requests = [];
    for (const [key, group] of missing) {
      const wanted = key.split(',');
      const per = Math.max(1, Math.min(RUNS_PER_REQUEST, Math.floor(MAX_VALUES / ((wanted.length + 1) * this.points))));
      for (let i = 0; i < group.length; i += per) requests.push([group.slice(i, i + per), wanted]);
    }
    await mapLimited(requests, CONCURRENCY, async ([group, wanted]) => {
      let answers = null;
      try {
        answers = await fetchMany(group, wanted, this.points);
      } catch {
        answers = null; // asked one by one below
      }
      if (answers) {
        for (const id of group) {
          const answer = answers.get(id);
          if (answer) this.store(id, wanted, answer.values);
        }
        return;
      }
      await mapLimited(group, SINGLE_CONCURRENCY, async (id) => {
        const answer = await api.series(id, ['t', ...wanted], this.points).catch(() => null);
        if (answer) this.store(id, wanted, answer.values || {});
      });
    });
  }

  store(id, wanted, values) {
    if (!this.runs.has(id)) this.runs.set(id, { values: {}, asked: new Set() });
    const entry = this.runs.get(id);
    // A run's t is the same in every answer (same run, same thinning); should it ever differ,
    // the columns asked before are dropped rather than paired with the wrong times.
    if (entry.values.t && values.t && values.t.length !== entry.values.t.length) {
      entry.values = {};
      entry.asked = new Set();
    }
    for (const c of wanted) entry.asked.add(c);
    for (const [name, column] of Object.entries(values)) if (!(name in entry.values)) entry.values[name] = column;
  }

  // The values of a run loaded so far ({t, x, ...}; {} when none).
  values(id) {
    const entry = this.runs.get(id);
    return entry ? entry.values : {};
  }

  // {t, v} of one channel, or null when the run has no such channel.
  channel(id, name) {
    const v = this.values(id);
    return v.t && v[name] ? { t: v.t, v: v[name] } : null;
  }
}
