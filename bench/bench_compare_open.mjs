#!/usr/bin/env node
// How long the dashboard's compare view of a large batch takes to open in headless Chromium
// (web/js/compare_view.js with web/js/compare_scale.js): a Monte Carlo batch of M members of a
// 0.5 s kanayama-circle recorded at 10 Hz is run on a fresh `wmrlab serve`, then /#batch=ID is
// opened R times. Per open it prints the ms from navigation to the first paint of the sampled
// paths and table (#compare-table filled), to the research half's first page, and to the view's
// "ready" (the metric aggregates over all M members included; the legend list, the run table
// and the difference-to-baseline plot of every shown run drawn), then one JSON line.
//
// Issue 12's figure is the 100-run compare: `--members 100` (a batch of up to 500 is shown whole:
// 100 paths, 100 legend rows, 100 table rows, 100 differences to the baseline).
//
// With --db STORE --batch ID it opens that store's batch instead (e.g. one merged from Slurm
// shards, docs/scale-out.md) and runs nothing.
//
//   node bench/bench_compare_open.mjs [--binary build/wmrlab] [--members 10000] [--repeats 3]
//   node bench/bench_compare_open.mjs --db store.db --batch 1 [--repeats 3]

const args = process.argv.slice(2);
const option = (name, fallback) => {
  const at = args.indexOf(`--${name}`);
  return at >= 0 ? args[at + 1] : fallback;
};
if (option('binary')) process.env.WMRLAB_BINARY = option('binary');
const members = Number(option('members', 10000));
const repeats = Number(option('repeats', 3));
// The harness reads WMRLAB_BINARY when it loads, hence the late import.
const { startSession, until } = await import('../tests/web/harness.mjs');

const session = await startSession({ db: option('db', '') });
const { page } = session;
try {
  let id = Number(option('batch', 0));
  let batchSeconds = null;
  if (!id) {
    const started = Date.now();
    const answer = await session.sendJson('POST', '/api/batches', {
      name: `compare bench ${members}`,
      base: { preset: 'kanayama-circle', overrides: { '/duration': 0.5, '/record/rate': 10 } },
      seeds: { first: 1, count: members },
    });
    if (answer.status !== 201) throw new Error(JSON.stringify(answer.body));
    id = answer.body.id;
    await until('the batch to finish', async () => (await session.getJson(`/api/batches/${id}`)).status === 'finished', 3600e3, 1000);
    batchSeconds = (Date.now() - started) / 1000;
    console.log(`batch of ${members} members ran in ${batchSeconds.toFixed(1)} s`);
  }

  const opens = [];
  for (let i = 0; i < repeats; i++) {
    await session.open('/');
    const t0 = Date.now();
    await page.evaluate((batch) => (location.hash = `batch=${batch}`), id);
    await page.locator('#compare-table table').waitFor({ timeout: 600e3 });
    const table = Date.now() - t0;
    await page.locator('#compare-research[data-state="ready"]').waitFor({ timeout: 600e3 });
    const research = Date.now() - t0;
    await page.locator('#compare-panel[data-state="ready"]').waitFor({ timeout: 600e3 });
    const ready = Date.now() - t0;
    const aggregated = Number(await page.locator('#compare-aggregates').getAttribute('data-runs')) || 0;
    const legendRows = await page.locator('#compare-run-list li').count();
    const diffRuns = Number(await page.locator('#compare-diff-chart').getAttribute('data-runs'));
    opens.push({ table, research, ready, aggregated, legendRows, diffRuns });
    console.log(`open ${i + 1}: table ${table} ms, research page ${research} ms, ready ${ready} ms (${legendRows} legend rows, ${diffRuns} runs minus the baseline, aggregates over ${aggregated} runs)`);
  }
  const median = (key) => opens.map((o) => o[key]).sort((a, b) => a - b)[Math.floor(opens.length / 2)];
  const max = (key) => Math.max(...opens.map((o) => o[key]));
  console.log(`median: table ${median('table')} ms, research ${median('research')} ms, ready ${median('ready')} ms (max ${max('ready')} ms)`);
  console.log(JSON.stringify({ batch: id, repeats, batch_s: batchSeconds, table_ms_median: median('table'), research_ms_median: median('research'),
    ready_ms_median: median('ready'), ready_ms_max: max('ready'), aggregated: opens.map((o) => o.aggregated), legend_rows: opens[0].legendRows, diff_runs: opens[0].diffRuns }));
} finally {
  await session.close();
}
