// The OpenAPI document against the server it describes, with tools nobody on the project wrote:
// @apidevtools/swagger-parser validates GET /api/openapi.json, then a tour calls every operation
// of the document on a real `wmrlab serve` (successes and errors: bad id, bad query, unknown key,
// bad body, a token'd server for 401, a foreign Host and Origin) and checks every answer with
// ajv (JSON Schema 2020-12, as OpenAPI 3.1 takes it): a status the operation does not list, a
// JSON body its schema refuses, a media type it does not list, or an operation of the document
// the tour never called fails the test.
//
// Environment: WMRLAB_BINARY (default build/wmrlab).

import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { after, before, test } from 'node:test';
import { fileURLToPath } from 'node:url';

import SwaggerParser from '@apidevtools/swagger-parser';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';
import WebSocket from 'ws';

const here = path.dirname(fileURLToPath(import.meta.url));
const repo = path.resolve(here, '..', '..');
const binary = path.resolve(repo, process.env.WMRLAB_BINARY || 'build/wmrlab');
const scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'wmrlab-openapi-test-'));
const servers = [];

// A `wmrlab serve` on a free port with its own store; resolves to its base URL.
async function startServer(name, env = {}) {
  assert.ok(fs.existsSync(binary), `no server binary at ${binary} (set WMRLAB_BINARY)`);
  const child = spawn(binary, ['serve', '--port', '0', '--db', path.join(scratch, name, 'wmrlab.db')], {
    cwd: repo,
    env: { ...process.env, WMRLAB_TOKEN: '', ...env },
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  servers.push(child);
  let log = '';
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`server did not start within 20 s:\n${log}`)), 20000);
    child.stdout.on('data', (chunk) => {
      log += chunk;
      const match = /listening on (http:\/\/[^\s/]+)\//.exec(log);
      if (match) {
        clearTimeout(timer);
        resolve(new URL(match[1]));
      }
    });
    child.stderr.on('data', (chunk) => (log += chunk));
    child.on('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`server exited with ${code}:\n${log}`));
    });
  });
}

// One HTTP exchange through node:http (it lets the test set Host and Origin as a foreign page would).
function request(base, method, target, { body, headers = {}, raw } = {}) {
  const payload = raw !== undefined ? raw : body !== undefined ? JSON.stringify(body) : undefined;
  const sent = { ...headers };
  if (payload !== undefined && !Object.keys(sent).some((k) => k.toLowerCase() === 'content-type')) sent['Content-Type'] = 'application/json';
  return new Promise((resolve, reject) => {
    const req = http.request({ host: base.hostname, port: base.port, method, path: target, headers: sent, agent: false }, (res) => {
      const chunks = [];
      res.on('data', (chunk) => chunks.push(chunk));
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, bytes: Buffer.concat(chunks) }));
    });
    req.on('error', reject);
    if (payload !== undefined) req.write(payload);
    req.end();
  });
}

// --- the document and what checks answers against it ------------------------------------------

let documentJson;      // as served
let operations;        // [{method, template, regex, operation}]
const exercised = new Set();
const ajv = new Ajv2020({ strict: true, allErrors: true });
addFormats(ajv);
// The document's own keys hold no schema keywords ajv must run; its components are reached by $ref.
for (const keyword of ['openapi', 'info', 'servers', 'paths', 'components']) ajv.addKeyword(keyword);
const validators = new Map();
// Every disagreement of an answer with the document, reported together at the end of a test (the
// tour goes on, so one run lists them all).
const mismatches = [];
function disagree(condition, message) {
  if (!condition) mismatches.push(message);
  return condition;
}
function assertNoMismatches() {
  const found = mismatches.splice(0);
  assert.deepEqual(found, [], `${found.length} answers disagree with the document:\n${found.join('\n')}`);
}

function operationKey(method, template) {
  return `${method.toUpperCase()} ${template}`;
}

function loadDocument(document) {
  documentJson = document;
  ajv.addSchema({ $id: 'wmrlab-api', ...document });
  operations = [];
  for (const [template, item] of Object.entries(document.paths))
    for (const [method, operation] of Object.entries(item)) {
      const regex = new RegExp(`^${template.replace(/[.]/g, '\\.').replace(/\{[^}]+\}/g, '[^/]+')}$`);
      operations.push({ method: method.toUpperCase(), template, regex, operation });
    }
}

