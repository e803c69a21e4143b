// Unit tests of the dashboard's pure ES modules (no browser): node --test tests/web/unit.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { encodeScan, parseScan, scanToWorld } from '../../web/js/scan.js';
import { backoffDelayS, edgeNote, fmt, meanStd, reasonText, recoveryWhy, summarize, pt } from '../../web/js/format.js';
import { Model, normalizeWorld, sampleToState } from '../../web/js/model.js';
import { ObstacleTimer, clockText, obstacleText, runProgress, summaryHtml } from '../../web/js/progress.js';

test('scan frame: encode and parse round trip, NaN beams kept', () => {
  const ranges = new Float32Array([1.5, NaN, 30]);
  const ab = encodeScan({ stamp_s: 12.25, angle_min_rad: -Math.PI / 2, angle_increment_rad: Math.PI / 2, ranges });
  assert.equal(ab.byteLength, 36 + 12);
  const s = parseScan(ab);
  assert.equal(s.stamp_s, 12.25);
  assert.equal(s.angle_min_rad, -Math.PI / 2);
  assert.equal(s.ranges.length, 3);
  assert.equal(s.ranges[0], 1.5);
  assert.ok(Number.isNaN(s.ranges[1]));
  // Node Buffers (a view into a larger pool) parse too.
  const buf = Buffer.concat([Buffer.alloc(5), Buffer.from(ab)]).subarray(5);
  assert.equal(parseScan(buf).ranges[2], 30);
});

test('scan frame: malformed frames are rejected with a reason', () => {
  assert.throws(() => parseScan(new ArrayBuffer(10)), /too short/);
  const ab = encodeScan({ stamp_s: 0, angle_min_rad: 0, angle_increment_rad: 0, ranges: new Float32Array(2) });
  new DataView(ab).setUint8(0, 'X'.charCodeAt(0));
  assert.throws(() => parseScan(ab), /bad magic/);
  const ab2 = encodeScan({ stamp_s: 0, angle_min_rad: 0, angle_increment_rad: 0, ranges: new Float32Array(2) });
  new DataView(ab2).setUint32(32, 100, true);
  assert.throws(() => parseScan(ab2), /100 beams/);
  const ab3 = encodeScan({ stamp_s: 0, angle_min_rad: 0, angle_increment_rad: 0, ranges: new Float32Array(2) });
  new DataView(ab3).setUint32(4, 2, true);
  assert.throws(() => parseScan(ab3), /version 2/);
});

test('scan points in the world: robot frame x forward, y left', () => {
  const scan = { angle_min_rad: 0, angle_increment_rad: Math.PI / 2, ranges: new Float32Array([2, 3, NaN]) };
  const p = scanToWorld(scan, { x_m: 10, y_m: 5, theta_rad: Math.PI / 2 });
  assert.equal(p.length, 4);
  assert.ok(Math.abs(p[0] - 10) < 1e-9 && Math.abs(p[1] - 7) < 1e-9); // ahead = north
  assert.ok(Math.abs(p[2] - 7) < 1e-9 && Math.abs(p[3] - 5) < 1e-9); // left = west
});

test('reasons carry the evidence against the threshold', () => {
  assert.deepEqual(reasonText({ eligible: true }), { short: 'eligible', evidence: '' });
  const r = reasonText({ eligible: false, why_not: 'magnetometer_pm', why_not_value: 0.99712, why_not_threshold: 0.998 });
  assert.equal(r.evidence, 'pm 0.9971 < 0.998');
  const l = reasonText({ eligible: false, why_not: 'lidar_right_difference', why_not_value: 1.234, why_not_threshold: 1 });
  assert.equal(l.evidence, '|dgr| 1.23 m > 1.0 m');
  assert.match(reasonText({ eligible: false, why_not: 'lidar_left_presence' }).short, /only one/);
});

