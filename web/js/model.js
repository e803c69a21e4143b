// The dashboard's data model: what every panel draws. Fed by the live WebSocket or by a replay of
// a stored run (the same code path), so replay shows exactly what live shows. No DOM here.
import { NAVIGATORS, isNum, pt } from './format.js';

const TRAIL_MAX = 20000;
const TRAIL_STEP_M = 0.05;

export class Model {
  constructor() {
    this.listeners = new Set();
    this.world = null;
    this.route = null;      // {id, name, version, length_m}
    this.nodes = null;      // {spacing_m, nodes:[...]}
    this.events = new Map(); // id -> event
    this.source = 'live';   // 'live' | 'replay'
    // The route in the world frame: the simulator's true teach path (GET .../trajectory), with
    // cumulative arc lengths; null for imports, recordings and real robots (then the route is
    // drawn in its teach odometry frame).
    this.routeWorld = null;
    this.resetRun();
  }

  setRouteWorld(points) {
    // Finite points, consecutive duplicates dropped (a zero-length segment has no heading).
    const pts = [];
    for (const p of Array.isArray(points) ? points : []) {
      if (!Array.isArray(p) || !isNum(p[0]) || !isNum(p[1])) continue;
      const q = pts[pts.length - 1];
      if (!q || q[0] !== p[0] || q[1] !== p[1]) pts.push(p);
    }
    if (pts.length < 2) { this.routeWorld = null; this.emit('route'); return; }
    const cum = [0];
    for (let i = 1; i < pts.length; i++) cum.push(cum[i - 1] + Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1]));
    this.routeWorld = { points: pts, cum, length: cum[cum.length - 1] };
    this.trailEstWorld = [];
    this.emit('route');
  }

  // Where the estimate d puts the robot on the route drawn in the world frame: the point of the
  // true teach path at the same fraction of its length (d is teach odometry, slightly off scale).
  // Uses no truth of the run itself: only d and the taught path.
  alongWorld(d) {
    const rw = this.routeWorld;
    const nodes = this.nodes && this.nodes.nodes;
    if (!rw || !isNum(d) || !nodes || nodes.length < 2) return null;
    const routeLength = nodes[nodes.length - 1].d_m;
    if (!(routeLength > 0)) return null;
    const s = Math.max(0, Math.min(rw.length, (d * rw.length) / routeLength));
    let lo = 0, hi = rw.cum.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (rw.cum[mid] <= s) lo = mid; else hi = mid; }
    const a = rw.points[lo], b = rw.points[hi];
    const seg = rw.cum[hi] - rw.cum[lo];
    const f = seg > 0 ? (s - rw.cum[lo]) / seg : 0;
    return { x_m: a[0] + f * (b[0] - a[0]), y_m: a[1] + f * (b[1] - a[1]), theta_rad: Math.atan2(b[1] - a[1], b[0] - a[0]) };
  }

  on(fn) { this.listeners.add(fn); return () => this.listeners.delete(fn); }
  emit(what) { for (const fn of this.listeners) fn(what, this); }

  resetRun() {
    this.state = null;
    this.scan = null;
    this.trailEst = [];
    this.trailEstWorld = [];  // the estimate d on the world-frame route (alongWorld)
    this.trailTrue = [];
    this.lastRunKey = null;
    this.joinedAt = null;   // {t_s, d_m} of the first state of the current run seen here
    this.backfilled = false; // backfill() applied for the current run
    this.winnerChanges = 0;
    this.lastWinner = undefined;
    this.firstLiveWinner = undefined;
    this.resetProfile();
  }

  resetProfile() {
    const spacing = this.nodes && isNum(this.nodes.spacing_m) && this.nodes.spacing_m > 0 ? this.nodes.spacing_m : 0.1;
    this.profile = {
      spacing, x: [], bz_n: [], bz_t: [], pm: [], gl_n: [], gl_t: [], gr_n: [], gr_t: [],
      p: NAVIGATORS.map(() => []), winner: [], version: 0, lastBin: null,
    };
    if (this.nodes && Array.isArray(this.nodes.nodes)) {
      const pr = this.profile;
      this.nodes.nodes.forEach((n, i) => {
        this.ensureBin(i);
        pr.bz_n[i] = num(n.bz_gauss);
        pr.gl_n[i] = num(n.gl_m);
        pr.gr_n[i] = num(n.gr_m);
      });
    }
  }

  ensureBin(i) {
    const pr = this.profile;
    while (pr.x.length <= i) {
      const k = pr.x.length;
      const nd = this.nodes && this.nodes.nodes && this.nodes.nodes[k];
      pr.x.push(nd && isNum(nd.d_m) ? nd.d_m : k * pr.spacing);
      for (const key of ['bz_n', 'bz_t', 'pm', 'gl_n', 'gl_t', 'gr_n', 'gr_t', 'winner']) pr[key].push(null);
      for (const arr of pr.p) arr.push(null);
    }
  }

  setWorld(world) { this.world = world; this.emit('world'); }

  setRouteNodes(route, nodes) {
    const old = this.profile;
    this.route = route;
    this.nodes = nodes;
    this.resetProfile();
    // Keep what was measured while the nodes were loading (same bin spacing).
    const pr = this.profile;
    if (old && Math.abs(old.spacing - pr.spacing) < 1e-9) {
      for (let i = 0; i < old.x.length; i++) {
        if (!binMeasured(old, i)) continue;
        this.ensureBin(i);
        copyBin(old, pr, i);
      }
      pr.lastBin = old.lastBin;
      pr.version = old.version + 1;
    }
    this.emit('route');
  }

  routeKey() { return this.route ? `${this.route.id}/${this.route.version}` : null; }

  // One state message (live or replayed sample).
  applyState(s) {
    const runKey = s.run ? `run ${s.run.id}` : s.mission === 'teaching' ? 'teach' : null;
    if (runKey && runKey !== this.lastRunKey) {
      // A new run or teach began: start the trail and the profiles afresh.
      const keepNodes = this.nodes;
      this.resetRun();
      this.nodes = keepNodes;
      this.resetProfile();
      this.lastRunKey = runKey;
    }
    this.state = s;
    // A run's state without fresh telemetry (the first one after start carries the last run's)
    // is shown but neither drawn on the trail nor counted.
    if (s.run && s.telemetry_live === false) { this.emit('state'); return; }
    if (s.run && !this.joinedAt) this.joinedAt = { t_s: s.t_s, d_m: s.localization && s.localization.d_m };
    const loc = s.localization || {};
    this.pushTrails(s);
    // Switches between two navigators (null winner, i.e. stopped/idle, does not count).
    if (s.winner) {
      if (this.lastWinner && s.winner !== this.lastWinner) this.winnerChanges++;
      if (!this.lastWinner) this.firstLiveWinner = s.winner;
      this.lastWinner = s.winner;
    }
    if ((s.mission === 'repeating' || s.mission === 'obstacle_stop' || s.mission === 'paused') && isNum(loc.d_m)) {
      this.addProfile(s);
    }
    this.emit('state');
  }

  // The state's points on the trails: the estimate (teach odometry frame, and during a run on
  // the world-frame route) and the truth.
  pushTrails(s) {
    const loc = s.localization || {};
    const pe = loc.pose_estimate;
    if (pe && isNum(pe.x_m)) pushTrail(this.trailEst, pe.x_m, pe.y_m);
    if (s.run) {
      const ew = this.alongWorld(loc.d_m);
      if (ew) pushTrail(this.trailEstWorld, ew.x_m, ew.y_m);
    }
    const tp = s.truth && s.truth.pose;
    if (tp && isNum(tp.x_m)) pushTrail(this.trailTrue, tp.x_m, tp.y_m);
  }

  addProfile(s) {
    const pr = this.profile;
    const i = Math.max(0, Math.round(s.localization.d_m / pr.spacing));
    if (i > 200000) return;
    this.ensureBin(i);
    // At high sim speed consecutive states are several bins apart: fill the bins in between
    // (up to 2 m) with this state's values, so the profiles are lines and not dots.
    const from = isNum(pr.lastBin) && pr.lastBin < i && i - pr.lastBin <= 20 ? pr.lastBin + 1 : i;
    pr.lastBin = i;
    const ev = s.evidence || {};
    const w = (s.navigators || []).find((n) => n.name === s.winner);
    for (let j = from; j <= i; j++) {
      pr.bz_t[j] = num(ev.bz_t_gauss);
      pr.pm[j] = num(ev.pm);
      pr.gl_t[j] = num(ev.gl_t_m);
      pr.gr_t[j] = num(ev.gr_t_m);
      if (pr.bz_n[j] === null) pr.bz_n[j] = num(ev.bz_n_gauss);
      if (pr.gl_n[j] === null) pr.gl_n[j] = num(ev.gl_n_m);
      if (pr.gr_n[j] === null) pr.gr_n[j] = num(ev.gr_n_m);
      (s.navigators || []).forEach((n) => {
        const k = NAVIGATORS.indexOf(n.name);
        if (k >= 0) pr.p[k][j] = num(n.priority);
      });
      pr.winner[j] = w ? num(w.priority) : null;
    }
    pr.version++;
  }

  // The current run's earlier states (stored samples, fetched when the page joins a run under
  // way or comes back from a replay): the states from before the first live state seen here
  // fill the profile bins the live link has not filled, and their trail goes before the live
  // one. Nothing live is overwritten; once per run. Returns the number of bins filled; states
  // of another run, or a second call, change nothing.
  backfill(runKey, states) {
    if (!runKey || runKey !== this.lastRunKey || this.backfilled || !Array.isArray(states)) return 0;
    this.backfilled = true;
    const t0 = this.joinedAt && isNum(this.joinedAt.t_s) ? this.joinedAt.t_s : Infinity;
    states = states.filter((st) => isNum(st.t_s) && st.t_s < t0);
    if (!states.length) return 0;
    const live = this.profile;
    const liveEst = this.trailEst, liveTrue = this.trailTrue, liveEstWorld = this.trailEstWorld;
    this.profile = { ...live, x: [], bz_n: [], bz_t: [], pm: [], gl_n: [], gl_t: [], gr_n: [], gr_t: [], p: NAVIGATORS.map(() => []), winner: [], lastBin: null };
    this.trailEst = [];
    this.trailEstWorld = [];
    this.trailTrue = [];
    let changes = 0, last;
    for (const s of states) {
      const loc = s.localization || {};
      this.pushTrails(s);
      if (s.winner) { if (last && s.winner !== last) changes++; last = s.winner; }
      if (isNum(loc.d_m)) this.addProfile(s);
    }
    const old = this.profile;
    this.profile = live;
    let filled = 0;
    for (let i = 0; i < old.x.length; i++) {
      if (binMeasured(live, i) || !binMeasured(old, i)) continue;
      this.ensureBin(i);
      copyBin(old, live, i);
      filled++;
    }
    const join = (before, after) => {
      const all = before.concat(after);
      return all.length > TRAIL_MAX ? all.slice(all.length - TRAIL_MAX) : all;
    };
    this.trailEst = join(this.trailEst, liveEst);
    this.trailEstWorld = join(this.trailEstWorld, liveEstWorld);
    this.trailTrue = join(this.trailTrue, liveTrue);
    // Switches before the page joined (from 10 Hz samples: a lower bound), plus the one between
    // the last stored winner and the first live one.
    this.winnerChanges += changes;
    if (last && this.firstLiveWinner && last !== this.firstLiveWinner) this.winnerChanges++;
    if (last && !this.lastWinner) this.lastWinner = last;
    live.version++;
    this.emit('state');
    return filled;
  }

  applyScan(scan) { this.scan = scan; this.emit('scan'); }

  applyEvent(e) {
    if (e.active === false) this.events.delete(e.id);
    else this.events.set(e.id, e);
    this.emit('events');
  }

  clearEvents() { this.events.clear(); this.emit('events'); }
}

