// REST calls and the WebSocket, with automatic reconnect (exponential backoff) and health figures.
import { backoffDelayS } from './format.js';
import { parseScan } from './scan.js';

const TOKEN_KEY = 'magnav.operatorToken';

export class Auth {
  constructor() {
    let t = null;
    try { t = sessionStorage.getItem(TOKEN_KEY); } catch { /* storage disabled */ }
    this.token = t;            // null: viewer; string (may be empty): operator
    this.listeners = new Set();
  }
  get operator() { return this.token !== null; }
  set(token) {
    this.token = token;
    try {
      if (token === null) sessionStorage.removeItem(TOKEN_KEY);
      else sessionStorage.setItem(TOKEN_KEY, token);
    } catch { /* storage disabled */ }
    for (const fn of this.listeners) fn(this);
  }
  on(fn) { this.listeners.add(fn); }
}

export class ApiError extends Error {
  constructor(status, title, detail) {
    super(detail ? `${title}: ${detail}` : title);
    this.status = status;
  }
}

export class Api {
  constructor(auth, base = '') { this.auth = auth; this.base = base; }

  async request(method, path, body, { raw = false } = {}) {
    const headers = {};
    if (body !== undefined) headers['Content-Type'] = 'application/json';
    if (method !== 'GET' && this.auth.token) headers.Authorization = `Bearer ${this.auth.token}`;
    const res = await fetch(this.base + path, {
      method, headers, body: body === undefined ? undefined : JSON.stringify(body), cache: 'no-store',
    });
    if (!res.ok) {
      let title = `${res.status} ${res.statusText}`;
      let detail = '';
      try { const p = await res.json(); title = p.title || title; detail = p.detail || ''; } catch { /* not json */ }
      throw new ApiError(res.status, title, detail);
    }
    if (raw) return res;
    const text = await res.text();
    return text ? JSON.parse(text) : null;
  }
  get(path) { return this.request('GET', path); }
  post(path, body = {}) { return this.request('POST', path, body); }
}

// The live link. Callbacks: onMessage(json), onScan(scan), onStatus(status).
export class Live {
  constructor(auth, { onMessage, onScan, onStatus, path = '/ws' }) {
    this.auth = auth;
    this.onMessage = onMessage;
    this.onScan = onScan;
    this.onStatus = onStatus;
    this.path = path;
    this.ws = null;
    this.attempt = 0;
    this.timer = null;
    this.status = { state: 'connecting', attempt: 0, retryAtMs: null, lastMsgMs: null, rateHz: 0, rttMs: null, everConnected: false, closedReason: '' };
    this.arrivals = [];
    this.stopped = false;
    this.pending = new Map();
    this.nextId = 0;
  }

  url() {
    const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
    return `${proto}//${location.host}${this.path}`;
  }

  start() { this.stopped = false; this.connect(); this.healthTimer = setInterval(() => this.ping(), 5000); }

  connect() {
    clearTimeout(this.timer);
    this.setStatus({ state: this.status.everConnected ? 'reconnecting' : 'connecting', retryAtMs: null });
    let ws;
    try { ws = new WebSocket(this.url()); } catch (e) { this.scheduleReconnect(String(e)); return; }
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    ws.onopen = () => {
      this.attempt = 0;
      this.hello();
      this.setStatus({ state: 'live', attempt: 0, everConnected: true, closedReason: '' });
      this.ping();
    };
    ws.onmessage = (ev) => {
      const now = performance.now();
      if (typeof ev.data === 'string') {
        let msg;
        try { msg = JSON.parse(ev.data); } catch { return; }
        if (msg.type === 'state' || msg.type === 'snapshot') this.countArrival(now, msg.type === 'state' ? msg : msg.state);
        if (this.settle(msg)) return;
        this.onMessage(msg);
      } else {
        try { this.onScan(parseScan(ev.data)); } catch (e) { console.warn(e.message); }
      }
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      if (!this.stopped) this.scheduleReconnect(ev.reason || `closed (code ${ev.code})`);
    };
    ws.onerror = () => { /* onclose follows */ };
  }

  hello() {
    const msg = { type: 'hello', topics: ['state', 'scan', 'event'], rates_hz: { state: 20, scan: 10 } };
    if (this.auth.token) msg.token = this.auth.token;
    this.send(msg);
  }

  countArrival(now, state) {
    // Lag: server publish time to arrival here, when the server stamps it (same clock on
    // loopback; a skewed tablet clock shows as a negative or huge figure, which is dropped).
    const pub = state && state.published_unix_s;
    const lag = typeof pub === 'number' ? Date.now() - pub * 1000 : null;
    this.status.lagMs = lag !== null && lag > -1000 && lag < 60000 ? Math.max(0, lag) : null;
    this.arrivals.push(now);
    while (this.arrivals.length && now - this.arrivals[0] > 2000) this.arrivals.shift();
    this.status.lastMsgMs = now;
    this.status.rateHz = this.arrivals.length / 2;
  }

  scheduleReconnect(reason) {
    const delayS = backoffDelayS(this.attempt++);
    this.setStatus({ state: 'offline', attempt: this.attempt, retryAtMs: performance.now() + delayS * 1000, closedReason: reason });
    this.timer = setTimeout(() => this.connect(), delayS * 1000);
  }

  retryNow() { if (!this.ws) { this.attempt = 0; this.connect(); } }

  async ping() {
    const t0 = performance.now();
    try {
      const res = await fetch('/healthz', { cache: 'no-store' });
      if (res.ok) this.setStatus({ rttMs: performance.now() - t0 });
    } catch { this.setStatus({ rttMs: null }); }
  }

  setStatus(patch) { Object.assign(this.status, patch); this.onStatus(this.status); }

  get open() { return this.ws && this.ws.readyState === WebSocket.OPEN; }

  send(msg) {
    if (!this.open) return false;
    this.ws.send(JSON.stringify(msg));
    return true;
  }

  command(command, args, id) {
    const msg = { type: 'command', command };
    if (this.auth.token !== null) msg.token = this.auth.token;
    if (args) msg.args = args;
    if (id !== undefined) msg.id = id;
    return this.send(msg);
  }

  // A command that waits for the server's ack (or error) with the same id. Resolves
  // {ok:true} | {ok:false, text}; {ok:false, text:'timeout'} after timeoutMs, or at once when the
  // socket is not open.
  request(command, args, timeoutMs = 1500) {
    const id = `c${++this.nextId}`;
    return new Promise((resolve) => {
      if (!this.command(command, args, id)) { resolve({ ok: false, text: 'not connected' }); return; }
      const timer = setTimeout(() => { this.pending.delete(id); resolve({ ok: false, text: 'timeout' }); }, timeoutMs);
      this.pending.set(id, (msg) => { clearTimeout(timer); resolve(msg.type === 'ack' ? { ok: true } : { ok: false, text: msg.text || msg.code }); });
    });
  }

  // Called for every JSON message: settles a pending request. True when it was one.
  settle(msg) {
    if ((msg.type !== 'ack' && msg.type !== 'error') || msg.id == null) return false;
    const fn = this.pending.get(msg.id);
    if (!fn) return false;
    this.pending.delete(msg.id);
    fn(msg);
    return true;
  }

  // For a token change: reconnect so that the hello carries it.
  rehello() { if (this.open) this.hello(); }
}