function findOperation(method, target) {
  const pathname = target.split('?')[0];
  const found = operations.find((o) => o.method === method && o.regex.test(pathname));
  assert.ok(found, `${method} ${pathname} is not an operation of the document`);
  return found;
}

function validatorFor(ref) {
  if (!validators.has(ref)) validators.set(ref, ajv.compile({ $ref: `wmrlab-api${ref}` }));
  return validators.get(ref);
}

// Checks one answer against the operation's response for its status; returns the parsed JSON body.
function check(method, target, response) {
  const { template, operation } = findOperation(method, target);
  exercised.add(operationKey(method, template));
  const documented = operation.responses[String(response.status)];
  const text = response.bytes.toString('utf8');
  const media = String(response.headers['content-type'] || '').split(';')[0].trim();
  const body = media === 'application/json' ? JSON.parse(text) : text;
  if (!disagree(documented, `${method} ${target} answered ${response.status}, which the document does not list for ${template} ` +
    `(lists ${Object.keys(operation.responses).join(', ')}): ${text.slice(0, 300)}`)) return body;
  if (!documented.content) {
    disagree(response.bytes.length === 0, `${method} ${target} ${response.status}: a body the document does not announce`);
    return body;
  }
  if (!disagree(documented.content[media], `${method} ${target} ${response.status}: media type ${media} not documented (has ${Object.keys(documented.content)})`))
    return body;
  if (media !== 'application/json') return body;
  const validate = validatorFor(documented.content[media].schema.$ref);
  disagree(validate(body), `${method} ${target} ${response.status}: body does not match ${documented.content[media].schema.$ref}: ` +
    `${ajv.errorsText(validate.errors, { separator: '\n  ' })}\n  body: ${text.slice(0, 400)}`);
  return body;
}

// Checks a body this test sends to succeed against the operation's request schema, so the
// request schemas are held to the server's truth too.
function checkRequest(method, target, body) {
  const { operation } = findOperation(method, target);
  const schema = operation.requestBody?.content?.['application/json']?.schema;
  assert.ok(schema, `${method} ${target}: the document has no request body`);
  const validate = validatorFor(schema.$ref);
  disagree(validate(body), `${method} ${target}: request ${JSON.stringify(body)} does not match ${schema.$ref}: ${ajv.errorsText(validate.errors)}`);
}

// A call, checked; `expect` is the status the tour means to provoke.
async function call(base, method, target, expect, options = {}) {
  if (options.body !== undefined && expect < 300) checkRequest(method, target, options.body);
  const response = await request(base, method, target, options);
  const body = check(method, target, response);
  assert.equal(response.status, expect, `${method} ${target}: expected ${expect}, got ${response.status}: ${response.bytes.toString().slice(0, 300)}`);
  return { body, headers: response.headers };
}

async function until(what, probe, timeoutMs = 60000) {
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    const value = await probe();
    if (value) return value;
    if (Date.now() > deadline) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 200));
  }
}

// A WebSocket upgrade of a documented endpoint: the status of the answer (101 when opened).
function upgrade(base, target, protocols = []) {
  return new Promise((resolve, reject) => {
    const socket = new WebSocket(`ws://${base.host}${target}`, protocols);
    socket.on('upgrade', (res) => {
      resolve({ status: res.statusCode, headers: res.headers, bytes: Buffer.alloc(0) });
      socket.close();
    });
    socket.on('unexpected-response', (_req, res) => {
      const chunks = [];
      res.on('data', (chunk) => chunks.push(chunk));
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, bytes: Buffer.concat(chunks) }));
    });
    socket.on('error', (error) => (error.message.includes('Unexpected server response') ? undefined : reject(error)));
  });
}

// The pointer of the first numeric leaf of a run's metrics ("/errors/position_error/itae", ...).
function firstMetric(metrics, prefix = '') {
  for (const [key, value] of Object.entries(metrics)) {
    if (typeof value === 'number') return `${prefix}/${key}`;
    if (value && typeof value === 'object') {
      const found = firstMetric(value, `${prefix}/${key}`);
      if (found) return found;
    }
  }
  return null;
}

