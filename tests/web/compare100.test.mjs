// Browser test of the compare view at 100 runs (issue 12, "Compare at scale"): a 100-member k1
// sweep of a 2 s kanayama-circle opens in the compare view; its legend is a searchable list
// (a click highlights one run in every plot), the runs take 100 distinct colours or a colour
// map over k1 with a colour bar in k1's unit, the run table of parameters and metrics sorts
// and filters, and the difference to the golden run (a member made the preset's golden) plots
// every run with the tolerance band and lists pass/fail per channel from the check route.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { shareSession, until } from './harness.mjs';

const MEMBERS = 100;
const K1 = Array.from({ length: MEMBERS }, (_, i) => +(0.6 + 0.02 * i).toFixed(2)); // 0.6 … 2.58 1/s
const GOLDEN_INDEX = 20; // k1 = 1, the preset's own
let session;
let page;
let batch, members, golden;

shareSession({ open: '/' }, (started) => ([session, page] = [started, started.page]));

test(`a ${MEMBERS}-run sweep opens in the compare view with a legend list`, async () => {
  const answer = await session.sendJson('POST', '/api/batches', {
    name: 'compare 100',
    base: { preset: 'kanayama-circle', overrides: { '/duration': 2, '/record/rate': 50 } },
    mode: 'grid',
    parameters: [{ pointer: '/controller/params/k1', values: K1 }],
    max_parallel: 2,
  });
  assert.equal(answer.status, 201, JSON.stringify(answer.body));
  batch = answer.body.id;
  await until('the batch to finish', async () => (await session.getJson(`/api/batches/${batch}`)).status === 'finished', 120000, 300);
  const comparison = await session.getJson(`/api/compare?batch=${batch}&metrics=/effort`);
  members = comparison.runs.map((r) => r.id);
  assert.equal(members.length, MEMBERS);
  const k1 = comparison.parameters.find((p) => p.pointer === '/controller/params/k1').values;
  golden = members[k1.indexOf(1)];
  assert.equal(k1.indexOf(1), GOLDEN_INDEX);
  assert.equal((await session.sendJson('PUT', '/api/presets/kanayama-circle/golden', { run_id: golden })).status, 200);

  const asked = [];
  const onRequest = (r) => asked.push(new URL(r.url()).pathname);
  page.on('request', onRequest);
  await session.open(`/#batch=${batch}`);
  await page.locator('#compare-panel[data-state="ready"]').waitFor({ timeout: 60000 });
  page.off('request', onRequest);
  // The samples came 25 runs an answer (GET /api/compare/series), not one request per run.
  assert.equal(asked.filter((p) => /^\/api\/runs\/\d+\/series$/.test(p)).length, 0);
  const many = asked.filter((p) => p === '/api/compare/series').length;
  assert.ok(many >= 4 && many <= 8, `${many} GET /api/compare/series`);
  const legend = page.locator('#compare-runs-legend');
  assert.equal(await legend.locator('li.compare-run').count(), MEMBERS);
  assert.match(await page.locator('#compare-legend-count').textContent(), /^100 runs$/);
  assert.doesNotMatch(await legend.textContent(), /null|undefined|NaN/);
  // 100 distinct colours (none repeats after 10).
  const swatches = await legend.locator('li.compare-run .swatch').evaluateAll((nodes) => nodes.map((n) => n.style.background));
  assert.equal(new Set(swatches).size, MEMBERS);
  // The hover title names the run and its values with units.
  const title = await legend.locator(`li[data-run="${golden}"]`).getAttribute('title');
  assert.match(title, new RegExp(`^#${golden} `));
  assert.match(title, /k1: 1 1\/s/);
  assert.match(title, /RMS ‖e_p‖: [\d.e-]+ m/);
  // The legend box keeps its size (the list scrolls), the plots keep theirs.
  const box = await legend.boundingBox();
  assert.ok(box.height <= 345, `legend ${box.height} px high`);
  assert.ok((await page.locator('#compare-chart').boundingBox()).height > 250);
  await session.screenshot('compare100-legend.png');

  // Search: the run whose k1 is 2.58 (the last) is found by its value.
  await legend.locator('#compare-legend-search').fill('k1: 2.58');
  assert.equal(await legend.getAttribute('data-shown'), '1');
  assert.equal(await legend.locator('li.compare-run:not([hidden])').getAttribute('data-run'), String(members[MEMBERS - 1]));
  await legend.locator('#compare-legend-search').fill('');
  assert.equal(await legend.getAttribute('data-shown'), String(MEMBERS));
});

