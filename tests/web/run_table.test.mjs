// Browser test of issue 12's runs (web/js/run_table.js, run_table_form.js, param_form.js):
// three named kanayama runs started from the form with a tag keep their preset (provenance),
// are found by tag in the Runs table after a reload, one is renamed and one deleted inline;
// a bad query shows its error at the character; "edit this run" loads a run's preset and
// changes into the form; Watch live sets the realtime factor; `1,5` in a number field is an
// error on that field, never 15. Screenshots go to tests/web/artifacts.
//
//   WMRLAB_BINARY=build/wmrlab node --test tests/web/run_table.test.mjs

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startSession, until } from './harness.mjs';

const PRESET = 'kanayama-circle';
const TAG = 'thesis-s8';

let session;
let page;
const ids = [];

const getJson = (route) => session.getJson(route);

before(async () => {
  session = await startSession();
  page = session.page;
});

after(async () => {
  if (session) await session.close();
});

async function pickPreset(name) {
  await page.locator('#preset-select').selectOption(name);
  await page.waitForFunction((n) => document.querySelector('#preset-summary').textContent === n || document.querySelector('#preset-select').value === n, name);
  await page.locator('[data-pointer="/controller/params/k1"]').waitFor();
}

test('three named kanayama runs from the form, tagged, keep their preset', async () => {
  await session.open('/');
  await pickPreset(PRESET);
  await page.waitForFunction(() => document.querySelector('#run-source').textContent.includes('kanayama-circle'));
  for (let i = 1; i <= 3; i++) {
    await page.locator('[data-pointer="/duration"]').fill('2');
    await page.locator('[data-pointer="/controller/params/k1"]').fill(String(i));
    await page.locator('#run-name').fill(`kanayama k1=${i}`);
    await page.locator('#run-tags').fill(`${TAG}, s8`);
    await page.locator('#run-note').fill(i === 2 ? 'the middle one' : '');
    ids.push(await session.startFromForm({ realtimeFactor: 0 }));
  }
  for (const id of ids) await until(`run ${id} to finish`, async () => (await getJson(`/api/runs/${id}`)).status === 'finished', 60000);
  const byPreset = await getJson(`/api/runs?preset=${PRESET}&limit=500`);
  for (const [i, id] of ids.entries()) {
    const run = byPreset.runs.find((r) => r.id === id);
    assert.ok(run, `run ${id} is not listed under preset ${PRESET}: the form lost the provenance`);
    assert.equal(run.name, `kanayama k1=${i + 1}`);
    assert.deepEqual(run.tags, ['s8', TAG]);
    const detail = await getJson(`/api/runs/${id}`);
    assert.equal(detail.scenario.controller.params.k1, i + 1);
    assert.equal(detail.scenario.duration, 2);
  }
  assert.equal((await getJson(`/api/runs/${ids[1]}`)).note, 'the middle one');
  await session.screenshot('run_table-01-form-labels.png');
});

test('after a reload the Runs table finds them by tag; rename and delete inline', async () => {
  await page.reload();
  await page.waitForFunction(() => document.body.dataset.ready === 'true');
  await page.locator('#tab-runs').click();
  await page.locator('#run-query').fill(`tag = ${TAG}`);
  await page.locator('#run-query-apply').click();
  const rows = page.locator('#run-table tbody tr[data-run]');
  await until('three rows', async () => (await rows.count()) === 3);
  assert.match(await page.locator('#run-table-summary').textContent(), /1–3 of 3/);
  // Metric columns come with the rows (the default picks), numbers in them.
  assert.match(await rows.first().locator('td.num').first().textContent(), /\d/);
  // Sorting by name (server side): ascending on the first click.
  await page.locator('#run-table th[data-sort="name"]').click();
  await until('sorted by name', async () => (await rows.first().locator('.run-name').textContent()) === 'kanayama k1=1');
  await session.screenshot('run_table-02-by-tag.png');

  // Rename the first (k1=1).
  const first = page.locator(`#run-table tr[data-run="${ids[0]}"]`);
  await first.locator('[data-action="label"]').click();
  const editor = page.locator(`#run-table tr.editing[data-run="${ids[0]}"]`);
  await editor.locator('.edit-name').fill('the baseline');
  await editor.locator('.edit-tags').fill(`${TAG} baseline`);
  await editor.locator('[data-action="save"]').click();
  await until('renamed in the store', async () => (await getJson(`/api/runs/${ids[0]}`)).name === 'the baseline');
  assert.deepEqual((await getJson(`/api/runs/${ids[0]}`)).tags, ['baseline', TAG]);
  await until('renamed in the table', async () => (await first.locator('.run-name').textContent()) === 'the baseline');

  // Delete the third, confirming the dialog.
  page.once('dialog', (dialog) => dialog.accept());
  await page.locator(`#run-table tr[data-run="${ids[2]}"] [data-action="delete"]`).click();
  await until('two rows left', async () => (await rows.count()) === 2);
  const gone = await page.evaluate(async (id) => (await fetch(`/api/runs/${id}`)).status, ids[2]);
  assert.equal(gone, 404);
  await session.screenshot('run_table-03-renamed-deleted.png');
});