let base;
before(async () => {
  base = await startServer('open');
});

after(() => {
  for (const child of servers) child.kill('SIGTERM');
  fs.rmSync(scratch, { recursive: true, force: true });
});

test('the document is valid OpenAPI 3.1 and its examples match their schemas', async () => {
  const response = await request(base, 'GET', '/api/openapi.json');
  assert.equal(response.status, 200);
  const document = JSON.parse(response.bytes.toString('utf8'));
  assert.match(document.openapi, /^3\.1\./);
  await SwaggerParser.validate(structuredClone(document));
  loadDocument(document);
  check('GET', '/api/openapi.json', response);
  // Every schema compiles under ajv's strict mode (not only those the tour's answers reach).
  for (const [name, schema] of Object.entries(document.components.schemas))
    for (const example of schema.examples || [undefined]) {
      const validate = validatorFor(`#/components/schemas/${name}`);
      if (example === undefined) continue;
      assert.ok(validate(example), `the example of ${name} does not match it: ${ajv.errorsText(validate.errors)}`);
    }
  for (const { template, operation, method } of operations) {
    for (const parameter of operation.parameters || [])
      assert.ok(parameter.schema?.type, `${method} ${template}: parameter ${parameter.name} has no type`);
    for (const [status, answer] of Object.entries(operation.responses))
      if (Number(status) >= 400) assert.equal(answer.content['application/json'].schema.$ref, '#/components/schemas/Error');
  }
  assertNoMismatches();
});