function num(v) { return isNum(v) ? v : null; }

// Whether bin i of a profile holds anything measured (not only the map's values).
function binMeasured(pr, i) {
  return i < pr.x.length && (pr.bz_t[i] !== null || pr.pm[i] !== null || pr.winner[i] !== null || pr.p.some((arr) => arr[i] !== null));
}

// Copies bin i's measurements from one profile to another; the map's values only where the
// target has none.
function copyBin(from, to, i) {
  for (const key of ['bz_t', 'pm', 'gl_t', 'gr_t', 'winner']) to[key][i] = from[key][i];
  for (const key of ['bz_n', 'gl_n', 'gr_n']) if (to[key][i] === null) to[key][i] = from[key][i];
  from.p.forEach((arr, k) => { to.p[k][i] = arr[i]; });
}

function pushTrail(trail, x, y) {
  const last = trail[trail.length - 1];
  if (last && Math.hypot(last[0] - x, last[1] - y) < TRAIL_STEP_M) return;
  trail.push([x, y]);
  if (trail.length > TRAIL_MAX) trail.splice(0, trail.length - TRAIL_MAX);
}

// A stored sample (GET /runs/{id}/samples, server/PROTOCOL.md "Stored samples") as a state
// message. The server stores what the live state carries under the same names: every
// navigator's priority, alpha, eligibility, why-not and proposal, and the evidence; they are
// read, never guessed. A row stored before schema 5 has null there (shown as "not recorded").
// Samples that already have the state shape pass through.
export const REPLAYED_FIELDS = [
  'winner', 'stop', 'command.v_mps', 'command.omega_radps',
  'localization.d_m', 'localization.node_index', 'localization.theta_rad', 'localization.d_sigma_m',
  'localization.confidence', 'localization.odometry_d_m',
  'localization.pose_estimate.x_m', 'localization.pose_estimate.y_m', 'localization.pose_estimate.theta_rad',
  'evidence.bz_t_gauss', 'evidence.bz_n_gauss', 'evidence.pm', 'evidence.gl_t_m', 'evidence.gl_n_m',
  'evidence.gr_t_m', 'evidence.gr_n_m', 'evidence.gl_gain', 'evidence.gr_gain', 'evidence.dgl_m', 'evidence.dgr_m',
  'evidence.lidar_reliable', 'evidence.magnetometer_reliable',
  'evidence.ages_s.odometry', 'evidence.ages_s.magnetometer', 'evidence.ages_s.lidar',
  'obstacle.inside', 'obstacle.distance_m', 'obstacle.points',
  'truth.pose.x_m', 'truth.pose.y_m', 'truth.pose.theta_rad', 'truth.lateral_error_m', 'truth.along_m',
  ...NAVIGATORS.flatMap((_, i) => ['name', 'priority', 'alpha', 'eligible', 'why_not', 'why_not_value', 'why_not_threshold',
    'omega_radps', 'lateral_offset_m', 'integral_correction_rad'].map((k) => `navigators.${i}.${k}`)),
];

