// A small stand-in for `magnav serve` that speaks server/PROTOCOL.md, for developing and
// screenshotting the dashboard without the C++ server. Not used by the CTest browser test (that
// one runs the real server). Usage:
//   node tests/web/fake_server.mjs [--port 8090] [--token secret] [--speed 10]
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';

const here = path.dirname(fileURLToPath(import.meta.url));
const webRoot = path.resolve(here, '../../web');
const require = createRequire(path.join(webRoot, 'package.json'));
const { WebSocketServer } = require('ws');
const { encodeScan } = await import(path.join(webRoot, 'js/scan.js'));

const arg = (name, def) => { const i = process.argv.indexOf(name); return i > 0 ? process.argv[i + 1] : def; };
const port = Number(arg('--port', 8090));
const token = arg('--token', process.env.MAGNAV_OPERATOR_TOKEN || '');
let speed = Number(arg('--speed', 10));

// World: an L-shaped corridor, 60 m east then 40 m north.
const path0 = [];
for (let d = 0; d <= 100; d += 0.1) path0.push(d <= 60 ? [d, 0] : [60, d - 60]);
const world = {
  polylines: [[[-2, 3], [57, 3], [57, 42]], [[-2, -3], [63, -3], [63, 42]]],
  circles: [[10, 4.5, 0.4], [20, 4.5, 0.4], [30, -4.2, 0.3], [61, 20, 0.3]],
  manholes: [[15, 0.3], [45, -0.2], [60.2, 25]],
  disturbed_areas: [[[35, -3], [42, -3], [42, 3], [35, 3]]],
  desired_path: path0.filter((_, i) => i % 10 === 0),
};
const routes = [];
const runs = [];
const samples = new Map();
const transitions = new Map();
const clients = new Set();
const NAVS = ['odometry', 'geometric', 'magnetic', 'mnpc'];
const ALPHA = { odometry: 1, geometric: 2, magnetic: 3, mnpc: 4 };

let mission = 'idle';
let t = 0;
let seq = 0;
let d = 0;
let run = null;
let route = null;
let lastWinner = null;
let teachD = 0;

function poseAt(dd) {
  if (dd <= 60) return { x_m: dd, y_m: 0, theta_rad: 0 };
  return { x_m: 60, y_m: dd - 60, theta_rad: Math.PI / 2 };
}
function bzMap(dd) {
  let b = 0.35;
  for (const [mx, my] of world.manholes) {
    const p = poseAt(dd);
    b += 0.05 * Math.exp(-((p.x_m - mx) ** 2 + (p.y_m - my) ** 2) / 0.5);
  }
  return b;
}
function makeNodes(len) {
  const nodes = [];
  for (let k = 0; k * 0.1 <= len; k++) {
    const dd = k * 0.1; const p = poseAt(dd);
    nodes.push({ d_m: dd, theta_rad: p.theta_rad, bz_gauss: bzMap(dd), theta_y_rad: p.theta_rad, gl_m: dd > 58 && dd < 62 ? null : 3, gr_m: 3, x_m: p.x_m, y_m: p.y_m });
  }
  return nodes;
}