test('a click on a legend row highlights that run in every plot, again releases it', async () => {
  const id = members[50];
  const row = page.locator(`#compare-runs-legend li[data-run="${id}"]`);
  await row.click();
  assert.equal(await page.locator('#compare-panel').getAttribute('data-highlighted'), String(id));
  assert.match(await row.getAttribute('class'), /highlighted/);
  assert.match(await page.locator(`#compare-run-table tr[data-run="${id}"]`).getAttribute('class'), /highlighted/);
  assert.equal(await page.locator('#compare-chart').getAttribute('data-highlighted'), '50');
  // In the SVG plots the other runs fade.
  const faded = await page.locator('#compare-parallel polyline[data-run]').evaluateAll((lines) => lines.filter((l) => l.style.opacity === '0.12').length);
  assert.equal(faded, MEMBERS - 1);
  await session.screenshot('compare100-highlight.png');
  await row.click();
  assert.equal(await page.locator('#compare-panel').getAttribute('data-highlighted'), '');
  assert.equal(await page.locator('#compare-chart').getAttribute('data-highlighted'), '');
});

test('colour by k1: a sequential map with a colour bar in 1/s', async () => {
  await page.locator('#compare-color-by').selectOption('/controller/params/k1');
  const bar = page.locator('#compare-colorbar');
  await bar.waitFor();
  assert.equal(Number(await bar.getAttribute('data-min')), 0.6);
  assert.equal(Number(await bar.getAttribute('data-max')), 2.58);
  assert.equal(await bar.getAttribute('data-unit'), '1/s');
  assert.match(await bar.textContent(), /k1 \[1\/s\].*0\.6 1\/s.*2\.58 1\/s/);
  // The ends of the map: the lowest k1 dark purple, the highest yellow (viridis).
  const color = (id) => page.locator(`#compare-runs-legend li[data-run="${id}"] .swatch`).evaluate((n) => getComputedStyle(n).backgroundColor);
  assert.equal(await color(members[0]), 'rgb(68, 1, 84)');
  assert.equal(await color(members[MEMBERS - 1]), 'rgb(253, 231, 37)');
  assert.equal(await page.locator(`#compare-runs-legend li[data-run="${members[0]}"] .compare-run-value`).textContent(), '0.6 1/s');
  await session.screenshot('compare100-colour-by-k1.png');
  await page.locator('#compare-color-by').selectOption('run');
  assert.equal(await page.locator('#compare-colorbar').count(), 0);
});

test('the run table holds parameters and metrics with units, sorts and filters', async () => {
  const table = page.locator('#compare-run-table');
  const headers = await table.locator('thead th').allTextContents();
  assert.ok(headers.includes('k1 [1/s]'), headers.join(' | '));
  assert.ok(headers.includes('RMS ‖e_p‖ [m]'), headers.join(' | '));
  assert.equal(await table.locator('tbody tr').count(), MEMBERS);
  const firstRun = () => table.locator('tbody tr').first().getAttribute('data-run').then(Number);
  await table.locator('th[data-key="/controller/params/k1"]').click();
  assert.equal(await table.getAttribute('data-sort-order'), 'asc');
  assert.equal(await firstRun(), members[0]);
  await table.locator('th[data-key="/controller/params/k1"]').click();
  assert.equal(await table.getAttribute('data-sort-order'), 'desc');
  assert.equal(await firstRun(), members[MEMBERS - 1]);
  // By a metric: the rows come in order of their RMS error.
  await table.locator('th[data-key="/errors/position_error/rms"]').click();
  const rmsColumn = headers.indexOf('RMS ‖e_p‖ [m]');
  const rms = await table.locator('tbody tr').evaluateAll((rows, c) => rows.map((r) => Number(r.children[c].textContent)), rmsColumn);
  for (let i = 1; i < rms.length; i++) assert.ok(rms[i] >= rms[i - 1], `row ${i}: ${rms[i]} after ${rms[i - 1]}`);
  assert.equal(await table.locator('td.best').count() >= 1, true);
  // The filter box: a k1 value picks its row.
  await page.locator('#compare-table-filter').fill('2.58');
  assert.equal(await table.getAttribute('data-rows'), '1');
  await page.locator('#compare-table-filter').fill('');
  assert.equal(await table.getAttribute('data-rows'), String(MEMBERS));
  await session.screenshot('compare100-table.png');
});

