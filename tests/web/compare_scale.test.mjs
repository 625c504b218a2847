// Browser test of the compare view of a batch larger than one compare page (500 runs,
// server/api/compare_handlers.cc): a 600-member Monte Carlo batch of a 0.5 s kanayama-circle opens
// in the compare view, which says how many members the batch has and what is sampled, pages its
// research half ("runs 1–500 of 600", then "runs 501–600 of 600") and summarises every metric
// over all 600 members, not over the sample.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { shareSession, until } from './harness.mjs';

const MEMBERS = 600;
let session;
let page;

shareSession({ open: '/' }, (started) => ([session, page] = [started, started.page]));

test(`the compare view of a ${MEMBERS}-member batch opens, pages and aggregates over all members`, async () => {
  const answer = await session.sendJson('POST', '/api/batches', {
    name: 'compare at scale',
    base: { preset: 'kanayama-circle', overrides: { '/duration': 0.5, '/record/rate': 10 } },
    seeds: { first: 1, count: MEMBERS },
    max_parallel: 2,
  });
  assert.equal(answer.status, 201, JSON.stringify(answer.body));
  const id = answer.body.id;
  await until('the batch to finish', async () => (await session.getJson(`/api/batches/${id}`)).status === 'finished', 120000, 500);

  await session.open(`/#batch=${id}`);
  await page.locator('#compare-panel[data-state="ready"]').waitFor({ timeout: 60000 });
  assert.match(await page.locator('#compare-hint').textContent(), new RegExp(`batch #${id}: ${MEMBERS} runs`));
  assert.equal(await page.locator('#compare-panel').getAttribute('data-members'), String(MEMBERS));
  assert.match(await page.locator('#compare-sample-note').textContent(), /a sample of 50 of 600 runs/);
  assert.equal(await page.locator('#compare-table tbody tr').count(), 50);

  // Aggregates: every metric counted over all 600 members (finite + missing = 600).
  assert.equal(await page.locator('#compare-aggregates').getAttribute('data-runs'), String(MEMBERS));
  const rows = await page.locator('#compare-aggregates-table tbody tr').evaluateAll((trs) =>
    trs.map((tr) => [tr.dataset.pointer, Number(tr.children[1].textContent), Number(tr.children[2].textContent)]));
  assert.ok(rows.length > 3, `only ${rows.length} aggregated metrics`);
  for (const [pointer, count, missing] of rows) assert.equal(count + missing, MEMBERS, pointer);
  const itae = rows.find(([pointer]) => pointer === '/errors/position_error/itae');
  assert.ok(itae && itae[1] === MEMBERS, JSON.stringify(itae));
  // min and max of /effort over all members, against the API's own two pages.
  const pages = [await session.getJson(`/api/compare?batch=${id}&limit=500&metrics=/effort`), await session.getJson(`/api/compare?batch=${id}&offset=500&limit=500&metrics=/effort`)];
  const effort = pages.flatMap((p) => p.metrics[0].values);
  assert.equal(effort.length, MEMBERS);
  const row = page.locator('#compare-aggregates-table tr[data-pointer="/effort"]');
  assert.equal(Number(await row.getAttribute('data-min')), Math.min(...effort));
  assert.equal(Number(await row.getAttribute('data-max')), Math.max(...effort));

  // The research half: one page of 500, then the last 100; the channel overlay is a sample.
  const research = page.locator('#compare-research');
  assert.match(await research.locator('#compare-page-text').textContent(), /runs 1–500 of 600/);
  assert.equal(await research.locator('#compare-page-prev').isDisabled(), true);
  assert.equal(await research.locator('#compare-parallel polyline[data-run]').count(), 500);
  assert.match(await research.locator('#compare-channel-note').textContent(), /a sample of 50 of 500 runs/);
  await session.screenshot('compare-scale.png');
  await research.locator('#compare-page-next').click();
  await page.locator('#compare-pager[data-offset="500"]').waitFor({ timeout: 30000 });
  await page.locator('#compare-research[data-state="ready"]').waitFor({ timeout: 30000 });
  assert.match(await research.locator('#compare-page-text').textContent(), /runs 501–600 of 600/);
  assert.equal(await research.locator('#compare-page-next').isDisabled(), true);
  assert.equal(await research.locator('#compare-parallel polyline[data-run]').count(), 100);
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
