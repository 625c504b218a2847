// Browser test of the run view's charts at the level of SDI/Foxglove (web/js/charts.js,
// chart_tools.js, chart_marks.js, chart_theme.js) and of their units: over every shipped preset,
// every chart axis and every CSV column carries a unit (the manipulator's inputs in N·m); on a
// stored rmpc run, the solve-time chart starts on a log scale and toggles, the solver status
// legend shows what the code means, wheel on a y axis zooms and reset undoes it, two cursors
// give Δt and Δy and move the top view, a chart and the top view export as PNG downloads, the
// dark theme follows prefers-color-scheme and the toggle, and at 900 px nothing is cut off.
// Screenshots: tests/web/artifacts/charts-*.png.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { artifacts, shareSession, until } from './harness.mjs';

let session;
let page;

shareSession({}, (started) => ([session, page] = [started, started.page]));

const ENDED = ['finished', 'diverged', 'failed', 'stopped', 'interrupted', 'controller_failed'];

async function finishedRun(body) {
  const created = await session.sendJson('POST', '/api/runs', body);
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  await until(`run ${id} to end`, async () => ENDED.includes((await session.getJson(`/api/runs/${id}`)).status), 90000);
  return id;
}

async function openStored(id) {
  await session.open(`/#run=${id}`);
  // A new hash may not reload the page: wait for this run's stored series in the charts.
  await page.waitForFunction((run) => document.querySelector('#charts').dataset.run === run && document.querySelector('#charts').dataset.replay === 'true', String(id), { timeout: 15000 });
  await page.locator('#replay').waitFor({ state: 'visible', timeout: 15000 });
  await until('charts with data', async () => (await page.locator('#charts .chart-body[data-points]').evaluateAll((n) => n.filter((x) => Number(x.dataset.points) > 5).length)) > 0);
}

// Every axis title of every chart of the open run (hidden groups too): {chart id: [titles]}.
function axisTitles() {
  return page.locator('#charts .chart-body[data-axes]').evaluateAll((nodes) => Object.fromEntries(nodes.map((n) => [n.id, JSON.parse(n.dataset.axes)])));
}

test('over every shipped preset, every chart axis and every CSV column carries a unit', async () => {
  const { presets } = await session.getJson('/api/presets');
  assert.ok(presets.length >= 10, `only ${presets.length} presets listed`);
  const failures = [];
  for (const { name } of presets) {
    try {
      const id = await finishedRun({ preset: name, overrides: { '/duration': 2, '/realtime_factor': 0 } });
      await openStored(id);
      const titles = await axisTitles();
      assert.ok(Object.keys(titles).length >= 1, 'no chart');
      for (const [chart, labels] of Object.entries(titles))
        for (const label of labels) if (!/\[[^\]]+\]/.test(label)) failures.push(`${name}: ${chart} axis "${label}" has no unit`);
      if (name.startsWith('wmm-')) {
        const inputs = titles['chart-inputs'] || [];
        assert.ok(inputs.some((l) => l.includes('[N·m]')), `${name}: Control inputs axes ${JSON.stringify(inputs)} are not in N·m`);
        const legend = await page.locator('#chart-inputs .u-legend th').allTextContents();
        for (const tau of ['τ_R', 'τ_L', 'τ_1', 'τ_2']) assert.ok(legend.some((l) => l.includes(tau) && l.includes('N·m')), `${name}: no ${tau} [N·m] in ${legend.join(' | ')}`);
        assert.ok(!legend.some((l) => /m\/s|rad\/s/.test(l)), `${name}: the inputs are labelled as velocities: ${legend.join(' | ')}`);
      }
      const csv = await (await fetch(`${session.base}/api/runs/${id}/series?format=csv&units=1&max_points=10`)).text();
      const [header, units] = csv.split('\n');
      const names = header.split(','), unitCells = units.split(',');
      assert.equal(unitCells.length, names.length, `${name}: the units row has ${unitCells.length} cells for ${names.length} columns`);
      names.forEach((column, i) => {
        if (!unitCells[i]) failures.push(`${name}: CSV column ${column} has no unit`);
      });
    } catch (error) {
      failures.push(`${name}: ${error.message.split('\n')[0]}`);
    }
  }
  await session.screenshot('charts-01-last-preset.png');
  assert.deepEqual(failures, []);
});

