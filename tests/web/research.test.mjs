// Browser test of the research loop (docs/research-api.md): compare three runs, toggle "show
// only differences", export the comparison as CSV, start a small batch from the Research tab and
// watch its progress reach 100 %, then compare the batch and check it against a golden run.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { shareSession, until } from './harness.mjs';

let session;
let page;

async function startRun(overrides) {
  const answer = await session.sendJson('POST', '/api/runs', { preset: 'kanayama-circle', overrides: { '/duration': 2, ...overrides } });
  assert.equal(answer.status, 201, JSON.stringify(answer.body));
  return answer.body.id;
}

async function waitEnded(id) {
  return until(`run ${id} to end`, async () => {
    const run = await session.getJson(`/api/runs/${id}`);
    return !['queued', 'running'].includes(run.status) && run;
  });
}

shareSession({ open: '/' }, (started) => ([session, page] = [started, started.page]));

test('compare three runs, show only their differences, export CSV', async () => {
  const ids = [await startRun({}), await startRun({ '/controller/params/k1': 3 }), await startRun({ '/controller/params/k2': 6 })];
  for (const id of ids) assert.equal((await waitEnded(id)).status, 'finished');
  await session.open(`/#compare=${ids.join(',')}`);
  await page.locator('#compare-research[data-state="ready"]').waitFor({ timeout: 20000 });

  // Only differences (the default): k1 and k2, nothing the runs share.
  const shown = () => page.locator('#compare-parameters tbody tr').evaluateAll((rows) => rows.map((r) => [r.dataset.pointer, r.dataset.differs]));
  const differing = await shown();
  assert.deepEqual(differing.map(([p]) => p).sort(), ['/controller/params/k1', '/controller/params/k2']);
  await page.locator('#compare-only-differences').uncheck();
  const all = await shown();
  assert.ok(all.length > differing.length + 5, `only ${all.length} parameters with the switch off`);
  assert.ok(all.some(([p, d]) => p === '/controller/params/k3' && d === 'false'));
  await page.locator('#compare-only-differences').check();
  assert.equal((await shown()).length, 2);

  // The plots: one line per run in the parallel coordinates, one bar per run, the channel chart.
  assert.equal(await page.locator('#compare-parallel polyline[data-run]').count(), 3);
  assert.equal(await page.locator('#compare-bars rect[data-run]').count(), 3);
  await until('the channel chart to have data', async () => (await page.locator('#compare-channel-chart').getAttribute('data-points')) > 10);

  // CSV export: one header and one row per run, the differing gains as columns.
  const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#export-csv').click()]);
  const csv = fs.readFileSync(await download.path(), 'utf8');
  const lines = csv.trim().split('\n');
  assert.equal(lines.length, 4, csv);
  assert.ok(lines[0].startsWith('id,name,status,/controller/params/k1,/controller/params/k2,'), lines[0]);
  assert.ok(lines[2].startsWith(`${ids[1]},`) && lines[2].includes(',3,'), lines[2]);
  await session.screenshot('research-compare.png');

  // Golden: the first run as baseline; the second (k1 changed) fails, the first passes.
  await page.locator('#set-golden').click();
  await until('the golden note', async () => (await page.locator('#golden-note').textContent()).includes(`#${ids[0]}`));
  await page.locator('#check-golden').click();
  await page.locator(`#compare-checks li[data-run="${ids[1]}"]`).waitFor({ timeout: 10000 });
  assert.equal(await page.locator(`#compare-checks li[data-run="${ids[0]}"]`).getAttribute('class'), 'pass');
  assert.equal(await page.locator(`#compare-checks li[data-run="${ids[1]}"]`).getAttribute('class'), 'fail');
});

test('a small batch started from the dashboard reaches 100 %', async () => {
  await page.locator('#tab-research').click();
  // The panel's own example (a 3 x 3 grid over kanayama-circle's k1 and k2), shortened to 3 s.
  const batch = JSON.parse(await page.locator('#batch-json').inputValue());
  assert.equal(batch.mode, 'grid');
  batch.name = 'browser batch';
  batch.base.overrides['/duration'] = 3;
  await page.locator('#batch-json').fill(JSON.stringify(batch));
  await page.locator('#batch-start').click();
  const fractions = [];
  await until('the batch to finish', async () => {
    const fraction = Number(await page.locator('#research-panel').getAttribute('data-batch-fraction'));
    fractions.push(fraction);
    return (await page.locator('#research-panel').getAttribute('data-batch-status')) === 'finished';
  }, 60000, 50);
  for (let i = 1; i < fractions.length; i++) assert.ok(fractions[i] >= fractions[i - 1], `progress went back: ${fractions}`);
  assert.match(await page.locator('#batch-progress-text').textContent(), /9\/9 \(100 %\)/);
  assert.equal(await page.locator('#batch-progress').evaluate((node) => node.value), 1);
  await session.screenshot('research-batch.png');

  await page.locator('#batch-compare').click();
  await page.locator('#compare-research[data-state="ready"][data-selection*="batch"]').waitFor({ timeout: 30000 });
  assert.equal(await page.locator('#compare-parallel polyline[data-run]').count(), 9);
  assert.match(await page.evaluate(() => location.hash), /^#batch=\d+$/);
});

test('a stored run re-runs from the run view with the same samples', async () => {
  const id = await startRun({});
  await waitEnded(id);
  await session.open(`/#run=${id}`);
  await page.locator('#rerun-button').waitFor({ timeout: 15000 });
  await page.locator('#rerun-button').click();
  await page.waitForFunction((previous) => document.body.dataset.runId && document.body.dataset.runId !== String(previous), id, { timeout: 15000 });
  const again = Number(await page.evaluate(() => document.body.dataset.runId));
  assert.equal((await waitEnded(again)).status, 'finished');
  const check = await session.sendJson('POST', `/api/runs/${again}/check`, { baseline: id });
  assert.equal(check.body.pass, true, JSON.stringify(check.body.failed_channels));
  assert.equal((await session.getJson(`/api/runs/${again}/manifest`)).replayed_from, id);
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
