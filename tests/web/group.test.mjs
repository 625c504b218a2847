// Browser test of the robot-group scene (web/js/scenes/group.js): paper 001's formation-dmpc on
// the five-robot V (preset formation-five). A stored run opened from its link must draw every
// follower and its slot on the top view (legend entries come from the shapes drawn) with
// follower-coloured ink on the canvas, and chart the four formation errors and the minimum
// distance; a live run must grow those charts while it streams.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { shareSession, until } from './harness.mjs';

let session;
let page;

shareSession({}, (started) => ([session, page] = [started, started.page]));

const FOLLOWER_COLORS = ['#d62728', '#2ca02c', '#9467bd', '#8c564b'];

test('a stored formation-five run draws every robot and its slot and charts the formation', async () => {
  const created = await session.sendJson('POST', '/api/runs', { preset: 'formation-five', overrides: { '/duration': 20, '/realtime_factor': 0 } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  await until(`run ${id} to finish`, async () => (await session.getJson(`/api/runs/${id}`)).status === 'finished', 60000);
  await session.open(`/#run=${id}`);
  await page.locator('#replay').waitFor({ state: 'visible', timeout: 15000 });

  const items = page.locator('#top-view-legend .legend-item');
  const legend = await until('the group on the legend', async () => {
    const texts = (await items.allTextContents()).map((t) => t.trim());
    return texts.includes('robot 4') && texts;
  });
  for (const label of ['robot', 'robot trail'])
    assert.ok(legend.includes(label), `the lead's ${label} is not drawn: ${legend.join(' | ')}`);
  for (let k = 1; k <= 4; k += 1)
    for (const label of [`robot ${k}`, `slot of robot ${k}`, `robot ${k} trail`])
      assert.ok(legend.includes(label), `${label} is not drawn: ${legend.join(' | ')}`);

  // Ink: every follower's colour appears on the canvas (trails and bodies), not only in the legend.
  const inked = await page.evaluate((colors) => {
    const canvas = document.querySelector('#top-view');
    const { width, height } = canvas;
    const pixels = canvas.getContext('2d').getImageData(0, 0, width, height).data;
    const rgb = colors.map((hex) => [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)));
    const counts = colors.map(() => 0);
    for (let p = 0; p < pixels.length; p += 4)
      rgb.forEach(([r, g, b], c) => {
        if (Math.abs(pixels[p] - r) < 8 && Math.abs(pixels[p + 1] - g) < 8 && Math.abs(pixels[p + 2] - b) < 8) counts[c] += 1;
      });
    return counts;
  }, FOLLOWER_COLORS);
  inked.forEach((count, k) => assert.ok(count > 20, `robot ${k + 1}'s colour ${FOLLOWER_COLORS[k]} has ${count} pixels on the canvas`));

  const formation = page.locator('#chart-ch-formation_error');
  await formation.waitFor({ timeout: 10000 });
  await until('points on the formation chart', async () => (await session.points('#chart-ch-formation_error')) > 100);
  assert.equal(await formation.getAttribute('data-live-series'), '4', 'a follower has no formation-error data');
  const labels = await formation.locator('.u-legend th').allTextContents();
  for (let k = 1; k <= 4; k += 1) assert.ok(labels.some((l) => l.includes(`formation_error_r${k}`)), `no series for robot ${k}: ${labels.join(' | ')}`);
  await until('points on the distance chart', async () => (await session.points('#chart-ch-min_distance')) > 100);
  await session.screenshot('group-01-formation-five.png');
});

test('a live formation-five run grows its formation charts', async () => {
  const created = await session.sendJson('POST', '/api/runs', { preset: 'formation-five', overrides: { '/realtime_factor': 2, '/duration': 60 } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  await session.open(`/#run=${id}`);
  await page.waitForFunction(() => document.body.dataset.runStatus === 'running', null, { timeout: 15000 });
  for (const chart of ['#chart-ch-formation_error', '#chart-ch-min_distance']) {
    await page.locator(chart).waitFor({ timeout: 10000 });
    const first = await until(`live points on ${chart}`, async () => (await session.points(chart)) > 0 && session.points(chart));
    await page.waitForTimeout(1500);
    assert.ok((await session.points(chart)) > first, `${chart} did not grow while the run streamed`);
  }
  assert.ok((await page.locator('#top-view-legend .legend-item').allTextContents()).some((t) => t.trim() === 'slot of robot 4'), 'the slots are not drawn live');
  await session.screenshot('group-02-formation-five-live.png');
  await session.sendJson('POST', `/api/runs/${id}/stop`);
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
