// The MCAP export read by the MCAP project's own readers (@mcap/core's McapIndexedReader and
// McapStreamReader, @mcap/support's decompress handlers) and checked against the store: three
// presets (one robot under an MPC, a formation, a mobile manipulator) run to their end, exported
// over HTTP and with `wmrlab export`; per channel the message count is the stored sample count,
// every schema compiles as a JSON Schema (ajv) and payloads validate against it, the metadata
// holds the scenario and the manifest, log times increase, and every /state value is the stored
// float64 series value at the same time, bit for bit.

import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { McapIndexedReader, McapStreamReader } from '@mcap/core';
import { loadDecompressHandlers } from '@mcap/support';
import Ajv2020 from 'ajv/dist/2020.js';

import { binary, startServer } from './server.mjs';

const PRESETS = [
  { preset: 'rmpc-kinematic', overrides: { '/duration': 20, '/realtime_factor': 0 }, robots: 1 },
  { preset: 'formation-line', overrides: { '/duration': 12, '/realtime_factor': 0 }, robots: 2 },
  { preset: 'wmm-helix', overrides: { '/duration': 2, '/realtime_factor': 0 }, robots: 1 },
];

let server;
let decompressHandlers;
const runs = new Map();

before(async () => {
  server = await startServer();
  decompressHandlers = await loadDecompressHandlers();
  for (const spec of PRESETS) runs.set(spec.preset, { spec, run: await server.runToEnd(spec.preset, spec.overrides) });
});

after(async () => {
  if (server) await server.stop();
});

async function httpExport(id) {
  const response = await server.fetch(`/api/runs/${id}/export?format=mcap`);
  assert.equal(response.status, 200);
  assert.equal(response.headers.get('content-type'), 'application/octet-stream');
  assert.match(response.headers.get('content-disposition'), new RegExp(`filename="run-${id}\\.mcap"`));
  return new Uint8Array(await response.arrayBuffer());
}

function cliExport(id, out) {
  const result = spawnSync(binary, ['export', String(id), '--format', 'mcap', '--db', server.db, '--out', out], { encoding: 'buffer', maxBuffer: 1 << 30 });
  assert.equal(result.status, 0, `wmrlab export: ${result.stderr}`);
  return out === '-' ? new Uint8Array(result.stdout) : new Uint8Array(fs.readFileSync(out));
}

async function storedSeries(id) {
  const response = await server.fetch(`/api/runs/${id}/series?format=f64`);
  assert.equal(response.status, 200);
  const channels = response.headers.get('x-wmrlab-channels').split(',');
  const rows = Number(response.headers.get('x-wmrlab-rows'));
  const values = new Float64Array(await response.arrayBuffer());
  assert.equal(values.length, channels.length * rows);
  const columns = {};
  channels.forEach((name, c) => (columns[name] = values.subarray(c * rows, (c + 1) * rows)));
  return { channels, rows, columns };
}

function indexedReader(bytes) {
  return McapIndexedReader.Initialize({
    readable: {
      size: async () => BigInt(bytes.length),
      read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
    },
    decompressHandlers,
  });
}

const decoder = new TextDecoder();

