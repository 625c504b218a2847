// The live Foxglove endpoint (ws://HOST:PORT/foxglove) tried with Foxglove's own client,
// @foxglove/ws-protocol's FoxgloveClient over `ws`, the way Foxglove Studio / Lichtblick connect:
// subprotocol foxglove.websocket.v1, serverInfo, advertise of a running rmpc-kinematic, subscribe
// to its scene and state channels, Message Data frames whose timestamps (simulated ns) increase
// and whose /state values equal the stored series at the same times, a gain changed through
// setParameters showing up as the run's params_changed event, and the refusals (no
// subprotocol, bad messages) that leave the connection up.

import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';
import wsProtocol from '@foxglove/ws-protocol';
import WebSocket from 'ws';

const { FoxgloveClient } = wsProtocol;

import { nextEvent, startServer } from './server.mjs';

let server;
before(async () => {
  server = await startServer();
});
after(async () => {
  await server?.stop();
});

const decoder = new TextDecoder();
const port = () => Number(new URL(server.base).port);

async function until(check, what, ms = 20000) {
  const deadline = Date.now() + ms;
  while (!check()) {
    if (Date.now() > deadline) throw new Error(`timed out waiting for ${what}`);
    await new Promise((resolve) => setTimeout(resolve, 20));
  }
}

