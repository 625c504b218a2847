#!/usr/bin/env node
// Fan-out of the live Foxglove endpoint: N FoxgloveClients (@foxglove/ws-protocol over `ws`,
// from tests/interop/node_modules) subscribed to /run/<id>/state of one run at R Hz each, for
// N in 1, 10, 50 and R in 30, 120. Prints, per case, the messages each client received per
// second and the frame age (median, p99, max) in ms, then one JSON line with every figure.
//
// Frame age: the wall time (Date.now(), ms) at which a client decodes a message, minus the wall
// time at which the server produced its sample. The run is paced (realtime_factor 1: one
// simulated s per wall s), so the sample of simulated time t is produced at
// started_at_ms + 1000 t, started_at_ms being the server's own wall clock (GET /api/runs/{id},
// ms resolution) on the same machine. The age therefore covers broadcaster -> session strand ->
// JSON conversion -> the bounded queue -> socket -> the client's decoding, plus the pacing
// slack of the simulation (< 1 ms) and node's own event-loop delay with many clients in one
// process (which inflates the 50-client figures). started_at_ms is stamped when the run record
// is written, a few ms after the simulation's own clock starts, so every age is offset by that
// constant (a median below 0 for one client): the spread above the one-client median is what
// fan-out adds; both are printed.
//
//   node bench/bench_foxglove.mjs [--binary build/wmrlab] [--seconds 5]

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

const repo = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const require = createRequire(path.join(repo, 'tests', 'interop', 'package.json'));
const { FoxgloveClient } = require('@foxglove/ws-protocol');
const WebSocket = require('ws');

const args = process.argv.slice(2);
const option = (name, fallback) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : fallback;
};
const binary = path.resolve(repo, option('--binary', process.env.WMRLAB_BINARY || 'build/wmrlab'));
const seconds = Number(option('--seconds', '5'));

async function startServer() {
  const scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'wmrlab-bench-foxglove-'));
  const child = spawn(binary, ['serve', '--port', '0', '--db', path.join(scratch, 'wmrlab.db'), '--max-viewers-per-run', '100', '--max-connections-per-client', '200'], {
    env: { ...process.env, WMRLAB_TOKEN: '' },
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  let log = '';
  const base = await new Promise((resolve, reject) => {
    child.stdout.on('data', (chunk) => {
      log += chunk;
      const match = /listening on (http:\/\/[^\s/]+)\//.exec(log);
      if (match) resolve(match[1]);
    });
    child.stderr.on('data', (chunk) => (log += chunk));
    child.on('exit', (code) => reject(new Error(`server exited with ${code}: ${log}`)));
  });
  return { base, port: Number(new URL(base).port), child, scratch };
}

function percentile(sorted, p) {
  if (!sorted.length) return NaN;
  return sorted[Math.min(sorted.length - 1, Math.floor(p * sorted.length))];
}

async function runCase(server, clients, rate) {
  const ages = [];
  const counts = new Array(clients).fill(0);
  const decoder = new TextDecoder();
  let startedAt = null;
  let stateTopic = null;
  const connections = await Promise.all(
    Array.from({ length: clients }, (_, index) =>
      new Promise((resolve) => {
        const ws = new WebSocket(`ws://127.0.0.1:${server.port}/foxglove?rate=${rate}`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
        const client = new FoxgloveClient({ ws });
        client.on('error', () => {});
        client.on('advertise', (channels) => {
          const state = stateTopic && channels.find((channel) => channel.topic === stateTopic);
          if (state) client.subscribe(state.id);
        });
        client.on('message', ({ timestamp, data }) => {
          const now = Date.now();
          decoder.decode(data);  // what a panel does first
          counts[index] += 1;
          if (startedAt !== null) ages.push(now - (startedAt + Number(timestamp) / 1e6));
        });
        client.on('serverInfo', () => resolve({ ws, client }));
      }),
    ),
  );
  const response = await fetch(`${server.base}/api/runs`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ preset: 'kanayama-circle', overrides: { '/realtime_factor': 1, '/duration': seconds } }),
  });
  const { id } = await response.json();
  stateTopic = `/run/${id}/state`;
  // The advertise comes within kSyncPeriod (200 ms); started_at_ms once the run runs.
  while (startedAt === null) {
    const run = await (await fetch(`${server.base}/api/runs/${id}`)).json();
    if (run.started_at_ms) startedAt = run.started_at_ms;
    else await new Promise((r) => setTimeout(r, 20));
  }
  while ((await (await fetch(`${server.base}/api/runs/${id}`)).json()).status === 'running') await new Promise((r) => setTimeout(r, 100));
  await new Promise((r) => setTimeout(r, 300));
  for (const { client } of connections) client.close();
  ages.sort((a, b) => a - b);
  const perClient = counts.reduce((a, b) => a + b, 0) / clients / seconds;
  return {
    clients,
    rate_hz: rate,
    messages_per_client_per_s: Number(perClient.toFixed(1)),
    frame_age_ms: { median: percentile(ages, 0.5), p99: percentile(ages, 0.99), max: ages[ages.length - 1] },
    p99_minus_median_ms: percentile(ages, 0.99) - percentile(ages, 0.5),
    samples: ages.length,
  };
}

const server = await startServer();
const results = [];
try {
  for (const rate of [30, 120])
    for (const clients of [1, 10, 50]) {
      const result = await runCase(server, clients, rate);
      results.push(result);
      const age = result.frame_age_ms;
      console.log(
        `${String(clients).padStart(3)} clients x ${String(rate).padStart(3)} Hz: ${result.messages_per_client_per_s} msg/s per client, ` +
          `frame age median ${age.median.toFixed(1)} ms, p99 ${age.p99.toFixed(1)} ms, max ${age.max.toFixed(1)} ms, p99 - median ${result.p99_minus_median_ms.toFixed(1)} ms (${result.samples} messages)`,
      );
    }
} finally {
  server.child.kill('SIGTERM');
  fs.rmSync(server.scratch, { recursive: true, force: true });
}
console.log(JSON.stringify({ bench: 'foxglove_fanout', seconds, results }));
process.exit(0);