function stateMsg() {
  const p = poseAt(d);
  const inDisturbed = d > 35 && d < 42;
  const pedestrian = run && d > 20 && d < 26;
  const bz_n = bzMap(d);
  const bz_t = bz_n + (inDisturbed ? 0.004 * Math.sin(d * 3) + 0.003 : 0.0003 * Math.sin(t * 7));
  const pm = 1 - Math.abs(bz_n - bz_t);
  const gl_t = pedestrian ? 1.2 : 3 + 0.05 * Math.sin(t);
  const dgl = Math.abs(3 - gl_t);
  const lidarOk = dgl <= 1.0;
  const magOk = pm >= 0.998;
  const navs = NAVS.map((name) => {
    const usesL = name === 'geometric' || name === 'mnpc';
    const usesM = name === 'magnetic' || name === 'mnpc';
    let why = 'none'; let val = null; let th = null;
    if (usesL && !lidarOk) { why = 'lidar_left_difference'; val = dgl; th = 1.0; } else if (usesM && !magOk) { why = 'magnetometer_pm'; val = pm; th = 0.998; }
    const eligible = why === 'none';
    return { name, omega_radps: 0.01 * Math.sin(t + name.length), alpha: ALPHA[name], priority: eligible ? ALPHA[name] : 0, eligible, why_not: why, why_not_value: val, why_not_threshold: th, deflection: [0, null, null], lateral_offset_m: usesL ? 0.02 : null };
  });
  const driving = mission === 'repeating';
  let winner = null;
  if (driving) winner = navs.filter((n) => n.eligible).sort((a, b) => b.priority - a.priority)[0].name;
  if (mission === 'teaching') winner = null;
  const err = 0.1 * Math.sin(d / 5);
  const tp = { x_m: p.x_m + (p.theta_rad ? err : 0), y_m: p.y_m + (p.theta_rad ? 0 : err), theta_rad: p.theta_rad + 0.02 };
  return {
    type: 'state', t_s: t, seq: seq++, mission, driver: 'sim', scenario: 'fake',
    route: route ? { id: route.id, name: route.name, version: route.latest_version, length_m: route.length_m } : null,
    run: run ? { id: run.id, method: run.method } : null,
    command: { v_mps: driving || mission === 'teaching' ? 0.6 : 0, omega_radps: 0 },
    stop: mission === 'estopped' ? 'estop' : 'none', detail: '',
    localization: { node_index: Math.round(d / 0.1), d_m: d, d_sigma_m: 0.05, theta_rad: p.theta_rad, confidence: 0.9, odometry_d_m: d * 1.01, pose_estimate: { x_m: p.x_m - err * 0.5, y_m: p.y_m + err * 0.3, theta_rad: p.theta_rad } },
    evidence: { bz_t_gauss: bz_t, bz_n_gauss: bz_n, pm, pm_threshold: 0.998, theta_y_t_rad: p.theta_rad, theta_y_n_rad: p.theta_rad, gl_t_m: gl_t, gl_n_m: 3, gr_t_m: 3, gr_n_m: 3, gl_rotation_rad: 0.05, gr_rotation_rad: 0.05, dgl_m: dgl, dgr_m: 0.02, lidar_threshold_m: 1.0, ages_s: { odometry: 0, magnetometer: 0.01, lidar: 0.02 }, lidar_reliable: lidarOk, magnetometer_reliable: magOk },
    navigators: navs, winner,
    obstacle: { inside: false, distance_m: null, points: 0, box_length_m: 1.0, box_width_m: 0.8 },
    lateral_window: { range_m: 6, angle_rad: 0.5236, frame: "route" },
    truth: { ground_truth: true, pose: tp, lateral_error_m: err, along_m: d, min_clearance_m: 2, collided: false, objects: pedestrian || (d > 15 && d < 30) ? [{ kind: 'pedestrian', x_m: 24, y_m: 1.0, radius_m: 0.3 }, { kind: 'pedestrian', x_m: 25, y_m: 1.6, radius_m: 0.3 }] : [{ kind: 'vehicle', x_m: 50, y_m: -2.2, radius_m: 1.2 }] },
    stats: { distance_m: d, mean_abs_lateral_error_m: 0.06, switches: 0 },
  };
}

function broadcast(obj) { const s = JSON.stringify(obj); for (const c of clients) if (c.readyState === 1) c.send(s); }
function event(id, severity, code, text, active = true) { broadcast({ type: 'event', id, severity, code, text, t_s: t, active }); }

const DT = 0.05;
setInterval(() => {
  const dtSim = DT * speed;
  t += dtSim;
  if (mission === 'repeating') {
    d += 0.6 * dtSim;
    if (d >= route.length_m) { d = route.length_m; endRun('done'); }
  } else if (mission === 'teaching') {
    d += 0.6 * dtSim; teachD = d;
    if (d >= 100) d = 100;
  }
  const s = stateMsg();
  if (run && s.winner && s.winner !== lastWinner) {
    const tr = { t_s: t, d_m: d, from: lastWinner, to: s.winner, reason: lastWinner ? 'priority' : 'start' };
    transitions.get(run.id).push(tr);
    lastWinner = s.winner;
  }
  if (run && mission !== 'idle') samples.get(run.id).push(s);
  if (run) {
    const pedestrianNear = d > 20 && d < 26;
    event('lidar', 'warning', 'lidar_unreliable', 'Geometric landmarks differ from the map (pedestrians).', pedestrianNear);
  }
  broadcast(s);
}, DT * 1000);
setInterval(() => {
  const n = 721; const ranges = new Float32Array(n);
  for (let i = 0; i < n; i++) { const a = -Math.PI / 2 + (i * Math.PI) / (n - 1); const r = Math.abs(Math.sin(a)) > 0.05 ? 3 / Math.abs(Math.sin(a)) : NaN; ranges[i] = r < 30 ? r : NaN; }
  const buf = Buffer.from(encodeScan({ stamp_s: t, angle_min_rad: -Math.PI / 2, angle_increment_rad: Math.PI / (n - 1), ranges }));
  for (const c of clients) if (c.readyState === 1) c.send(buf, { binary: true });
}, 100);

