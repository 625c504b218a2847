// Browser test of the Sweeps & tuning tab (web/js/research_panel.js, study_*.js): a small sweep
// started from the run form's "sweep this field" button (3 values of k1 x 2 seeds of a short,
// noisy kanayama-circle), the form and its JSON kept in step both ways, then after a reload the
// sweep reopened from the stored list with its results table (sortable) and the seeds grouped
// per value (n = 2, mean and the 95 % Student-t interval checked against the stored metrics);
// the share links; a small tuning reopened with its trials table, history, slices, contour and
// gain importance. Every plot's axes carry a title with a unit in brackets.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { shareSession, until } from './harness.mjs';

let session;
let page;

shareSession({ open: '/' }, (started) => ([session, page] = [started, started.page]));

const K1 = '/controller/params/k1';
const RMS = '/errors/position_error/rms';

async function openTab() {
  await page.locator('#tab-research').click();
  await page.locator('#research-panel[data-forms-ready="true"]').waitFor({ timeout: 15000 });
}

async function jsonOf(selector) {
  return JSON.parse(await page.locator(selector).inputValue());
}

// Every axis title of the plots under `root` names a unit: "quantity [unit]".
async function assertAxisUnits(root) {
  const titles = await page.locator(`${root} svg text.axis-title`).allTextContents();
  assert.ok(titles.length >= 2, `no axis titles under ${root}`);
  for (const title of titles) assert.match(title, /\[[^\]]+\]/, `axis title without a unit: "${title}"`);
}

// No plot title overprints an axis title (the tuning plot's old fault).
async function assertNoOverprint(root) {
  const overlaps = await page.locator(`${root} svg`).evaluateAll((svgs) =>
    svgs.flatMap((svg) => {
      const title = svg.querySelector('text[font-weight="bold"]');
      if (!title) return [];
      const a = title.getBoundingClientRect();
      return [...svg.querySelectorAll('text.axis-title')]
        .map((t) => t.getBoundingClientRect())
        .filter((b) => a.left < b.right && b.left < a.right && a.top < b.bottom && b.top < a.bottom)
        .map(() => title.textContent);
    }),
  );
  assert.deepEqual(overlaps, []);
}

let batchId;

test('a sweep started from "sweep this field": form and JSON both ways, 3 values x 2 seeds', async () => {
  await session.choosePreset('kanayama-circle');
  // An edit in the run form travels with the sweep as an override of the preset.
  await page.locator('#scenario-form [data-pointer="/controller/params/k2"]').fill('5');
  await page.locator(`#scenario-form .sweep-field-button[data-sweep-pointer="${K1}"]`).click();
  await page.locator('#research-panel').waitFor({ state: 'visible' });
  await page.locator(`#sf-form .sf-param[data-field="${K1}"]`).waitFor({ timeout: 10000 });

  // Prefilled: k1 of kanayama-circle, 3 steps around its value 1, 2 seeds.
  let doc = await jsonOf('#batch-json');
  assert.equal(doc.base.preset, 'kanayama-circle');
  assert.deepEqual(doc.base.overrides, { '/controller/params/k2': 5 });
  assert.deepEqual(doc.parameters.map((p) => [p.pointer, p.min, p.max, p.steps]), [[K1, 0.5, 2, 3]]);
  assert.deepEqual(doc.seeds, { first: 1, count: 2 });

  // Form -> JSON: a short run, and the scale switched to log.
  await page.locator('#sf-duration').fill('1');
  await page.locator('.sf-param .sf-scale').selectOption('log');
  doc = await jsonOf('#batch-json');
  assert.equal(doc.base.overrides['/duration'], 1);
  assert.equal(doc.parameters[0].scale, 'log');
  assert.match(await page.locator('#sf-members').textContent(), /^6 runs/);

  // JSON -> form: sensor noise (so the seeds differ), a name, a linear scale again.
  doc.name = 'browser sweep k1';
  doc.base.overrides['/sensor_noise/position_std'] = 0.02;
  delete doc.parameters[0].scale;
  await page.locator('#batch-json').fill(JSON.stringify(doc, null, 2));
  await until('the form to follow the JSON', async () => (await page.locator('#sf-name').inputValue()) === 'browser sweep k1');
  assert.equal(await page.locator('.sf-param .sf-scale').inputValue(), 'linear');
  // A broken JSON keeps the last valid document and says so.
  await page.locator('#batch-json').fill('{"name": ');
  assert.match(await page.locator('#sf-json-note').textContent(), /not valid/);
  await page.locator('#batch-json').fill(JSON.stringify(doc, null, 2));

  await page.locator('#batch-start').click();
  await until('the sweep to finish', async () => (await page.locator('#research-panel').getAttribute('data-batch-status')) === 'finished', 60000);
  batchId = Number(await page.locator('#research-panel').getAttribute('data-open-batch'));
  assert.ok(batchId > 0);
  assert.match(await page.locator('#batch-progress-text').textContent(), /6\/6 \(100 %\)/);
  assert.match(await page.evaluate(() => location.hash), new RegExp(`^#batch=${batchId}&view=study$`));
});