test('formatting, backoff and Table-2 statistics', () => {
  assert.equal(fmt(null), '—');
  assert.equal(fmt(NaN), '—');
  assert.equal(fmt(1.236, 2, 'm'), '1.24 m');
  assert.deepEqual([0, 1, 2, 3, 4, 5, 10].map((a) => backoffDelayS(a)), [0.5, 1, 2, 4, 8, 8, 8]);
  assert.equal(meanStd(0.171, 0.13), '0.171 (0.130)');
  const s = summarize([1, 3, null, NaN]);
  assert.equal(s.n, 2);
  assert.equal(s.mean, 2);
  assert.equal(s.std, 1);
  assert.deepEqual(pt({ x_m: 1, y_m: 2 }), [1, 2]);
});

function state(d, winner, priorities, extra = {}) {
  const names = ['odometry', 'geometric', 'magnetic', 'mnpc'];
  return {
    type: 'state', t_s: d, mission: 'repeating', run: { id: 1, method: 'dcs' },
    localization: { d_m: d, pose_estimate: { x_m: d, y_m: 0, theta_rad: 0 } },
    evidence: { bz_t_gauss: 0.4, bz_n_gauss: 0.41, pm: 0.99, gl_t_m: 2, gl_n_m: 2.1 },
    navigators: names.map((name, k) => ({ name, priority: priorities[k], eligible: priorities[k] > 0 })),
    winner, ...extra,
  };
}

test('model: winner switches counted between navigators, profiles filled along d', () => {
  const m = new Model();
  m.applyState({ type: 'state', mission: 'idle', winner: null });
  m.applyState(state(0, 'mnpc', [1, 2, 3, 4]));
  m.applyState(state(0.3, 'mnpc', [1, 2, 3, 4]));
  assert.equal(m.winnerChanges, 0, 'idle -> first winner is not a switch');
  m.applyState(state(0.6, 'magnetic', [1, 0, 3, 0]));
  m.applyState(state(0.9, null, [1, 0, 0, 0], { mission: 'obstacle_stop' }));
  m.applyState(state(1.2, 'odometry', [1, 0, 0, 0]));
  assert.equal(m.winnerChanges, 2);
  const pr = m.profile;
  assert.equal(pr.x.length, 13);
  assert.equal(pr.p[3][1], 4, 'bins between two states are filled');
  assert.equal(pr.p[3][6], 0);
  assert.equal(pr.winner[6], 3);
  assert.equal(pr.bz_t[12], 0.4);
  assert.equal(m.trailEst.length, 5);
  // A new run starts afresh.
  m.applyState({ ...state(0, 'mnpc', [1, 2, 3, 4]), run: { id: 2, method: 'dcs' } });
  assert.equal(m.winnerChanges, 0);
  assert.equal(m.trailEst.length, 1);
});

test('model: route nodes give the map profile; events with the same id replace and remove', () => {
  const m = new Model();
  m.setRouteNodes({ id: 1, version: 1 }, { spacing_m: 0.1, nodes: [0, 1, 2].map((k) => ({ d_m: k * 0.1, bz_gauss: 0.3 + k, gl_m: null, gr_m: 2 })) });
  assert.deepEqual(m.profile.bz_n, [0.3, 1.3, 2.3]);
  assert.deepEqual(m.profile.gl_n, [null, null, null]);
  m.applyEvent({ id: 'obstacle', severity: 'warning', text: 'a' });
  m.applyEvent({ id: 'obstacle', severity: 'error', text: 'b' });
  assert.equal(m.events.size, 1);
  assert.equal(m.events.get('obstacle').text, 'b');
  m.applyEvent({ id: 'obstacle', active: false });
  assert.equal(m.events.size, 0);
});

