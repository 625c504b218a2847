// Browser test of the dashboard (web/): starts the built server on a free port with a store in a
// temporary folder, drives Debian's Chromium through playwright-core (no browser download), and
// checks what a user would: the form comes from the catalog, a run of the rmpc-kinematic preset
// starts from the page and streams (the top view redraws, the charts grow), a bad frame on the
// stream does not break the page, a gain slider changes the running controller (the store then
// holds a params_changed event), an invalid scenario is refused with its field shown, a stored
// run replays, and the compare view overlays two runs with the best metrics marked.
// The server and browser come from harness.mjs.
//
//   WMRLAB_BINARY=build/wmrlab node --test tests/web/dashboard.test.mjs

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startSession, until } from './harness.mjs';

const PRESET = 'rmpc-kinematic';

let session;
let page;
let firstRunId;
let secondRunId;
// Set when the WebSocket route has passed a sample frame and injected bad frames after it.
let injected = false;

const getJson = (route) => session.getJson(route);
const canvasDigest = (selector) => session.canvasDigest(selector);
const inkFraction = (selector) => session.inkFraction(selector);
const points = (selector) => session.points(selector);
const startFromForm = (options) => session.startFromForm(options);

before(async () => {
  session = await startSession({
    // Bad frames injected into the live stream must be ignored, never break the page. Routing
    // patches the page's WebSocket, so it is set up before the page loads.
    beforeLoad: (p) =>
      p.routeWebSocket(/\/ws\/runs\//, (ws) => {
        const upstream = ws.connectToServer();
        let injectedHere = false; // into every connection, after its first sample
        ws.onMessage((message) => upstream.send(message));
        upstream.onMessage((message) => {
          ws.send(message);
          if (!injectedHere && typeof message === 'string' && message.includes('"type":"sample"')) {
            injectedHere = true;
            injected = true;
            ws.send('{ this is not json');
            ws.send(JSON.stringify({ type: 'sample', t: 'soon', values: 'none' }));
            ws.send(JSON.stringify({ type: 'mystery' }));
          }
        });
      }),
  });
  page = session.page;
});

after(async () => {
  if (session) await session.close();
});

test('the page loads its modules and builds the form from the catalog and the preset', async () => {
  await session.open('/');
  const catalog = await getJson('/api/catalog');
  const presets = await getJson('/api/presets');
  assert.ok(presets.presets.some((p) => p.name === PRESET), `the server lists no preset ${PRESET}`);
  // A cascade shows its outer and inner law, each with its own schema's inputs.
  if (presets.presets.some((p) => p.name === 'rmpc-cascade')) {
    await page.locator('#preset-select').selectOption('rmpc-cascade');
    await page.waitForFunction(() => document.querySelector('#preset-summary').textContent === 'rmpc-cascade');
    assert.equal(await page.locator('[data-pointer="/controller/type"]').inputValue(), 'cascade');
    assert.equal(await page.locator('[data-pointer="/controller/params/outer/type"]').inputValue(), 'rmpc');
    assert.equal(await page.locator('[data-pointer="/controller/params/inner/type"]').inputValue(), 'computed-torque');
    assert.equal(await page.locator('[data-pointer="/controller/params/outer/params/horizon"]').count(), 1);
    assert.equal(await page.locator('[data-pointer="/controller/params/inner/params/kp"]').count(), 1);
  }
  await page.locator('#preset-select').selectOption(PRESET);
  await page.waitForFunction(() => document.querySelector('#preset-summary').textContent === 'rmpc-kinematic');
  assert.equal(await page.locator('[data-pointer="/controller/type"]').inputValue(), 'rmpc');
  // Every rmpc parameter of the catalog has an input, with its unit and a tooltip.
  const rmpc = catalog.controllers.find((c) => c.name === 'rmpc');
  assert.ok(rmpc, 'the catalog has no rmpc controller');
  for (const spec of rmpc.parameters) {
    const field = page.locator(`[data-pointer="/controller/params/${spec.name}"]`);
    assert.equal(await field.count(), 1, `no input for rmpc's ${spec.name}`);
    const tooltip = await field.evaluate((n) => n.closest('.field').querySelector('label').title);
    assert.ok(tooltip.startsWith(spec.name) && tooltip.includes(spec.description), `the tooltip of ${spec.name} lacks its description: ${tooltip}`);
  }
  const k1Unit = await page.locator('[data-pointer="/controller/params/k1"]').locator('xpath=following-sibling::span[@class="unit"]').textContent();
  assert.equal(k1Unit, rmpc.parameters.find((p) => p.name === 'k1').unit);
  // The preset's value, not the default, is in the form.
  const scenario = await getJson(`/api/presets/${PRESET}`);
  assert.equal(Number(await page.locator('[data-pointer="/controller/params/horizon"]').inputValue()), scenario.controller.params.horizon);
  await session.screenshot('01-form.png');
});