test('after a reload the sweep is reopened from the list: results, seed groups with 95 % CI, plot', async () => {
  await session.open('/');
  await openTab();
  const item = page.locator(`#batch-list li[data-id="${batchId}"]`);
  await item.waitFor({ timeout: 10000 });
  assert.equal(await item.getAttribute('data-status'), 'finished');
  assert.match(await item.textContent(), /browser sweep k1.*6\/6 runs/);
  await item.click();
  await page.locator(`#batch-results[data-state="ready"][data-batch="${batchId}"]`).waitFor({ timeout: 20000 });
  // The form shows the stored document again (ready to run once more).
  assert.equal(await page.locator('#sf-name').inputValue(), 'browser sweep k1');
  assert.equal((await jsonOf('#batch-json')).base.overrides['/sensor_noise/position_std'], 0.02);

  // One row per member.
  assert.equal(await page.locator('#batch-results-table tbody tr').count(), 6);
  // Sorted by RMS (a click on its header): ascending, then descending.
  const header = page.locator(`#batch-results-table th[data-key="m:${RMS}"]`);
  const column = async () => {
    const index = await header.evaluate((th) => [...th.parentNode.children].indexOf(th));
    return page.locator('#batch-results-table tbody tr').evaluateAll((rows, i) => rows.map((r) => Number(r.children[i].textContent)), index);
  };
  await header.click();
  const up = await column();
  assert.deepEqual(up, [...up].sort((a, b) => a - b));
  await header.click();
  const down = await column();
  assert.deepEqual(down, [...up].reverse());

  // Three groups of two seeds; mean and CI half-width as computed from the stored metrics.
  const rows = page.locator('#batch-groups-table tbody tr');
  assert.equal(await rows.count(), 3);
  assert.deepEqual(await rows.evaluateAll((r) => r.map((x) => x.dataset.n)), ['2', '2', '2']);
  const batch = await session.getJson(`/api/batches/${batchId}`);
  const compare = await session.getJson(`/api/compare?batch=${batchId}&metrics=${RMS}`);
  const rms = new Map(compare.runs.map((run, i) => [run.id, compare.metrics.find((m) => m.pointer === RMS).values[i]]));
  const first = batch.members.filter((m) => m.values[K1] === 0.5).map((m) => rms.get(m.run_id));
  assert.equal(first.length, 2);
  const mean = (first[0] + first[1]) / 2;
  const sd = Math.abs(first[0] - first[1]) / Math.SQRT2;
  const half = (12.706205 * sd) / Math.SQRT2; // t(0.975, 1) = 12.706205 (scipy.stats.t.ppf)
  assert.ok(sd > 0, 'the two seeds gave the same RMS: the noise override did not reach them');
  const cells = await page.locator('#batch-groups-table').evaluate((table, pointer) => {
    const keys = [...table.querySelectorAll('th')].map((th) => th.dataset.key);
    const row = [...table.querySelectorAll('tbody tr')].find((tr) => Number(tr.children[keys.indexOf(`v:/controller/params/k1`)].textContent) === 0.5);
    return { mean: row.children[keys.indexOf(`mean:${pointer}`)].textContent, ci: row.children[keys.indexOf(`ci:${pointer}`)].textContent };
  }, RMS);
  assert.ok(Math.abs(Number(cells.mean) - mean) <= 1e-3 * Math.abs(mean), `${cells.mean} vs ${mean}`);
  assert.ok(Math.abs(Number(cells.ci.replace('± ', '')) - half) <= 1e-3 * half, `${cells.ci} vs ${half}`);

  // The plot: three means with error bars against k1.
  await page.locator('#batch-ci-metric').selectOption(RMS);
  assert.equal(await page.locator('#batch-ci-plot circle.mean-point').count(), 3);
  assert.equal(await page.locator('#batch-ci-plot line.error-bar').count(), 3);
  await assertAxisUnits('#batch-ci-plot');
  assert.match(await page.locator('#batch-ci-plot text.x-title').textContent(), /k1 \[1\/s\]/);
  await assertNoOverprint('#batch-ci-plot');
  await page.locator('#batch-results-table').evaluate((node) => node.scrollIntoView({ block: 'start' }));
  await session.screenshot('studies-sweep-results.png');
  await page.locator('#batch-ci-plot').evaluate((node) => node.scrollIntoView({ block: 'end' }));
  await session.screenshot('studies-sweep-ci-plot.png');
});