test('replay samples: state-shaped pass through; the server\'s stored samples are read, not guessed', () => {
  const s = state(1, 'mnpc', [1, 2, 3, 4]);
  assert.equal(sampleToState(s, { id: 3, method: 'dcs' }).run.id, 1);
  // A stored sample as GET /runs/{id}/samples serves it (server/api/state_json.cc sample_json).
  const navs = [
    { name: 'odometry', priority: 1, alpha: 1, eligible: true, why_not: 'none', why_not_value: null, why_not_threshold: null, omega_radps: 0.01, lateral_offset_m: null, integral_correction_rad: 0 },
    { name: 'geometric', priority: 0, alpha: 2, eligible: false, why_not: 'lidar_left_difference', why_not_value: 1.4, why_not_threshold: 1.0, omega_radps: 0.02, lateral_offset_m: 0.1, integral_correction_rad: 0.001 },
    { name: 'magnetic', priority: 3, alpha: 3, eligible: true, why_not: 'none', why_not_value: null, why_not_threshold: null, omega_radps: 0.03, lateral_offset_m: null, integral_correction_rad: 0 },
    { name: 'mnpc', priority: 0, alpha: 4, eligible: false, why_not: 'lidar_left_difference', why_not_value: 1.4, why_not_threshold: 1.0, omega_radps: 0.04, lateral_offset_m: 0.1, integral_correction_rad: 0.002 },
  ];
  const srv = sampleToState({ seq: 3, t_s: 2, d_m: 5, node_index: 50, x_m: 1, y_m: 2, theta_rad: 0.1, loc_theta_rad: 0.12, d_sigma_m: 0.05, odometry_d_m: 5.1,
    confidence: 0.8, v_mps: 0.6, omega_radps: 0.03, winner: 'magnetic', pm: 0.999, stop: 'none', truth_x_m: 1.1, truth_y_m: 2, truth_theta_rad: 0.1,
    lateral_error_m: 0.1, truth_along_m: 5.05, navigators: navs,
    evidence: { bz_t_gauss: 0.4, bz_n_gauss: 0.41, pm: 0.999, gl_t_m: 1.2, gl_n_m: 1.1, gr_t_m: null, gr_n_m: null, gl_gain: 1, gr_gain: null, dgl_m: 1.4, dgr_m: null,
      ages_s: { odometry: 0.01, magnetometer: 0.02, lidar: 0.03 }, lidar_reliable: false, magnetometer_reliable: true },
    obstacle: { inside: false, distance_m: null, points: 0 } }, { id: 3, method: 'dcs' });
  assert.equal(srv.run.id, 3);
  assert.equal(srv.localization.d_m, 5);
  assert.equal(srv.localization.node_index, 50);
  assert.equal(srv.localization.theta_rad, 0.12, 'the localized heading, not the pose estimate\'s');
  assert.equal(srv.navigators[2].priority, 3);
  assert.equal(srv.navigators[3].eligible, false);
  assert.equal(srv.navigators[3].why_not, 'lidar_left_difference');
  assert.equal(srv.navigators[3].why_not_value, 1.4);
  assert.equal(srv.navigators[1].omega_radps, 0.02);
  assert.equal(srv.evidence.gl_t_m, 1.2);
  assert.equal(srv.evidence.ages_s.lidar, 0.03);
  assert.equal(srv.evidence.magnetometer_reliable, true);
  assert.equal(srv.truth.lateral_error_m, 0.1);
  assert.equal(srv.command.v_mps, 0.6);
  // A row stored before schema 5: priorities only; eligibility is not recorded and not guessed.
  const old = sampleToState({ t_s: 1, d_m: 2, winner: 'geometric', pm: 0.9, stop: 'none', truth_x_m: null, truth_along_m: null,
    navigators: navs.map((n) => ({ name: n.name, priority: n.priority, alpha: null, eligible: null, why_not: null })) }, { id: 4, method: 'dcs' });
  assert.equal(old.navigators[1].priority, 0);
  assert.equal(old.navigators[1].eligible, null);
  assert.equal(old.truth, undefined);
  // A replayed log's stored sample: no true pose, but the along-track truth.
  const rep = sampleToState({ t_s: 1, d_m: 2.1, x_m: 0, y_m: 0, theta_rad: 0, winner: 'odometry', truth_x_m: null, truth_y_m: null, lateral_error_m: null, truth_along_m: 2.0 }, { id: 5, method: 'dcs' });
  assert.equal(rep.truth.along_m, 2.0);
  assert.equal(rep.truth.pose.x_m, null);
  const w = normalizeWorld({ polylines: [[[0, 0], [1, 1]]], circles: [{ x_m: 1, y_m: 2, radius_m: 0.5 }], manholes: [{ x_m: 3, y_m: 4 }], desired_path: [[0, 0]] });
  assert.deepEqual(w.circles[0], [1, 2, 0.5]);
  assert.deepEqual(w.manholes[0], [3, 4]);
  assert.deepEqual(w.disturbed_areas, []);
});

