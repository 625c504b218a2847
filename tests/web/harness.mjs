// What every browser test of the dashboard shares: the built server on a free port with a store
// in a temporary folder, Debian's Chromium through playwright-core (no browser download), and the
// small probes the tests assert with (canvas ink and digests, chart point counts, polling).
//
//   const session = await startSession();   // in before()
//   await session.page.goto(`${session.base}/`);
//   await session.close();                   // in after(): browser, then the server (SIGTERM)
// or, for a file whose tests share one session, shareSession() registers both hooks:
//   shareSession({ open: '/' }, (started) => ([session, page] = [started, started.page]));
//
// Environment: WMRLAB_BINARY (default build/wmrlab), WMRLAB_CHROMIUM (default /usr/bin/chromium).
// Screenshots go to tests/web/artifacts/ (git-ignored).

import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { createHash } from 'node:crypto';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { after, before } from 'node:test';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
export const repo = path.resolve(here, '..', '..');
export const artifacts = path.join(here, 'artifacts');
const binary = path.resolve(repo, process.env.WMRLAB_BINARY || 'build/wmrlab');
const chromiumPath = process.env.WMRLAB_CHROMIUM || '/usr/bin/chromium';

function waitForListening(child, log) {
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`server did not start within 20 s:\n${log.text}`)), 20000);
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

// Polls `check` until it returns something truthy (which is returned) or the time is up.
export async function until(what, check, timeoutMs = 20000, intervalMs = 200) {
  const deadline = Date.now() + timeoutMs;
  let last;
  while (Date.now() < deadline) {
    try {
      last = await check();
      if (last) return last;
    } catch (error) {
      last = error;
    }
    await new Promise((r) => setTimeout(r, intervalMs));
  }
  throw new Error(`timed out waiting for ${what} (last: ${last instanceof Error ? last.message : JSON.stringify(last)})`);
}

