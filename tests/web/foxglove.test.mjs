// The Foxglove WebSocket server (/foxglove) against the ecosystem's own client,
// @foxglove/ws-protocol's FoxgloveClient over the `ws` package, and a real `magnav serve`
// (simulated robot, small scenario, x10): both subprotocols, every channel subscribed and every
// message valid against its advertised schema (ajv) and, for foxglove.* schemas, Foxglove's
// published ones (@foxglove/schemas); time frames; services with the token rules of /ws.
// Run by CTest: node tests/web/foxglove.test.mjs --magnav build/magnav --source .
// No sleeps for synchronisation: every wait polls a condition with a failure-guard timeout.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const arg = (name, def) => { const i = process.argv.indexOf(name); return i > 0 ? process.argv[i + 1] : def; };
const source = path.resolve(arg('--source', path.join(here, '../..')));
const magnav = path.resolve(arg('--magnav', path.join(source, 'build/magnav')));
const require = createRequire(path.join(source, 'web/package.json'));
const load = async (name) => import(pathToFileURL(require.resolve(name)).href);
const TOKEN = 'foxglove-test-token';
const GUARD_MS = 240000; // failure guard only

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'magnav-foxglove-'));
const scanDir = path.join(tmp, 'scans');
let recordedRun = null;  // the run of the channel test, e-stopped: its scans are in scanDir
let server; let serverLog = ''; let port; let base;
let FoxgloveClient; let WebSocket; let Ajv; let foxgloveSchemas;

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => resolve(p)); });
  });
}

async function waitFor(what, fn, timeoutMs = GUARD_MS) {
  const end = Date.now() + timeoutMs;
  let last;
  for (;;) {
    try { last = await fn(); if (last) return last; } catch (e) { last = e; }
    if (Date.now() > end) throw new Error(`timed out waiting for ${what} (last: ${last?.message ?? last})\n--- server log ---\n${serverLog.slice(-3000)}`);
    await new Promise((r) => setTimeout(r, 100)); // polling interval of a condition wait
  }
}

