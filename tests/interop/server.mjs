// What the interop tests share: the built `wmrlab serve` (WMRLAB_BINARY, default build/wmrlab)
// on a free port with a scratch store, ready once GET /api/health answers; JSON helpers that
// send the token; a run taken to its end; and stop(), which ends the server and removes the
// scratch directory.

import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
export const repo = path.resolve(here, '..', '..');
export const binary = path.resolve(repo, process.env.WMRLAB_BINARY || 'build/wmrlab');

// A port nobody listens on now: the kernel's pick for a listener closed at once. (Another
// process could take it before the server does; the health wait below then fails clearly.)
function freePort() {
  return new Promise((resolve, reject) => {
    const probe = net.createServer();
    probe.once('error', reject);
    probe.listen(0, '127.0.0.1', () => {
      const { port } = probe.address();
      probe.close(() => resolve(port));
    });
  });
}

export async function until(what, check, timeoutMs = 60000, intervalMs = 100) {
  const deadline = Date.now() + timeoutMs;
  let last;
  while (Date.now() < deadline) {
    last = await check();
    if (last) return last;
    await new Promise((resolve) => setTimeout(resolve, intervalMs));
  }
  throw new Error(`timed out waiting for ${what} (last: ${JSON.stringify(last)})`);
}

// Resolves with the first event `name` of `emitter` (a FoxgloveClient, say) that `accept` takes,
// or rejects after `ms`.
export function nextEvent(emitter, name, accept = () => true, ms = 20000) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no ${name} within ${ms} ms`)), ms);
    const listener = (value) => {
      if (!accept(value)) return;
      clearTimeout(timer);
      emitter.off(name, listener);
      resolve(value);
    };
    emitter.on(name, listener);
  });
}

// `token`: WMRLAB_TOKEN for the server, sent by the helpers as a Bearer header. `args`: more
// options for `wmrlab serve`.
export async function startServer({ token = '', args = [] } = {}) {
  assert.ok(fs.existsSync(binary), `no server binary at ${binary} (set WMRLAB_BINARY)`);
  const scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'wmrlab-interop-'));
  const db = path.join(scratch, 'data', 'wmrlab.db');
  const log = { text: '' };
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const child = spawn(binary, ['serve', '--port', String(port), '--db', db, ...args], {
    cwd: repo,
    env: { ...process.env, WMRLAB_TOKEN: token },
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  child.stdout.on('data', (chunk) => (log.text += chunk));
  child.stderr.on('data', (chunk) => (log.text += chunk));
  const auth = token ? { Authorization: `Bearer ${token}` } : {};
  const server = {
    base,
    db,
    scratch,
    token,
    auth,
    log: () => log.text,

    async fetch(route, init = {}) {
      return fetch(`${base}${route}`, { ...init, headers: { ...auth, ...(init.headers || {}) } });
    },
    async getJson(route) {
      const response = await server.fetch(route);
      const text = await response.text();
      assert.ok(response.ok, `GET ${route}: ${response.status} ${text}`);
      return JSON.parse(text);
    },
    async sendJson(method, route, body) {
      const response = await server.fetch(route, { method, headers: { 'Content-Type': 'application/json' }, body: body === undefined ? undefined : JSON.stringify(body) });
      const text = await response.text();
      return { status: response.status, body: text ? JSON.parse(text) : null };
    },
    // Starts {"preset": name, "overrides": {...}} and returns the run record once it ended.
    async runToEnd(preset, overrides = {}, timeoutMs = 120000) {
      const created = await server.sendJson('POST', '/api/runs', { preset, overrides });
      assert.equal(created.status, 201, `POST /api/runs ${preset}: ${JSON.stringify(created.body)}`);
      const id = created.body.id ?? created.body.run?.id;
      assert.ok(Number.isInteger(id), `no run id in ${JSON.stringify(created.body)}`);
      return until(`run ${id} (${preset}) to end`, async () => {
        const run = await server.getJson(`/api/runs/${id}`);
        return run.status !== 'queued' && run.status !== 'running' ? run : null;
      }, timeoutMs, 200);
    },
    async stop() {
      if (child.exitCode === null) {
        const exited = new Promise((resolve) => child.once('exit', resolve));
        child.kill('SIGTERM');
        const timer = setTimeout(() => child.kill('SIGKILL'), 10000);
        await exited;
        clearTimeout(timer);
      }
      fs.rmSync(scratch, { recursive: true, force: true });
    },
  };
  try {
    await until('GET /api/health', async () => {
      if (child.exitCode !== null) throw new Error(`wmrlab serve exited with ${child.exitCode}:\n${log.text}`);
      try {
        return (await fetch(`${base}/api/health`)).ok;
      } catch {
        return false;
      }
    }, 20000);
  } catch (error) {
    await server.stop();
    throw new Error(`${error.message}\n${log.text}`);
  }
  return server;
}