function connect(query = '', on = server) {
  const ws = new WebSocket(`ws://127.0.0.1:${Number(new URL(on.base).port)}/foxglove${query}`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  const statuses = [];
  client.on('status', (status) => statuses.push(status));
  client.on('error', () => {});
  return { ws, client, statuses };
}

test('an upgrade without the subprotocol is refused with a clear 400', async () => {
  const ws = new WebSocket(`ws://127.0.0.1:${port()}/foxglove`);
  const response = await new Promise((resolve, reject) => {
    ws.on('unexpected-response', (_request, res) => {
      let body = '';
      res.on('data', (chunk) => (body += chunk));
      res.on('end', () => resolve({ status: res.statusCode, body: JSON.parse(body) }));
    });
    ws.on('open', () => reject(new Error('the upgrade was accepted without the subprotocol')));
    ws.on('error', () => {});
  });
  assert.equal(response.status, 400);
  assert.equal(response.body.error.code, 'missing_subprotocol');
  assert.equal(response.body.error.field, 'Sec-WebSocket-Protocol');
  assert.match(response.body.error.message, /foxglove\.websocket\.v1/);
});

test('FoxgloveClient sees a live rmpc-kinematic: advertise, increasing simulated timestamps, /state equal to the stored series, setParameters -> params_changed', async () => {
  const { ws, client, statuses } = connect('?rate=60');
  const info = await nextEvent(client, 'serverInfo');
  assert.equal(info.name, 'wmrlab');
  assert.ok(info.capabilities.includes('parameters'), JSON.stringify(info.capabilities));
  assert.deepEqual(info.supportedEncodings, ['json']);
  assert.ok(info.metadata.version);
  assert.equal(ws.protocol, 'foxglove.websocket.v1');

  const channels = new Map();
  client.on('advertise', (list) => list.forEach((channel) => channels.set(channel.id, channel)));
  const unadvertised = new Set();
  client.on('unadvertise', (ids) => ids.forEach((id) => unadvertised.add(id)));

  // 30 simulated s at 10x: about 3 s of wall time, 60 Hz frames.
  const created = await server.sendJson('POST', '/api/runs', {
    preset: 'rmpc-kinematic',
    overrides: { '/realtime_factor': 10 },
  });
  assert.equal(created.status, 201, JSON.stringify(created.body));
  const id = created.body.id;
  const prefix = `/run/${id}`;
  await until(() => [...channels.values()].some((channel) => channel.topic.startsWith(`${prefix}/`)), 'the run advertised');
  const byTopic = (topic) => [...channels.values()].find((channel) => channel.topic === `${prefix}${topic}`);
  const state = byTopic('/state');
  const scene = byTopic('/scene');
  assert.ok(state, `no ${prefix}/state among ${[...channels.values()].map((c) => c.topic)}`);
  assert.ok(scene, `no ${prefix}/scene among ${[...channels.values()].map((c) => c.topic)}`);
  for (const channel of [state, scene]) {
    assert.equal(channel.encoding, 'json');
    assert.equal(channel.schemaEncoding, 'jsonschema');
    JSON.parse(channel.schema);
  }

  const received = new Map();  // subscription id -> [{timestamp, payload}]
  client.on('message', ({ subscriptionId, timestamp, data }) => {
    if (!received.has(subscriptionId)) received.set(subscriptionId, []);
    received.get(subscriptionId).push({ timestamp, payload: JSON.parse(decoder.decode(data)) });
  });
  const stateSubscription = client.subscribe(state.id);
  const sceneSubscription = client.subscribe(scene.id);

  // Bad messages: a status error each, and the connection stays up.
  client.unsubscribe(4242);
  ws.send('{"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]}');
  ws.send('not json');
  await nextEvent(client, 'status', () => statuses.filter((s) => s.level === 2).length >= 3, 5000);
  const errors = statuses.filter((s) => s.level === 2).map((s) => s.message);
  assert.match(errors[0], /no subscription with id 4242/);
  assert.match(errors[1], /subscriptions\[0\]\.id must be an integer from 0 to 4294967295, got -1/);
  assert.match(errors[2], /not JSON/);

  // Parameters: the run's gains, named /run/<id>/<gain>.
  await nextEvent(client, 'message', () => true);  // running: its simulation accepts changes
  client.getParameters([`${prefix}/k1`], 'get1');
  const got = await nextEvent(client, 'parameterValues', (m) => m.id === 'get1');
  assert.deepEqual(got.parameters, [{ name: `${prefix}/k1`, value: 1.2 }]);
  client.setParameters([{ name: `${prefix}/k1`, value: -3 }], 'bad1');
  const refused = await nextEvent(client, 'parameterValues', (m) => m.id === 'bad1');
  assert.deepEqual(refused.parameters, [{ name: `${prefix}/k1`, value: 1.2 }]);
  assert.ok(statuses.some((s) => s.level === 2 && s.message.includes(`"${prefix}/k1" = -3`)), JSON.stringify(statuses));
  client.subscribeParameterUpdates([`${prefix}/k1`]);
  // Both listeners first: the answer and the update may arrive in one read.
  const setAnswer = nextEvent(client, 'parameterValues', (m) => m.id === 'set1');
  const updated = nextEvent(client, 'parameterValues', (m) => m.id === undefined);
  client.setParameters([{ name: `${prefix}/k1`, value: 1.3 }], 'set1');
  const set = await setAnswer;
  assert.deepEqual(set.parameters, [{ name: `${prefix}/k1`, value: 1.3 }]);
  const update = await updated;
  assert.deepEqual(update.parameters, [{ name: `${prefix}/k1`, value: 1.3 }]);

  // The run ends: its channels are unadvertised after its last messages.
  await until(() => unadvertised.has(state.id), 'the run unadvertised', 30000);
  assert.ok(unadvertised.has(scene.id));
  client.close();

  const stateMessages = received.get(stateSubscription) ?? [];
  const sceneMessages = received.get(sceneSubscription) ?? [];
  assert.ok(stateMessages.length >= 100, `only ${stateMessages.length} /state messages`);
  assert.ok(sceneMessages.length >= 10, `only ${sceneMessages.length} /scene messages`);
  for (const messages of [stateMessages, sceneMessages])
    for (let i = 1; i < messages.length; ++i) assert.ok(messages[i].timestamp > messages[i - 1].timestamp, `timestamps at ${i}`);

  // The same numbers as the store holds, bit for bit, at the same simulated times.
  const response = await server.fetch(`/api/runs/${id}/series?format=f64`);
  assert.equal(response.status, 200);
  const names = response.headers.get('x-wmrlab-channels').split(',');
  const rows = Number(response.headers.get('x-wmrlab-rows'));
  const columns = new Float64Array(await response.arrayBuffer());
  const column = (name) => columns.subarray(names.indexOf(name) * rows, (names.indexOf(name) + 1) * rows);
  const times = column('t');
  const rowAt = new Map();
  times.forEach((t, row) => rowAt.set(BigInt(Math.round(t * 1e9)), row));
  let compared = 0;
  for (const { timestamp, payload } of stateMessages) {
    const row = rowAt.get(timestamp);
    assert.ok(row !== undefined, `no stored sample at ${timestamp} ns`);
    for (const name of names) {
      if (!(name in payload)) continue;
      const stored = column(name)[row];
      const sent = payload[name];
      if (Number.isNaN(stored)) assert.ok(sent === null || sent === 'NaN', `${name} at ${timestamp}`);
      // Bit for bit, the sign of zero included (a −0 once arrived as +0: the viewer frame wrote
      // "-0", which the endpoint's JSON parser read as the integer 0; now written "-0.0").
      else assert.equal(sent, stored, `${name} at ${timestamp} ns`);
      ++compared;
    }
  }
  assert.ok(compared >= stateMessages.length * 5, `compared ${compared} values`);

  // The gain change is the run's params_changed event.
  const events = await server.getJson(`/api/runs/${id}/events?kind=params_changed`);
  const list = events.events ?? events;
  assert.ok(list.some((event) => event.data.params.k1 === 1.3), JSON.stringify(list));
});

test('with a token, the endpoint takes it as ?token= and refuses an upgrade without it', async () => {
  const guarded = await startServer({ token: 'fox-secret' });
  try {
    const refused = await new Promise((resolve) => {
      const ws = new WebSocket(`ws://127.0.0.1:${Number(new URL(guarded.base).port)}/foxglove`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
      ws.on('unexpected-response', (_request, res) => resolve(res.statusCode));
      ws.on('open', () => resolve('open'));
      ws.on('error', () => {});
    });
    assert.equal(refused, 401);
    const { client } = connect('?token=fox-secret', guarded);
    const info = await nextEvent(client, 'serverInfo');
    assert.equal(info.name, 'wmrlab');
    client.close();
  } finally {
    await guarded.stop();
  }
});