test('difference to the golden run: every run with the tolerance band, pass/fail per channel', async () => {
  const view = page.locator('#compare-baseline-view');
  await page.locator('#compare-baseline-view[data-state="ready"]').waitFor();
  assert.equal(await view.locator('#compare-baseline').inputValue(), String(golden));
  assert.match(await view.locator(`#compare-baseline option[value="${golden}"]`).textContent(), /golden of kanayama-circle/);
  const chart = view.locator('#compare-diff-chart');
  assert.equal(await chart.getAttribute('data-channel'), 'x_e');
  assert.equal(await view.locator('#compare-tol-abs-unit').textContent(), 'm');
  assert.equal(await chart.getAttribute('data-axis-label'), 'x_e − baseline [m]');
  assert.equal(await chart.getAttribute('data-runs'), String(MEMBERS));
  assert.ok(Number(await chart.getAttribute('data-points')) > 50);
  assert.ok(Number(await chart.getAttribute('data-outside')) > 0, 'no run leaves a 1 mm band although k1 spans 0.6–2.58');

  // Only the plotted channel, 5 mm: the runs nearest k1 = 1 pass, the far ones fail.
  await view.locator('#compare-check-scope').selectOption('channel');
  await view.locator('#compare-tol-abs').fill('0.005');
  await view.locator('#compare-tol-abs').dispatchEvent('change');
  await page.locator('#compare-baseline-view[data-state="ready"]').waitFor();
  await view.locator('#compare-check-run').click();
  await page.locator('#compare-check-results[data-state="ready"]').waitFor({ timeout: 30000 });
  const verdicts = await view.locator('#compare-check-table tbody tr').evaluateAll((rows) => rows.map((r) => [Number(r.dataset.run), r.dataset.pass]));
  assert.equal(verdicts.length, MEMBERS - 1);
  assert.ok(!verdicts.some(([id]) => id === golden), 'the baseline was checked against itself');
  const verdictOf = new Map(verdicts);
  assert.equal(verdictOf.get(members[GOLDEN_INDEX - 1]), 'true');
  assert.equal(verdictOf.get(members[GOLDEN_INDEX + 1]), 'true');
  assert.equal(verdictOf.get(members[0]), 'false');
  assert.equal(verdictOf.get(members[MEMBERS - 1]), 'false');
  assert.equal(await view.locator(`#compare-check-table tr[data-run="${members[0]}"] td[data-channel="x_e"]`).textContent(), '✗');
  assert.equal(await view.locator('#compare-check-table thead th.check-channel').allTextContents().then((a) => a.join()), 'x_e');
  // The server's verdicts agree with the route asked directly.
  const direct = await session.sendJson('POST', `/api/runs/${members[GOLDEN_INDEX + 1]}/check`, { baseline: golden, default: { abs: 0.005, rel: 0, time: 0 }, channels: { x_e: { abs: 0.005, rel: 0, time: 0 } }, only_listed: true });
  const far = await session.sendJson('POST', `/api/runs/${members[MEMBERS - 1]}/check`, { baseline: golden, channels: { x_e: { abs: 0.005, rel: 0, time: 0 } }, only_listed: true });
  assert.equal(direct.body.pass, true);
  assert.equal(far.body.pass, false);
  // The legend of the check: how many pass, and the plot's own count of runs leaving the band.
  const passed = verdicts.filter(([, pass]) => pass === 'true').length;
  assert.ok(passed >= 2 && passed < MEMBERS - 1, `${passed} pass`);
  assert.equal(await view.locator('#compare-check-results').getAttribute('data-passed'), String(passed));
  await session.screenshot('compare100-diff-to-golden.png');

  // Every channel, with a tolerance of 100 (in each channel's unit): everything passes per channel.
  await view.locator('#compare-check-scope').selectOption('all');
  await view.locator('#compare-tol-abs').fill('100');
  await view.locator('#compare-tol-abs').dispatchEvent('change');
  await page.locator('#compare-baseline-view[data-state="ready"]').waitFor();
  assert.equal(await chart.getAttribute('data-outside'), '0');
  await view.locator('#compare-check-run').click();
  await page.locator('#compare-check-results[data-state="ready"]').waitFor({ timeout: 30000 });
  const channelCells = await view.locator('#compare-check-table td[data-channel]').evaluateAll((cells) => cells.map((c) => c.textContent));
  assert.ok(channelCells.length >= (MEMBERS - 1) * 5, `${channelCells.length} channel cells`);
  assert.ok(channelCells.every((c) => c === '✓'), 'a channel failed a 100-unit tolerance');

  // A tolerance typed with a comma is refused, naming the field.
  await view.locator('#compare-tol-abs').fill('1,5');
  await view.locator('#compare-tol-abs').dispatchEvent('change');
  assert.match(await view.locator('#compare-diff-note').textContent(), /abs = "1,5": a tolerance is a number ≥ 0/);
});

