// An exported run read back with the ecosystem's own MCAP reader (@mcap/core, pinned in
// web/package-lock.json), and every message validated against its advertised JSON schema (ajv)
// and, for foxglove.* schemas, against Foxglove's published ones (@foxglove/schemas).
// Run by CTest (tests/web/CMakeLists.txt):
//   node tests/web/mcap.test.mjs --magnav build/magnav --source .
// It records a real run (`magnav demo --scenario small --db`), exports it with
// `magnav export --run 1 --mcap`, and reads the file.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';
import { createRequire } from 'node:module';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const arg = (name, def) => { const i = process.argv.indexOf(name); return i > 0 ? process.argv[i + 1] : def; };
const source = path.resolve(arg('--source', path.join(here, '../..')));
const magnav = path.resolve(arg('--magnav', path.join(source, 'build/magnav')));
const require = createRequire(path.join(source, 'web/package.json'));
const load = async (name) => import(pathToFileURL(require.resolve(name)).href);

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'magnav-mcap-'));
let file;      // the exported bytes
let mcap;      // @mcap/core
let Ajv;
let foxgloveSchemas;

before(async () => {
  mcap = await load('@mcap/core');
  Ajv = (await load('ajv')).default;
  foxgloveSchemas = await load('@foxglove/schemas/jsonschema');
  const db = path.join(tmp, 'runs.db');
  execFileSync(magnav, ['demo', '--scenario', 'small', '--seeds', '1', '--methods', 'dcs', '--db', db],
               { cwd: source, stdio: ['ignore', 'ignore', 'inherit'] });
  const out = path.join(tmp, 'run1.mcap');
  const said = execFileSync(magnav, ['export', '--run', '1', '--mcap', out, '--db', db],
                            { cwd: source, encoding: 'utf8' });
  assert.match(said, /-> .*run1\.mcap, \d+ bytes/);
  file = fs.readFileSync(out);
});

after(() => fs.rmSync(tmp, { recursive: true, force: true }));

function readable(buf) {
  return {
    size: async () => BigInt(buf.length),
    read: async (offset, length) => buf.subarray(Number(offset), Number(offset + length)),
  };
}

function streamRecords(buf) {
  const reader = new mcap.McapStreamReader({ validateCrcs: true });
  reader.append(buf);
  const records = [];
  for (let r; (r = reader.nextRecord()); ) records.push(r);
  assert.ok(reader.done(), 'the stream reader reached the trailing magic');
  return records;
}

const key = (m) => `${m.channelId}/${m.sequence}/${m.logTime}`;

test('the CRCs hold: chunks, attachments, data section, summary', async () => {
  // The stream reader checks chunk and attachment CRCs as it goes (validateCrcs) ...
  const records = streamRecords(file);
  assert.ok(records.some((r) => r.type === 'DataEnd'));
  // ... the indexed reader the summary CRC when it opens the file ...
  const indexed = await mcap.McapIndexedReader.Initialize({ readable: readable(file) });
  assert.notEqual(indexed.footer.summaryCrc, 0);
  // ... and the data section CRC covers every byte from the leading magic to Data End.
  assert.ok(indexed.dataSectionCrc, 'the data section CRC is set');
  assert.equal(zlib.crc32(file.subarray(0, Number(indexed.dataEndOffset))), indexed.dataSectionCrc);
  // A flipped byte inside a chunk is caught.
  const chunk = indexed.chunkIndexes[0];
  const broken = Buffer.from(file);
  broken[Number(chunk.chunkStartOffset + chunk.chunkLength) - 30] ^= 0x01;
  assert.throws(() => streamRecords(broken), /CRC/);
  for (const a of indexed.attachmentIndexes) assert.ok(a.dataSize > 0n);
  let attachments = 0;
  for await (const a of indexed.readAttachments({ validateCrcs: true })) { attachments += 1; assert.ok(a.data.length > 0); }
  assert.equal(attachments, 1);
});