test('a tour of every operation: each answer is one the document lists, in its schema', async () => {
  assert.ok(documentJson, 'the document test ran first');
  // Server-wide facts.
  await call(base, 'GET', '/api/health', 200);
  await call(base, 'GET', '/api/health', 421, { headers: { Host: 'evil.example' } });
  await call(base, 'GET', '/api/runs', 403, { headers: { Origin: 'http://evil.example' } });
  await call(base, 'GET', '/api/catalog', 200);
  await call(base, 'GET', '/api/catalog?x=1', 400);

  // Presets.
  const { body: presets } = await call(base, 'GET', '/api/presets', 200);
  assert.ok(presets.presets.some((p) => p.name === 'kanayama-circle'));
  await call(base, 'GET', '/api/presets/kanayama-circle', 200);
  await call(base, 'GET', '/api/presets/no-such-preset', 404);

  // A short run, then its reads.
  const short = { preset: 'kanayama-circle', overrides: { '/duration': 1 } };
  const { body: created } = await call(base, 'POST', '/api/runs', 201, { body: short });
  await call(base, 'POST', '/api/runs', 404, { body: { preset: 'no-such-preset' } });
  await call(base, 'POST', '/api/runs', 400, { body: { preset: 'kanayama-circle', overrides: { '/duration': -1 } } });
  await call(base, 'POST', '/api/runs', 400, { raw: '{"preset": ' });
  await call(base, 'POST', '/api/runs', 415, { raw: '{}', headers: { 'Content-Type': 'text/plain' } });
  await call(base, 'POST', '/api/runs', 413, { raw: `{"name": "${'x'.repeat((1 << 20) + 10)}"}` });
  const id = created.id;
  const { body: other } = await call(base, 'POST', '/api/runs', 201, {
    body: { preset: 'kanayama-circle', overrides: { '/duration': 1, '/controller/params/k1': 3 } },
  });
  await until(`run ${id} to end`, async () => !['queued', 'running'].includes((await call(base, 'GET', `/api/runs/${id}`, 200)).body.status));
  const { body: run } = await call(base, 'GET', `/api/runs/${id}?wait=0`, 200);
  assert.equal(run.status, 'finished');
  await call(base, 'GET', '/api/runs/abc', 400);
  await call(base, 'GET', '/api/runs/0', 400);
  await call(base, 'GET', '/api/runs/999999', 404);
  await call(base, 'GET', '/api/runs?limit=5&offset=0&status=finished', 200);
  await call(base, 'GET', '/api/runs?limit=0', 400);
  await call(base, 'GET', '/api/runs?limt=5', 400);
  await call(base, 'GET', '/api/runs?status=bogus', 400);
  // Run labels and the run query (issue 12).
  await call(base, 'PATCH', `/api/runs/${id}`, 200, { body: { name: 'renamed', tags: ['thesis', 'batch:1'], note: 'a note' } });
  await call(base, 'PATCH', `/api/runs/${id}`, 400, { body: { tags: ['has space'] } });
  await call(base, 'PATCH', `/api/runs/${id}`, 400, { body: { color: 'red' } });
  await call(base, 'PATCH', '/api/runs/999999', 404, { body: { name: 'x' } });
  const { body: queried } = await call(base, 'GET', `/api/runs?filter=${encodeURIComponent('tag = thesis and metrics.errors.position_error.rms >= 0')}&metrics=/errors/position_error/rms&sort=created&order=asc`, 200);
  assert.deepEqual(queried.runs.map((r) => r.id), [id]);
  await call(base, 'GET', `/api/runs?filter=${encodeURIComponent('tag = ')}`, 400);
  await call(base, 'GET', '/api/runs?sort=nonsense', 400);
  await call(base, 'POST', '/api/runs', 400, { body: { preset: 'kanayama-circle', name: '' } });

  const channel = run.channels.find((c) => c !== 't');
  await call(base, 'GET', `/api/runs/${id}/series`, 200);
  await call(base, 'GET', `/api/runs/${id}/series?channels=t,${channel}&max_points=10&from=0&to=1`, 200);
  await call(base, 'GET', `/api/runs/${id}/series?format=csv`, 200);
  await call(base, 'GET', `/api/runs/${id}/series?format=f64&channels=t`, 200);
  await call(base, 'GET', `/api/runs/${id}/series?format=xml`, 400);
  await call(base, 'GET', `/api/runs/${id}/series?channels=no_such_channel`, 400);
  await call(base, 'GET', '/api/runs/999999/series', 404);
  await call(base, 'GET', `/api/runs/${id}/events?limit=10`, 200);
  await call(base, 'GET', `/api/runs/${id}/events?limit=0`, 400);
  await call(base, 'GET', '/api/runs/999999/events', 404);
  await call(base, 'GET', `/api/runs/${id}/manifest`, 200);
  await call(base, 'GET', '/api/runs/999999/manifest', 404);
  await call(base, 'GET', `/api/runs/${id}/export`, 200);
  await call(base, 'GET', `/api/runs/${id}/export?format=csv`, 400);
  await call(base, 'GET', '/api/runs/999999/export', 404);

  // A live run: tuning, viewers, stop.
  const { body: live } = await call(base, 'POST', '/api/runs', 201, {
    body: { preset: 'kanayama-circle', overrides: { '/duration': 600, '/realtime_factor': 1 } },
  });
  await until(`run ${live.id} to start`, async () => (await call(base, 'GET', `/api/runs/${live.id}`, 200)).body.status === 'running');
  await call(base, 'PATCH', `/api/runs/${live.id}/params`, 200, { body: { params: { k1: 2 } } });
  await call(base, 'PATCH', `/api/runs/${live.id}/params`, 400, { body: { params: { k1: 'abc' } } });
  await call(base, 'PATCH', `/api/runs/${live.id}/params`, 400, { body: { gains: { k1: 2 } } });
  await call(base, 'PATCH', `/api/runs/${live.id}/params`, 400, { body: { params: {} } });
  await call(base, 'PATCH', '/api/runs/999999/params', 404, { body: { params: { k1: 2 } } });
  await call(base, 'DELETE', `/api/runs/${live.id}`, 409);
  await call(base, 'PUT', '/api/presets/kanayama-circle/golden', 409, { body: { run_id: live.id } });
  check('GET', `/ws/runs/${live.id}`, await upgrade(base, `/ws/runs/${live.id}?rate=10`));
  check('GET', `/ws/runs/${live.id}`, await upgrade(base, `/ws/runs/${live.id}?rate=1000`));
  check('GET', '/ws/runs/999999', await upgrade(base, '/ws/runs/999999'));
  // The external controller's link: without its subprotocol the upgrade is refused (400).
  check('GET', `/ws/runs/${live.id}/control`, await upgrade(base, `/ws/runs/${live.id}/control`));
  await call(base, 'GET', `/ws/runs/${live.id}`, 426);
  const foxglove = ['foxglove.websocket.v1'];
  check('GET', '/foxglove', await upgrade(base, '/foxglove?rate=10', foxglove));
  check('GET', '/foxglove', await upgrade(base, '/foxglove', []));  // 400 missing_subprotocol
  check('GET', '/foxglove', await upgrade(base, '/foxglove?replay=abc', foxglove));
  check('GET', '/foxglove', await upgrade(base, '/foxglove?replay=999999', foxglove));
  check('GET', '/foxglove', await upgrade(base, `/foxglove?replay=${live.id}`, foxglove));  // 409 run_active
  await call(base, 'GET', '/foxglove', 426);
  await call(base, 'POST', `/api/runs/${live.id}/stop`, 202);
  await until(`run ${live.id} to stop`, async () => (await call(base, 'GET', `/api/runs/${live.id}`, 200)).body.status === 'stopped');
  await call(base, 'POST', `/api/runs/${live.id}/stop`, 409);
  await call(base, 'POST', '/api/runs/999999/stop', 404);
  await call(base, 'POST', `/api/runs/${live.id}/stop`, 400, { body: { force: true } });  // a stop takes no body
  await call(base, 'PATCH', `/api/runs/${live.id}/params`, 409, { body: { params: { k1: 2 } } });
  await call(base, 'GET', `/api/runs/${live.id}/events?kind=params_changed`, 200);

  // Compare and bands.
  const pair = `${id},${live.id}`;
  await call(base, 'GET', `/api/compare?ids=${pair}`, 200);
  await call(base, 'GET', `/api/compare?ids=${pair}&format=csv`, 200);
  await call(base, 'GET', `/api/compare?ids=${pair}&format=latex&metrics=${firstMetric(run.metrics)}`, 200);
  await call(base, 'GET', '/api/compare?preset=kanayama-circle&limit=5', 200);
  await call(base, 'GET', '/api/compare', 400);
  await call(base, 'GET', '/api/compare?ids=1,x', 400);
  await call(base, 'GET', '/api/compare?ids=999999', 404);
  await call(base, 'GET', `/api/compare/bands?ids=${pair}&channel=${channel}&points=20`, 200);
  await call(base, 'GET', `/api/compare/bands?ids=${pair}`, 400);
  await call(base, 'GET', `/api/compare/bands?ids=${pair}&channel=${channel}&points=1`, 400);
  await call(base, 'GET', `/api/compare/bands?batch=999999&channel=${channel}`, 404);
  await call(base, 'GET', `/api/compare/series?ids=${pair}&channels=${channel}&max_points=50`, 200);
  await call(base, 'GET', `/api/compare/series?ids=${pair}&channels=${channel}&max_points=1`, 400);
  await call(base, 'GET', `/api/compare/series?batch=999999&channels=${channel}`, 404);

  // Golden runs and checks.
  await call(base, 'POST', `/api/runs/${id}/check`, 404); // the preset has no golden run yet
  await call(base, 'GET', '/api/presets/kanayama-circle/golden', 404);
  await call(base, 'PUT', '/api/presets/kanayama-circle/golden', 200, { body: { run_id: id } });
  await call(base, 'PUT', '/api/presets/kanayama-circle/golden', 400, { body: { run_id: 0 } });
  await call(base, 'PUT', '/api/presets/kanayama-circle/golden', 404, { body: { run_id: 999999 } });
  await call(base, 'PUT', '/api/presets/.bad/golden', 400, { body: { run_id: id } });
  await call(base, 'GET', '/api/presets/.bad/golden', 400);  // as PUT: a name no preset can have
  await call(base, 'DELETE', '/api/presets/.bad/golden', 400);
  await call(base, 'GET', '/api/presets/kanayama-circle/golden', 200);
  await call(base, 'GET', '/api/golden', 200);
  const { body: report } = await call(base, 'POST', `/api/runs/${id}/check`, 200);
  assert.equal(report.pass, true);
  await until(`run ${other.id} to end`, async () => (await call(base, 'GET', `/api/runs/${other.id}`, 200)).body.status === 'finished');
  const { body: failed } = await call(base, 'POST', `/api/runs/${id}/check`, 200, { body: { baseline: other.id, default: { abs: 0, rel: 0, time: 0 } } });
  assert.equal(failed.pass, false); // k1 = 3 against k1 = 1: x differs from the first steps on
  await call(base, 'POST', `/api/runs/${id}/check`, 400, { body: { baseline: 'x' } });
  await call(base, 'POST', `/api/runs/${id}/check`, 404, { body: { baseline: 999999 } });
  await call(base, 'POST', '/api/runs/999999/check', 404);
  await call(base, 'DELETE', '/api/presets/kanayama-circle/golden', 200);
  await call(base, 'DELETE', '/api/presets/kanayama-circle/golden', 404);

  // Rerun, promote, delete.
  const { body: rerun } = await call(base, 'POST', `/api/runs/${live.id}/rerun`, 201, { body: { replay_events: false } });
  await call(base, 'POST', `/api/runs/${rerun.id}/stop`, 202);
  await call(base, 'POST', `/api/runs/${id}/rerun`, 201);
  await call(base, 'POST', `/api/runs/${id}/rerun`, 400, { body: { replay_events: 5 } });
  await call(base, 'POST', '/api/runs/999999/rerun', 404);
  await call(base, 'POST', `/api/runs/${live.id}/promote`, 201, { body: { name: 'kanayama-circle-promoted', description: 'from the contract test' } });
  await call(base, 'POST', `/api/runs/${live.id}/promote`, 409, { body: { name: 'kanayama-circle-promoted' } });
  await call(base, 'POST', `/api/runs/${live.id}/promote`, 400, { body: { name: '../etc' } });
  await call(base, 'POST', '/api/runs/999999/promote', 404, { body: { name: 'x' } });
  await call(base, 'GET', '/api/presets', 200);
  await until(`run ${rerun.id} to stop`, async () => !['queued', 'running'].includes((await call(base, 'GET', `/api/runs/${rerun.id}`, 200)).body.status));
  await call(base, 'DELETE', `/api/runs/${rerun.id}`, 200);
  await call(base, 'DELETE', `/api/runs/${rerun.id}`, 404);

  // Batches.
  const batchSpec = {
    name: 'contract batch',
    base: { preset: 'kanayama-circle', overrides: { '/duration': 0.5 } },
    mode: 'grid',
    parameters: [{ pointer: '/controller/params/k1', values: [0.5, 1] }],
    seeds: [1],
  };
  const { body: batch } = await call(base, 'POST', '/api/batches', 201, { body: batchSpec });
  await call(base, 'POST', '/api/batches', 400, { body: { ...batchSpec, mode: 'spiral' } });
  await call(base, 'POST', '/api/batches', 400, { raw: '[1]' });
  await until(`batch ${batch.id} to end`, async () => (await call(base, 'GET', `/api/batches/${batch.id}?members=0`, 200)).body.status !== 'running');
  await call(base, 'GET', `/api/batches/${batch.id}`, 200);
  await call(base, 'GET', `/api/batches/${batch.id}?members=2`, 400);
  await call(base, 'GET', '/api/batches/999999', 404);
  await call(base, 'GET', '/api/batches?limit=5', 200);
  await call(base, 'GET', '/api/batches?limit=501', 400);
  await call(base, 'POST', `/api/batches/${batch.id}/cancel`, 409);
  await call(base, 'POST', '/api/batches/999999/cancel', 404);
  await call(base, 'GET', `/api/compare?batch=${batch.id}`, 200);
  const { body: slow } = await call(base, 'POST', '/api/batches', 201, {
    body: { ...batchSpec, base: { preset: 'kanayama-circle', overrides: { '/duration': 600, '/realtime_factor': 1 } } },
  });
  await call(base, 'POST', `/api/batches/${slow.id}/cancel`, 202);

  // Tunings.
  const tuningSpec = {
    name: 'contract tuning',
    base: { preset: 'kanayama-circle', overrides: { '/duration': 0.5 } },
    gains: [{ pointer: '/controller/params/k1', min: 0.5, max: 4 }],
    objective: { terms: [{ metric: firstMetric(run.metrics), weight: 1 }] },
    algorithm: 'bobyqa',
    budget: { trials: 2 },
  };
  const { body: tuning } = await call(base, 'POST', '/api/tunings', 201, { body: tuningSpec });
  await call(base, 'POST', '/api/tunings', 400, { body: { ...tuningSpec, algorithm: 'guess' } });
  await until(`tuning ${tuning.id} to end`, async () => (await call(base, 'GET', `/api/tunings/${tuning.id}`, 200)).body.status !== 'running');
  await call(base, 'GET', '/api/tunings?limit=5', 200);
  await call(base, 'GET', '/api/tunings?offset=-1', 400);
  await call(base, 'GET', '/api/tunings/999999', 404);
  await call(base, 'POST', `/api/tunings/${tuning.id}/apply`, 201);
  await call(base, 'POST', '/api/tunings/999999/apply', 404);
  await call(base, 'POST', `/api/tunings/${tuning.id}/cancel`, 409);
  await call(base, 'POST', '/api/tunings/999999/cancel', 404);
  const { body: slowTuning } = await call(base, 'POST', '/api/tunings', 201, {
    body: { ...tuningSpec, base: { preset: 'kanayama-circle', overrides: { '/duration': 600, '/realtime_factor': 1 } } },
  });
  await call(base, 'POST', `/api/tunings/${slowTuning.id}/apply`, 409);
  await call(base, 'POST', `/api/tunings/${slowTuning.id}/cancel`, 202);

  // Studies (docs/studies.md): the shipped p000 study, reduced (two short runs).
  const { body: studies } = await call(base, 'GET', '/api/studies', 200);
  assert.ok(studies.studies.some((s) => s.name === 'p000-kanayama-rms'));
  const { body: study } = await call(base, 'POST', '/api/studies', 201, { body: { name: 'p000-kanayama-rms', reduced: true } });
  await call(base, 'POST', '/api/studies', 404, { body: { name: 'no-such-study' } });
  await call(base, 'POST', '/api/studies', 400, { body: { name: '../etc' } });
  await call(base, 'POST', '/api/studies', 400, { body: { name: 'p000-kanayama-rms', reduced: 'yes' } });
  await call(base, 'GET', '/api/studies/abc', 400);
  await call(base, 'GET', '/api/studies/999999', 404);
  await until(`study ${study.id} to end`, async () => (await call(base, 'GET', `/api/studies/${study.id}`, 200)).body.status !== 'running');
  await call(base, 'GET', `/api/studies/${study.id}/files/report.md`, 200);
  await call(base, 'GET', `/api/studies/${study.id}/files/final_error.svg`, 200);
  await call(base, 'GET', `/api/studies/${study.id}/files/nothing.txt`, 404);
  await call(base, 'POST', `/api/studies/${study.id}/cancel`, 409);
  await call(base, 'POST', '/api/studies/0/cancel', 400);
  assertNoMismatches();
});

test('a server with a token: 401 on every route but health, and the same document', async () => {
  const guarded = await startServer('token', { WMRLAB_TOKEN: 'contract-secret' });
  const auth = { Authorization: 'Bearer contract-secret' };
  await call(guarded, 'GET', '/api/health', 200);
  await call(guarded, 'GET', '/api/openapi.json', 401);
  await call(guarded, 'GET', '/api/runs', 401);
  await call(guarded, 'GET', '/api/runs', 401, { headers: { Authorization: 'Bearer wrong' } });
  await call(guarded, 'POST', '/api/runs', 401, { body: { preset: 'kanayama-circle' } });
  await call(guarded, 'GET', '/api/runs', 200, { headers: auth });
  const { body } = await call(guarded, 'GET', '/api/openapi.json', 200, { headers: auth });
  assert.deepEqual(body.paths, documentJson.paths);
  check('GET', '/ws/runs/1', await upgrade(guarded, '/ws/runs/1'));
  assertNoMismatches();
});

test('every operation of the document was called', () => {
  const missing = operations.map((o) => operationKey(o.method, o.template)).filter((key) => !exercised.has(key));
  assert.deepEqual(missing, [], `operations the tour never called: ${missing.join(', ')}`);
});