test('model: route nodes arriving after the first states keep what was measured', () => {
  const m = new Model();
  m.applyState(state(0.2, 'mnpc', [1, 2, 3, 4]));
  m.applyState(state(0.4, 'mnpc', [1, 2, 3, 4]));
  m.setRouteNodes({ id: 1, version: 1 }, { spacing_m: 0.1, nodes: [0, 1, 2, 3, 4, 5].map((k) => ({ d_m: k * 0.1, bz_gauss: 0.5, gl_m: 1, gr_m: 2 })) });
  assert.equal(m.profile.p[3][4], 4);
  assert.equal(m.profile.bz_t[3], 0.4);
  assert.equal(m.profile.bz_n[3], 0.5, 'the map value comes from the nodes');
  assert.equal(m.profile.x.length, 6);
});

test('model: joining a run under way, stored samples fill what the live link did not see', () => {
  const m = new Model();
  const run = { id: 7, method: 'dcs' };
  const live = (t, d, winner, p, extra = {}) => ({ ...state(d, winner, p), t_s: t, run, ...extra });
  // The first state after a start can carry the last run's telemetry: not drawn, not the join.
  m.applyState(live(9.9, 67.4, 'odometry', [1, 0, 0, 0], { telemetry_live: false }));
  assert.equal(m.joinedAt, null);
  assert.equal(m.trailEst.length, 0);
  m.applyState(live(10, 1.0, 'mnpc', [1, 2, 3, 4]));
  m.applyState(live(10.5, 1.2, 'mnpc', [1, 2, 3, 4]));
  assert.deepEqual(m.joinedAt, { t_s: 10, d_m: 1.0 });
  // Stored: mnpc, then magnetic from t = 6 s (one switch), then magnetic -> mnpc at the join (a
  // second); the samples from t = 10 s on are the live link's and count for nothing.
  const stored = [0, 2, 4, 6, 8, 10, 11, 12].map((t) => sampleToState({ t_s: t, d_m: t * 0.1, x_m: t * 0.1, y_m: 0, theta_rad: 0,
    winner: t < 6 ? 'mnpc' : t < 10 ? 'magnetic' : 'geometric', pm: 0.999,
    navigators: [['odometry', 1], ['geometric', 2], ['magnetic', 3], ['mnpc', t < 6 ? 4 : 0]].map(([name, priority]) => ({ name, priority })) }, run));
  assert.equal(m.backfill('run 8', stored), 0, "another run's samples change nothing");
  const filled = m.backfill('run 7', stored);
  assert.ok(filled >= 9, `bins 0..9 filled from samples before t = 10 s (got ${filled})`);
  const pr = m.profile;
  assert.equal(pr.winner[2], 4, 'a stored winner (mnpc) gives its alpha');
  assert.equal(pr.winner[7], 3, 'magnetic');
  assert.equal(pr.pm[4], 0.999);
  assert.equal(pr.p[3][10], 4, 'the live bin at d = 1.0 m is kept');
  assert.equal(pr.bz_t[10], 0.4, 'live values are not overwritten');
  assert.equal(pr.winner[11], 4, 'no stored sample from after the join (geometric at t = 11 s)');
  assert.deepEqual(m.trailEst.map((q) => Math.round(q[0] * 10) / 10), [0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2], 'stored trail first, then live');
  assert.equal(m.winnerChanges, 2, 'mnpc -> magnetic before the join, magnetic -> mnpc at it');
  // Once per run: a second fetch (a replay round trip) adds nothing.
  assert.equal(m.backfill('run 7', stored), 0);
  assert.equal(m.trailEst.length, 7);
  assert.equal(m.winnerChanges, 2);
  // Route nodes arriving after the samples keep the filled bins.
  m.setRouteNodes({ id: 1, version: 1 }, { spacing_m: 0.1, nodes: Array.from({ length: 20 }, (_, k) => ({ d_m: k * 0.1, bz_gauss: 0.5, gl_m: 1, gr_m: 2 })) });
  assert.equal(m.profile.winner[2], 4);
  assert.equal(m.profile.pm[4], 0.999);
  assert.equal(m.profile.bz_n[4], 0.5, 'the map value comes from the nodes');
});