function endRun(outcome) {
  run.ended = new Date().toISOString(); run.outcome = outcome;
  run.stats = { mean_abs_lateral_error_m: 0.07 + 0.01 * run.id, std_lateral_error_m: 0.05, distance_m: d, switches: transitions.get(run.id).length - 1, completed: outcome === 'done' };
  event('run', 'info', `run_${outcome}`, `Run ${run.id} ended: ${outcome}`);
  mission = outcome === 'done' ? 'done' : 'idle';
  run = null;
}

function problem(res, status, title, detail = '') {
  res.writeHead(status, { 'Content-Type': 'application/problem+json' });
  res.end(JSON.stringify({ type: 'about:blank', title, status, detail }));
}
function json(res, obj, status = 200) { res.writeHead(status, { 'Content-Type': 'application/json' }); res.end(JSON.stringify(obj)); }
const MIME = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.css': 'text/css', '.png': 'image/png', '.svg': 'image/svg+xml', '.json': 'application/json' };

const server = http.createServer(async (req, res) => {
  const url = new URL(req.url, 'http://x');
  const p = url.pathname;
  let body = '';
  for await (const chunk of req) body += chunk;
  const b = body ? JSON.parse(body) : {};
  if (req.method !== 'GET' && token && req.headers.authorization !== `Bearer ${token}`) return problem(res, 403, 'Forbidden', 'operator token required');
  if (p === '/healthz') return json(res, { status: 'ok' });
  if (p.startsWith('/api/v1/')) {
    const r = p.slice(8);
    let m;
    if (req.method === 'GET' && r === 'state') return json(res, stateMsg());
    if (req.method === 'GET' && r === 'world') return json(res, world);
    if (req.method === 'GET' && r === 'config') return json(res, { server: { sim_speed_factor: speed, operator_token: '' } });
    if (req.method === 'GET' && r === 'scenarios') return json(res, [{ name: 'fake', path: 'fake', description: 'L-shaped corridor (fake server)' }]);
    if (req.method === 'POST' && r === 'scenarios/select') return mission === 'idle' ? json(res, { name: b.name }) : problem(res, 409, 'Conflict', 'not idle');
    if (req.method === 'GET' && r === 'routes') return json(res, routes.map(({ nodes, ...x }) => x));
    if ((m = r.match(/^routes\/(\d+)\/versions$/))) { const rt = routes.find((x) => x.id === +m[1]); return rt ? json(res, [{ version: rt.latest_version, created: rt.created, node_count: rt.node_count, length_m: rt.length_m, checksum: 'x' }]) : problem(res, 404, 'Not found'); }
    if ((m = r.match(/^routes\/(\d+)\/versions\/(\d+)\/nodes$/))) { const rt = routes.find((x) => x.id === +m[1]); return rt ? json(res, { spacing_m: 0.1, nodes: rt.nodes }) : problem(res, 404, 'Not found'); }
    if (req.method === 'POST' && r === 'teach/start') { if (!['idle', 'done', 'failed'].includes(mission)) return problem(res, 409, 'Conflict', `mission is ${mission}`); mission = 'teaching'; d = 0; event('teach', 'info', 'teach_started', 'Teach run started'); return json(res, {}); }
    if (req.method === 'POST' && r === 'teach/stop') {
      if (mission !== 'teaching') return problem(res, 409, 'Conflict', 'not teaching');
      const len = Math.max(1, teachD); const nodes = makeNodes(len);
      const rt = { id: routes.length + 1, name: b.name || 'route', description: '', created: new Date().toISOString(), latest_version: 1, length_m: len, node_count: nodes.length, scenario: 'fake', nodes };
      routes.push(rt); mission = 'idle'; d = 0; event('teach', 'info', 'route_stored', 'Route stored', false);
      return json(res, { route_id: rt.id, version: 1 });
    }
    if (req.method === 'GET' && r === 'runs') return json(res, runs);
    if (req.method === 'POST' && r === 'runs') {
      if (!['idle', 'done', 'failed'].includes(mission)) return problem(res, 409, 'Conflict', `mission is ${mission}`);
      route = routes.find((x) => x.id === b.route_id);
      if (!route) return problem(res, 404, 'Not found', 'route');
      run = { id: runs.length + 1, route_id: route.id, version: route.latest_version, method: b.method || 'dcs', scenario: 'fake', seed: 1, started: new Date().toISOString(), ended: null, outcome: null, stats: {} };
      runs.push(run); samples.set(run.id, []); transitions.set(run.id, []); lastWinner = null; d = 0; mission = 'repeating';
      return json(res, run, 201);
    }
    if ((m = r.match(/^runs\/(\d+)\/(pause|resume|stop)$/)) && req.method === 'POST') {
      if (!run || run.id !== +m[1]) return problem(res, 409, 'Conflict', 'not the current run');
      if (m[2] === 'pause' && mission === 'repeating') mission = 'paused';
      else if (m[2] === 'resume' && mission === 'paused') mission = 'repeating';
      else if (m[2] === 'stop') endRun('stopped');
      else return problem(res, 409, 'Conflict', `mission is ${mission}`);
      return json(res, {});
    }
    if ((m = r.match(/^runs\/(\d+)\/samples$/))) return json(res, (samples.get(+m[1]) || []).filter((_, i) => i % 4 === 0));
    if ((m = r.match(/^runs\/(\d+)\/transitions$/))) return json(res, transitions.get(+m[1]) || []);
    if (req.method === 'POST' && r === 'robot/estop') { mission = 'estopped'; event('estop', 'critical', 'estop', 'E-STOP engaged'); return json(res, {}); }
    if (req.method === 'POST' && r === 'robot/release') {
      if (mission !== 'estopped') return problem(res, 409, 'Conflict', 'not e-stopped');
      mission = b.to === 'paused' && run ? 'paused' : 'idle'; if (mission === 'idle' && run) endRun('stopped'); mission = b.to === 'paused' && run ? 'paused' : 'idle';
      event('estop', 'critical', 'estop', '', false); return json(res, {});
    }
    return problem(res, 404, 'Not found', p);
  }
  const file = path.join(webRoot, p === '/' ? 'index.html' : path.normalize(p));
  if (!file.startsWith(webRoot) || !fs.existsSync(file) || fs.statSync(file).isDirectory()) return problem(res, 404, 'Not found', p);
  res.writeHead(200, { 'Content-Type': MIME[path.extname(file)] || 'application/octet-stream' });
  fs.createReadStream(file).pipe(res);
});