test('a stored rmpc run: log solve time, solver codes with meanings, y zoom, cursors, PNG, dark mode, 900 px', async () => {
  // NLopt's codes (the preset may default to gauss-newton-rti, whose codes differ).
  const id = await finishedRun({ preset: 'rmpc-kinematic', overrides: { '/duration': 6, '/realtime_factor': 0, '/controller/params/solver': 'nlopt' } });
  const run = await session.getJson(`/api/runs/${id}`);
  assert.equal(run.channel_meta.solver_status.values['5'], 'hit max evaluations');
  assert.ok(run.channel_meta.solver_status.flagged.includes('5'));
  assert.equal(run.channel_meta.x_e.unit, 'm');
  await openStored(id);

  // The solve time starts on a log axis (the first solve would flatten the rest); the toggle.
  const solve = page.locator('#chart-solve');
  assert.equal(await solve.getAttribute('data-log'), 'true');
  const solveBox = solve.locator('xpath=..');
  await solveBox.locator('[data-tool="log"]').click();
  await until('a linear solve-time axis', async () => (await solve.getAttribute('data-log')) === 'false');
  await solveBox.locator('[data-tool="log"]').click();
  await until('a log solve-time axis again', async () => (await solve.getAttribute('data-log')) === 'true');

  // The solver status legend says what the code means.
  const statusChart = await page.locator('#charts .chart-body').evaluateAll((nodes) => nodes.filter((n) => n.dataset.axes && n.querySelector('.u-legend') && /solver_status/.test(n.querySelector('.u-legend').textContent)).map((n) => n.id));
  assert.ok(statusChart.length >= 1, 'no chart shows solver_status');
  const statusNode = page.locator(`#${statusChart[0]}`);
  await statusNode.locator('xpath=..').evaluate((n) => (n.hidden = false));
  const legendText = await statusNode.locator('.u-legend').textContent();
  assert.match(legendText, /(success|converged|stopval|max evaluations|max time|failure)/, `no meaning in the legend: ${legendText}`);

  // Wheel on the left y axis of the error chart zooms it; reset undoes it.
  const errors = page.locator('#chart-errors');
  const axis = errors.locator('.u-axis').nth(1);
  const axisBox = await axis.boundingBox();
  await page.mouse.move(axisBox.x + axisBox.width / 2, axisBox.y + axisBox.height / 2);
  await page.mouse.wheel(0, -200);
  await until('the error chart zoomed in y', async () => (await errors.getAttribute('data-y-zoomed')) === 'true');
  await errors.locator('xpath=..').locator('[data-tool="reset"]').click();
  await until('the zoom reset', async () => (await errors.getAttribute('data-y-zoomed')) === null);
  // Dragging the axis pans it (and fixes its range until reset). Measured again: the click on
  // reset may have scrolled the panel.
  const dragBox = await axis.boundingBox();
  await page.mouse.move(dragBox.x + dragBox.width / 2, dragBox.y + dragBox.height / 2);
  await page.mouse.down();
  await page.mouse.move(dragBox.x + dragBox.width / 2, dragBox.y + dragBox.height / 2 + 30, { steps: 4 });
  await page.mouse.up();
  await until('the error chart panned in y', async () => (await errors.getAttribute('data-y-zoomed')) === 'true');
  await errors.locator('xpath=..').locator('[data-tool="reset"]').click();
  await until('the pan reset', async () => (await errors.getAttribute('data-y-zoomed')) === null);

  // Cursors: click sets A, shift-click B; the readout gives Δt and Δy with units; the top view moves.
  const scrubberBefore = Number(await page.locator('#replay-scrubber').inputValue());
  const digestBefore = await session.canvasDigest('#top-view');
  const plot = errors.locator('.u-over');
  const plotBox = await plot.boundingBox();
  await plot.click({ position: { x: plotBox.width * 0.25, y: plotBox.height / 2 } });
  await plot.click({ position: { x: plotBox.width * 0.6, y: plotBox.height / 2 }, modifiers: ['Shift'] });
  await until('two cursors', async () => (await page.locator('#charts').getAttribute('data-cursors')) === '2');
  const readout = await errors.locator('xpath=..').locator('.chart-readout').textContent();
  assert.match(readout, /Δt \d+\.\d+ s/);
  assert.match(readout, /Δx_e \[m\]/);
  const scrubberAfter = Number(await page.locator('#replay-scrubber').inputValue());
  assert.ok(scrubberAfter < scrubberBefore, `the click did not move the replay (${scrubberBefore} -> ${scrubberAfter})`);
  assert.notEqual(await session.canvasDigest('#top-view'), digestBefore, 'the top view did not move to the clicked time');
  // Hovering shows the top view at the time under the pointer.
  await plot.hover({ position: { x: plotBox.width * 0.1, y: plotBox.height / 2 } });
  await until('the top view at the hovered time', async () => Number(await page.locator('#top-view').getAttribute('data-shown-time')) > 0);
  await session.screenshot('charts-02-cursors.png');

  // PNG of a chart and of the top view: browser downloads.
  const [chartDownload] = await Promise.all([page.waitForEvent('download'), errors.locator('xpath=..').locator('[data-tool="png"]').click()]);
  assert.match(chartDownload.suggestedFilename(), /^tracking-errors.*\.png$/);
  const [viewDownload] = await Promise.all([page.waitForEvent('download'), page.locator('#top-view-png').click()]);
  assert.match(viewDownload.suggestedFilename(), /top-view\.png$/);

  // Dark mode: the toggle, and prefers-color-scheme when the user has not chosen.
  await page.locator('#theme-toggle').click();
  assert.equal(await page.evaluate(() => document.documentElement.dataset.theme), 'dark');
  const background = await page.evaluate(() => getComputedStyle(document.querySelector('.panel')).backgroundColor);
  assert.equal(background, 'rgb(22, 27, 34)');
  await session.screenshot('charts-03-dark.png');
  await page.evaluate(() => localStorage.removeItem('wmrlab-theme'));
  await page.emulateMedia({ colorScheme: 'dark' });
  await openStored(id);
  assert.equal(await page.evaluate(() => document.documentElement.dataset.theme), 'dark');
  await page.emulateMedia({ colorScheme: 'light' });
  await openStored(id);
  assert.equal(await page.evaluate(() => document.documentElement.dataset.theme), 'light');

  // 900 px wide: no horizontal overflow, every chart inside the window.
  await page.setViewportSize({ width: 900, height: 800 });
  await page.waitForTimeout(300);
  assert.ok(await page.evaluate(() => document.documentElement.scrollWidth <= 900), 'the page scrolls sideways at 900 px');
  const rights = await page.locator('#charts .chart:not([hidden])').evaluateAll((nodes) => nodes.map((n) => n.getBoundingClientRect().right));
  assert.ok(rights.length > 0 && rights.every((r) => r <= 900), `a chart is cut off at 900 px: ${rights.join(', ')}`);
  const canvasRight = await page.locator('#top-view').evaluate((n) => n.getBoundingClientRect().right);
  assert.ok(canvasRight <= 900, `the top view is cut off at 900 px (${canvasRight})`);
  await page.screenshot({ path: `${artifacts}/charts-04-900px.png`, fullPage: true });
  await page.setViewportSize({ width: 1280, height: 800 });
});

