// The Foxglove replay of a stored run (ws://HOST:PORT/foxglove?replay=ID&speed=S) tried with
// Foxglove's own client, @foxglove/ws-protocol's FoxgloveClient over `ws`: the refusals before
// the upgrade (each naming its field), serverInfo with the `time` capability, the advertise of
// the stored run's channels with the schemas of its MCAP export, every stored sample replayed
// once in time order (/state equal to the stored float64 series, bit for bit), Time messages that
// run ahead of every message, /scene/static once, the ended status on a connection that stays
// open, and the unadvertise when the server stops.

import assert from 'node:assert/strict';
import { after, before, test } from 'node:test';

import { McapIndexedReader } from '@mcap/core';
import wsProtocol from '@foxglove/ws-protocol';
import WebSocket from 'ws';

import { nextEvent, startServer } from './server.mjs';

const { FoxgloveClient } = wsProtocol;
const decoder = new TextDecoder();

let server;
let run;  // a stored rmpc-kinematic, ended
before(async () => {
  server = await startServer();
  run = await server.runToEnd('rmpc-kinematic', { '/duration': 20, '/realtime_factor': 0 });  // 201 samples (10 Hz recording)
});
after(async () => {
  await server?.stop();
});

const url = (query, on = server) => `ws://127.0.0.1:${Number(new URL(on.base).port)}/foxglove${query}`;

// The HTTP answer to an upgrade the server refuses: {status, body}.
function refusedUpgrade(query) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(url(query), [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
    ws.on('unexpected-response', (_request, res) => {
      let body = '';
      res.on('data', (chunk) => (body += chunk));
      res.on('end', () => resolve({ status: res.statusCode, body: JSON.parse(body) }));
    });
    ws.on('open', () => {
      ws.close();
      reject(new Error(`the upgrade ${query} was accepted`));
    });
    ws.on('error', () => {});
  });
}

