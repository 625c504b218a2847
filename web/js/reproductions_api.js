// The studies routes for the Reproductions tab (server/api/study_handlers.cc, docs/studies.md),
// with the same errors as api.js: a refusal rejects with an ApiError carrying the server's code,
// message, field, hint and issues.

import { ApiError, fetchWithToken, authToken } from './api.js';

async function request(method, path, body) {
  const init = { method, headers: { Accept: 'application/json' } };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetchWithToken(path, init);
  } catch (e) {
    throw new ApiError({ code: 'network', message: `${method} ${path}: ${e.message}` });
  }
  const text = await response.text();
  let parsed = null;
  try {
    parsed = text ? JSON.parse(text) : null;
  } catch {
    throw new ApiError({ status: response.status, code: `http_${response.status}`, message: text.slice(0, 300) });
  }
  if (!response.ok) {
    const error = (parsed && parsed.error) || {};
    throw new ApiError({ status: response.status, code: error.code || `http_${response.status}`, message: error.message || `HTTP ${response.status}`,
      field: error.field, hint: error.hint, issues: error.issues });
  }
  return parsed;
}

export const studiesApi = {
  list: () => request('GET', '/api/studies'),
  get: (id) => request('GET', `/api/studies/${id}`),
  start: (name, reduced) => request('POST', '/api/studies', { name, reduced }),
  cancel: (id) => request('POST', `/api/studies/${id}/cancel`, {}),
};

export function studyFileUrl(id, file) {
  return `/api/studies/${id}/files/${encodeURIComponent(file)}`;
}

// An <img> of one of the study's SVG figures: by URL, or (a server with a token, which an <img>
// cannot send) fetched with the header and shown from memory.
export async function studyFigure(id, file) {
  const image = document.createElement('img');
  image.className = 'repro-figure';
  image.alt = file;
  if (!authToken()) {
    image.src = studyFileUrl(id, file);
    return image;
  }
  const response = await fetchWithToken(studyFileUrl(id, file));
  if (!response.ok) throw new ApiError({ status: response.status, code: `http_${response.status}`, message: `${file}: HTTP ${response.status}` });
  image.src = URL.createObjectURL(await response.blob());
  return image;
}
