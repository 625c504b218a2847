// `wmrlab serve --allow-origin ORIGIN`: a hosted viewer's page (Origin https://app.foxglove.dev)
// may open the Foxglove endpoint, the way the hosted Foxglove app would; every other foreign
// Origin still gets 403 cross_origin, and the listed origin gets nothing else (neither the REST
// API nor the dashboard's /ws/runs). Without the option the hosted app is refused too.

import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';

import wsProtocol from '@foxglove/ws-protocol';
import WebSocket from 'ws';

import { startServer } from './server.mjs';

const { FoxgloveClient } = wsProtocol;
const HOSTED = 'https://app.foxglove.dev';

let open;    // started with --allow-origin HOSTED (twice: repeatable, and a second origin)
let closed;  // without it
before(async () => {
  open = await startServer({ args: ['--allow-origin', HOSTED, '--allow-origin', 'https://lichtblick.example:8443'] });
  closed = await startServer();
});
after(async () => {
  await open?.stop();
  await closed?.stop();
});

// Resolves with 'open' (serverInfo received) or the refusal {status, code, field}.
function upgrade(server, path, origin) {
  return new Promise((resolve) => {
    const ws = new WebSocket(`ws://127.0.0.1:${Number(new URL(server.base).port)}${path}`,
                             path.startsWith('/foxglove') ? [FoxgloveClient.SUPPORTED_SUBPROTOCOL] : [], { origin });
    ws.on('unexpected-response', (_request, res) => {
      let body = '';
      res.on('data', (chunk) => (body += chunk));
      res.on('end', () => {
        const error = JSON.parse(body).error;
        resolve({ status: res.statusCode, code: error.code, field: error.field });
      });
    });
    ws.on('open', () => {
      if (!path.startsWith('/foxglove')) {
        ws.close();
        resolve('open');
        return;
      }
      const client = new FoxgloveClient({ ws });
      client.on('error', () => {});
      client.on('serverInfo', () => {
        client.close();
        resolve('open');
      });
    });
    ws.on('error', () => {});
  });
}

test('--allow-origin lets the listed hosted viewers open /foxglove, and only that', async () => {
  assert.equal(await upgrade(open, '/foxglove', HOSTED), 'open');
  assert.equal(await upgrade(open, '/foxglove', 'https://APP.foxglove.dev:443'), 'open');  // the same origin, spelt otherwise
  assert.equal(await upgrade(open, '/foxglove', 'https://lichtblick.example:8443'), 'open');
  const refused = { status: 403, code: 'cross_origin', field: 'Origin' };
  for (const origin of ['https://evil.example', 'http://app.foxglove.dev', 'https://app.foxglove.dev:8443',
                        'https://app.foxglove.dev.evil.example', 'null'])
    assert.deepEqual(await upgrade(open, '/foxglove', origin), refused, origin);
  // The dashboard's own WebSocket and the REST API stay closed to the listed origin.
  const stored = await open.runToEnd('kanayama-circle', { '/duration': 0.2, '/realtime_factor': 0 });
  assert.deepEqual(await upgrade(open, `/ws/runs/${stored.id}`, HOSTED), refused);
  const rest = await open.fetch('/api/runs', { headers: { Origin: HOSTED } });
  assert.equal(rest.status, 403);
  assert.equal((await rest.json()).error.code, 'cross_origin');
  // The server's own page still gets in.
  assert.equal(await upgrade(open, `/ws/runs/${stored.id}`, `http://127.0.0.1:${new URL(open.base).port}`), 'open');
});

test('without --allow-origin the hosted app is refused', async () => {
  assert.deepEqual(await upgrade(closed, '/foxglove', HOSTED), { status: 403, code: 'cross_origin', field: 'Origin' });
});

test('a bad --allow-origin is refused at start, naming it', async () => {
  const { spawnSync } = await import('node:child_process');
  const { binary } = await import('./server.mjs');
  for (const bad of ['app.foxglove.dev', 'ftp://x.example', 'https://x.example/path', 'https://']) {
    const result = spawnSync(binary, ['serve', '--port', '0', '--allow-origin', bad], { encoding: 'utf8' });
    assert.equal(result.status, 2, `${bad}: ${result.stderr}`);
    assert.match(result.stderr, new RegExp(`--allow-origin '${bad.replace(/[/.]/g, '\\$&')}' is not an origin`));
  }
});
