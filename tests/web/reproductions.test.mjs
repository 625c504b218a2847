// Browser test of the Reproductions tab (web/js/reproductions.js, docs/studies.md) against a
// server whose study files are the engine's fixtures (tests/server/research/studies, seconds
// each): the claims grouped by paper with their words and where, "Run reduced" and "Run full"
// from the page until the verdict shows with its reason, the paper's value beside ours, the date
// and code version, and the links to the runs and the compare view; a screenshot in
// tests/web/artifacts/reproductions.png.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { repo, shareSession, until } from './harness.mjs';

// The server reads its studies from here (server/research/study_spec.h, FindStudiesDirectory).
process.env.WMRLAB_STUDIES_DIR = path.join(repo, 'tests', 'server', 'research', 'studies');

let session;
let page;

shareSession({}, (started) => ([session, page] = [started, started.page]));

const card = (name) => page.locator(`article[data-study="${name}"]`);
const badge = (name) => card(name).locator('.repro-head .verdict');

test('the tab lists every study by paper, with the claim and where', async () => {
  await session.open('/#reproductions');
  await page.locator('#reproductions-panel[data-loaded="true"]').waitFor({ timeout: 20000 });
  assert.equal(await page.locator('#reproductions-panel').isVisible(), true);
  assert.equal(await page.locator('#tab-reproductions').getAttribute('aria-selected'), 'true');
  const names = await page.locator('article[data-study]').evaluateAll((nodes) => nodes.map((n) => n.dataset.study).sort());
  assert.deepEqual(names, ['fixture-paired', 'fixture-sweep', 'fixture-threshold']);
  assert.equal(await page.locator('section.repro-paper[data-paper="000"]').count(), 1);
  assert.match(await card('fixture-threshold').locator('.repro-quote').textContent(), /falls below 1 mm within 10 s/);
  assert.equal(await badge('fixture-threshold').textContent(), 'not run yet');
  // A study without a reduced version cannot be run reduced.
  assert.equal(await card('fixture-sweep').locator('.repro-run-reduced').isDisabled(), true);
});

test('run reduced, then full, from the page: verdict, reason, values, provenance, links', async () => {
  await card('fixture-threshold').locator('.repro-run-reduced').click();
  await until('the reduced verdict', async () => (await badge('fixture-threshold').textContent()) === 'not reproduced (reduced run)', 60000);
  assert.match(await card('fixture-threshold').locator('.repro-reason').first().textContent(), /max final_error of kanayama = .* m fails < 0\.001 m/);

  await card('fixture-threshold').locator('.repro-run-full').click();
  await until('the full verdict', async () => (await badge('fixture-threshold').textContent()) === 'reproduced', 60000);
  const claim = card('fixture-threshold');
  // The paper's value beside ours (the fixture ties it to the max final error, in m).
  const row = await claim.locator('.repro-values tbody tr').first().locator('td').allTextContents();
  assert.equal(row[0], 'final position error');
  assert.equal(row[1], '0.001');
  assert.ok(Number(row[2]) > 0 && Number(row[2]) < 0.001, `ours: ${row[2]}`);
  assert.equal(row[3], 'm');
  const meta = await claim.locator('.repro-meta').textContent();
  assert.match(meta, /last run \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC · code 0\.\d+\.\d+/);
  assert.match(meta, /reduced: not reproduced/);
  const batchLink = claim.locator('a.repro-batch-link').first();
  assert.match(await batchLink.getAttribute('href'), /^\/#batch=\d+$/);
  const report = await session.base + (await claim.locator('a.repro-report-link').getAttribute('href'));
  const markdown = await (await fetch(report)).text();
  assert.match(markdown, /\*\*Verdict: reproduced\*\*/);

  // Our figures, inline.
  await claim.locator('.repro-figures summary').click();
  await until('the figures', async () => (await claim.locator('img.repro-figure').count()) >= 1);
  await session.screenshot('reproductions.png');
  assert.deepEqual(session.pageErrors, []);
});

test('a paired study with several verdicts, and a compare link over its runs', async () => {
  await session.open('/#reproductions');
  await page.locator('#reproductions-panel[data-loaded="true"]').waitFor({ timeout: 20000 });
  await card('fixture-paired').locator('.repro-run-reduced').click();
  await until('the paired verdicts', async () => (await card('fixture-paired').locator('.repro-verdicts li').count()) === 3 &&
    (await badge('fixture-paired').textContent()) !== 'not run yet', 60000);
  const reasons = await card('fixture-paired').locator('.repro-verdicts li').allTextContents();
  assert.ok(reasons.some((text) => /paired t = .*one-sided p = /.test(text)), reasons.join('\n'));
  const compare = await card('fixture-paired').locator('a.repro-compare-link').getAttribute('href');
  assert.match(compare, /^\/#compare=\d+(,\d+){7}$/);  // 2 groups x 4 seeds, reduced
  // The compare link opens the compare view on those runs; a group's link, its batch.
  await card('fixture-paired').locator('a.repro-compare-link').click();
  await until('the compare view', async () => page.locator('#compare-panel').isVisible());
  assert.match(await page.locator('#compare-hint').textContent(), /runs #\d+/);
  await session.open('/#reproductions');
  await page.locator('#reproductions-panel').waitFor({ state: 'visible', timeout: 20000 });
  await card('fixture-paired').locator('a.repro-batch-link').first().click();
  await until('the batch in the compare view', async () => /batch #\d+: 4 runs/.test(await page.locator('#compare-hint').textContent()));
  assert.deepEqual(session.pageErrors, []);
});