test('a bad query shows its error at the character, and a good one clears it', async () => {
  await page.locator('#run-query').fill(`tag = ${TAG} and`);
  await page.locator('#run-query-apply').click();
  const error = page.locator('#run-query-error');
  await error.waitFor({ state: 'visible' });
  assert.match(await error.textContent(), /invalid_query: at character 20: expected a field/);
  assert.equal(await page.locator('#run-query-error .query-caret').textContent(), `${' '.repeat(19)}^`);
  await session.screenshot('run_table-04-query-error.png');
  await page.locator('#run-query').fill('controler = kanayama');
  await page.locator('#run-query-apply').click();
  await until('the second error', async () => /at character 1: expected a field/.test(await error.textContent()));
  assert.equal(await page.locator('#run-query-error mark').textContent(), 'c');
  await page.locator('#run-query').fill(`controller = kanayama and tag = ${TAG} and metrics.errors.position_error.rms >= 0`);
  await page.locator('#run-query-apply').click();
  await until('the error cleared', async () => await error.isHidden());
  await until('two rows', async () => (await page.locator('#run-table tbody tr[data-run]').count()) === 2);
});

test('"edit this run" loads its preset and changes into the form; the rerun keeps the preset', async () => {
  await page.locator(`#run-table tr[data-run="${ids[1]}"] [data-action="edit-run"]`).click();
  await page.waitForFunction(() => !document.querySelector('#live-panel').hidden);
  await until('k1 = 2 in the form', async () => (await page.locator('[data-pointer="/controller/params/k1"]').inputValue()) === '2');
  assert.equal(await page.locator('[data-pointer="/duration"]').inputValue(), '2');
  assert.equal(await page.locator('#run-name').inputValue(), 'kanayama k1=2');
  assert.equal(await page.locator('#run-note').inputValue(), 'the middle one');
  assert.match(await page.locator('#run-source').textContent(), new RegExp(`editing run #${ids[1]}.*preset ${PRESET}`));
  await session.screenshot('run_table-05-edit-this-run.png');
  await page.locator('[data-pointer="/controller/params/k3"]').fill('3');
  await page.locator('#run-name').fill('kanayama k1=2 k3=3');
  const id = await session.startFromForm({ realtimeFactor: 0 });
  await until('the edited run to finish', async () => (await getJson(`/api/runs/${id}`)).status === 'finished', 60000);
  const run = await getJson(`/api/runs/${id}`);
  assert.equal(run.preset, PRESET);
  assert.equal(run.name, 'kanayama k1=2 k3=3');
  assert.equal(run.scenario.controller.params.k1, 2);
  assert.equal(run.scenario.controller.params.k3, 3);
  assert.equal(run.scenario.duration, 2);
  // The open run's own "Edit this run" button is there too.
  assert.ok(await page.locator('#edit-run-button').isVisible());
});

test('Watch live sets the realtime factor beside Start', async () => {
  const watch = page.locator('#watch-live');
  assert.ok(await watch.isVisible());
  await watch.selectOption('2');
  assert.equal(await page.locator('[data-pointer="/realtime_factor"]').inputValue(), '2');
  await page.locator('[data-pointer="/realtime_factor"]').fill('0');
  await until('the select follows the field', async () => (await watch.inputValue()) === '0');
});

test('1,5 in a number field is an error on that field, never 15', async () => {
  const before = await page.evaluate(() => document.body.dataset.runId);
  const k1 = page.locator('[data-pointer="/controller/params/k1"]');
  await k1.fill('');
  await k1.pressSequentially('1,5');
  assert.equal(await k1.inputValue(), '1,5');
  const issue = k1.locator('xpath=..').locator('.issue');
  await issue.waitFor();
  assert.match(await issue.textContent(), /decimal comma: write 1\.5/);
  assert.ok(await k1.evaluate((n) => n.classList.contains('invalid')));
  await page.locator('#start-button').click();
  await page.locator('.message.error').first().waitFor();
  assert.match(await page.locator('.message.error').first().textContent(), /controller\/params\/k1/);
  await page.waitForTimeout(500);
  assert.equal(await page.evaluate(() => document.body.dataset.runId), before, 'a run was started with 1,5');
  await session.screenshot('run_table-06-comma.png');
  await k1.fill('1.5');
  await until('the comma error cleared', async () => (await issue.count()) === 0);
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
