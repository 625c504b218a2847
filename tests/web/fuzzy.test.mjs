// Browser test of paper 004's presets on the dashboard: a live fuzzy-slip run (IT2) shows the
// slip acting on the robot, the wheel-speed tracking and the fuzzy weights' evolution (the
// scene hook web/js/scenes/fuzzy_slip.js), and these charts grow while the run streams; the
// stored T1 run opens with the same charts filled.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { shareSession, until } from './harness.mjs';

let session;
let page;

shareSession({}, (started) => ([session, page] = [started, started.page]));

const CHARTS = {
  '#chart-ch-fuzzy_slip': 3,
  '#chart-ch-fuzzy_wheel_speed': 4,
  '#chart-ch-fuzzy_weights_position': 4,
  '#chart-ch-fuzzy_weights_velocity': 4,
};

test('fuzzy-slip started from the form grows its slip, wheel-speed and weight charts live', async () => {
  await session.open('/');
  await page.locator('#preset-select').selectOption('fuzzy-slip');
  await page.waitForFunction(() => document.querySelector('#preset-summary').textContent === 'fuzzy-slip');
  const id = await session.startFromForm({ realtimeFactor: 2 });
  await page.waitForFunction(() => document.body.dataset.runStatus === 'running', null, { timeout: 15000 });
  // The form sent the preset's controller unchanged (its true_disturbances list included).
  const stored = await session.getJson(`/api/runs/${id}`);
  assert.equal(stored.scenario.controller.type, 'fuzzy-it2');
  assert.equal(stored.scenario.controller.params.true_disturbances.length, 5);
  assert.equal(stored.scenario.reference.type, 'sequence');
  for (const chart of Object.keys(CHARTS)) await page.locator(chart).waitFor({ timeout: 10000 });
  const first = {};
  for (const chart of Object.keys(CHARTS))
    first[chart] = await until(`live points on ${chart}`, async () => (await session.points(chart)) > 0 && session.points(chart));
  await page.waitForTimeout(2000);
  for (const [chart, series] of Object.entries(CHARTS)) {
    assert.ok((await session.points(chart)) > first[chart], `${chart} did not grow while the run streamed`);
    assert.equal(await page.locator(chart).getAttribute('data-live-series'), String(series), `${chart}: a series has no data`);
  }
  const slipLegend = await page.locator('#chart-ch-fuzzy_slip .u-legend th').allTextContents();
  for (const label of ['right', 'left', 'lateral'])
    assert.ok(slipLegend.some((l) => l.includes(label)), `the slip chart lacks ${label}: ${slipLegend.join(' | ')}`);
  await session.screenshot('fuzzy-01-live.png');
  await session.sendJson('POST', `/api/runs/${id}/stop`);
});

test('a stored fuzzy-slip-t1 run opens with the same charts filled', async () => {
  const created = await session.sendJson('POST', '/api/runs', { preset: 'fuzzy-slip-t1', overrides: { '/realtime_factor': 0, '/duration': 25 } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  await until(`run ${id} to finish`, async () => (await session.getJson(`/api/runs/${id}`)).status === 'finished', 60000);
  await session.open(`/#run=${id}`);
  await page.locator('#replay').waitFor({ state: 'visible', timeout: 15000 });
  for (const [chart, series] of Object.entries(CHARTS)) {
    await page.locator(chart).waitFor({ timeout: 10000 });
    await until(`points on ${chart}`, async () => (await session.points(chart)) > 1000);
    assert.equal(await page.locator(chart).getAttribute('data-live-series'), String(series), `${chart}: a series has no data`);
  }
  // The generic groups still chart the rest (the fuzzy outputs), and the slip truth is not
  // charted twice.
  await page.locator('#chart-ch-fuzzy_position').waitFor({ state: 'attached', timeout: 10000 });
  assert.equal(await page.locator('#chart-ch-slip').count(), 0);
  await session.screenshot('fuzzy-02-stored-t1.png');
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
