// Browser test of paper 003's wheeled mobile manipulator views (web/js/scenes/wmm.js): the
// wmm-helix preset (dcic) picked in the form and run to the end, then replayed: the top view
// shows the end effector's trail, the helix and the wall; the side view draws; the charts of the
// per-direction end-effector errors, the four torques and the contact force have their points;
// and the metrics carry the per-direction table the dashboard shows.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { shareSession, until } from './harness.mjs';

let session;
let page;

shareSession({ open: '/' }, (started) => ([session, page] = [started, started.page]));

test('wmm-helix runs from the form and draws its top view, side view and charts', async () => {
  await session.choosePreset('wmm-helix');
  const id = await session.startFromForm({ realtimeFactor: 0 });
  const run = await until(`run ${id} to end`, async () => {
    const r = await session.getJson(`/api/runs/${id}`);
    return ['finished', 'diverged', 'failed', 'stopped', 'interrupted'].includes(r.status) && r;
  }, 90000);
  assert.equal(run.status, 'finished', `${run.status} ${run.message || ''}`);
  await page.locator('#replay').waitFor({ state: 'visible', timeout: 15000 });

  // The top view: its legend names the scene's paths, and it has ink.
  const legend = await page.locator('#top-view-legend').textContent();
  for (const label of ['end-effector reference (helix)', 'end effector', 'wall x = 2 m'])
    assert.ok(legend.includes(label), `top view legend lacks "${label}": ${legend}`);
  assert.ok((await session.inkFraction('#top-view')) > 0.01, 'the top view is blank');

  // The side view drew every sample of the replay.
  const side = page.locator('#wmm-side-view');
  await side.waitFor({ timeout: 10000 });
  await until('the side view to draw', async () => Number(await side.getAttribute('data-drawn')) > 100);
  assert.ok((await session.inkFraction('#wmm-side-view')) > 0.02, 'the side view is blank');

  // Paper 003's statistics table beside the paper's Table II row for dcic.
  const table = await page.locator('#wmm-statistics table').textContent();
  assert.match(table, /e_max/);
  assert.match(table, /paper \(dcic\)/);
  assert.match(table, /0\.00250 \/ 0\.00200 \/ 0\.00540/);
  assert.match(await page.locator('#wmm-l2').textContent(), /τ_R [0-9.e-]+, τ_L [0-9.e-]+, τ_1 [0-9.e-]+, τ_2 [0-9.e-]+/);

  // The declared charts, with points in every series (25 s at 50 Hz: 1251 samples).
  for (const [chart, series] of [['#chart-ch-wmm-ee-error', 3], ['#chart-ch-wmm-torques', 4], ['#chart-ch-wmm-force', 4]]) {
    await page.locator(chart).waitFor({ timeout: 10000 });
    await until(`points on ${chart}`, async () => (await session.points(chart)) > 1000);
    assert.equal(await page.locator(chart).getAttribute('data-live-series'), String(series), `${chart}: a series has no data`);
  }

  // The API returns paper 003's per-direction statistics.
  const stored = await session.getJson(`/api/runs/${id}`);
  const errors = stored.metrics.errors;
  for (const d of ['ee_x_e', 'ee_y_e', 'ee_z_e']) for (const key of ['e_max', 'mean', 's2']) assert.ok(Number.isFinite(errors[d][key]), `${d}.${key} missing`);
  assert.ok(Number.isFinite(stored.metrics.inputs.u3.chattering_l2));
  await session.screenshot('wmm-helix.png');
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