// The value at a dotted path ('navigators.2.priority'), undefined when a step is missing.
export function fieldAt(obj, path) {
  let v = obj;
  for (const k of path.split('.')) { if (v === null || v === undefined) return undefined; v = v[k]; }
  return v;
}

export function sampleToState(sm, run) {
  if (sm.navigators && sm.localization) return { ...sm, run: sm.run || (run ? { id: run.id, method: run.method } : null) };
  const v = (x) => (x === undefined ? null : x);
  const stored = Array.isArray(sm.navigators) ? sm.navigators : [];
  const navigators = NAVIGATORS.map((name) => {
    const n = stored.find((x) => x && x.name === name) || {};
    return {
      name, priority: v(n.priority), alpha: v(n.alpha), eligible: v(n.eligible), why_not: v(n.why_not),
      why_not_value: v(n.why_not_value), why_not_threshold: v(n.why_not_threshold), omega_radps: v(n.omega_radps),
      lateral_offset_m: v(n.lateral_offset_m), integral_correction_rad: v(n.integral_correction_rad),
    };
  });
  const ev = sm.evidence || {};
  const ages = ev.ages_s || {};
  const ob = sm.obstacle || {};
  // Truth: a true pose (simulator), or only the along-track position (a replayed log).
  const hasTruth = isNum(sm.truth_x_m) || isNum(sm.truth_along_m);
  return {
    type: 'state', t_s: v(sm.t_s), mission: 'repeating',
    run: run ? { id: run.id, method: run.method } : null,
    command: { v_mps: v(sm.v_mps), omega_radps: v(sm.omega_radps) },
    stop: sm.stop || 'none',
    localization: {
      d_m: v(sm.d_m), node_index: v(sm.node_index), theta_rad: v(sm.loc_theta_rad), d_sigma_m: v(sm.d_sigma_m),
      confidence: v(sm.confidence), odometry_d_m: v(sm.odometry_d_m),
      pose_estimate: { x_m: v(sm.x_m), y_m: v(sm.y_m), theta_rad: v(sm.theta_rad) },
    },
    evidence: {
      bz_t_gauss: v(ev.bz_t_gauss), bz_n_gauss: v(ev.bz_n_gauss), pm: v(sm.pm), pm_threshold: 0.998,
      gl_t_m: v(ev.gl_t_m), gl_n_m: v(ev.gl_n_m), gr_t_m: v(ev.gr_t_m), gr_n_m: v(ev.gr_n_m),
      gl_gain: v(ev.gl_gain), gr_gain: v(ev.gr_gain), dgl_m: v(ev.dgl_m), dgr_m: v(ev.dgr_m), lidar_threshold_m: 1.0,
      lidar_reliable: v(ev.lidar_reliable), magnetometer_reliable: v(ev.magnetometer_reliable),
      ages_s: { odometry: v(ages.odometry), magnetometer: v(ages.magnetometer), lidar: v(ages.lidar) },
    },
    navigators,
    winner: v(sm.winner),
    obstacle: { inside: ob.inside === undefined ? sm.stop === 'obstacle' : ob.inside, distance_m: v(ob.distance_m), points: v(ob.points) },
    truth: hasTruth ? {
      ground_truth: true,
      pose: { x_m: v(sm.truth_x_m), y_m: v(sm.truth_y_m), theta_rad: v(sm.truth_theta_rad) },
      lateral_error_m: v(sm.lateral_error_m),
      along_m: v(sm.truth_along_m),
    } : undefined,
  };
}

// The world drawing, normalised to arrays of [x, y].
export function normalizeWorld(w) {
  if (!w) return null;
  const poly = (l) => (Array.isArray(l) ? l.map(pt) : Array.isArray(l && l.points) ? l.points.map(pt) : []);
  return {
    polylines: (w.polylines || []).map(poly),
    circles: (w.circles || []).map((c) => (Array.isArray(c) ? c : [c.x_m ?? c.x, c.y_m ?? c.y, c.radius_m ?? c.r])),
    manholes: (w.manholes || []).map(pt),
    disturbed_areas: (w.disturbed_areas || []).map(poly),
    desired_path: poly(w.desired_path || []),
  };
}