test('model: the estimate d on the route drawn in the world frame (the true teach path)', () => {
  const m = new Model();
  // Teach odometry says 10.2 m; the true path is an L of 5 + 5 m.
  m.setRouteNodes({ id: 1, version: 1 }, { spacing_m: 0.1, nodes: Array.from({ length: 103 }, (_, k) => ({ d_m: k * 0.1, bz_gauss: 0.4, x_m: k * 0.1, y_m: 0.3 * k * 0.1 })) });
  assert.equal(m.alongWorld(5), null, 'no world route yet');
  m.setRouteWorld([[0, 0], [5, 0], [5, 5]]);
  const mid = m.alongWorld(5.1);  // half of 10.2 m -> half of 10 m: the corner
  assert.ok(Math.abs(mid.x_m - 5) < 1e-9 && Math.abs(mid.y_m) < 1e-9, JSON.stringify(mid));
  const late = m.alongWorld(7.65);  // 75 %
  assert.ok(Math.abs(late.x_m - 5) < 1e-9 && Math.abs(late.y_m - 2.5) < 1e-9, JSON.stringify(late));
  assert.ok(Math.abs(late.theta_rad - Math.PI / 2) < 1e-9);
  assert.deepEqual(m.alongWorld(-3), { x_m: 0, y_m: 0, theta_rad: 0 }, 'clamped to the start');
  // A run's states leave a world-frame trail; a route without a true path has none.
  m.applyState({ ...state(2.55, 'mnpc', [1, 2, 3, 4]), run: { id: 1, method: 'dcs' }, t_s: 1 });
  assert.deepEqual(m.trailEstWorld.map((p) => p.map((v) => Math.round(v * 100) / 100)), [[2.5, 0]]);
  m.setRouteWorld([]);
  assert.equal(m.routeWorld, null);
});

test('front-edge note: silent for the paper\'s difference, says how a clipped side was read', () => {
  assert.equal(edgeNote(1), '');
  assert.equal(edgeNote(null), '');
  assert.equal(edgeNote(0), ' (front edge: no offset)');
  assert.equal(edgeNote(0.756), ' (front edge: offset = diff / 0.76)');
});

test('progress: fraction, elapsed and ETA of a run; none without a run', () => {
  const s = { run: { id: 3 }, route: { length_m: 200 }, localization: { d_m: 50 }, stats: { duration_s: 90 }, command: { v_mps: 0.5 } };
  const p = runProgress(s, 0.6);
  assert.equal(p.fraction, 0.25);
  assert.equal(p.elapsed_s, 90);
  assert.equal(p.eta_s, 300);  // 150 m at the commanded 0.5 m/s
  // Waiting (v = 0): the ETA at the nominal speed; unknown without one.
  assert.equal(runProgress({ ...s, command: { v_mps: 0 } }, 0.6).eta_s, 250);
  assert.equal(runProgress({ ...s, command: { v_mps: 0 } }, null).eta_s, null);
  assert.equal(runProgress({ ...s, run: null }), null);
  assert.equal(runProgress({ ...s, localization: { d_m: null } }), null);
  assert.equal(runProgress({ ...s, localization: { d_m: 260 } }).fraction, 1);
  assert.equal(clockText(59.6), '1:00');
  assert.equal(clockText(3725), '1:02:05');
  assert.equal(clockText(null), '—');
});

test('obstacle timer: counts the wait from the first obstacle state; escalates past the stall time', () => {
  const t = new ObstacleTimer();
  const st = (t_s, mission, id = 1) => ({ t_s, mission, run: { id } });
  assert.equal(t.update(st(10, 'repeating')), null);
  assert.equal(t.update(st(11, 'obstacle_stop')), 0);
  assert.equal(t.update(st(40, 'obstacle_stop')), 29);
  assert.equal(obstacleText(29, 30).escalated, false);
  assert.equal(t.update(st(42, 'obstacle_stop')), 31);
  assert.equal(obstacleText(31, 30).escalated, true);
  assert.match(obstacleText(31, 30).text, /operator needed/);
  assert.equal(obstacleText(31, 0).escalated, false);  // 0: the server never escalates
  assert.equal(t.update(st(43, 'repeating')), null);
  assert.equal(t.update(st(44, 'obstacle_stop', 2)), 0);  // another run: a new wait
  assert.equal(obstacleText(null, 30), null);
});