// A replay connection that records everything: messages per subscription (with the latest Time
// seen when each arrived), Time frames, statuses, advertised and unadvertised channels.
function replay(query, on = server) {
  const ws = new WebSocket(url(query, on), [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  const record = { ws, client, statuses: [], times: [], channels: new Map(), unadvertised: new Set(), messages: new Map() };
  let latestTime = -1n;
  client.on('error', () => {});
  client.on('status', (status) => record.statuses.push(status));
  client.on('time', ({ timestamp }) => {
    record.times.push(timestamp);
    latestTime = timestamp;
  });
  client.on('advertise', (list) => list.forEach((channel) => record.channels.set(channel.id, channel)));
  client.on('unadvertise', (ids) => ids.forEach((id) => record.unadvertised.add(id)));
  client.on('message', ({ subscriptionId, timestamp, data }) => {
    if (!record.messages.has(subscriptionId)) record.messages.set(subscriptionId, []);
    record.messages.get(subscriptionId).push({ timestamp, clock: latestTime, payload: JSON.parse(decoder.decode(data)) });
  });
  record.info = nextEvent(client, 'serverInfo');
  record.advertised = nextEvent(client, 'advertise');
  record.topic = (topic) => [...record.channels.values()].find((channel) => channel.topic === topic);
  return record;
}

async function storedSeries(id) {
  const response = await server.fetch(`/api/runs/${id}/series?format=f64`);
  assert.equal(response.status, 200);
  const names = response.headers.get('x-wmrlab-channels').split(',');
  const rows = Number(response.headers.get('x-wmrlab-rows'));
  const values = new Float64Array(await response.arrayBuffer());
  const column = (name) => values.subarray(names.indexOf(name) * rows, (names.indexOf(name) + 1) * rows);
  return { names, rows, column };
}

test('a replay upgrade with a bad query or a run that cannot be replayed is refused, naming the field', async () => {
  const cases = [
    ['?replay=abc', 400, 'invalid_parameter', 'replay'],
    ['?replay=0', 400, 'invalid_parameter', 'replay'],
    ['?replay=999999', 404, 'run_not_found', 'replay'],
    [`?replay=${run.id}&speed=0`, 400, 'invalid_parameter', 'speed'],
    [`?replay=${run.id}&speed=101`, 400, 'invalid_parameter', 'speed'],
    [`?replay=${run.id}&speed=nan`, 400, 'invalid_parameter', 'speed'],
    ['?speed=2', 400, 'invalid_parameter', 'speed'],
    [`?replay=${run.id}&rate=30`, 400, 'invalid_parameter', 'rate'],
    [`?replay=${run.id}&sped=2`, 400, 'unknown_parameter', 'sped'],
  ];
  for (const [query, status, code, field] of cases) {
    const answer = await refusedUpgrade(query);
    assert.equal(answer.status, status, `${query}: ${JSON.stringify(answer.body)}`);
    assert.equal(answer.body.error.code, code, query);
    assert.equal(answer.body.error.field, field, query);
  }
  // A run still running has nothing to replay yet: 409, and the hint says where to watch it.
  const created = await server.sendJson('POST', '/api/runs', { preset: 'rmpc-kinematic', overrides: { '/realtime_factor': 1 } });
  assert.equal(created.status, 201);
  try {
    const answer = await refusedUpgrade(`?replay=${created.body.id}`);
    assert.equal(answer.status, 409);
    assert.equal(answer.body.error.code, 'run_active');
    assert.equal(answer.body.error.field, 'replay');
  } finally {
    await server.sendJson('POST', `/api/runs/${created.body.id}/stop`);
  }
});

test('FoxgloveClient replays a stored rmpc-kinematic: time capability, the MCAP channels, every sample once in order, values bit for bit', async () => {
  const speed = 20;
  const r = replay(`?replay=${run.id}&speed=${speed}`);
  const info = await r.info;
  assert.equal(info.name, 'wmrlab');
  assert.deepEqual(info.capabilities, ['time']);
  assert.equal(info.metadata.replay, String(run.id));
  await r.advertised;
  const prefix = `/run/${run.id}`;

  // The same channels and schemas as the run's MCAP export.
  const response = await server.fetch(`/api/runs/${run.id}/export?format=mcap`);
  const bytes = new Uint8Array(await response.arrayBuffer());
  const reader = await McapIndexedReader.Initialize({
    readable: { size: async () => BigInt(bytes.length), read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)) },
  });
  const recorded = [...reader.channelsById.values()];
  assert.equal(r.channels.size, recorded.length);
  for (const channel of recorded) {
    const advertised = r.topic(`${prefix}${channel.topic}`);
    assert.ok(advertised, `${prefix}${channel.topic} not advertised`);
    const schema = reader.schemasById.get(channel.schemaId);
    assert.equal(advertised.schemaName, schema.name);
    assert.equal(advertised.schema, decoder.decode(schema.data));
    assert.equal(advertised.encoding, channel.messageEncoding);
  }

  // A parameter request is refused (no parameters capability); the connection stays up.
  r.client.getParameters([`${prefix}/k1`], 'p1');
  await nextEvent(r.client, 'status', (s) => s.level === 2 && /no parameters/.test(s.message));

  const state = r.client.subscribe(r.topic(`${prefix}/state`).id);
  const scene = r.client.subscribe(r.topic(`${prefix}/scene`).id);
  const staticScene = r.client.subscribe(r.topic(`${prefix}/scene/static`).id);
  const started = Date.now();
  const ended = await nextEvent(r.client, 'status', (s) => s.level === 0 && /ended/.test(s.message), 60000);
  const wall = (Date.now() - started) / 1000;
  assert.match(ended.message, new RegExp(`replay of run ${run.id} ended: ${run.sample_count} samples`));

  const series = await storedSeries(run.id);
  assert.equal(series.rows, run.sample_count);
  const stateMessages = r.messages.get(state) ?? [];
  const sceneMessages = r.messages.get(scene) ?? [];
  // Every stored sample, once, in order: nothing dropped however fast the replay.
  assert.ok(stateMessages.length >= 100, `only ${stateMessages.length} /state messages`);
  assert.equal(stateMessages.length, run.sample_count);
  assert.equal(sceneMessages.length, run.sample_count);
  assert.equal((r.messages.get(staticScene) ?? []).length, 1);
  const times = series.column('t');
  for (const messages of [stateMessages, sceneMessages]) {
    messages.forEach(({ timestamp, clock }, i) => {
      assert.equal(timestamp, BigInt(Math.round(times[i] * 1e9)), `sample ${i}`);
      if (i > 0) assert.ok(timestamp > messages[i - 1].timestamp, `timestamps at ${i}`);
      // A Time frame announced each message's time before it came.
      assert.ok(clock >= timestamp, `message at ${timestamp} ns came before its Time (${clock})`);
    });
  }
  for (let i = 0; i < stateMessages.length; ++i) {
    const payload = stateMessages[i].payload;
    for (const name of series.names) {
      const stored = series.column(name)[i];
      if (Number.isNaN(stored)) assert.equal(payload[name], null, `${name} at row ${i}`);
      else assert.equal(payload[name], stored, `${name} at row ${i}`);
    }
  }
  // Time frames: increasing, the last one the last sample's time.
  assert.ok(r.times.length >= 2, `only ${r.times.length} Time frames`);
  for (let i = 1; i < r.times.length; ++i) assert.ok(r.times[i] >= r.times[i - 1], `Time frames at ${i}`);
  assert.equal(r.times.at(-1), stateMessages.at(-1).timestamp);
  // Paced at `speed` x simulated time: the replay cannot be faster than that (a lower bound only).
  const simulated = times[times.length - 1] - times[0];
  assert.ok(wall >= 0.8 * (simulated / speed), `${simulated} s simulated replayed in ${wall} s at speed ${speed}`);

  // It stays open after the end, the channels advertised.
  assert.equal(r.ws.readyState, WebSocket.OPEN);
  assert.equal(r.unadvertised.size, 0);
  r.client.close();
});

test('a replay in progress is unadvertised when the server stops, then closed', async () => {
  const own = await startServer();
  try {
    const stored = await own.runToEnd('rmpc-kinematic', { '/duration': 5, '/realtime_factor': 0 });
    const r = replay(`?replay=${stored.id}&speed=0.05`, own);
    await r.advertised;
    const state = r.client.subscribe(r.topic(`/run/${stored.id}/state`).id);
    await nextEvent(r.client, 'message', ({ subscriptionId }) => subscriptionId === state);
    const closed = new Promise((resolve) => r.ws.on('close', (code) => resolve(code)));
    await own.stop();
    assert.equal(await closed, 1001);  // going away
    assert.equal(r.unadvertised.size, r.channels.size);
    assert.ok(r.channels.size > 0);
  } finally {
    await own.stop();
  }
});