test('an invalid scenario is refused and the field is shown with the message', async () => {
  await page.locator('[data-pointer="/dt"]').fill('5');
  await page.locator('#start-button').click();
  const message = page.locator('.message.error').first();
  await message.waitFor({ timeout: 10000 });
  assert.match(await message.textContent(), /invalid_scenario/);
  assert.match(await message.textContent(), /\/dt/);
  const issue = page.locator('[data-pointer="/dt"]').locator('xpath=..').locator('.issue');
  await issue.waitFor({ timeout: 5000 });
  assert.match(await issue.textContent(), /0\.1/); // the rule names the largest dt
  assert.ok(await page.locator('[data-pointer="/dt"]').evaluate((n) => n.classList.contains('invalid')));
  await session.screenshot('02-invalid-scenario.png');
  await page.locator('[data-pointer="/dt"]').fill(String((await getJson(`/api/presets/${PRESET}`)).dt));
  await page.locator('.message .close').first().click();
});

test('a run starts from the page and streams: the top view redraws and the charts grow', async () => {
  firstRunId = await startFromForm({ realtimeFactor: 1 });
  assert.ok(firstRunId > 0);
  await page.waitForFunction(() => document.body.dataset.runStatus === 'running', null, { timeout: 15000 });
  await page.locator('#chart-errors').waitFor({ timeout: 10000 });
  await page.locator('#chart-inputs').waitFor();
  const pointsBefore = await until('samples on the error chart', async () => (await points('#chart-errors')) > 0 && points('#chart-errors'));
  const inputsBefore = await points('#chart-inputs');
  const digestBefore = await canvasDigest('#top-view');
  await page.waitForTimeout(1500);
  const pointsAfter = await points('#chart-errors');
  assert.ok(pointsAfter > pointsBefore, `the error chart did not grow (${pointsBefore} -> ${pointsAfter})`);
  assert.ok((await points('#chart-inputs')) > inputsBefore, 'the input chart did not grow');
  assert.notEqual(await canvasDigest('#top-view'), digestBefore, 'the top view did not change while the run streamed');
  assert.ok((await inkFraction('#top-view')) > 0.01, 'the top view is blank');
  // The rmpc run records its solve time: the third chart exists and has points.
  await page.locator('#chart-solve').waitFor({ timeout: 5000 });
  assert.ok((await points('#chart-solve')) > 0);
  assert.ok(injected, 'no sample frame passed the stream');
  let note = '';
  await until('the bad frames to be counted', async () => /unreadable frame/.test((note = await page.locator('#dropped').textContent()))).catch((error) => {
    throw new Error(`${error.message}; the stream note says "${note}"`);
  });
  // Zoom and pan leave the view usable; follow keeps the robot in the centre.
  const box = await page.locator('#top-view').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.wheel(0, -400);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 60, box.y + box.height / 2 + 20, { steps: 5 });
  await page.mouse.up();
  await page.locator('#follow-robot').check();
  await page.waitForTimeout(300);
  assert.ok((await inkFraction('#top-view')) > 0.005);
  await page.locator('#fit-view').click();
});