const rest = async (method, p, body) => {
  const res = await fetch(`${base}${p}`, {
    method, headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${TOKEN}` },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  return { status: res.status, body: await res.json().catch(() => null) };
};

// A connected FoxgloveClient and everything it received.
async function connect(protocols = [FoxgloveClient.SUPPORTED_SUBPROTOCOL], options = {}) {
  const ws = new WebSocket(`ws://127.0.0.1:${port}/foxglove`, protocols, options);
  const client = new FoxgloveClient({ ws });
  const got = { ws, client, serverInfo: null, channels: [], services: [], messages: new Map(), times: [], statuses: [],
    responses: [], failures: [], closed: false };
  client.on('serverInfo', (i) => { got.serverInfo = i; });
  client.on('advertise', (c) => { got.channels.push(...c); });
  client.on('advertiseServices', (s) => { got.services.push(...s); });
  client.on('message', (m) => {
    const list = got.messages.get(m.subscriptionId) ?? [];
    list.push({ timestamp: m.timestamp, text: Buffer.from(m.data.buffer, m.data.byteOffset, m.data.byteLength).toString('utf8') });
    got.messages.set(m.subscriptionId, list);
  });
  client.on('time', (t) => { got.times.push(t.timestamp); });
  client.on('status', (s) => { got.statuses.push(s); });
  client.on('serviceCallResponse', (r) => { got.responses.push({ ...r, body: JSON.parse(Buffer.from(r.data.buffer, r.data.byteOffset, r.data.byteLength).toString('utf8')) }); });
  client.on('serviceCallFailure', (f) => { got.failures.push(f); });
  client.on('close', () => { got.closed = true; });
  await waitFor('serverInfo, advertise and services', () => got.serverInfo && got.channels.length && got.services.length, 30000);
  return got;
}

const call = (got, name, callId, body) => {
  const service = got.services.find((s) => s.name === name);
  assert.ok(service, `service ${name} advertised`);
  got.client.sendServiceCallRequest({ serviceId: service.id, callId, encoding: 'json', data: new TextEncoder().encode(JSON.stringify(body)) });
};

before(async () => {
  ({ FoxgloveClient } = require('@foxglove/ws-protocol'));
  WebSocket = require('ws');
  Ajv = (await load('ajv')).default;
  foxgloveSchemas = await load('@foxglove/schemas/jsonschema');
  port = await freePort();
  base = `http://127.0.0.1:${port}`;
  const env = { ...process.env, MAGNAV_OPERATOR_TOKEN: TOKEN };
  // The shipped config with live scan recording on (server/PROTOCOL.md "Scan recording").
  const config = JSON.parse(fs.readFileSync(path.join(source, 'config/magnav.json'), 'utf8'));
  config.storage.scan_recording_dir = scanDir;
  const configFile = path.join(tmp, 'magnav.json');
  fs.writeFileSync(configFile, JSON.stringify(config));
  server = spawn(magnav, ['serve', '--config', configFile, '--listen', `127.0.0.1:${port}`, '--db', 'none', '--scenario', 'small', '--speed', '10'],
                 { cwd: source, env, stdio: ['ignore', 'pipe', 'pipe'] });
  server.stdout.on('data', (d) => { serverLog += d; });
  server.stderr.on('data', (d) => { serverLog += d; });
  server.exited = new Promise((r) => server.once('exit', (code) => r(code)));
  await waitFor('GET /healthz', async () => (await fetch(`${base}/healthz`)).ok);
});

after(async () => {
  if (server && server.exitCode === null) {
    server.kill('SIGTERM');
    const r = await Promise.race([server.exited, new Promise((res) => setTimeout(() => res('timeout'), 10000))]);
    if (r === 'timeout') server.kill('SIGKILL');
  }
  fs.rmSync(tmp, { recursive: true, force: true });
});

test('the upgrade echoes the Foxglove subprotocol offered and refuses others', async () => {
  for (const p of ['foxglove.websocket.v1', 'foxglove.sdk.v1']) {
    const got = await connect([p]);
    assert.equal(got.ws.protocol, p);
    assert.deepEqual(got.serverInfo.capabilities.sort(), ['clientPublish', 'services', 'time']);
    got.client.close();
  }
  const refused = await new Promise((resolve) => {
    const ws = new WebSocket(`ws://127.0.0.1:${port}/foxglove`, ['chat']);
    ws.on('unexpected-response', (_req, res) => resolve(res.statusCode));
    ws.on('open', () => resolve('open'));
    ws.on('error', () => {});
  });
  assert.equal(refused, 400);
});

test('every channel subscribed, every message valid against its schema, time frames', async () => {
  const routes = await waitFor('the auto-taught route', async () => {
    const r = await rest('GET', '/api/v1/routes');
    return r.body?.length && r.body[0].latest_version > 0 ? r.body : null;
  });
  const got = await connect();
  const ours = new Ajv({ allErrors: true, strict: true });
  const theirs = new Ajv({ allErrors: true, strict: false });
  const subs = new Map();
  for (const c of got.channels) {
    assert.equal(c.encoding, 'json');
    assert.equal(c.schemaEncoding, 'jsonschema');
    const official = c.schemaName.startsWith('foxglove.') ? foxgloveSchemas[c.schemaName.slice(9)] : null;
    if (c.schemaName.startsWith('foxglove.')) assert.ok(official, `@foxglove/schemas has ${c.schemaName}`);
    subs.set(got.client.subscribe(c.id), { channel: c, ours: ours.compile(JSON.parse(c.schema)), theirs: official && theirs.compile(official) });
  }
  // /magnav/state streams while idle too, and says so.
  const stateId = [...subs].find(([, s]) => s.channel.topic === '/magnav/state')[0];
  await waitFor('a state while idle', () => got.messages.get(stateId)?.some((m) => JSON.parse(m.text).mission === 'idle'));
  assert.ok(got.messages.get(stateId).every((m) => JSON.parse(m.text).run_id === null));
  const started = await rest('POST', '/api/v1/runs', { route_id: routes[0].id });
  assert.equal(started.status, 201, JSON.stringify(started.body));
  recordedRun = started.body.id;
  // The driver clock starts anew with a run: order is checked from the run's first pose on.
  const estimateSub = [...subs].find(([, s]) => s.channel.topic === '/magnav/pose_estimate')[0];
  await waitFor('the first pose of the run', () => got.messages.get(estimateSub)?.length);
  got.times.length = 0;
  // Channels that also stream while idle: their time order is checked from here on.
  const runFrom = new Map([...subs.keys()].map((id) => [id, got.messages.get(id)?.length ?? 0]));
  const topicsWithData = () => [...subs].filter(([id]) => (got.messages.get(id)?.length ?? 0) >= 3).map(([, s]) => s.channel.topic);
  await waitFor('messages on state, poses and transforms',
    () => ['/magnav/state', '/magnav/pose_estimate', '/magnav/true_pose', '/tf', '/magnav/scan', '/magnav/scene'].every((t) => topicsWithData().includes(t)));
  // The run's scan recording is being written: its download is refused (409) until the run ends.
  await waitFor('the .part of the running run', async () => {
    const r = await fetch(`${base}/api/v1/runs/${recordedRun}/scans.mcap`);
    const body = await r.json().catch(() => null);
    if (r.status === 404) return null;  // the writer has not opened the file yet
    assert.equal(r.status, 409, JSON.stringify(body));
    assert.match(body.detail, /still being written/);
    return true;
  });
  assert.equal((await rest('GET', `/api/v1/runs/${recordedRun}`)).body.scan_recording.state, 'writing');
  // An event: the e-stop, from a viewer (no token needed), gives a status and a log message.
  call(got, '/magnav/estop', 1, {});
  await waitFor('the e-stop response', () => got.responses.find((r) => r.callId === 1));
  assert.equal(got.responses.find((r) => r.callId === 1).body.ok, true);
  const eventsSub = [...subs].find(([, s]) => s.channel.topic === '/magnav/events')[0];
  await waitFor('the e-stop as a log and a status', () => got.messages.get(eventsSub)?.some((m) => JSON.parse(m.text).name === 'estop') &&
    got.statuses.some((s) => s.message.startsWith('estop')));
  await waitFor('a state of the run', () => got.messages.get(stateId).some((m) => {
    const v = JSON.parse(m.text); return v.mission === 'repeating' && v.run_id === started.body.id && v.d_m !== null;
  }));
  let checked = 0;
  for (const [id, list] of got.messages) {
    const s = subs.get(id);
    assert.ok(s, `message on subscription ${id}`);
    for (const m of list) {
      const value = JSON.parse(m.text);
      assert.ok(s.ours(value), `${s.channel.topic}: ${JSON.stringify(s.ours.errors)}`);
      if (s.theirs) assert.ok(s.theirs(value), `${s.channel.topic} (@foxglove/schemas): ${JSON.stringify(s.theirs.errors)}`);
      checked += 1;
    }
    if (s.channel.topic !== '/magnav/events')  // events carry their own times
      for (let i = Math.max(1, runFrom.get(id) + 1); i < list.length; i += 1) assert.ok(list[i - 1].timestamp <= list[i].timestamp, `${s.channel.topic} in time order at ${i}: ${list[i - 1].timestamp} > ${list[i].timestamp}`);
  }
  assert.ok(checked > 20, `checked ${checked} messages`);
  // The scan: every beam either a range the viewer draws or the invalid marker, which the
  // Float32Array of Foxglove's and Lichtblick's 3D panels (normalizeFloat32Array) turns into
  // +Infinity, a point they do not draw (docs/foxglove/README.md "Invalid beams").
  const scanSub = [...subs].find(([, s]) => s.channel.topic === '/magnav/scan')[0];
  let drawn = 0; let hidden = 0;
  for (const m of got.messages.get(scanSub)) {
    const scan = JSON.parse(m.text);
    assert.equal(scan.frame_id, 'laser');
    assert.ok(scan.ranges.length > 100);
    const f32 = new Float32Array(scan.ranges);
    scan.ranges.forEach((r, i) => {
      if (r > 1e38) { assert.equal(f32[i], Infinity); hidden += 1; } else { assert.ok(r > 0 && r <= 100 && Number.isFinite(f32[i]), `beam ${i}: ${r}`); drawn += 1; }
    });
  }
  assert.ok(drawn > 0, 'beams with a return');
  const scanBytes = got.messages.get(scanSub).reduce((a, m) => a + m.text.length, 0) / got.messages.get(scanSub).length;
  console.log(`# scans: ${got.messages.get(scanSub).length}, beams drawn ${drawn}, invalid (not drawn) ${hidden}, ${scanBytes.toFixed(0)} bytes per scan`);
  // The frames: base_link -> laser always; the scene in frame laser.
  const tfSub = [...subs].find(([, s]) => s.channel.topic === '/tf')[0];
  assert.ok(got.messages.get(tfSub).every((m) => JSON.parse(m.text).transforms.some((t) => t.parent_frame_id === 'base_link' && t.child_frame_id === 'laser')));
  const sceneSub = [...subs].find(([, s]) => s.channel.topic === '/magnav/scene')[0];
  const scene = JSON.parse(got.messages.get(sceneSub).at(-1).text);
  assert.deepEqual(scene.entities.map((e) => e.id), ['obstacle_box', 'lateral_windows']);
  assert.ok(scene.entities.every((e) => e.frame_id === 'laser'));
  await waitFor('time frames after the first pose', () => got.times.length > 3);
  for (let i = 1; i < got.times.length; i += 1) assert.ok(got.times[i - 1] <= got.times[i]);
  // Unsubscribed: nothing more on that channel.
  const stateSub = [...subs].find(([, s]) => s.channel.topic === '/magnav/state')[0];
  got.client.unsubscribe(stateSub);
  const before = got.times.length;
  await waitFor('more time frames', () => got.times.length > before + 5);
  const n = got.messages.get(stateSub).length;
  const more = got.times.length;
  await waitFor('still more time frames', () => got.times.length > more + 5);
  assert.ok(got.messages.get(stateSub).length <= n + 1, 'no state after unsubscribe (one may have been in flight)');
  got.client.close();
  // Release for the next test.
  assert.equal((await rest('POST', '/api/v1/robot/release', { to: 'idle' })).status, 200);
});

test('the live scan recording of the e-stopped run, downloaded from GET /runs/{id}/scans.mcap, reads back with @mcap/core, every scan valid', async () => {
  assert.ok(recordedRun, 'the channel test ran a run');
  const file = path.join(scanDir, `run-${recordedRun}-scans.mcap`);
  // The runs JSON says when it is complete; then the endpoint serves exactly the file on disk.
  const listed = await waitFor('the complete recording in the runs JSON', async () => {
    const r = (await rest('GET', '/api/v1/runs')).body.find((x) => x.id === recordedRun);
    return r?.scan_recording?.state === 'complete' ? r.scan_recording : null;
  });
  assert.equal(listed.href, `/api/v1/runs/${recordedRun}/scans.mcap`);
  assert.ok(!fs.existsSync(`${file}.part`), 'the .part was renamed');
  const res = await fetch(`${base}${listed.href}`);
  assert.equal(res.status, 200);
  assert.equal(res.headers.get('content-type'), 'application/octet-stream');
  assert.match(res.headers.get('content-disposition'), new RegExp(`filename="run-${recordedRun}-scans.mcap"`));
  const buf = Buffer.from(await res.arrayBuffer());
  assert.equal(Number(res.headers.get('content-length')), buf.length);
  assert.equal(buf.length, listed.bytes);
  assert.ok(buf.equals(fs.readFileSync(file)), 'the download is the file on the supervisor\'s disk');
  // No recording: a clear 404.
  const none = await fetch(`${base}/api/v1/runs/999999/scans.mcap`);
  assert.equal(none.status, 404);
  assert.match((await none.json()).detail, /no run 999999/);
  const mcap = await load('@mcap/core');
  const readable = { size: async () => BigInt(buf.length), read: async (o, l) => buf.subarray(Number(o), Number(o + l)) };
  const reader = await mcap.McapIndexedReader.Initialize({ readable });  // checks the summary CRC
  const topics = new Map([...reader.channelsById.values()].map((c) => [c.id, c]));
  assert.deepEqual([...topics.values()].map((c) => c.topic).sort(), ['/magnav/pose_estimate', '/magnav/scan', '/tf']);
  const ajv = new Ajv({ allErrors: true, strict: false });
  const check = new Map([...topics.values()].map((c) => [c.id, ajv.compile(foxgloveSchemas[reader.schemasById.get(c.schemaId).name.slice(9)])]));
  const counts = new Map();
  let last = -1n;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    const value = JSON.parse(new TextDecoder().decode(m.data));
    const ok = check.get(m.channelId);
    assert.ok(ok(value), `${topics.get(m.channelId).topic}: ${JSON.stringify(ok.errors)}`);
    counts.set(topics.get(m.channelId).topic, (counts.get(topics.get(m.channelId).topic) ?? 0) + 1);
    assert.ok(m.logTime >= last, 'log time order');
    last = m.logTime;
  }
  const meta = [];
  for await (const r of reader.readMetadata({ name: 'magnav_scan_recording' })) meta.push(r.metadata);
  assert.equal(meta.length, 1);
  assert.equal(meta[0].get('outcome'), 'estopped');
  assert.equal(meta[0].get('run_id'), String(recordedRun));
  const scans = counts.get('/magnav/scan');
  assert.ok(scans > 10, `${scans} scans`);
  assert.equal(scans, Number(meta[0].get('scans_recorded')));
  assert.equal(counts.get('/tf'), scans);
  console.log(`# scan recording: ${scans} scans, ${meta[0].get('scans_dropped')} dropped, ${buf.length} bytes (${(buf.length / scans).toFixed(0)} per scan)`);
});

test('pause, resume and stop need the operator token; the e-stop does not', async () => {
  const got = await connect();
  call(got, '/magnav/pause', 10, {});
  call(got, '/magnav/stop', 11, { token: 'wrong' });
  await waitFor('two refusals', () => got.failures.length >= 2);
  for (const f of got.failures) assert.match(f.message, /operator token/);
  assert.deepEqual(got.failures.map((f) => f.callId).sort(), [10, 11]);
  // With the token the call reaches the runtime, which answers (409: no run to pause).
  call(got, '/magnav/pause', 12, { token: TOKEN });
  await waitFor('the pause response', () => got.responses.find((r) => r.callId === 12));
  const r = got.responses.find((x) => x.callId === 12).body;
  assert.equal(typeof r.ok, 'boolean');
  assert.equal(typeof r.status, 'number');
  assert.notEqual(r.status, 403);
  // A connection whose upgrade carries the token is an operator for every call.
  const ws = new WebSocket(`ws://127.0.0.1:${port}/foxglove`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL], { headers: { Authorization: `Bearer ${TOKEN}` } });
  const client = new FoxgloveClient({ ws });
  const services = [];
  const responses = [];
  client.on('advertiseServices', (s) => services.push(...s));
  client.on('serviceCallResponse', (x) => responses.push(x));
  await waitFor('services', () => services.length);
  client.sendServiceCallRequest({ serviceId: services.find((s) => s.name === '/magnav/stop').id, callId: 1, encoding: 'json', data: new TextEncoder().encode('{}') });
  await waitFor('the stop response', () => responses.length);
  client.close();
  got.client.close();
  // A foreign Origin is refused at the upgrade, as on /ws.
  const refused = await new Promise((resolve) => {
    const w = new WebSocket(`ws://127.0.0.1:${port}/foxglove`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL], { origin: 'https://evil.example' });
    w.on('unexpected-response', (_req, res) => resolve(res.statusCode));
    w.on('open', () => resolve('open'));
    w.on('error', () => {});
  });
  assert.equal(refused, 403);
});