test('end-of-run summary: outcome, error, shares, stops; escaped', () => {
  const html = summaryHtml({ id: 7, route_id: 1, version: 2, method: 'dcs', outcome: 'done',
    stats: { mean_abs_lateral_error_m: 0.0543, max_abs_lateral_error_m: 0.31, distance_m: 749.2, duration_s: 1250,
      drive_share: { odometry: 0.1, geometric: 0.2, magnetic: 0, mnpc: 0.7 }, obstacle_stops: 2, switches: 14 } }, '<campus>');
  assert.match(html, /Run 7 ended: done/);
  assert.match(html, /0\.054 m mean, 0\.31 m max/);
  assert.match(html, /MNPC 70 %/);
  assert.doesNotMatch(html, /Magnetic 0 %/);
  assert.match(html, /&lt;campus&gt; v2/);
  assert.match(html, /20:50/);
  assert.match(summaryHtml({ id: 8, outcome: 'stopped', stats: {} }, null), /not measured/);
  assert.equal(summaryHtml(null), '');
});

test('method labels: every selectable method is named and says what it adds; the default is marked', async () => {
  const { METHODS, methodInfo } = await import('../../web/js/format.js');
  for (const [name] of METHODS) {
    const info = methodInfo(name);
    assert.ok(info.label.length > 0 && info.label !== name || name === 'dcs', name);
    assert.ok(info.adds.length > 20, name);
  }
  assert.equal(methodInfo('dcs_recovery', true).label, 'DCS + recovery (default)');
  assert.match(methodInfo('dcs_recovery').adds, /re-acquires/);
  assert.equal(methodInfo('nosuch').label, 'nosuch');
});

// The fleet view's model (web/js/fleet_model.js): MQTT messages of magnav-fleet/1 -> rows.
import { FleetModel, batteryText, estopMessage, parseTopic, robotStatus } from '../../web/js/fleet_model.js';

test('fleet model: topics, rows, offline and stale marking, the shared map, the e-stop message', () => {
  assert.deepEqual(parseTopic('magnav/v2/acme/r1/state', 'magnav/v2'), { manufacturer: 'acme', serial: 'r1', key: 'acme/r1', kind: 'state' });
  assert.equal(parseTopic('other/v2/acme/r1/state', 'magnav/v2'), null);
  assert.equal(parseTopic('magnav/v2/acme', 'magnav/v2'), null);
  const m = new FleetModel('magnav/v2');
  assert.equal(m.apply('magnav/v2/acme/r1/state', 'not json', 0), null);
  m.apply('magnav/v2/acme/r1/connection', JSON.stringify({ connectionState: 'ONLINE' }), 0);
  m.apply('magnav/v2/acme/r1/state', JSON.stringify({ mission: 'repeating', driving: true, estopped: false,
    agvPosition: { x: 1, y: 2, theta: 0, mapId: 'small', positionInitialized: true } }), 1000);
  m.apply('magnav/v2/acme/r2/connection', JSON.stringify({ connectionState: 'CONNECTIONBROKEN' }), 1000);
  const [r1, r2] = m.rows();
  assert.equal(r1.serial, 'r1');
  assert.equal(robotStatus(r1, 2000), 'online');
  assert.equal(robotStatus(r1, 1000 + 4000), 'stale'); // no state for 4 s
  assert.equal(robotStatus(r2, 2000), 'offline');
  assert.equal(m.sharedMap(), 'small');
  m.apply('magnav/v2/acme/r2/visualization', JSON.stringify({ agvPosition: { x: 0, y: 0, mapId: 'campus', positionInitialized: true } }), 1000);
  assert.equal(m.sharedMap(), null); // two maps: none drawn
  assert.equal(m.estopTopic('acme/r2'), 'magnav/v2/acme/r2/instantActions/estop');
  const e = JSON.parse(estopMessage('x1', 0));
  assert.equal(e.actions[0].actionType, 'estop');
  assert.equal(e.actions[0].actionId, 'x1');
});

