// Browser test: every shipped preset runs from the dashboard. For each preset the server lists,
// pick it in the form, shorten it (2 s simulated, as fast as possible), press Start, and check
// that the run finishes, replays from the store with the top view drawn and at least one chart
// with data, and that the page raised no script error. New presets are covered as they ship.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { shareSession, until } from './harness.mjs';

let session;
let page;

shareSession({ open: '/' }, (started) => ([session, page] = [started, started.page]));

test('every preset starts from the form, finishes and replays with its views drawn', async () => {
  const { presets } = await session.getJson('/api/presets');
  assert.ok(presets.length >= 10, `only ${presets.length} presets listed`);
  const failures = [];
  for (const { name } of presets) {
    try {
      await session.choosePreset(name);
      await page.locator('[data-pointer="/duration"]').fill('2');
      const id = await session.startFromForm({ realtimeFactor: 0 });
      const run = await until(`${name}: run ${id} to end`, async () => {
        const r = await session.getJson(`/api/runs/${id}`);
        return ['finished', 'diverged', 'failed', 'stopped', 'interrupted'].includes(r.status) && r;
      }, 60000);
      assert.equal(run.status, 'finished', `${name}: ${run.status} ${run.message || ''}`);
      await page.locator('#replay').waitFor({ state: 'visible', timeout: 15000 });
      const withData = await until(`${name}: a chart with data`, async () => {
        const counts = await page.locator('#charts .chart-body').evaluateAll((nodes) => nodes.map((n) => Number(n.dataset.points || 0)));
        return counts.filter((c) => c > 10).length;
      }, 10000);
      assert.ok(withData >= 1, `${name}: no chart has data`);
      assert.ok((await session.inkFraction('#top-view')) > 0.01, `${name}: the top view is blank`);
    } catch (error) {
      failures.push(`${name}: ${error.message.split('\n')[0]}`);
    }
  }
  await session.screenshot('presets-last.png');
  assert.deepEqual(failures, []);
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