const wss = new WebSocketServer({ server, path: '/ws' });
wss.on('connection', (ws) => {
  clients.add(ws);
  ws.send(JSON.stringify({ type: 'snapshot', state: stateMsg(), route: null, run, world, events: [], operator: false, token_required: !!token }));
  ws.on('message', (data, isBinary) => {
    if (isBinary) return;
    const msg = JSON.parse(String(data));
    if (msg.type === 'hello') {
      ws.operator = !token || msg.token === token;
      if (msg.token !== undefined && !ws.operator) ws.send(JSON.stringify({ type: 'error', code: 'forbidden', text: 'wrong operator token: read-only viewer' }));
      ws.send(JSON.stringify({ type: 'hello_ack', operator: ws.operator }));
    }
    if (msg.type === 'command') {
      if (token && msg.token !== token && !ws.operator) return ws.send(JSON.stringify({ type: 'error', code: 'forbidden', text: 'commands need the operator token', id: msg.id ?? null }));
      if (msg.command === 'estop') { mission = 'estopped'; event('estop', 'critical', 'estop', 'E-STOP engaged'); }
      ws.send(JSON.stringify({ type: 'ack', command: msg.command, id: msg.id ?? null, ok: true }));
    }
  });
  ws.on('close', () => clients.delete(ws));
});
server.listen(port, '127.0.0.1', () => console.log(`fake magnav: http://127.0.0.1:${port} token=${token ? 'set' : 'none'}`));
