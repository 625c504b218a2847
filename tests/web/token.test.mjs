// Browser test of the dashboard against a server started with a token (WMRLAB_TOKEN): the
// server then refuses every route but /api/health and the page without it, and takes ?token=
// only on the WebSocket. The page, opened as /?token=..., must still load its catalog and
// presets (Bearer header), start a run (a JSON body with its Content-Type), follow it live
// (?token= on the WebSocket) and download its CSV export (a fetch with the header, not a bare link).
//
//   WMRLAB_BINARY=build/wmrlab node --test tests/web/token.test.mjs

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startSession, until } from './harness.mjs';

const TOKEN = 'browser-test-token';
let session;
let page;
let liveFrames = 0;

before(async () => {
  session = await startSession({
    token: TOKEN,
    beforeLoad: (p) =>
      p.on('websocket', (ws) => {
        ws.on('framereceived', () => (liveFrames += 1));
      }),
  });
  page = session.page;
});

after(async () => {
  if (session) await session.close();
});

test('without the token the API refuses, the page and health do not', async () => {
  assert.equal((await fetch(`${session.base}/api/runs`)).status, 401);
  assert.equal((await fetch(`${session.base}/api/runs?token=${TOKEN}`)).status, 401);
  assert.equal((await fetch(`${session.base}/api/health`)).status, 200);
  const pageResponse = await fetch(`${session.base}/`);
  assert.equal(pageResponse.status, 200);
  assert.equal(pageResponse.headers.get('x-frame-options'), 'DENY');
  assert.equal(pageResponse.headers.get('content-security-policy'), "frame-ancestors 'none'");
});

test('the page opened with ?token= loads, runs, streams and downloads', async () => {
  await session.open(`/?token=${TOKEN}`);
  await session.choosePreset('kanayama-circle');
  const id = await session.startFromForm({ realtimeFactor: 4 });
  assert.ok(id > 0);
  await until('live frames on the WebSocket', async () => liveFrames > 3, 15000);
  await page.waitForFunction(() => ['finished', 'stopped'].includes(document.body.dataset.runStatus), null, { timeout: 30000 });
  const run = await session.getJson(`/api/runs/${id}`);
  assert.ok(run.sample_count > 0);
  const link = page.locator('a.export', { hasText: 'CSV' });
  await link.waitFor({ state: 'visible', timeout: 10000 });
  const [download] = await Promise.all([page.waitForEvent('download', { timeout: 15000 }), link.click()]);
  const stream = await download.createReadStream();
  let text = '';
  for await (const chunk of stream) text += chunk;
  assert.match(text.split('\n')[0], /^t,/, `the CSV download starts with ${text.slice(0, 80)}`);
  assert.deepEqual(session.pageErrors, []);
});