test('client publish: teleop for the operator (a Twist on /cmd_vel), the deadman stops it; a viewer is refused', async () => {
  const op = await connect(undefined, { headers: { Authorization: `Bearer ${TOKEN}` } });
  const state = op.channels.find((c) => c.topic === '/magnav/state');
  const sub = op.client.subscribe(state.id);
  const states = () => (op.messages.get(sub) ?? []).map((m) => JSON.parse(m.text));
  await waitFor('an idle state', () => states().some((v) => v.mission === 'idle'));
  const channel = op.client.advertise({ topic: '/cmd_vel', encoding: 'json', schemaName: 'geometry_msgs/Twist' });
  const twist = new TextEncoder().encode(JSON.stringify({ linear: { x: 0.3, y: 0, z: 0 }, angular: { x: 0, y: 0, z: 0.1 } }));
  // The client's publish rate (10 Hz, like a Teleop panel set to 10 Hz), not a synchronisation.
  const timer = setInterval(() => op.client.sendMessage(channel, twist), 100);
  try {
    await waitFor('the robot commanded by the teleop', () => states().some((v) => v.mission === 'idle' && v.v_mps === 0.3 && v.omega_radps === 0.1));
  } finally {
    clearInterval(timer);
  }
  const n = states().length;
  await waitFor('the deadman: the command back to zero', () => states().slice(n).some((v) => v.v_mps === 0 && v.omega_radps === 0));
  assert.ok(!op.statuses.some((x) => /teleop/.test(x.message)), JSON.stringify(op.statuses));
  op.client.close();
  // A viewer (no token) is refused with one status; the e-stop stays everyone's (services).
  const viewer = await connect();
  const vc = viewer.client.advertise({ topic: '/magnav/teleop', encoding: 'json', schemaName: 'magnav.Teleop' });
  viewer.client.sendMessage(vc, new TextEncoder().encode(JSON.stringify({ v_mps: 0.3, omega_radps: 0 })));
  await waitFor('the refusal', () => viewer.statuses.some((x) => /teleop needs the operator token/.test(x.message)));
  // Another topic is refused at the advertise.
  viewer.client.advertise({ topic: '/arm', encoding: 'json', schemaName: 'x' });
  await waitFor('the refused topic', () => viewer.statuses.some((x) => /publish only teleop/.test(x.message)));
  viewer.client.close();
});
