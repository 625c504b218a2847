// The samples of the compared runs, asked once per view: the paths, the position errors, the
// channel overlay and the difference to baseline all read one run's channels from here, so a
// 100-run compare sends one GET /api/runs/{id}/series per run (a few at a time), not one per
// plot. Every run is thinned to the same number of points.

import { api } from './api.js';
import { mapLimited } from './compare_scale.js';

const CONCURRENCY = 6; // requests in flight (a browser's per-host limit)

export class SeriesCache {
  constructor(points) {
    this.points = points;
    this.runs = new Map(); // id → {values: {t, channel: [...]}, asked: Set of channels}
  }

  // Fetches the `channels` (those each run recorded: available(id) → Set, or all) of `ids` that
  // are not here yet: one request per run.
  async load(ids, channels, available = () => null) {
    const missing = [];
    for (const id of ids) {
      const entry = this.runs.get(id);
      const has = available(id);
      const wanted = channels.filter((c) => (!has || has.has(c)) && !(entry && entry.asked.has(c)));
      if (wanted.length) missing.push([id, wanted]);
    }
    await mapLimited(missing, CONCURRENCY, async ([id, wanted]) => {
      const answer = await api.series(id, wanted.includes('t') ? wanted : ['t', ...wanted], this.points).catch(() => null);
      if (!this.runs.has(id)) this.runs.set(id, { values: {}, asked: new Set() });
      const entry = this.runs.get(id);
      if (!answer) return; // e.g. a channel this run lacks (guessed from another run): asked again with its own
      for (const c of wanted) entry.asked.add(c);
      const values = (answer && answer.values) || {};
      // A run's t is the same in every answer (same run, same thinning); should it ever differ,
      // the columns asked before are dropped rather than paired with the wrong times.
      if (entry.values.t && values.t && values.t.length !== entry.values.t.length) {
        entry.values = {};
        entry.asked = new Set(wanted);
      }
      for (const [name, column] of Object.entries(values)) if (!(name in entry.values)) entry.values[name] = column;
    });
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
