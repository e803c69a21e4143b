// The fleet view: every robot's state from the site broker over MQTT-over-WebSockets (the mqtt
// package, vendored by web/tools/vendor.sh), offline marking, E-STOP per robot and for all.
// URL parameters: broker (ws:// or wss:// URL; default ws://<this host>:9001), prefix
// (magnav/v2), user. The password is typed, never put in the URL.
import mqtt from '../vendor/mqtt/mqtt.esm.js';
import { FleetModel, batteryText, estopMessage, robotStatus } from './fleet_model.js';
import { Theme } from './theme.js';

const params = new URLSearchParams(location.search);
const prefix = params.get('prefix') || 'magnav/v2';
const model = new FleetModel(prefix);
const $ = (id) => document.getElementById(id);
let client = null;
let estopCounter = 0;

new Theme($('theme'));
$('broker-url').value = params.get('broker') || `ws://${location.hostname || '127.0.0.1'}:9001`;
$('username').value = params.get('user') || '';

function setBroker(state, text) {
  $('broker-state').dataset.state = state;
  $('broker-state').textContent = text;
}

function connect() {
  if (client) client.end(true);
  const opts = { protocolVersion: 5, reconnectPeriod: 1000, connectTimeout: 5000, clean: true };
  if ($('username').value) {
    opts.username = $('username').value;
    opts.password = $('password').value;
  }
  setBroker('connecting', 'connecting…');
  client = mqtt.connect($('broker-url').value, opts);
  client.on('connect', () => {
    setBroker('connected', 'connected');
    client.subscribe([`${prefix}/+/+/connection`, `${prefix}/+/+/state`, `${prefix}/+/+/visualization`, `${prefix}/+/+/runs`], { qos: 0 });
  });
  client.on('reconnect', () => setBroker('connecting', 'reconnecting…'));
  client.on('close', () => setBroker('lost', 'broker lost: every robot shown offline'));
  client.on('error', (e) => setBroker('lost', `error: ${e.message}`));
  client.on('message', (topic, payload) => {
    if (model.apply(topic, payload.toString(), Date.now())) schedule();
  });
}

function estop(key) {
  if (!client) return;
  const id = `fleet-estop-${Date.now()}-${++estopCounter}`;
  client.publish(model.estopTopic(key), estopMessage(id, Date.now()), { qos: 1 });
}

let pending = false;
function schedule() {
  if (pending) return;
  pending = true;
  requestAnimationFrame(() => { pending = false; render(); });
}

const fmtNum = (v, digits, unit = '') => (typeof v === 'number' && Number.isFinite(v) ? `${v.toFixed(digits)}${unit}` : '—');

function cell(text) { const td = document.createElement('td'); td.textContent = text; return td; }

function render() {
  const now = Date.now();
  const brokerUp = $('broker-state').dataset.state === 'connected';
  const body = $('rows');
  const rows = model.rows();
  let driving = 0;
  let estopped = 0;
  body.replaceChildren();
  for (const r of rows) {
    const s = r.state || {};
    const status = brokerUp ? robotStatus(r, now) : 'offline';
    if (status !== 'offline' && s.driving) driving += 1;
    if (s.estopped) estopped += 1;
    const tr = document.createElement('tr');
    tr.dataset.robot = r.key;
    tr.dataset.testid = 'robot-row';
    tr.setAttribute('data-testid', 'robot-row');
    tr.dataset.status = status;
    tr.dataset.estopped = String(!!s.estopped);
    tr.append(cell(r.serial));
    const link = cell(status === 'offline' ? (r.connection === 'CONNECTIONBROKEN' ? 'offline (lost)' : 'offline') : status);
    link.className = 'link-badge';
    link.dataset.status = status;
    link.setAttribute('data-testid', 'robot-link');
    tr.append(link);
    const mission = cell(s.mission || '—');
    mission.className = 'mission';
    mission.setAttribute('data-testid', 'robot-mission');
    tr.append(mission);
    tr.append(cell(s.route ? `${s.route.name} v${s.route.version}` : '—'));
    tr.append(cell(fmtNum(s.dM, 1, ' m')));
    tr.append(cell(fmtNum(s.confidence, 2)));
    tr.append(cell(s.winner || '—'));
    tr.append(cell(s.stopReason && s.stopReason !== 'none' ? s.stopReason : '—'));
    tr.append(cell(batteryText(s)));
    const dash = document.createElement('td');
    if (s.dashboardUrl && /^https?:\/\//.test(s.dashboardUrl)) {
      const a = document.createElement('a');
      a.href = s.dashboardUrl;
      a.textContent = 'open';
      a.target = '_blank';
      a.rel = 'noopener';
      a.setAttribute('data-testid', 'robot-dashboard');
      dash.append(a);
    } else dash.textContent = '—';
    tr.append(dash);
    const stop = document.createElement('td');
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'estop';
    b.textContent = 'E-STOP';
    b.setAttribute('data-testid', 'robot-estop');
    b.addEventListener('click', () => estop(r.key));
    stop.append(b);
    tr.append(stop);
    body.append(tr);
  }
  $('robot-count').textContent = String(rows.length);
  $('driving-count').textContent = String(driving);
  $('estopped-count').textContent = String(estopped);
  renderMap(rows);
}

function renderMap(rows) {
  const svg = $('fleet-map');
  const shared = model.sharedMap();
  const placed = rows.filter((r) => r.pose);
  svg.replaceChildren();
  $('map-name').textContent = shared !== null ? shared : '';
  $('map-note').hidden = shared !== null;
  if (shared === null || placed.length === 0) return;
  const xs = placed.map((r) => r.pose.x);
  const ys = placed.map((r) => r.pose.y);
  const minX = Math.min(...xs) - 5, maxX = Math.max(...xs) + 5, minY = Math.min(...ys) - 5, maxY = Math.max(...ys) + 5;
  const scale = 100 / Math.max(maxX - minX, maxY - minY, 1);
  const ns = 'http://www.w3.org/2000/svg';
  for (const r of placed) {
    const x = (r.pose.x - minX) * scale, y = 100 - (r.pose.y - minY) * scale;
    const dot = document.createElementNS(ns, 'circle');
    dot.setAttribute('cx', x.toFixed(2));
    dot.setAttribute('cy', y.toFixed(2));
    dot.setAttribute('r', '1.6');
    dot.setAttribute('fill', r.state && r.state.estopped ? '#c62828' : '#1f4e9a');
    dot.setAttribute('data-robot', r.key);
    const label = document.createElementNS(ns, 'text');
    label.setAttribute('x', (x + 2).toFixed(2));
    label.setAttribute('y', (y - 1).toFixed(2));
    label.textContent = r.serial;
    svg.append(dot, label);
  }
}

$('login').addEventListener('submit', (e) => { e.preventDefault(); connect(); });
$('estop-all').addEventListener('click', () => { for (const r of model.rows()) estop(r.key); });
setInterval(render, 1000); // staleness marking moves with time, not only with messages
connect();
