// Benchmark (prints, never asserts; not a test): the control-loop period of a real `magnav serve`
// during a run, without Foxglove clients and with N of them (default 20) subscribed to every
// channel of /foxglove (issue 24 target: period unchanged within 10 %). Uses the pinned
// @foxglove/ws-protocol client from web/node_modules. Prints the payload bytes/s the clients
// receive and, for one client, each channel's schema, message rate and size.
//   node tests/server/bench/foxglove_fanout.mjs --magnav build/magnav [--clients 20] [--seconds 105] [--scenario campus]
import { spawn } from 'node:child_process';
import net from 'node:net';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const source = path.resolve(here, '../../..');
const arg = (name, def) => { const i = process.argv.indexOf(name); return i > 0 ? process.argv[i + 1] : def; };
const magnav = path.resolve(arg('--magnav', path.join(source, 'build/magnav')));
const clients = Number(arg('--clients', 20));
// The period summary of /metrics covers the last 4096 cycles (102 s at 40 Hz): each phase lasts
// longer than that, so that its figures are its own.
const seconds = Number(arg('--seconds', 105));
const require = createRequire(path.join(source, 'web/package.json'));
const { FoxgloveClient } = require('@foxglove/ws-protocol');
const WebSocket = require('ws');

const port = await new Promise((resolve) => { const s = net.createServer(); s.listen(0, '127.0.0.1', () => { const p = s.address().port; s.close(() => resolve(p)); }); });
const base = `http://127.0.0.1:${port}`;
const server = spawn(magnav, ['serve', '--listen', `127.0.0.1:${port}`, '--db', 'none', '--scenario', arg('--scenario', 'campus')],
                     { cwd: source, stdio: ['ignore', 'ignore', 'inherit'] });
const wait = async (fn, ms = 600000) => { const end = Date.now() + ms; for (;;) { const v = await fn().catch(() => null); if (v) return v; if (Date.now() > end) throw new Error('timeout'); await new Promise((r) => setTimeout(r, 200)); } };
const metric = async () => {
  const text = await (await fetch(`${base}/metrics`)).text();
  const q = (k) => Number(text.match(new RegExp(`magnav_loop_period_seconds\\{quantile="${k}"\\} (\\S+)`))[1]);
  return { p50: q('0.5'), p99: q('0.99'), target: Number(text.match(/^magnav_loop_target_period_seconds (\S+)$/m)[1]) };
};
const sleep = (s) => new Promise((r) => setTimeout(r, s * 1000));
try {
  const routes = await wait(async () => { const r = await (await fetch(`${base}/api/v1/routes`)).json(); return r.length && r[0].latest_version ? r : null; });
  const run = await fetch(`${base}/api/v1/runs`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify({ route_id: routes[0].id }) });
  if (run.status !== 201) throw new Error(`run: ${run.status} ${await run.text()}`);
  await sleep(seconds);
  const quiet = await metric();
  const conns = [];
  let received = 0;
  let bytes = 0;
  // Per channel, as the first client sees it: topic, schema, messages and payload bytes.
  const perChannel = new Map();
  for (let i = 0; i < clients; i += 1) {
    const ws = new WebSocket(`ws://127.0.0.1:${port}/foxglove`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
    const c = new FoxgloveClient({ ws });
    const bySub = new Map();
    c.on('advertise', (chs) => {
      for (const ch of chs) {
        const sub = c.subscribe(ch.id);
        if (i === 0) { const e = { topic: ch.topic, schema: ch.schemaName, n: 0, bytes: 0 }; bySub.set(sub, e); perChannel.set(ch.id, e); }
      }
    });
    c.on('message', (m) => {
      received += 1;
      bytes += m.data.byteLength;
      const e = bySub.get(m.subscriptionId);
      if (e) { e.n += 1; e.bytes += m.data.byteLength; }
    });
    conns.push(c);
  }
  const t0 = Date.now();
  await sleep(seconds);
  const loaded = await metric();
  const elapsed = (Date.now() - t0) / 1000;
  const rate = received / elapsed;
  console.log(`loop target period ${(quiet.target * 1e3).toFixed(2)} ms`);
  console.log(`without clients: period p50 ${(quiet.p50 * 1e3).toFixed(3)} ms, p99 ${(quiet.p99 * 1e3).toFixed(3)} ms`);
  console.log(`with ${clients} Foxglove clients (every channel): period p50 ${(loaded.p50 * 1e3).toFixed(3)} ms, p99 ${(loaded.p99 * 1e3).toFixed(3)} ms; ${rate.toFixed(0)} messages/s received in all`);
  console.log(`p50 change ${(100 * (loaded.p50 / quiet.p50 - 1)).toFixed(1)} %, p99 change ${(100 * (loaded.p99 / quiet.p99 - 1)).toFixed(1)} %`);
  console.log(`payload bytes received by the ${clients} clients: ${(bytes / elapsed / 1e6).toFixed(2)} MB/s (${(bytes / elapsed / clients / 1e3).toFixed(1)} kB/s each)`);
  console.log('per channel, one client (every channel subscribed):');
  for (const e of [...perChannel.values()].sort((a, b) => a.topic.localeCompare(b.topic)))
    console.log(`  ${e.topic.padEnd(24)} ${e.schema.padEnd(26)} ${(e.n / elapsed).toFixed(2).padStart(7)} msg/s ${(e.n ? e.bytes / e.n : 0).toFixed(0).padStart(7)} B/msg`);
  for (const c of conns) c.close();
} finally {
  server.kill('SIGTERM');
}
