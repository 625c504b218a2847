// WebSocket client for /ws/runs/{id} (docs/research-api.md). It turns frames into callbacks and never
// lets a bad frame escape: text that is not JSON, an unknown type, or a frame whose fields have
// the wrong shape is counted in `badFrames` and reported through onBadFrame, and the stream goes
// on. set_params requests carry a request_id and resolve when the matching ack or error arrives.

import { authToken } from './api.js';

let nextRequest = 1;

export class RunSocket {
  // handlers: {onHello(frame), onSample(frame), onEvent(frame), onStatus(frame), onAck(frame),
  //            onRemoteError(frame), onBadFrame(reason, text), onClose({code, reason, clean})}
  constructor(runId, handlers, { rate = 30 } = {}) {
    this.runId = runId;
    this.handlers = handlers;
    this.badFrames = 0;
    this.pending = new Map(); // request_id -> {resolve, reject, timer}
    this.closedByUs = false;
    this.gotStatus = false;
    const scheme = window.location.protocol === 'https:' ? 'wss' : 'ws';
    const params = new URLSearchParams({ rate: String(rate) });
    if (authToken()) params.set('token', authToken());
    this.socket = new WebSocket(`${scheme}://${window.location.host}/ws/runs/${runId}?${params}`);
    this.socket.addEventListener('message', (event) => this.receive(event.data));
    this.socket.addEventListener('close', (event) => this.closed(event));
    this.socket.addEventListener('error', () => {}); // a close event follows with the details
  }

  get open() {
    return this.socket.readyState === WebSocket.OPEN;
  }

  close() {
    this.closedByUs = true;
    if (this.socket.readyState <= WebSocket.OPEN) this.socket.close(1000, 'viewer left');
  }

  setRate(rate) {
    this.send({ type: 'set_rate', rate });
  }

  // Resolves with the ack frame, rejects with {code, message, field, hint} from an error frame
  // (or a local one when the socket is closed or the server does not answer in time).
  setParams(params, timeoutMs = 5000) {
    const requestId = `p${nextRequest++}`;
    return new Promise((resolve, reject) => {
      if (!this.open) {
        reject({ code: 'not_connected', message: 'the run is not connected (finished or closed)', field: '' });
        return;
      }
      const timer = setTimeout(() => {
        this.pending.delete(requestId);
        reject({ code: 'timeout', message: `no answer to set_params within ${timeoutMs / 1000} s`, field: '' });
      }, timeoutMs);
      this.pending.set(requestId, { resolve, reject, timer });
      this.send({ type: 'set_params', request_id: requestId, params });
    });
  }

  send(message) {
    if (this.open) this.socket.send(JSON.stringify(message));
  }

  bad(reason, text) {
    this.badFrames += 1;
    this.call('onBadFrame', reason, typeof text === 'string' ? text.slice(0, 200) : '');
  }

  // Handlers run inside try/catch: a view that throws on a frame must not stop the stream.
  call(name, ...args) {
    const handler = this.handlers[name];
    if (!handler) return;
    try {
      handler(...args);
    } catch (e) {
      console.error(`RunSocket ${name} handler failed`, e);
      if (name !== 'onBadFrame') this.bad(`${name} handler: ${e.message}`, '');
    }
  }

  receive(data) {
    if (typeof data !== 'string') {
      this.bad('binary frame', '');
      return;
    }
    let frame;
    try {
      frame = JSON.parse(data);
    } catch {
      this.bad('not JSON', data);
      return;
    }
    if (!frame || typeof frame !== 'object' || typeof frame.type !== 'string') {
      this.bad('no type', data);
      return;
    }
    switch (frame.type) {
      case 'hello':
        if (!Array.isArray(frame.channels)) return this.bad('hello without channels', data);
        this.call('onHello', frame);
        break;
      case 'sample':
        if (!Array.isArray(frame.values) || !Number.isFinite(frame.t)) return this.bad('sample without t/values', data);
        this.call('onSample', frame);
        break;
      case 'event':
        this.call('onEvent', frame);
        break;
      case 'status':
        this.gotStatus = true;
        this.call('onStatus', frame);
        break;
      case 'ack':
        this.settle(frame, true);
        this.call('onAck', frame);
        break;
      case 'error':
        this.settle(frame, false);
        this.call('onRemoteError', frame);
        break;
      default:
        this.bad(`unknown type ${frame.type}`, data);
    }
  }

  settle(frame, ok) {
    const entry = this.pending.get(frame.request_id);
    if (!entry) return;
    this.pending.delete(frame.request_id);
    clearTimeout(entry.timer);
    if (ok) entry.resolve(frame);
    else entry.reject(frame.error && typeof frame.error === 'object' ? frame.error : { code: 'error', message: 'refused', field: '' });
  }

  closed(event) {
    for (const [, entry] of this.pending) {
      clearTimeout(entry.timer);
      entry.reject({ code: 'closed', message: 'the connection closed before the server answered', field: '' });
    }
    this.pending.clear();
    this.call('onClose', { code: event.code, reason: event.reason, clean: this.closedByUs || this.gotStatus });
  }
}
