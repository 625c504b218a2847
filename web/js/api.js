// REST client for the wmrlab server (contract: docs/research-api.md). Every call resolves to the parsed
// JSON body or rejects with an ApiError that keeps the server's code, message, field, hint and,
// for an invalid scenario, the list of issues, so the page can point at the offending input.

import { plottable } from './format.js';

export class ApiError extends Error {
  constructor({ status = 0, code = 'network', message = 'request failed', field = '', hint = '', issues = [] } = {}) {
    super(message);
    this.name = 'ApiError';
    this.status = status;
    this.code = code;
    this.field = field || '';
    this.hint = hint || '';
    this.issues = Array.isArray(issues) ? issues : [];
  }

  // One line for a status bar: "invalid_parameter (field limit): limit must be ...".
  describe() {
    const where = this.field ? ` [${this.field}]` : '';
    return `${this.code}${where}: ${this.message}`;
  }
}

// A server started with WMRLAB_TOKEN wants it on every call but /api/health: as
// `Authorization: Bearer` on REST (it refuses ?token= there, which would end up in logs) and as
// ?token= on the WebSocket (ws_client.js). The page takes it from ?token= in its own address.
// Every body is sent as JSON with its Content-Type (the server refuses others with 415).
const token = new URLSearchParams(window.location.search).get('token') || '';

export function authToken() {
  return token;
}

// fetch() with the token header: for answers the JSON client does not parse (CSV, downloads).
export function fetchWithToken(path, init = {}) {
  const headers = { ...(init.headers || {}) };
  if (token) headers.Authorization = `Bearer ${token}`;
  return fetch(path, { ...init, headers });
}

// A plain <a href download> cannot send the token header: with a token, a click on the link
// fetches the file with the header and saves it from memory instead. Returns the anchor.
export function withTokenDownload(anchor) {
  if (!token) return anchor;
  anchor.addEventListener('click', async (event) => {
    event.preventDefault();
    const response = await fetchWithToken(anchor.getAttribute('href'));
    if (!response.ok) {
      anchor.title = `download failed: HTTP ${response.status}`;
      return;
    }
    const url = URL.createObjectURL(await response.blob());
    const link = document.createElement('a');
    link.href = url;
    link.download = anchor.getAttribute('download') || '';
    document.body.append(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(url), 60000);
  });
  return anchor;
}

async function request(method, path, body) {
  const headers = { Accept: 'application/json' };
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  if (token) headers.Authorization = `Bearer ${token}`;
  let response;
  try {
    response = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  } catch (e) {
    throw new ApiError({ code: 'network', message: `${method} ${path}: ${e.message}` });
  }
  const text = await response.text();
  let parsed = null;
  if (text) {
    try {
      parsed = JSON.parse(text);
    } catch {
      if (!response.ok) throw new ApiError({ status: response.status, code: `http_${response.status}`, message: text.slice(0, 300) });
      throw new ApiError({ status: response.status, code: 'bad_response', message: `${method} ${path}: the answer is not JSON` });
    }
  }
  if (!response.ok) {
    const error = parsed && typeof parsed === 'object' && parsed.error ? parsed.error : {};
    throw new ApiError({
      status: response.status,
      code: error.code || `http_${response.status}`,
      message: error.message || response.statusText || `HTTP ${response.status}`,
      field: error.field,
      hint: error.hint,
      issues: error.issues,
    });
  }
  return parsed;
}

function plottableSeries(series) {
  if (series && series.values && typeof series.values === 'object')
    for (const name of Object.keys(series.values)) series.values[name] = plottable(series.values[name]);
  return series;
}

function query(params) {
  const search = new URLSearchParams();
  for (const [key, value] of Object.entries(params)) {
    if (value !== undefined && value !== null && value !== '') search.set(key, String(value));
  }
  const text = search.toString();
  return text ? `?${text}` : '';
}

export const api = {
  health: () => request('GET', '/api/health'),
  catalog: () => request('GET', '/api/catalog'),
  presets: () => request('GET', '/api/presets'),
  preset: (name) => request('GET', `/api/presets/${encodeURIComponent(name)}`),
  listRuns: (params = {}) => request('GET', `/api/runs${query(params)}`),
  run: (id) => request('GET', `/api/runs/${id}`),
  // Every column comes back plottable: "NaN" / "Infinity" samples of a diverged run are gaps.
  series: (id, channels, maxPoints) =>
    request('GET', `/api/runs/${id}/series${query({ channels: channels && channels.join(','), max_points: maxPoints })}`).then(plottableSeries),
  events: (id, params = {}) => request('GET', `/api/runs/${id}/events${query(params)}`),
  startRun: (scenario) => request('POST', '/api/runs', scenario),
  stopRun: (id) => request('POST', `/api/runs/${id}/stop`, {}),
  deleteRun: (id) => request('DELETE', `/api/runs/${id}`),
  patchRun: (id, labels) => request('PATCH', `/api/runs/${id}`, labels), // {name, tags, note}: issue 12
  setParams: (id, params) => request('PATCH', `/api/runs/${id}/params`, { params }),
  compare: (ids) => request('GET', `/api/compare${query({ ids: ids.join(',') })}`),
  // The research loop (docs/research-api.md).
  compareQuery: (selection) => query(selection),
  compareSelection: (selection) => request('GET', `/api/compare${query(selection)}`),
  bands: (selection, channel, points = 200) => request('GET', `/api/compare/bands${query({ ...selection, channel, points })}`),
  setGolden: (preset, runId) => request('PUT', `/api/presets/${encodeURIComponent(preset)}/golden`, { run_id: runId }),
  check: (id, body = {}) => request('POST', `/api/runs/${id}/check`, body),
  rerun: (id, replayEvents = true) => request('POST', `/api/runs/${id}/rerun`, { replay_events: replayEvents }),
  promote: (id, name) => request('POST', `/api/runs/${id}/promote`, { name }),
  startBatch: (document) => request('POST', '/api/batches', document),
  batch: (id, members = false) => request('GET', `/api/batches/${id}${query({ members: members ? 1 : 0 })}`),
  cancelBatch: (id) => request('POST', `/api/batches/${id}/cancel`, {}),
  startTuning: (document) => request('POST', '/api/tunings', document),
  tuning: (id) => request('GET', `/api/tunings/${id}`),
  cancelTuning: (id) => request('POST', `/api/tunings/${id}/cancel`, {}),
  applyTuning: (id) => request('POST', `/api/tunings/${id}/apply`, {}),
  // The stored studies, newest first (the Sweeps & tuning tab's list).
  listBatches: (limit, offset) => request('GET', `/api/batches${query({ limit, offset })}`),
  listTunings: (limit, offset) => request('GET', `/api/tunings${query({ limit, offset })}`),
};

// Terminal statuses (sim/run_status.h and the store): such a run no longer changes.
export const TERMINAL_STATUSES = new Set(['finished', 'stopped', 'diverged', 'controller_failed', 'interrupted', 'storage_full', 'timeout', 'controller_timeout', 'failed']);

export function isTerminal(status) {
  return TERMINAL_STATUSES.has(status);
}