test('a running sweep reopened after a reload shows its progress to the end', async () => {
  // Paced at 2x real time, one member at a time: about 4 s of wall time, so it still runs.
  const started = await session.sendJson('POST', '/api/batches', {
    name: 'paced sweep', base: { preset: 'kanayama-circle', overrides: { '/duration': 2, '/realtime_factor': 2 } },
    mode: 'grid', parameters: [{ pointer: K1, values: [1, 2] }], seeds: [1, 2], max_parallel: 1,
  });
  assert.equal(started.status, 201, JSON.stringify(started.body));
  const id = started.body.id;
  await session.open('/');
  await openTab();
  const item = page.locator(`#batch-list li[data-id="${id}"]`);
  await item.waitFor({ timeout: 10000 });
  assert.equal(await item.getAttribute('data-status'), 'running');
  await session.screenshot('studies-list-running.png');
  await item.click();
  const fractions = [];
  await until('the paced sweep to finish', async () => {
    // One read of both attributes: the page sets them together.
    const seen = await page.locator('#research-panel').evaluate((node) => ({ ...node.dataset }));
    if (seen.openBatch !== String(id) || seen.batchFraction === undefined) return false;
    fractions.push(Number(seen.batchFraction));
    return seen.batchStatus === 'finished';
  }, 30000, 100);
  assert.ok(fractions[0] < 1, `already done when reopened: ${fractions}`);
  for (let i = 1; i < fractions.length; i++) assert.ok(fractions[i] >= fractions[i - 1], `progress went back: ${fractions}`);
  assert.equal(fractions.at(-1), 1);
  await until('the list to show it finished', async () => (await item.getAttribute('data-status')) === 'finished');
  await page.locator(`#batch-results[data-state="ready"][data-batch="${id}"]`).waitFor({ timeout: 20000 });
  assert.equal(await page.locator('#batch-results-table tbody tr').count(), 4);
});

test('share links: #batch=ID&view=study opens the tab, #batch=ID still compares', async () => {
  await session.open(`/#batch=${batchId}&view=study`);
  await page.locator(`#batch-results[data-state="ready"][data-batch="${batchId}"]`).waitFor({ timeout: 20000 });
  assert.equal(await page.evaluate(() => document.body.dataset.tab), 'research');
  await session.open(`/#batch=${batchId}`);
  await page.locator('#compare-research[data-state="ready"][data-selection*="batch"]').waitFor({ timeout: 30000 });
  assert.equal(await page.evaluate(() => document.body.dataset.tab), 'compare');
});