test('fleet model: the battery cell shows what a real base reports, nothing when none does', () => {
  assert.equal(batteryText({ batteryState: null }), '—'); // simulation
  assert.equal(batteryText({}), '—');
  assert.equal(batteryText({ batteryState: { batteryCharge: 87.4, batteryVoltage: 24.15 } }), '87 % · 24.1 V');
  assert.equal(batteryText({ batteryState: { batteryCharge: null, batteryVoltage: 12.6 } }), '12.6 V');
  assert.equal(batteryText({ batteryState: { batteryCharge: 40, batteryVoltage: null } }), '40 %');
});

import { PAPER_TABLE2, compareTable, durationText, filterRuns, localTime, routeFormatOf, runDurationS, runFileDownloads } from '../../web/js/compare.js';

test('compare: Table 2 pools |lateral error| of completed runs per method; others listed', () => {
  const runs = [
    { id: 1, method: 'dcs', outcome: 'done' },
    { id: 2, method: 'dcs', outcome: 'done' },
    { id: 3, method: 'dcs', outcome: 'stopped' },
    { id: 4, method: 'odometry', outcome: 'failed' },
  ];
  const samples = new Map([
    [1, [{ lateral_error_m: 0.1 }, { lateral_error_m: -0.3 }, { lateral_error_m: null }]],
    [2, [{ lateral_error_m: 0.2 }]],
    [3, [{ lateral_error_m: 9 }]],
  ]);
  const rows = compareTable(runs, samples);
  const dcs = rows.find((r) => r.method === 'dcs');
  assert.deepEqual(dcs.completed, [1, 2]);
  assert.deepEqual(dcs.others, [{ id: 3, outcome: 'stopped' }]);
  assert.equal(dcs.samples, 3);  // pooled along the runs, the stopped run's 9 m left out
  assert.ok(Math.abs(dcs.mean - 0.2) < 1e-12);
  assert.ok(Math.abs(dcs.std - Math.sqrt((0.01 + 0.01 + 0) / 3)) < 1e-12);
  assert.deepEqual(dcs.paper, PAPER_TABLE2.dcs);
  const odo = rows.find((r) => r.method === 'odometry');
  assert.equal(odo.mean, null);
  assert.equal(odo.samples, 0);
  assert.equal(odo.paper.mean, 0.720);
  assert.equal(rows.find((r) => r.method === 'dcs').paper.std, 0.130);
});

test('compare: filters, local time, duration, route file formats', () => {
  const runs = [{ id: 1, route_id: 1, method: 'dcs', outcome: 'done' }, { id: 2, route_id: 2, method: 'mnpc', outcome: 'stopped' }];
  assert.deepEqual(filterRuns(runs, { route: '2' }).map((r) => r.id), [2]);
  assert.deepEqual(filterRuns(runs, { method: 'dcs', outcome: 'done' }).map((r) => r.id), [1]);
  assert.deepEqual(filterRuns(runs, { outcome: 'failed' }), []);
  assert.equal(filterRuns(runs).length, 2);
  const iso = '2026-12-18T02:03:04.000Z';
  const d = new Date(iso);
  assert.equal(localTime(iso), `${d.getFullYear()}-12-${String(d.getDate()).padStart(2, '0')} ${String(d.getHours()).padStart(2, '0')}:${String(d.getMinutes()).padStart(2, '0')}:04`);
  assert.equal(localTime(''), '');
  assert.equal(runDurationS({ stats: { duration_s: 75.4 } }), 75.4);
  assert.equal(runDurationS({ stats: {}, started: '2026-12-18T00:00:00Z', ended: '2026-12-18T00:01:30Z' }), 90);
  assert.equal(runDurationS({ stats: {}, started: iso }), null);
  assert.equal(durationText(75.4), '1:15');
  assert.equal(durationText(3725), '1:02:05');
  assert.equal(durationText(null), '—');
  assert.equal(routeFormatOf('a.GeoJSON'), 'geojson');
  assert.equal(routeFormatOf('a.csv'), 'csv');
  assert.equal(routeFormatOf('a.json'), 'json');
  assert.equal(routeFormatOf('a.txt'), null);
});