test('a gain slider changes the running controller and the store records params_changed', async () => {
  assert.equal(await page.evaluate(() => document.body.dataset.runStatus), 'running', 'the run ended before the slider could be moved');
  const row = page.locator('#tuning-panel .tune-row').filter({ has: page.locator('input[type="range"][data-param="k1"]') });
  const slider = row.locator('input[type="range"]');
  await slider.waitFor({ timeout: 5000 });
  assert.ok(await slider.isEnabled());
  const number = row.locator('.tune-number');
  const before = Number(await number.inputValue());
  await session.dragSlider(slider, 25);
  const after = Number(await number.inputValue());
  assert.ok(after > before, `the slider did not raise k1 (${before} -> ${after})`);
  const status = row.locator('.tune-status');
  await until('the ack of set_params', async () => /applied/.test(await status.textContent()), 10000);
  const event = await until('a params_changed event in the store', async () => {
    const answer = await getJson(`/api/runs/${firstRunId}/events`);
    return answer.events.find((e) => e.kind === 'params_changed');
  });
  assert.ok(JSON.stringify(event.data).includes('k1'), `the event does not name k1: ${JSON.stringify(event)}`);
  await until('the event in the page', async () => /params_changed/.test(await page.locator('#events').textContent()));
  // A value outside the schema is refused and the row shows the error with its field.
  await number.fill('-1');
  await number.press('Enter');
  await until('the refusal', async () => /✗/.test(await status.textContent()), 10000);
  assert.match(await status.textContent(), /k1/);
  await session.screenshot('03-live-run.png');
});

test('Stop ends the run and the stored run replays through the same views', async () => {
  await page.locator('#stop-button').click();
  await page.waitForFunction(() => ['stopped', 'finished'].includes(document.body.dataset.runStatus), null, { timeout: 15000 });
  const run = await until('the stored status', async () => {
    const r = await getJson(`/api/runs/${firstRunId}`);
    return ['stopped', 'finished'].includes(r.status) && r;
  });
  assert.ok(run.sample_count > 0);
  // After the status frame the page reloads the run from the store with the replay scrubber.
  await page.locator('#replay').waitFor({ state: 'visible', timeout: 10000 });
  assert.ok((await points('#chart-errors')) > 10);
  const digest = await canvasDigest('#top-view');
  const scrubber = page.locator('#replay-scrubber');
  await scrubber.evaluate((s) => {
    s.value = String(Math.floor(Number(s.max) / 3));
    s.dispatchEvent(new Event('input', { bubbles: true }));
  });
  await page.waitForTimeout(200);
  assert.notEqual(await canvasDigest('#top-view'), digest, 'moving the replay scrubber did not move the robot');
  await session.screenshot('04-replay.png');
});

test('a second run with another gain, then the compare view overlays both', async () => {
  await page.locator('[data-pointer="/controller/params/k1"]').fill('2.5');
  await page.locator('[data-pointer="/duration"]').fill('12');
  secondRunId = await startFromForm({ realtimeFactor: 0 });
  assert.notEqual(secondRunId, firstRunId);
  await until('the second run to finish', async () => (await getJson(`/api/runs/${secondRunId}`)).status === 'finished', 60000);
  // The run list shows both with their metrics.
  const row = (id) => page.locator(`#run-list tr[data-run="${id}"]`);
  await until('both runs in the list', async () => (await row(firstRunId).count()) === 1 && (await row(secondRunId).count()) === 1);
  await until('metrics in the list', async () => /\d/.test(await row(secondRunId).locator('td').nth(4).textContent()));
  await row(firstRunId).locator('input[type="checkbox"]').check();
  await row(secondRunId).locator('input[type="checkbox"]').check();
  await page.locator('#compare-button').click();
  await page.waitForFunction(() => document.querySelector('#compare-panel').dataset.state === 'ready', null, { timeout: 15000 });
  assert.ok(await page.locator('#compare-panel').isVisible());
  const rows = page.locator('#compare-table table.metrics tbody tr');
  assert.equal(await rows.count(), 2);
  assert.ok((await page.locator('#compare-table td.best').count()) >= 1, 'no best value is marked');
  assert.ok((await page.locator('#compare-chart').getAttribute('data-points')) > 0);
  assert.ok((await inkFraction('#compare-canvas')) > 0.01, 'the compare view drew no paths');
  await page.waitForTimeout(300);
  await session.screenshot('05-compare.png');
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});

test('the server stops cleanly on SIGTERM after the session', async () => {
  const result = await session.close();
  const log = session.serverLog();
  session = null;
  assert.deepEqual(result, { code: 0, signal: null }, `server log:\n${log}`);
  assert.doesNotMatch(log, /Sanitizer|runtime error/, log);
});