test('the indexed reader and the stream reader agree; counts match the statistics', async () => {
  const indexed = await mcap.McapIndexedReader.Initialize({ readable: readable(file) });
  const stats = indexed.statistics;
  assert.ok(stats, 'statistics present');
  const fromIndex = [];
  for await (const m of indexed.readMessages({ validateCrcs: true })) fromIndex.push(m);
  const fromStream = streamRecords(file).filter((r) => r.type === 'Message');
  assert.equal(BigInt(fromIndex.length), stats.messageCount);
  assert.equal(fromStream.length, fromIndex.length);
  const data = new Map(fromStream.map((m) => [key(m), Buffer.from(m.data).toString('utf8')]));
  assert.equal(data.size, fromStream.length, 'channel/sequence/time identify a message');
  for (const m of fromIndex) assert.equal(Buffer.from(m.data).toString('utf8'), data.get(key(m)), key(m));
  // Per channel: the statistics' count, and every channel in time order in the file.
  const perChannel = new Map();
  for (const m of fromStream) {
    const list = perChannel.get(m.channelId) ?? [];
    list.push(m);
    perChannel.set(m.channelId, list);
  }
  for (const [id, count] of stats.channelMessageCounts) assert.equal(BigInt(perChannel.get(id)?.length ?? 0), count, `channel ${id}`);
  for (const [id, list] of perChannel) {
    for (let i = 1; i < list.length; i += 1) assert.ok(list[i - 1].logTime <= list[i].logTime, `channel ${id} out of order at ${i}`);
    list.forEach((m, i) => assert.equal(m.sequence, i));
  }
  // The indexed reader yields in log-time order across channels.
  for (let i = 1; i < fromIndex.length; i += 1) assert.ok(fromIndex[i - 1].logTime <= fromIndex[i].logTime);
  assert.equal(stats.chunkCount, indexed.chunkIndexes.length);
  assert.equal(stats.channelCount, indexed.channelsById.size);
  assert.equal(stats.schemaCount, indexed.schemasById.size);
  assert.equal(stats.messageStartTime, fromIndex[0].logTime);
  assert.equal(stats.messageEndTime, fromIndex.at(-1).logTime);
});

test('the channels a viewer needs, every message valid against its schema', async () => {
  const indexed = await mcap.McapIndexedReader.Initialize({ readable: readable(file) });
  const topics = new Map([...indexed.channelsById.values()].map((c) => [c.topic, c]));
  for (const t of ['/magnav/state', '/magnav/pose_estimate', '/magnav/true_pose', '/magnav/transitions',
                   '/magnav/events', '/magnav/route', '/magnav/trails'])
    assert.ok(topics.has(t), `channel ${t}`);
  const ours = new Ajv({ allErrors: true, strict: true });
  const theirs = new Ajv({ allErrors: true, strict: false });
  const validators = new Map();
  for (const [id, c] of indexed.channelsById) {
    const schema = indexed.schemasById.get(c.schemaId);
    assert.equal(schema.encoding, 'jsonschema');
    assert.equal(c.messageEncoding, 'json');
    const official = schema.name.startsWith('foxglove.') ? foxgloveSchemas[schema.name.slice('foxglove.'.length)] : null;
    if (schema.name.startsWith('foxglove.')) assert.ok(official, `@foxglove/schemas has ${schema.name}`);
    validators.set(id, {
      ours: ours.compile(JSON.parse(Buffer.from(schema.data).toString('utf8'))),
      theirs: official ? theirs.compile(official) : null,
      name: schema.name,
    });
  }
  const counts = new Map();
  const trails = [];
  for await (const m of indexed.readMessages()) {
    const v = validators.get(m.channelId);
    const value = JSON.parse(Buffer.from(m.data).toString('utf8'));
    if (m.channelId === topics.get('/magnav/trails').id) trails.push(value);
    assert.ok(v.ours(value), `${v.name}: ${JSON.stringify(v.ours.errors)}`);
    if (v.theirs) assert.ok(v.theirs(value), `${v.name} (@foxglove/schemas): ${JSON.stringify(v.theirs.errors)}`);
    counts.set(v.name, (counts.get(v.name) ?? 0) + 1);
  }
  const meta = [];
  for await (const m of indexed.readMetadata()) meta.push(m);
  assert.equal(meta.length, 1);
  const run = meta[0].metadata;
  assert.equal(meta[0].name, 'magnav_run');
  assert.equal(run.get('method'), 'dcs');
  assert.equal(run.get('scenario'), 'small');
  assert.ok(['done', 'failed', 'stopped'].includes(run.get('outcome')), run.get('outcome'));
  const samples = Number(run.get('sample_count'));
  assert.ok(samples > 100, `a real run has samples (${samples})`);
  assert.equal(indexed.statistics.channelMessageCounts.get(topics.get('/magnav/state').id), BigInt(samples));
  assert.ok(JSON.parse(run.get('stats')).distance_m > 10);
  assert.equal(counts.get('foxglove.SceneUpdate'), 2);  // the route and the trails, one each
  // Fig. 7's trails: the estimate's and the true path, a point per stored sample with a pose.
  assert.equal(trails.length, 1);
  assert.deepEqual(trails[0].entities.map((e) => e.id), ['trail_estimate', 'trail_true']);
  const posed = counts.get('foxglove.PoseInFrame');  // estimate and truth messages, one per posed sample
  assert.equal(trails[0].entities[0].lines[0].points.length + trails[0].entities[1].lines[0].points.length, posed);
  let route;
  for await (const a of indexed.readAttachments()) route = JSON.parse(Buffer.from(a.data).toString('utf8'));
  assert.equal(route.format, 'magnav-route');
  assert.equal(route.nodes.length, Number(route.node_count));
  assert.ok(route.nodes.length > 100);
});

