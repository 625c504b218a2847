// Browser test of live tuning for an external controller: the server runs with the fake
// controller (tests/controllers/external/fake_controller.cc, kanayama mode: it declares k1, k2,
// k3 with units and a [0, 100] range) allowed as the command "fake"; a run of the
// kanayama-circle scenario with controller {"type": "external"} is opened in the page, the
// sliders of the declared parameters appear (once the controller's hello is in) with their
// units, moving one leaves a params_changed event in the store, and a value outside the
// declared range is refused with the server's message shown in the row.
//
//   WMRLAB_BINARY=build/wmrlab WMRLAB_FAKE_EXTERNAL_CONTROLLER=build/fake_external_controller \
//     node --test tests/web/external.test.mjs

import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { repo, shareSession, until } from './harness.mjs';

const fake = path.resolve(repo, process.env.WMRLAB_FAKE_EXTERNAL_CONTROLLER || 'build/fake_external_controller');

let session;
let page;
shareSession({ serveArgs: ['--allow-controller-command', `fake=${fake}`] }, (started) => ([session, page] = [started, started.page]));

test('the sliders of an external controller come from its hello and tune the running law', async () => {
  assert.ok(fs.existsSync(fake), `no fake controller at ${fake} (build the fake_external_controller target)`);
  const scenario = JSON.parse(fs.readFileSync(path.join(repo, 'presets', 'kanayama-circle.json'), 'utf8'));
  scenario.name = 'external-tuning';
  scenario.controller = { type: 'external', params: { command: 'fake', period: 0.01 } };
  scenario.duration = 20;
  scenario.realtime_factor = 2; // about 10 s of wall time: long enough to move a slider
  const started = await session.sendJson('POST', '/api/runs', scenario);
  assert.ok(started.status < 300, `the run was refused: ${JSON.stringify(started.body)}`);
  const id = started.body.id;
  await session.open(`/#run=${id}`);

  const row = (name) => page.locator('#tuning-panel .tune-row').filter({ has: page.locator(`input[type="range"][data-param="parameters.${name}"]`) });
  for (const [name, unit] of [['k1', '[1/s]'], ['k2', '[1/m²]'], ['k3', '[1/s]']]) {
    await row(name).waitFor({ timeout: 15000 });
    assert.equal(await row(name).locator('.unit').textContent(), unit, `the unit of ${name}`);
  }
  assert.equal(await page.evaluate(() => document.body.dataset.runStatus), 'running', 'the run ended before the slider could be moved');
  const k1 = row('k1');
  const slider = k1.locator('input[type="range"]');
  assert.ok(await slider.isEnabled());
  const number = k1.locator('.tune-number');
  const before = Number(await number.inputValue());
  assert.equal(before, 1, 'k1 starts at its declared default');
  await session.dragSlider(slider, 30);
  const after = Number(await number.inputValue());
  assert.ok(after > before, `the slider did not raise k1 (${before} -> ${after})`);
  const status = k1.locator('.tune-status');
  await until('the ack of the change', async () => /applied/.test(await status.textContent()), 10000);
  const event = await until('a params_changed event in the store', async () => {
    const answer = await session.getJson(`/api/runs/${id}/events?kind=params_changed`);
    return answer.events.find((e) => JSON.stringify(e.data).includes('k1'));
  });
  assert.ok(JSON.stringify(event.data).includes('parameters'), `the change is not under parameters: ${JSON.stringify(event)}`);
  // Outside the declared [0, 100]: refused, the row says why and names the field.
  await number.fill('1000');
  await number.press('Enter');
  await until('the refusal', async () => /✗/.test(await status.textContent()), 10000);
  assert.match(await status.textContent(), /k1/);
  await session.screenshot('external-tuning.png');
  assert.deepEqual(session.pageErrors, []);
  await session.sendJson('POST', `/api/runs/${id}/stop`);
});