import { otherScenarioQuestion, scenarioMark, teachDriverText } from '../../web/js/provenance.js';
import { controlNote } from '../../web/js/compare.js';

test('who drives a teach run: pilot, teleop, nobody; unknown when not reported', () => {
  assert.equal(teachDriverText({ driver: 'pilot' }).kind, 'pilot');
  assert.match(teachDriverText({ driver: 'pilot' }).text, /simulated pilot/);
  assert.match(teachDriverText({ driver: 'teleop' }).text, /you, by teleop/);
  assert.match(teachDriverText({ driver: 'none' }).text, /Nobody drives/);
  assert.equal(teachDriverText(undefined).kind, 'unknown');
});

test('a route from another or an unknown scenario is marked, the loaded one is not', () => {
  assert.equal(scenarioMark({ name: 'a', scenario: 'small' }, 'small'), null);
  assert.equal(scenarioMark({ name: 'a', scenario: 'campus' }, null), null, 'nothing loaded: nothing to compare');
  assert.equal(scenarioMark({ name: 'a', scenario: 'campus' }, 'small').short, 'taught in campus');
  assert.equal(scenarioMark({ name: 'a', scenario: null }, 'small').short, 'unknown scenario');
  assert.equal(scenarioMark({ name: 'a' }, 'small').short, 'unknown scenario');
  assert.match(otherScenarioQuestion({ name: 'r', scenario: 'campus' }, 'small'), /"r" was taught in scenario campus, but small is loaded/);
  assert.equal(otherScenarioQuestion({ name: 'r', scenario: 'small' }, 'small'), null);
});

test('compare: a controlled comparison has one scenario, day and seed', () => {
  const r = (scenario, day, seed) => ({ scenario, day, seed });
  assert.equal(controlNote([r('small', 1, 7), r('small', 1, 7)]), 'controlled: same scenario, day and seed');
  assert.equal(controlNote([r('small', 1, 7), r('small', 0, 7), r('small', null, 8)]), 'not controlled: days differ (1, 0, —); seeds differ (7, 8)');
  assert.equal(controlNote([]), '');
});

test('compare: a run row offers the MCAP export, and the scan recording only once it is complete', () => {
  const names = (r) => runFileDownloads(r).map(([p, id, file]) => `${p} ${id} ${file}`);
  assert.deepEqual(names({ id: 4, scan_recording: null }), ['/export?format=mcap run-mcap run4.mcap']);
  assert.deepEqual(names({ id: 4 }), ['/export?format=mcap run-mcap run4.mcap']);
  assert.deepEqual(names({ id: 4, scan_recording: { state: 'writing', bytes: 10 } }), ['/export?format=mcap run-mcap run4.mcap']);
  assert.deepEqual(names({ id: 4, scan_recording: { state: 'complete', bytes: 10, href: '/api/v1/runs/4/scans.mcap' } }),
    ['/export?format=mcap run-mcap run4.mcap', '/scans.mcap scans-mcap run-4-scans.mcap']);
});

test('dcs_recovery\'s why names the recovered offset, moving returns and a faded compass bias', () => {
  const d = Math.PI / 180;
  assert.equal(recoveryWhy({ recovery: { state: 'ready' } }), 'highest eligible priority, recovery ready');
  const s = {
    recovery: { state: 'active', offset_m: -1.234 },
    dynamic_returns: { moved_in: 7 },
    compass_bias: { state: 'held', bias_rad: 0.4 * d, learned_bias_rad: 1.2 * d, travel_since_learned_m: 110 },
  };
  assert.equal(recoveryWhy(s), 'recovered offset -1.23 m, 7 moving returns ignored, compass bias 0.4° (learned 1.2° 110 m back)');
  // Just learned: no fade to mention; still learning or off: no bias at all.
  assert.match(recoveryWhy({ compass_bias: { state: 'active', bias_rad: d, learned_bias_rad: d, travel_since_learned_m: 0 } }), /compass bias 1\.0°$/);
  assert.doesNotMatch(recoveryWhy({ compass_bias: { state: 'learning', bias_rad: 0 } }), /compass/);
});