test('the Monte Carlo band is clipped to its plot box', async () => {
  await page.locator('#compare-band').click();
  const svg = page.locator('#compare-band-plot svg');
  await svg.waitFor({ timeout: 20000 });
  const clip = await svg.locator('g.band-plot-area').getAttribute('clip-path');
  const id = /url\(#(.+)\)/.exec(clip)[1];
  assert.equal(await svg.locator(`clipPath[id="${id}"] rect`).count(), 1);
  assert.equal(await svg.locator('g.band-plot-area polygon.band-ci').count(), 1);
});

test('the helpers: bounded concurrency, the check route\'s band, distinct colours', async () => {
  const result = await page.evaluate(async () => {
    const { mapLimited } = await import('/js/compare_scale.js');
    const { resample, toleranceBand } = await import('/js/compare_baseline.js');
    const { distinctColors, mapColors } = await import('/js/compare_colors.js');
    let inFlight = 0, most = 0;
    const order = await mapLimited([...Array(20).keys()], 4, async (i) => {
      most = Math.max(most, ++inFlight);
      await new Promise((r) => setTimeout(r, 5 + (i % 3) * 5));
      inFlight--;
      return i * 2;
    });
    // Baseline 0, 1, 2, 3 at t = 0..3: with time ± 1, lo/hi at t = 1 are 0 and 2; allowed = 0.5 + 0.1 · 2.
    const band = toleranceBand([0, 1, 2, 3], [0, 1, 2, 3], { abs: 0.5, rel: 0.1, time: 1 });
    return {
      most, order,
      upper: band.upper, lower: band.lower,
      resampled: resample([0, 1, 2], [0, 10, null], [-1, 0, 0.5, 1, 1.5, 2, 3]),
      distinct: new Set(distinctColors(100)).size, small: distinctColors(3),
      map: mapColors([1, null, 3, NaN]),
    };
  });
  assert.equal(result.most, 4);
  assert.deepEqual(result.order, [...Array(20).keys()].map((i) => i * 2));
  const close = (a, b) => a.every((v, i) => Math.abs(v - b[i]) < 1e-12);
  assert.ok(close(result.upper, [1 + 0.6 - 0, 2 + 0.7 - 1, 3 + 0.8 - 2, 3 + 0.8 - 3]), JSON.stringify(result.upper));
  assert.ok(close(result.lower, [0 - 0.6 - 0, 0 - 0.7 - 1, 1 - 0.8 - 2, 2 - 0.8 - 3]), JSON.stringify(result.lower));
  assert.deepEqual(result.resampled, [null, 0, 5, 10, null, null, null]);
  assert.equal(result.distinct, 100);
  assert.deepEqual(result.small, ['#1f77b4', '#d62728', '#2ca02c']);
  assert.equal(result.map.missing, 2);
  assert.deepEqual([result.map.min, result.map.max], [1, 3]);
  assert.deepEqual(result.map.colors, ['#440154', '#9aa3af', '#fde725', '#9aa3af']);
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