// Starts the server and a browser page. `beforeLoad(page)` runs before any navigation (e.g. to
// route WebSockets, which must be patched before the page opens them).
// `token`: start the server with WMRLAB_TOKEN set; getJson/sendJson then send it as a Bearer
// header (the page itself must be opened as /?token=...).
// `serveArgs`: more options for `wmrlab serve` (e.g. --allow-controller-command NAME=CMD).
// `db`: serve this store instead of a fresh one (bench/bench_compare_open.mjs on a merged batch).
export async function startSession({ beforeLoad, token = '', serveArgs = [], db = '' } = {}) {
  assert.ok(fs.existsSync(binary), `no server binary at ${binary} (set WMRLAB_BINARY)`);
  assert.ok(fs.existsSync(chromiumPath), `no Chromium at ${chromiumPath} (scripts/setup --browser installs it)`);
  assert.ok(fs.existsSync(path.join(repo, 'web', 'node_modules', 'uplot', 'dist', 'uPlot.esm.js')), 'uPlot missing: run scripts/setup (npm ci --prefix web)');
  fs.mkdirSync(artifacts, { recursive: true });
  const scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'wmrlab-web-test-'));
  const log = { text: '' };
  const server = spawn(binary, ['serve', '--port', '0', '--db', db || path.join(scratch, 'data', 'wmrlab.db'), '--web', path.join(repo, 'web'), ...serveArgs], {
    cwd: repo,
    env: { ...process.env, WMRLAB_TOKEN: token },
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  const base = await waitForListening(server, log);
  let context = await chromium.launchPersistentContext(path.join(scratch, 'profile'), {
    executablePath: chromiumPath,
    headless: true,
    viewport: { width: 1280, height: 800 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const page = context.pages()[0] || (await context.newPage());
  const pageErrors = [];
  page.on('pageerror', (error) => pageErrors.push(error.message));
  page.on('console', (message) => {
    if (message.type() === 'error' && !/Failed to load resource/.test(message.text())) pageErrors.push(message.text());
  });
  if (beforeLoad) await beforeLoad(page);

  const auth = token ? { Authorization: `Bearer ${token}` } : {};
  const session = {
    base,
    page,
    pageErrors,
    serverLog: () => log.text,

    async getJson(route) {
      const response = await fetch(`${base}${route}`, { headers: auth });
      const body = await response.json();
      assert.ok(response.ok, `GET ${route}: ${response.status} ${JSON.stringify(body)}`);
      return body;
    },

    async sendJson(method, route, body) {
      const response = await fetch(`${base}${route}`, { method, headers: { 'Content-Type': 'application/json', ...auth }, body: body === undefined ? undefined : JSON.stringify(body) });
      const text = await response.text();
      return { status: response.status, body: text ? JSON.parse(text) : null };
    },

    // Opens the page and waits until its modules have loaded the catalog and presets.
    async open(route = '/') {
      await page.goto(`${base}${route}`);
      await page.waitForFunction(() => document.body.dataset.ready === 'true', null, { timeout: 15000 });
    },

    // Picks a preset in the form and waits for the form to show it.
    async choosePreset(name) {
      await page.locator('#preset-select').selectOption(name);
      await page.waitForFunction((n) => document.querySelector('#preset-summary').textContent === n, name, { timeout: 15000 });
    },

    // Starts a run from the form and returns its id.
    async startFromForm({ realtimeFactor } = {}) {
      if (realtimeFactor !== undefined) await page.locator('[data-pointer="/realtime_factor"]').fill(String(realtimeFactor));
      const before = await page.evaluate(() => document.body.dataset.runId || '');
      await page.locator('#start-button').click();
      await page.waitForFunction((previous) => document.body.dataset.runId && document.body.dataset.runId !== previous, before, { timeout: 15000 });
      return Number(await page.evaluate(() => document.body.dataset.runId));
    },

    // Drags a range input's thumb `dx` pixels to the right, as a user would (input, then change).
    async dragSlider(slider, dx) {
      await slider.scrollIntoViewIfNeeded();
      const box = await slider.boundingBox();
      const position = Number(await slider.inputValue()) / Number(await slider.getAttribute('max'));
      const x = box.x + 8 + position * (box.width - 16);
      await page.mouse.move(x, box.y + box.height / 2);
      await page.mouse.down();
      await page.mouse.move(x + dx, box.y + box.height / 2, { steps: 5 });
      await page.mouse.up();
    },

    // A digest of the canvas's pixels: changes when anything on it is redrawn differently.
    canvasDigest(selector) {
      return page.evaluate((s) => document.querySelector(s).toDataURL('image/png'), selector).then((url) => createHash('sha256').update(url).digest('hex'));
    },

    // Share of canvas pixels that are not the white background (the grid alone is a few percent).
    inkFraction(selector) {
      return page.evaluate((s) => {
        const canvas = document.querySelector(s);
        const data = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
        let ink = 0;
        for (let i = 0; i < data.length; i += 4) if (data[i] < 200 || data[i + 1] < 200 || data[i + 2] < 200) ink++;
        return ink / (data.length / 4);
      }, selector);
    },

    // The number of points a TimeChart body publishes in its data-points attribute.
    points(selector) {
      return page.locator(selector).getAttribute('data-points').then(Number);
    },

    screenshot(name) {
      return page.screenshot({ path: path.join(artifacts, name) });
    },

    // Closes the browser, then stops the server with SIGTERM; resolves to how it exited.
    async close() {
      if (context) await context.close().catch(() => {});
      context = null;
      let result = { code: server.exitCode, signal: server.signalCode };
      if (server.exitCode === null && server.signalCode === null) {
        const exited = new Promise((resolve) => server.once('exit', (code, signal) => resolve({ code, signal })));
        server.kill('SIGTERM');
        result = await Promise.race([exited, new Promise((resolve) => setTimeout(() => resolve({ code: 'timeout' }), 15000))]);
        if (result.code === 'timeout') server.kill('SIGKILL');
      }
      fs.rmSync(scratch, { recursive: true, force: true });
      return result;
    },
  };
  return session;
}

// Registers the before/after hooks of a test file whose tests share one session: before, the
// session is started with `options` (as startSession takes them), opened at `open` when given,
// and handed to `ready`; after, it is closed (browser, then server).
export function shareSession({ open, ...options } = {}, ready = () => {}) {
  let session = null;
  before(async () => {
    session = await startSession(options);
    ready(session);
    if (open) await session.open(open);
  });
  after(async () => {
    if (session) await session.close();
  });
}