test('arrow keys on a slider send one change per adjustment; the ack says when; the ended run shows the final gains', async () => {
  const created = await session.sendJson('POST', '/api/runs', { preset: 'kanayama-circle', overrides: { '/duration': 40, '/realtime_factor': 1 } });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  await session.open(`/#run=${id}`);
  await page.waitForFunction(() => document.body.dataset.runStatus === 'running', null, { timeout: 15000 });
  const row = page.locator('.tune-row[data-tune-pointer="/controller/params/k1"]');
  const slider = row.locator('input[type="range"]');
  await slider.waitFor({ timeout: 10000 });
  await until('the slider enabled', () => slider.isEnabled());
  await slider.focus();
  for (let i = 0; i < 20; i++) await page.keyboard.press('ArrowRight', { delay: 10 });
  const status = row.locator('.tune-status');
  await until('the ack with its time', async () => /applied at t = \d+\.\d+ s/.test(await status.textContent()), 10000);
  const sent = Number(await row.locator('input[type="number"]').inputValue());
  await page.waitForTimeout(800);
  const events = (await session.getJson(`/api/runs/${id}/events?kind=params_changed`)).events;
  assert.equal(events.length, 1, `20 key presses sent ${events.length} changes`);
  const ackT = Number(/t = (\d+\.\d+) s/.exec(await status.textContent())[1]);
  assert.ok(Math.abs(ackT - events[0].t) < 0.01, `the ack says t = ${ackT} s, the event ${events[0].t} s`);
  // The change is marked on the time axis.
  await until('a params_changed mark on the charts', async () => Number(await page.locator('#charts').getAttribute('data-marks')) >= 1);
  await session.screenshot('charts-05-ack.png');

  await session.sendJson('POST', `/api/runs/${id}/stop`);
  await until('the run stored as ended', async () => ENDED.includes((await session.getJson(`/api/runs/${id}`)).status), 20000);
  await openStored(id);
  await page.locator('#tuning-final').waitFor({ timeout: 10000 });
  const shown = Number(await page.locator('.tune-row[data-tune-pointer="/controller/params/k1"] input[type="number"]').inputValue());
  assert.equal(shown, sent, `the ended run shows k1 = ${shown}, not the ${sent} in force at its end`);
});

test('the page raised no script errors', () => {
  assert.deepEqual(session.pageErrors, []);
});
