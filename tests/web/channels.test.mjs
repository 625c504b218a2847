// Browser test of the generic channel charts and the scene hooks (web/js/channel_groups.js,
// web/js/scene_hooks.js, web/js/scenes/): a run of a controller that records its own channels
// shows them without the page knowing the controller. Paper 002's output-feedback preset records
// the observer's estimates and the disturbance estimate next to the true disturbance; paper 000's
// ARFL records its look-ahead point. Both are run through the REST API, opened from the URL like
// a shared link, and checked for: the estimate-vs-true chart with points, the picker that shows a
// hidden group, the estimated pose and the look-ahead point on the top view's legend, and the
// live stream filling the same charts.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { shareSession, until } from './harness.mjs';

let session;
let page;

shareSession({}, (started) => ([session, page] = [started, started.page]));

async function finishedRun(preset, overrides) {
  const created = await session.sendJson('POST', '/api/runs', { preset, overrides });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  await until(`run ${id} to finish`, async () => (await session.getJson(`/api/runs/${id}`)).status === 'finished', 60000);
  return id;
}

test('a stored output-feedback run charts its estimates, the true disturbance and its estimated pose', async () => {
  const id = await finishedRun('output-feedback-circle', { '/duration': 10, '/realtime_factor': 0 });
  await session.open(`/#run=${id}`);
  await page.locator('#replay').waitFor({ state: 'visible', timeout: 15000 });
  // τ_d estimate and truth share one chart (quantity tau_d), with all four series.
  const disturbance = page.locator('#chart-ch-tau_d');
  await disturbance.waitFor({ timeout: 10000 });
  await until('points on the disturbance chart', async () => (await session.points('#chart-ch-tau_d')) > 100);
  const labels = await disturbance.locator('.u-legend th').allTextContents();
  for (const name of ['tau_d_estimate_right', 'tau_d_estimate_left', 'tau_d_true_right', 'tau_d_true_left'])
    assert.ok(labels.some((l) => l.includes(name)), `the disturbance chart lacks ${name}: ${labels.join(' | ')}`);
  assert.equal(await disturbance.getAttribute('data-live-series'), '4', 'a disturbance series has no data');
  // v, its reference, its desired value and its estimate on one chart.
  const velocity = await page.locator('#chart-ch-v .u-legend th').allTextContents();
  for (const name of ['v_ref', 'v_d', 'v_hat']) assert.ok(velocity.some((l) => l.includes(name)), `the v chart lacks ${name}: ${velocity.join(' | ')}`);
  assert.equal(await page.locator('#chart-ch-v').getAttribute('data-live-series'), '4', 'a velocity series has no data');
  // More groups than are shown at first: the picker shows a hidden one, with its points.
  const picker = page.locator('#channel-picker');
  await picker.waitFor();
  const unticked = picker.locator('input[type="checkbox"]:not(:checked)');
  assert.ok((await unticked.count()) >= 1, 'every group is shown: the picker has nothing to toggle');
  const group = await unticked.first().getAttribute('data-group');
  const hidden = picker.locator(`input[data-group="${group}"]`);
  const node = page.locator(`.chart[data-group="${group}"]`);
  assert.equal(await node.isVisible(), false);
  await hidden.check();
  assert.equal(await node.isVisible(), true, `ticking ${group} did not show its chart`);
  assert.ok(Number(await node.locator('.chart-body').getAttribute('data-points')) > 100);
  await hidden.uncheck();
  assert.equal(await node.isVisible(), false);
  // The scene hook draws the observer's estimated pose on the top view.
  assert.match(await page.locator('#top-view-legend').textContent(), /estimated pose/);
  await session.screenshot('channels-01-output-feedback.png');
});

test('a live ARFL run fills its generic charts and shows the look-ahead point', async () => {
  const created = await session.sendJson('POST', '/api/runs', { preset: 'arfl-circle', overrides: { '/realtime_factor': 2, '/duration': 60 } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  await session.open(`/#run=${id}`);
  await page.waitForFunction(() => document.body.dataset.runStatus === 'running', null, { timeout: 15000 });
  const chart = '#chart-ch-look_ahead_error';
  await page.locator(chart).waitFor({ timeout: 10000 });
  const before = await until('live points on the look-ahead error chart', async () => (await session.points(chart)) > 0 && session.points(chart));
  await page.waitForTimeout(1500);
  assert.ok((await session.points(chart)) > before, 'the look-ahead error chart did not grow while the run streamed');
  assert.equal(await page.locator(chart).getAttribute('data-live-series'), '3', 'a look-ahead error series has no live data');
  assert.match(await page.locator('#top-view-legend').textContent(), /look-ahead point/);
  await session.screenshot('channels-02-arfl-live.png');
  await session.sendJson('POST', `/api/runs/${id}/stop`);
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