// docs/foxglove/magnav_layout.json names message paths; each must exist in an exported run, so
// that the layout's panels (the paper's Fig. 7, 8, 11) draw something.
test('every message path of the shipped layout resolves in an exported run', async () => {
  const layout = JSON.parse(fs.readFileSync(path.join(source, 'docs/foxglove/magnav_layout.json'), 'utf8'));
  const indexed = await mcap.McapIndexedReader.Initialize({ readable: readable(file) });
  const topicOf = new Map([...indexed.channelsById.values()].map((c) => [c.id, c.topic]));
  const sample = new Map();  // topic -> a message with the most non-null fields
  for await (const m of indexed.readMessages()) {
    const topic = topicOf.get(m.channelId);
    const value = JSON.parse(Buffer.from(m.data).toString('utf8'));
    if (!sample.has(topic) || JSON.stringify(value).split('null').length < JSON.stringify(sample.get(topic)).split('null').length) sample.set(topic, value);
  }
  const paths = [];
  for (const [id, cfg] of Object.entries(layout.configById)) {
    for (const p of cfg.paths ?? []) paths.push([id, p.value]);
    if (cfg.xAxisPath) paths.push([id, cfg.xAxisPath.value]);
    if (cfg.topicPath) paths.push([id, cfg.topicPath]);
    if (cfg.topicToRender) paths.push([id, cfg.topicToRender]);
    for (const t of Object.keys(cfg.topics ?? {})) paths.push([id, t]);
  }
  assert.ok(paths.length >= 10);
  const topics = new Set(topicOf.values());
  for (const [panel, p] of paths) {
    const topic = p.split('.')[0];
    assert.ok(topics.has(topic), `${panel}: topic ${topic} is a channel of the file`);
    if (p === topic) continue;  // a topic alone (3D topics, the log panel)
    assert.ok(sample.has(topic), `${panel}: ${topic} has messages`);
    let v = sample.get(topic);
    for (const part of p.slice(topic.length + 1).split('.').filter(Boolean)) {
      const m = part.match(/^(\w+)(?:\[(\d+)\])?$/);
      assert.ok(m, `${panel}: path part ${part}`);
      assert.ok(v !== null && typeof v === 'object' && m[1] in v, `${panel}: ${p} (no ${m[1]})`);
      v = v[m[1]];
      if (m[2] !== undefined) v = v[Number(m[2])];
    }
    assert.notEqual(v, undefined, `${panel}: ${p}`);
  }
});