test('a small tuning from the form, reopened: trials table, history, slices, contour, importance', async () => {
  await session.open('/');
  await openTab();
  await page.locator('#tf-form .tf-gain').first().waitFor();
  // Two gains (k1, k2): the example's third one removed in the form.
  await page.locator(`#tf-form .tf-gain[data-field="/controller/params/k3"] .tf-remove`).click();
  await page.locator('#tf-duration').fill('1');
  await page.locator('#tf-metric').fill(RMS);
  await page.locator('#tf-trials').fill('8');
  await page.locator('#tf-name').fill('browser tuning');
  const doc = await jsonOf('#tuning-json');
  assert.deepEqual(doc.gains.map((g) => g.pointer), [K1, '/controller/params/k2']);
  assert.equal(doc.objective.terms[0].metric, RMS);
  assert.equal(doc.objective.terms[0].weight, 1);
  assert.equal(doc.budget.trials, 8);
  await page.locator('#tf-direction').selectOption('maximize');
  assert.equal((await jsonOf('#tuning-json')).objective.terms[0].weight, -1);
  await page.locator('#tf-direction').selectOption('minimize');
  // Only the first term is in the form; the effort term of the example stays in the JSON.
  assert.equal((await jsonOf('#tuning-json')).objective.terms.length, 2);

  await page.locator('#tuning-start').click();
  await until('the tuning to finish', async () => ['finished', 'cancelled', 'failed'].includes(await page.locator('#research-panel').getAttribute('data-tuning-status')), 90000);
  assert.equal(await page.locator('#research-panel').getAttribute('data-tuning-status'), 'finished');
  const id = Number(await page.locator('#research-panel').getAttribute('data-open-tuning'));

  await session.open('/');
  await openTab();
  const item = page.locator(`#tuning-list li[data-id="${id}"]`);
  await item.waitFor({ timeout: 10000 });
  await item.click();
  await page.locator(`#tuning-history[data-state="ready"][data-tuning="${id}"]`).waitFor({ timeout: 20000 });
  const tuning = await session.getJson(`/api/tunings/${id}`);
  const trials = tuning.trials.length;
  assert.ok(trials >= 4 && trials <= 8, `${trials} trials`);
  assert.equal(await page.locator('#tuning-trials-table tbody tr').count(), trials);
  assert.equal(await page.locator('#tuning-trials-table tr.best-row').getAttribute('data-trial'), String(tuning.best.index));
  assert.equal(await page.locator('#tuning-history-plot polyline[data-series="best so far"]').count(), 1);
  assert.equal(await page.locator('#tuning-slices svg').count(), 2);
  assert.equal(await page.locator('#tuning-slices svg').first().locator('circle').count(), trials);
  assert.equal(await page.locator('#tuning-contour rect.contour-cell').count(), 24 * 24);
  assert.equal(await page.locator('#tuning-contour circle.contour-point').count(), trials);
  assert.equal(await page.locator('#tuning-importance-plot rect.importance-bar').count(), 2);
  const importance = JSON.parse(await page.locator('#tuning-history').getAttribute('data-importance'));
  for (const value of Object.values(importance)) assert.ok(value === null || (value >= 0 && value <= 1), JSON.stringify(importance));
  await assertAxisUnits('#tuning-history');
  await assertNoOverprint('#tuning-history');
  assert.equal(await page.locator('#tuning-history-plot text.y-title').textContent(), 'objective [m + input²·s]');
  assert.match(await page.locator('#tuning-objective-note').textContent(), /^objective position_error\/rms \+ 0\.001·effort \[m \+ input²·s\], minimised/);
  await page.locator('#tuning-results, #tuning-history').first().evaluate((node) => node.scrollIntoView({ block: 'start' }));
  await session.screenshot('studies-tuning-trials.png');
  await page.locator('#tuning-contour').evaluate((node) => node.scrollIntoView({ block: 'end' }));
  await session.screenshot('studies-tuning-plots.png');

  // The share link #tuning=ID opens it in the tab.
  await session.open(`/#tuning=${id}`);
  await page.locator(`#tuning-history[data-state="ready"][data-tuning="${id}"]`).waitFor({ timeout: 20000 });
  assert.equal(await page.evaluate(() => document.body.dataset.tab), 'research');
});

test('the statistics the tab shows: t quantiles, Spearman, grouping (against scipy)', async () => {
  const got = await page.evaluate(async () => {
    const stats = await import('/js/study_stats.js');
    const groups = stats.groupBySweptValues(
      [{ values: { a: 1 }, metrics: { m: 1 } }, { values: { a: 1 }, metrics: { m: 3 } }, { values: { a: 2 }, metrics: { m: NaN } }, { values: { a: 2 }, metrics: { m: 5 } }],
      ['a'], ['m']);
    return {
      t: [1, 2, 10, 30, 31, 50, 100, 1000].map((d) => stats.studentT975(d)),
      rho: [stats.spearman([1, 2, 3, 4, 5], [2, 1, 4, 3, 5]), stats.spearman([1, 1, 2, 3], [1, 2, 3, 3]), stats.spearman([1, 2, 3], [5, 5, 5])],
      groups: groups.map((g) => [g.values.a, g.count, g.stats.m.n, g.stats.m.excluded, g.stats.m.mean, g.stats.m.half]),
    };
  });
  // scipy.stats.t.ppf(0.975, dof) and scipy.stats.spearmanr(x, y).correlation.
  const t = [12.706205, 4.302653, 2.228139, 2.042272, 2.039513, 2.008559, 1.983972, 1.962339];
  got.t.forEach((v, i) => assert.ok(Math.abs(v - t[i]) < 2e-5, `t(${i}): ${v} vs ${t[i]}`));
  assert.ok(Math.abs(got.rho[0] - 0.8) < 1e-12 && Math.abs(got.rho[1] - 0.888888888888889) < 1e-12, JSON.stringify(got.rho));
  assert.ok(Number.isNaN(got.rho[2])); // a constant side has no rank correlation
  assert.deepEqual(got.groups[0].slice(0, 5), [1, 2, 2, 0, 2]);
  assert.ok(Math.abs(got.groups[0][5] - 12.706205) < 1e-5); // sd = √2, n = 2: half = t·√2/√2
  assert.deepEqual(got.groups[1].slice(0, 5), [2, 2, 1, 1, 5]);
  assert.ok(Number.isNaN(got.groups[1][5])); // one finite value: no interval
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