for (const { preset, robots } of PRESETS) {
  test(`${preset}: the MCAP export reads back with McapIndexedReader and McapStreamReader`, async (t) => {
    const { run } = runs.get(preset);
    assert.equal(run.status, 'finished', JSON.stringify(run));
    const id = run.id;
    const samples = run.sample_count;
    assert.ok(samples > 100, `only ${samples} samples`);

    const bytes = await httpExport(id);
    const file = path.join(server.scratch, `run-${id}.mcap`);
    // The same bytes over HTTP, into a file and to stdout (the export is deterministic).
    assert.ok(Buffer.from(cliExport(id, file)).equals(Buffer.from(bytes)), 'the CLI file differs from the HTTP export');
    assert.ok(Buffer.from(cliExport(id, '-')).equals(Buffer.from(bytes)), 'the CLI stdout differs from the HTTP export');

    const reader = await indexedReader(bytes);
    const topics = [...reader.channelsById.values()].map((c) => c.topic);
    const expected = ['/robots/tf', ...Array.from({ length: robots }, (_, k) => `/robots/${k}/pose`), '/scene', '/scene/static', '/state'];
    assert.deepEqual(topics, expected);
    assert.ok(reader.statistics, 'no Statistics record');
    assert.ok(reader.chunkIndexes.length >= 1);
    assert.equal(reader.statistics.chunkCount, reader.chunkIndexes.length);

    // Schemas: JSON Schemas that compile; one validator per channel.
    const ajv = new Ajv2020({ strict: false, allErrors: true });
    const validators = new Map();
    for (const channel of reader.channelsById.values()) {
      assert.equal(channel.messageEncoding, 'json');
      const schema = reader.schemasById.get(channel.schemaId);
      assert.ok(schema, `channel ${channel.topic} has no schema`);
      assert.equal(schema.encoding, 'jsonschema');
      validators.set(channel.id, ajv.compile(JSON.parse(decoder.decode(schema.data))));
    }

    // Metadata: the scenario and the manifest as the server serves them.
    const metadata = new Map();
    for await (const record of reader.readMetadata()) metadata.set(record.name, record.metadata);
    assert.deepEqual([...metadata.keys()].sort(), ['manifest', 'run', 'scenario']);
    assert.deepEqual(JSON.parse(metadata.get('scenario').get('json')), run.scenario);
    assert.deepEqual(JSON.parse(metadata.get('manifest').get('json')), await server.getJson(`/api/runs/${id}/manifest`));
    assert.equal(metadata.get('run').get('id'), String(id));

    // Every message, in log-time order: counts, payloads against schemas, /state against the store.
    const series = await storedSeries(id);
    assert.equal(series.rows, samples);
    const byTopic = new Map(topics.map((topic) => [topic, 0]));
    const lastTime = new Map();
    let previous = -1n;
    let validated = 0;
    for await (const message of reader.readMessages()) {
      const topic = reader.channelsById.get(message.channelId).topic;
      const index = byTopic.get(topic);
      byTopic.set(topic, index + 1);
      assert.ok(message.logTime >= previous, 'log times go back');
      previous = message.logTime;
      if (topic !== '/scene/static') {
        assert.ok(!lastTime.has(topic) || message.logTime > lastTime.get(topic), `${topic}: log time not increasing`);
        lastTime.set(topic, message.logTime);
      }
      const payload = JSON.parse(decoder.decode(message.data));
      if (index < 3 || index % 97 === 0 || topic === '/scene/static') {
        const validate = validators.get(message.channelId);
        assert.ok(validate(payload), `${topic} #${index}: ${ajv.errorsText(validate.errors)}`);
        validated += 1;
      }
      if (topic === '/state') {
        assert.equal(message.logTime, BigInt(Math.round(series.columns.t[index] * 1e9)));
        for (const name of series.channels) {
          const stored = series.columns[name][index];
          if (Number.isFinite(stored)) assert.equal(payload[name], stored, `/state #${index} ${name}`);
          else assert.equal(payload[name], null, `/state #${index} ${name}`);
        }
      }
    }
    for (const topic of topics) assert.equal(byTopic.get(topic), topic === '/scene/static' ? 1 : samples, `${topic} message count`);
    for (const [channelId, count] of reader.statistics.channelMessageCounts)
      assert.equal(Number(count), byTopic.get(reader.channelsById.get(channelId).topic));
    assert.ok(validated > 10);
    t.diagnostic(`${preset}: ${samples} samples, ${bytes.length} bytes, ${reader.chunkIndexes.length} chunks`);

    // The stream reader, fed in 64 KiB pieces as a download would arrive.
    const stream = new McapStreamReader({ decompressHandlers });
    const streamCounts = new Map();
    let sawFooter = false;
    let sawScenario = false;
    for (let offset = 0; offset < bytes.length; offset += 65536) {
      stream.append(bytes.subarray(offset, Math.min(bytes.length, offset + 65536)));
      for (let record; (record = stream.nextRecord()); ) {
        if (record.type === 'Message') streamCounts.set(record.channelId, (streamCounts.get(record.channelId) ?? 0) + 1);
        if (record.type === 'Metadata' && record.name === 'scenario') sawScenario = JSON.parse(record.metadata.get('json')).name === run.scenario.name;
        if (record.type === 'Footer') sawFooter = true;
      }
    }
    assert.ok(stream.done(), 'the stream reader did not reach the end');
    assert.ok(sawFooter && sawScenario);
    for (const [channelId, count] of reader.statistics.channelMessageCounts) assert.equal(streamCounts.get(channelId), Number(count));
  });
}

test('a bad format, an unknown run and a bad id are refused with the error shape', async () => {
  const bad = await server.fetch('/api/runs/1/export?format=zip');
  assert.equal(bad.status, 400);
  const body = await bad.json();
  assert.equal(body.error.field, 'format');
  assert.match(body.error.message, /json or mcap/);
  assert.equal((await server.fetch('/api/runs/999999/export?format=mcap')).status, 404);
  const cli = spawnSync(binary, ['export', '999999', '--db', server.db, '--out', path.join(server.scratch, 'x.mcap')], { encoding: 'utf8' });
  assert.equal(cli.status, 2);
  assert.match(cli.stderr, /no run 999999/);
  assert.ok(!fs.existsSync(path.join(server.scratch, 'x.mcap')) && !fs.existsSync(path.join(server.scratch, 'x.mcap.partial')));
  const noStore = spawnSync(binary, ['export', '1', '--db', path.join(server.scratch, 'none.db')], { encoding: 'utf8' });
  assert.equal(noStore.status, 2);
  assert.match(noStore.stderr, /no store/);
});
