// What the interop tests share: the built `wmrlab serve` (WMRLAB_BINARY, default build/wmrlab)
// on a free port (--port 0, the port read from its "listening on" line) with a scratch store,
// ready once GET /api/health answers; JSON helpers that send the token; a run taken to its end;
// and stop(), which ends the server and removes the scratch directory.

import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
export const repo = path.resolve(here, '..', '..');
export const binary = path.resolve(repo, process.env.WMRLAB_BINARY || 'build/wmrlab');

function waitForListening(child, log, timeoutMs) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`server did not start within ${timeoutMs} ms:\n${log.text}`)), timeoutMs);
    child.stdout.on('data', (chunk) => {
      log.text += chunk;
      const match = /listening on (http:\/\/[^\s/]+)\//.exec(log.text);
      if (match) {
        clearTimeout(timer);
        resolve(match[1]);
      }
    });
    child.stderr.on('data', (chunk) => (log.text += chunk));
    child.on('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`server exited with ${code}:\n${log.text}`));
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

// `token`: WMRLAB_TOKEN for the server, sent by the helpers as a Bearer header. `args`: more
// options for `wmrlab serve`.
export async function startServer({ token = '', args = [] } = {}) {
  assert.ok(fs.existsSync(binary), `no server binary at ${binary} (set WMRLAB_BINARY)`);
  const scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'wmrlab-interop-'));
  const db = path.join(scratch, 'data', 'wmrlab.db');
  const log = { text: '' };
  const child = spawn(binary, ['serve', '--port', '0', '--db', db, ...args], {
    cwd: repo,
    env: { ...process.env, WMRLAB_TOKEN: token },
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  let base;
  try {
    base = await waitForListening(child, log, 20000);
  } catch (error) {
    child.kill('SIGKILL');
    fs.rmSync(scratch, { recursive: true, force: true });
    throw error;
  }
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
      try {
        return (await fetch(`${base}/api/health`)).ok;
      } catch {
        return false;
      }
    }, 20000);
  } catch (error) {
    await server.stop();
    throw error;
  }
  return server;
}
