// MagNav dashboard: wires the model, the live link, the panels and the controls.
import { Api, Auth, Live } from './connection.js';
import { Charts, loadCharts } from './charts.js';
import { MapView } from './map.js';
import { Model, normalizeWorld, sampleToState } from './model.js';
import { refreshesLists, selectsStoredRoute } from './events.js';
import { ObstacleTimer, clockText, obstacleText, runProgress, summaryHtml } from './progress.js';
import { Theme } from './theme.js';
import {
  ROUTE_CONTENT_TYPE, compareTable, controlNote, durationText, filterRuns, localTime, overlayStyle, routeFormatOf, runDurationS,
  runFileDownloads,
} from './compare.js';
import { otherScenarioQuestion, scenarioMark, teachDriverText } from './provenance.js';
import {
  METHODS, MISSION_LABELS, methodInfo, NAVIGATORS, NAVIGATOR_LABELS, NAVIGATOR_COLORS, USES, edgeNote, escapeHtml, fmt, isNum, meanStd, reasonText,
  recoveryWhy, summarize,
} from './format.js';

const $ = (id) => document.getElementById(id);
const auth = new Auth();
const api = new Api(auth);
const model = new Model();
let liveState = null;          // the latest live state (kept while replaying)
let routes = [];
let runs = [];
const localAlerts = new Map(); // id -> {severity, text, t, expires}
let nodesLoading = null;
let replay = null;             // {run, states, transitions, i, playing, lastTick}
let simText = '—';             // simulated seconds per wall second, from GET /api/v1/config
let defaultMethod = 'dcs_recovery';  // server.default_method, from GET /api/v1/config
let methodPreselected = false;
let scenarioTouched = false;   // the operator picked another scenario: do not reset the select
let tokenRequired = true;      // from the snapshot: false on a loopback server without a token
let serverConfig = null;       // GET /api/v1/config: nominal speed, stall time
let worldScenario = null;      // the scenario whose world the map shows (loaded once per scenario)
let lastScenario = null;
let lastRunId = null;          // the run the live states named last (its summary when it ends)
let linkUp = false;            // the live link delivers fresh states
const obstacleTimer = new ObstacleTimer();

// ---------------------------------------------------------------- live link
const live = new Live(auth, {
  onMessage(msg) {
    if (msg.type === 'snapshot') {
      if (msg.world) { model.setWorld(normalizeWorld(msg.world)); worldScenario = msg.state ? msg.state.scenario : worldScenario; }
      model.events.clear();
      for (const e of msg.events || []) model.applyEvent(e);
      model.emit('events');
      tokenRequired = msg.token_required !== false;
      if (msg.state) onLiveState(msg.state);
      refreshLists();
    } else if (msg.type === 'state') {
      onLiveState(msg);
    } else if (msg.type === 'event') {
      model.applyEvent(msg);
      if (selectsStoredRoute(msg.code)) selectStoredRoute();
      else if (refreshesLists(msg.code)) refreshLists();
    } else if (msg.type === 'hello_ack') {
      if (auth.token && msg.operator === false) tokenRejected();
    } else if (msg.type === 'error') {
      addLocalAlert(`cmd-${Date.now()}`, 'error', `Command rejected: ${msg.text || msg.code}`, 15000);
      if (msg.code === 'forbidden' || msg.code === 'unauthorized') tokenRejected();
    }
  },
  onScan(scan) { if (!replay) model.applyScan(scan); },
  onStatus(st) { renderConnection(st); },
});

let prevMission = null;
function onLiveState(s) {
  liveState = s;
  const frame = s.lateral_window && s.lateral_window.frame;
  const windowsText = frame ? `lateral windows (${frame} frame)` : 'lateral windows';
  if ($('legend-windows').textContent !== windowsText) $('legend-windows').textContent = windowsText;
  if (lastScenario !== null && s.scenario !== lastScenario) {
    // Another scenario: nothing of the previous one stays on screen.
    model.resetRun();
    mapView.refit(true);
    $('run-summary').hidden = true;
  }
  if (s.scenario !== lastScenario) renderRouteOptions();  // the marks depend on it
  lastScenario = s.scenario;
  const runId = s.run ? s.run.id : null;
  const ended = lastRunId !== null && runId !== lastRunId ? lastRunId : null;
  if (runId !== null) { lastRunId = runId; $('run-summary').hidden = true; }
  if (s.mission !== prevMission || ended !== null) {
    // The routes as a teach starts: what a later route_stored is compared with (the lists may
    // be reloaded, with the new route, before the event arrives).
    if (s.mission === 'teaching' && prevMission !== 'teaching') routesBeforeTeach = new Map(routes.map((r) => [r.id, r.latest_version]));
    if (prevMission) refreshLists().then(() => { if (ended !== null) showSummary(ended); });
    prevMission = s.mission;
  }
  if (ended !== null && runId === null) lastRunId = null;
  if (replay) { $('replay-live').textContent = MISSION_LABELS[s.mission] || s.mission; return; }
  // The e-stop banner at once, not at the next 10 Hz render: nobody may miss it.
  const estopped = s.mission === 'estopped';
  if (estopped !== !$('estop-banner').hidden) {
    if (estopped) performance.mark('magnav:estop-state');
    renderEstopBanner(estopped);
  }
  ensureRoute(s.route);
  model.applyState(s);
  backfillRun(s);
}

// Joined a run under way (page opened or reloaded mid-run, back from a replay): the stored
// samples fill the along-route profiles and the trail from before this page saw it.
let backfilledKey = null;
async function backfillRun(s) {
  const key = model.lastRunKey;
  const at = model.joinedAt;
  if (!s.run || !key || key === backfilledKey || !key.startsWith('run ') || !at) return;
  backfilledKey = key;
  if (!(isNum(at.d_m) && at.d_m > 0.5)) return;  // seen from its start: nothing to fill
  try {
    const rows = await api.get(`/api/v1/runs/${s.run.id}/samples?format=json`);
    // The route first: the trail on the world-frame route needs its nodes and true path.
    if (nodesLoading && nodesLoading.done) await nodesLoading.done;
    if (replay || model.lastRunKey !== key || model.joinedAt !== at) return;
    const run = runs.find((r) => r.id === s.run.id) || s.run;
    model.backfill(key, (Array.isArray(rows) ? rows : []).map((r) => sampleToState(r, run)));
  } catch (e) {
    addLocalAlert('backfill', 'warning', `Earlier part of run ${s.run.id} unavailable: ${e.message}`, 8000);
  }
}

function setRouteLegend() {
  const world = !!model.routeWorld;
  $('legend-route').textContent = world ? 'route (as taught, sim truth)' : 'route (teach odometry)';
  $('legend-estimate').textContent = world ? 'estimate d on the route / trail' : 'estimated pose / trail';
}

async function ensureRoute(route) {
  const key = route ? `${route.id}/${route.version}` : null;
  if (key === model.routeKey()) return;
  if (nodesLoading && nodesLoading.key === key) return nodesLoading.done;
  if (!route) { model.setRouteNodes(null, null); model.setRouteWorld(null); setRouteLegend(); return; }
  const job = { key };
  nodesLoading = job;
  job.done = loadRoute(route, job);
  return job.done;
}

async function loadRoute(route, job) {
  try {
    const [nodes, traj] = await Promise.all([
      api.get(`/api/v1/routes/${route.id}/versions/${route.version}/nodes`),
      api.get(`/api/v1/routes/${route.id}/versions/${route.version}/trajectory`).catch(() => null),
    ]);
    if (nodesLoading === job) {
      model.setRouteNodes(route, nodes);
      model.setRouteWorld(traj && traj.points);
      setRouteLegend();
      mapView.refit();
    }
  } catch (e) {
    if (nodesLoading === job) { model.setRouteNodes(route, null); model.setRouteWorld(null); setRouteLegend(); }
    addLocalAlert('nodes', 'warning', `Route nodes unavailable: ${e.message}`, 10000);
  } finally {
    if (nodesLoading === job) nodesLoading = null;
  }
}

// ---------------------------------------------------------------- panels
const mapView = new MapView($('map'), model, {
  follow: () => $('follow').checked,
  setFollow: (v) => { $('follow').checked = v; },
  showLidar: () => $('show-lidar').checked,
  showObjects: () => $('show-objects').checked,
});
let charts = null;

function buildCards() {
  $('nav-cards').innerHTML = NAVIGATORS.map((n) => `
    <article class="card" data-testid="nav-card-${n}" data-nav="${n}" data-eligible="" data-winner="false" aria-label="${NAVIGATOR_LABELS[n]} navigator">
      <h4><span>${NAVIGATOR_LABELS[n]}</span><span class="drive">DRIVING</span><span class="prio" data-testid="nav-priority-${n}">—</span></h4>
      <div class="elig" data-testid="nav-eligible-${n}">—</div>
      <ul class="ev"></ul>
    </article>`).join('');
}


function renderNavigators(s) {
  const ev = (s && s.evidence) || {};
  const ages = ev.ages_s || {};
  $('winner').textContent = s && s.winner ? NAVIGATOR_LABELS[s.winner] || s.winner : 'none';
  $('winner').dataset.value = (s && s.winner) || '';
  // The server's count (nav/run_counts.h: changes of the driving navigator, the demo's rule) while
  // a live state carries it; the model's own count of the states seen only for a stored run.
  const st = s && s.stats;
  $('switches').textContent = String(st && isNum(st.switches) && s.run ? st.switches : model.winnerChanges);
  const wn = s && s.winner && (s.navigators || []).find((x) => x.name === s.winner);
  const method = s && ((s.run && s.run.method) || s.method);
  const why = method === 'dcs' ? 'highest eligible priority' : method === 'dcs_hysteresis' ? 'arbiter with dwell time'
    : method === 'dcs_recovery' ? recoveryWhy(s)
      : `method ${method}`;
  $('winner-why').textContent = wn ? `(${why}, p=${fmt(wn.priority, 0)})` : s && s.stop && s.stop !== 'none' ? `(stopped: ${s.stop})` : '';
  $('nav-t').textContent = s ? fmt(s.t_s, 1) : '—';
  for (const name of NAVIGATORS) {
    const card = document.querySelector(`[data-nav="${name}"]`);
    const n = s && (s.navigators || []).find((x) => x.name === name);
    if (!n) { card.dataset.eligible = ''; card.dataset.winner = 'false'; continue; }
    card.dataset.eligible = n.eligible === null || n.eligible === undefined ? 'unknown' : String(!!n.eligible);
    // DRIVING only while the robot moves on the route: the arbiter still names a winner while
    // e-stopped, paused or at an obstacle, but nobody drives then.
    card.dataset.winner = String(s.winner === name && !NOT_DRIVING.has(s.mission));
    card.dataset.priority = String(n.priority);
    card.querySelector('.prio').textContent = isNum(n.priority) ? `p=${n.priority.toFixed(0)}` : '—';
    const r = reasonText(n);
    card.querySelector('.elig').textContent = n.eligible ? `✓ eligible (α=${fmt(n.alpha, 0)})` : n.eligible == null ? 'eligibility not recorded in the stored samples' : `✗ ${r.short}${r.evidence ? ': ' + r.evidence : ''}`;
    const lines = [];
    const lidarTh = isNum(ev.lidar_threshold_m) ? ev.lidar_threshold_m : 1.0;
    const pmTh = isNum(ev.pm_threshold) ? ev.pm_threshold : 0.998;
    // An absent value is shown as absent (neutral), never as passing its threshold.
    if (USES[name].includes('lidar')) {
      for (const [k, v] of [['dgl', ev.dgl_m], ['dgr', ev.dgr_m]]) {
        if (!isNum(v)) { lines.push(`<li class="absent">|${k}| absent (threshold ${lidarTh.toFixed(1)} m)</li>`); continue; }
        const bad = v > lidarTh;
        lines.push(`<li class="${bad ? 'bad' : 'ok'}">|${k}| ${v.toFixed(2)} m ${bad ? '>' : '≤'} ${lidarTh.toFixed(1)} m</li>`);
      }
    }
    if (USES[name].includes('magnetometer')) {
      if (!isNum(ev.pm)) lines.push(`<li class="absent">pm absent (threshold ${pmTh.toFixed(3)})</li>`);
      else {
        const bad = ev.pm < pmTh;
        lines.push(`<li class="${bad ? 'bad' : 'ok'}">pm ${fmt(ev.pm, 4)} ${bad ? '<' : '≥'} ${pmTh.toFixed(3)}</li>`);
      }
    }
    const ageText = USES[name].map((k) => `${k} ${isNum(ages[k]) ? (ages[k] * 1000).toFixed(0) + ' ms' : '—'}`).join(', ');
    lines.push(`<li>age: ${ageText}</li>`);
    const iTerm = isNum(n.integral_correction_rad) && n.integral_correction_rad !== 0
      ? `, integral ${(n.integral_correction_rad * 180 / Math.PI).toFixed(2)}°` : '';
    lines.push(`<li>ω ${fmt(n.omega_radps, 3)} rad/s${isNum(n.lateral_offset_m) ? `, offset ${n.lateral_offset_m.toFixed(2)} m` : ''}${iTerm}</li>`);
    card.querySelector('.ev').innerHTML = lines.join('');
  }
  $('evidence').textContent = s ? `bz_t ${fmt(ev.bz_t_gauss, 4)} G, bz_n ${fmt(ev.bz_n_gauss, 4)} G · gl_t ${fmt(ev.gl_t_m)} / gl_n ${fmt(ev.gl_n_m)} m${edgeNote(ev.gl_gain)} · gr_t ${fmt(ev.gr_t_m)} / gr_n ${fmt(ev.gr_n_m)} m${edgeNote(ev.gr_gain)} · LIDAR ${ev.lidar_reliable ? 'reliable' : 'unreliable'}, magnetometer ${ev.magnetometer_reliable ? 'reliable' : 'unreliable'}` : '';
}

// The page-wide banner and the tab title while e-stopped, with the reason of the active e-stop
// event (who stopped it; "latched before the restart" after a restart).
const NOT_DRIVING = new Set(['estopped', 'paused', 'obstacle_stop', 'idle', 'done', 'failed', 'teaching']);

function renderEstopBanner(estopped) {
  const banner = $('estop-banner');
  if (banner.hidden === !estopped && !estopped) return;
  if (estopped && banner.hidden) performance.mark('magnav:estop-banner');
  banner.hidden = !estopped;
  const e = model.events.get('estop');
  $('estop-reason').textContent = estopped && e && e.active !== false && e.text ? `— ${e.text}` : '';
  const title = estopped ? 'E-STOPPED · MagNav' : 'MagNav dashboard';
  if (document.title !== title) document.title = title;
}

// Real robot (serve --robot): one row per device (connected, rate, age, clock offset, last
// error); hidden for the simulator and recordings, which have no devices.
function renderDevices(s) {
  const box = $('devices');
  const list = s && Array.isArray(s.devices) ? s.devices : [];
  box.hidden = list.length === 0;
  if (!list.length) return;
  const body = $('devices-body');
  while (body.rows.length > list.length) body.deleteRow(-1);
  while (body.rows.length < list.length) {
    const row = body.insertRow();
    for (let i = 0; i < 6; ++i) row.insertCell();
  }
  list.forEach((d, i) => {
    const c = body.rows[i].cells;
    const state = !d.connected ? 'disconnected' : d.stale ? 'stale' : 'ok';
    body.rows[i].dataset.state = state;
    body.rows[i].title = d.fault || d.identity || '';
    c[0].textContent = `${d.name} ${d.url}`;
    c[1].textContent = state;
    c[2].textContent = isNum(d.rate_hz) ? `${d.rate_hz.toFixed(0)} Hz` : '—';
    c[3].textContent = isNum(d.age_s) ? `${(d.age_s * 1000).toFixed(0)} ms` : '—';
    c[4].textContent = isNum(d.clock_offset_s) ? `${d.clock_offset_s.toFixed(4)} s` : '—';
    c[5].textContent = d.last_error || '';
  });
}

function renderStatus(s) {
  renderDevices(s);
  const m = $('mission');
  const mission = s ? s.mission : 'unknown';
  m.dataset.state = mission;
  m.textContent = MISSION_LABELS[mission] || mission;
  $('estop').classList.toggle('engaged', mission === 'estopped');
  // Release only while e-stopped (a deliberate act; the box is clutter otherwise).
  $('release').parentElement.hidden = mission !== 'estopped';
  renderEstopBanner(mission === 'estopped');
  const r = s && s.route;
  $('st-route').textContent = r ? `${r.name} v${r.version}` : '—';
  const shown = s && s.run ? s.run.method : s && s.method ? s.method : null;
  const info = methodInfo(shown, shown === defaultMethod);
  $('st-method').textContent = shown === null ? '—' : s.run ? info.label : `${info.label} (no run)`;
  $('st-method').title = shown === null ? '' : `${shown}: ${info.adds}`;
  $('st-method').dataset.value = shown || '';
  const loc = (s && s.localization) || {};
  renderTeachDriver(s);
  if (s && s.mission === 'teaching' && s.teach) $('st-d').textContent = `teach ${fmt(s.teach.travel_m, 1)} m, ${s.teach.nodes} nodes`;
  else $('st-d').textContent = s && s.run ? `${fmt(loc.d_m, 1)} / ${r ? fmt(r.length_m, 1) : '—'} m` : '—';
  const v = s && s.command ? s.command.v_mps : null;
  $('st-speed').textContent = isNum(v) ? `${v.toFixed(2)} m/s` : '—';
  $('st-speed').dataset.value = isNum(v) ? String(v) : '';
  $('st-laterr').textContent = s && s.truth ? fmt(s.truth.lateral_error_m, 2, 'm') : 'n/a';
  const along = s && s.truth ? s.truth.along_m : null;
  $('st-alongerr').textContent = s && s.run && isNum(along) && isNum(loc.d_m) ? fmt(loc.d_m - along, 2, 'm') : 'n/a';
  $('st-sim').textContent = s && s.driver && s.driver !== 'sim' ? s.driver : `${s && s.scenario ? s.scenario + ' ' : ''}${simText}`;
  $('st-stop').textContent = !s ? '—' : s.mission === 'estopped' ? 'e-stop'
    : s.stop && s.stop !== 'none' ? s.stop + (s.detail ? ` (${s.detail})` : '') : 'none';
  renderProgress(s);
}

// The bar under the status line: along the route with elapsed time and ETA; at an obstacle the
// wait, which turns red once it passes server.obstacle_stall_alert_seconds.
function renderProgress(s) {
  const box = $('progress');
  const p = model.source === 'live' || replay ? runProgress(s, serverConfig && serverConfig.speed) : null;
  box.hidden = !p;
  if (!p) return;
  box.querySelector('.fill').style.width = `${(p.fraction * 100).toFixed(1)}%`;
  box.dataset.fraction = p.fraction.toFixed(3);
  const ob = obstacleText(obstacleTimer.update(s), serverConfig && serverConfig.stallS);
  box.dataset.escalated = String(!!(ob && ob.escalated));
  $('progress-text').textContent = `${(p.fraction * 100).toFixed(0)} % · ${fmt(p.d_m, 0)} of ${fmt(p.length_m, 0)} m · elapsed ${clockText(p.elapsed_s)} · ETA ${p.eta_s === null ? '—' : clockText(p.eta_s)}${ob ? ' · ' + ob.text : ''}`;
}

function showSummary(runId) {
  const run = runs.find((r) => r.id === runId);
  if (!run) return;
  const route = routes.find((x) => x.id === run.route_id);
  $('run-summary-body').innerHTML = summaryHtml(run, route && route.name);
  $('run-summary').hidden = false;
}
$('run-summary-close').addEventListener('click', () => { $('run-summary').hidden = true; });

function renderConnection(st) {
  const el = $('st-conn');
  const dot = $('conn-dot');
  const now = performance.now();
  let state = st.state;
  let text;
  if (state === 'live') {
    const age = st.lastMsgMs ? now - st.lastMsgMs : null;
    if (age !== null && age > 2000) state = 'stale';
    const lag = isNum(st.lagMs) && age !== null ? st.lagMs + age : age;
    text = `${state === 'stale' ? 'stale' : 'live'} · ${st.rateHz.toFixed(0)} Hz · lag ${lag === null ? '—' : lag.toFixed(0) + ' ms'}${isNum(st.rttMs) ? ` · rtt ${st.rttMs.toFixed(0)} ms` : ''}`;
  } else if (state === 'offline') {
    const inS = st.retryAtMs ? Math.max(0, (st.retryAtMs - now) / 1000) : 0;
    text = `disconnected — reconnecting in ${inS.toFixed(0)} s (attempt ${st.attempt})`;
  } else {
    text = state === 'reconnecting' ? 'reconnecting…' : 'connecting…';
  }
  // Link lost or stale: every live value is greyed and stamped with its age; motion controls
  // are disabled until fresh states arrive again.
  const up = state === 'live';
  document.body.dataset.link = state;
  const ageS = st.lastMsgMs ? (now - st.lastMsgMs) / 1000 : null;
  $('stale-age').hidden = up;
  $('stale-age').textContent = up ? '' : ageS === null ? 'no live values yet' : `values ${ageS.toFixed(0)} s old`;
  if (up !== linkUp) { linkUp = up; updateControls(); }
  el.textContent = text;
  el.dataset.state = state;
  el.parentElement.dataset.state = state;
  dot.className = state === 'live' ? 'live' : state === 'stale' ? 'stale' : 'offline';
  if (state === 'offline' || state === 'reconnecting') {
    addLocalAlert('connection', 'error', st.everConnected ? `Connection to the server lost (${st.closedReason || 'network'}); reconnecting automatically.` : 'Cannot reach the server; retrying.');
  } else if (state === 'live' && localAlerts.has('connection')) {
    localAlerts.delete('connection');
    addLocalAlert('reconnected', 'info', 'Reconnected to the server.', 8000);
  }
}

const SEV_RANK = { critical: 0, error: 1, warning: 2, info: 3 };
function addLocalAlert(id, severity, text, ttlMs = 0) {
  const prev = localAlerts.get(id);
  if (prev && prev.text === text && prev.severity === severity) return;
  localAlerts.set(id, { id, severity, text, t: new Date(), expires: ttlMs ? performance.now() + ttlMs : 0, local: true });
  alertsDirty = true;
}
let alertsDirty = true;
model.on((what) => { if (what === 'events') alertsDirty = true; });

function renderAlerts() {
  const now = performance.now();
  for (const [id, a] of localAlerts) if (a.expires && a.expires < now) { localAlerts.delete(id); alertsDirty = true; }
  if (!alertsDirty) return;
  alertsDirty = false;
  const all = [...model.events.values(), ...localAlerts.values()];
  all.sort((a, b) => (SEV_RANK[a.severity] ?? 4) - (SEV_RANK[b.severity] ?? 4));
  $('alerts').innerHTML = all.length ? all.map((a) => `
    <li data-testid="alert" data-severity="${escapeHtml(a.severity || 'info')}" data-id="${escapeHtml(a.id)}">
      <span class="sev">${escapeHtml(a.severity || 'info')}</span>
      <span class="txt">${escapeHtml(a.text || a.code || a.id)}${isNum(a.t_s) ? ` <span class="muted">t=${a.t_s.toFixed(1)} s</span>` : ''}</span>
      ${a.local ? `<button data-dismiss="${escapeHtml(a.id)}" aria-label="Dismiss alert">✕</button>` : ''}
    </li>`).join('') : '<li class="muted" data-severity="none">No active alerts.</li>';
  $('alert-count').textContent = all.length ? `${all.length} active` : '';
}
$('alerts').addEventListener('click', (e) => {
  const id = e.target.dataset && e.target.dataset.dismiss;
  if (id) { localAlerts.delete(id); alertsDirty = true; }
});

// ---------------------------------------------------------------- controls
// items: [value, label] or [value, label, why-disabled]; a disabled option says why in its title.
function fillSelect(sel, items, keep = true) {
  const prev = sel.value;
  sel.innerHTML = items.map(([v, label, off]) => (off
    ? `<option value="${escapeHtml(v)}" disabled title="${escapeHtml(off)}">${escapeHtml(label)} (unusable)</option>`
    : `<option value="${escapeHtml(v)}">${escapeHtml(label)}</option>`)).join('');
  if (keep && items.some(([v, , off]) => String(v) === prev && !off)) sel.value = prev;
}
fillSelect($('method'), METHODS);

async function refreshLists() {
  const tasks = [
    api.get('/api/v1/scenarios').then((list) => {
      const sel = (list || []).find((s) => s.selected);
      const current = (sel && sel.name) || (liveState && liveState.scenario);
      fillSelect($('scenario'), (list || []).map((s) => [s.name,
        s.description ? `${s.name} — ${s.description.slice(0, 60)}${s.description.length > 60 ? '…' : ''}` : s.name,
        s.usable === false ? (s.problem || 'not usable') : null]));
      if (current && !scenarioTouched) $('scenario').value = current;
    }),
    api.get('/api/v1/routes').then((list) => {
      routes = list || [];
      renderRouteOptions();
      if (!routes.some((r) => String(r.id) === $('route').value) && routes.length) $('route').value = String(routes[routes.length - 1].id);
      renderRouteMark();
      return refreshVersions();
    }),
    api.get('/api/v1/runs').then((list) => { runs = list || []; renderRuns(); }),
    api.get('/api/v1/config').then((c) => {
      const f = c && c.server && c.server.sim_speed_factor;
      simText = isNum(f) ? `x${f}` : '—';
      const control = c && c.nav && c.nav.control;
      serverConfig = { speed: control ? control.speed_mps : null, stallS: c && c.server ? c.server.obstacle_stall_alert_seconds : null };
      const dm = c && c.server && c.server.default_method;
      if (!methodPreselected && typeof dm === 'string' && METHODS.some(([v]) => v === dm)) {
        methodPreselected = true;  // once: later refreshes keep the operator's choice
        defaultMethod = dm;
        fillSelect($('method'), METHODS.map(([v, label]) => [v, v === dm ? `${label} (default)` : label]), false);
        $('method').value = dm;
      }
    }),
  ];
  // The world once per scenario: a mission change does not reload it nor re-fit the map.
  const scenarioNow = liveState ? liveState.scenario : null;
  if (!model.world || scenarioNow !== worldScenario) {
    tasks.push(api.get('/api/v1/world').then((w) => {
      if (!w) return;
      const changed = worldScenario !== null && worldScenario !== scenarioNow;
      worldScenario = scenarioNow;
      model.setWorld(normalizeWorld(w));
      mapView.refit(changed);
    }));
  }
  const results = await Promise.allSettled(tasks);
  const failed = results.filter((r) => r.status === 'rejected');
  if (failed.length) addLocalAlert('lists', 'warning', `Some lists could not be loaded: ${failed[0].reason.message}`, 10000);
  updateControls();
}

// A route was stored (teach ended by the pilot or by Stop teach): the route whose latest
// version is new is the one to repeat next, so it and that version are selected.
let routesBeforeTeach = null;  // Map(route id -> latest version) when the last teach started
async function selectStoredRoute() {
  const before = routesBeforeTeach || new Map(routes.map((r) => [r.id, r.latest_version]));
  routesBeforeTeach = null;
  await refreshLists();
  const stored = routes.find((r) => !before.has(r.id) || r.latest_version > before.get(r.id));
  if (!stored) return;
  $('route').value = String(stored.id);
  await refreshVersions();
  $('version').value = String(stored.latest_version);
  updateRouteExport();
  updateControls();
}

async function refreshVersions() {
  const id = $('route').value;
  if (!id) { fillSelect($('version'), []); return; }
  const list = await api.get(`/api/v1/routes/${id}/versions`);
  const items = (list || []).map((v) => [v.version, `v${v.version} (${v.node_count} nodes)`]);
  fillSelect($('version'), items, false);
  if (items.length) $('version').value = String(items[items.length - 1][0]);
}
$('route').addEventListener('change', () => { renderRouteMark(); refreshVersions().catch(() => {}).finally(updateRouteExport); });

// A route taught in another scenario than the loaded one (or in an unknown one) is marked in the
// list and beside it; a run of it is started only once the operator confirms.
function renderRouteOptions() {
  const loaded = liveState ? liveState.scenario : null;
  fillSelect($('route'), routes.map((r) => {
    const m = scenarioMark(r, loaded);
    return [r.id, `${m ? '⚠ ' : ''}${r.name} (#${r.id}, v${r.latest_version}, ${fmt(r.length_m, 0)} m${m ? `, ${m.short}` : ''})`];
  }));
  renderRouteMark();
}
function renderRouteMark() {
  const route = routes.find((r) => String(r.id) === $('route').value);
  const m = scenarioMark(route, liveState ? liveState.scenario : null);
  const el = $('route-scenario');
  el.hidden = !m;
  el.textContent = m ? `⚠ This route was ${m.long}: a run asks you to confirm.` : '';
  el.dataset.scenario = route && route.scenario ? route.scenario : '';
}
function renderTeachDriver(s) {
  const el = $('teach-driver');
  const teaching = !!(s && s.mission === 'teaching');
  el.hidden = !teaching;
  if (!teaching) { delete el.dataset.driver; return; }
  const t = teachDriverText(s.teach);
  if (el.textContent !== t.text) el.textContent = t.text;
  el.dataset.driver = t.kind;
}
$('version').addEventListener('change', () => updateRouteExport());

// ---------------------------------------------------------------- route files in and out
function updateRouteExport() {
  const id = $('route').value, v = $('version').value;
  const route = routes.find((r) => String(r.id) === id);
  for (const f of ['json', 'csv', 'geojson']) {
    const a = $(`route-export-${f}`);
    if (id && v) {
      a.href = `/api/v1/routes/${id}/versions/${v}/export?format=${f}`;
      a.download = `${(route ? route.name : 'route').replace(/[^A-Za-z0-9_-]/g, '_')}_v${v}.${f}`;
      a.removeAttribute('aria-disabled');
    } else {
      a.removeAttribute('href');
      a.setAttribute('aria-disabled', 'true');
    }
  }
}

// Import: the file's text as the body, its format from the name; the server's answer (new
// version, "unchanged, version N", or its problem detail) is shown beside the picker.
async function importRouteFile(file) {
  const out = $('route-import-result');
  const format = routeFormatOf(file.name);
  out.className = 'muted';
  if (!format) { out.textContent = `${file.name}: not a route file (.json, .csv or .geojson)`; out.className = 'bad'; return; }
  out.textContent = `importing ${file.name}…`;
  try {
    const headers = { 'Content-Type': ROUTE_CONTENT_TYPE[format] };
    if (auth.token) headers.Authorization = `Bearer ${auth.token}`;
    const res = await fetch(`/api/v1/routes/import?format=${format}`, { method: 'POST', headers, body: await file.text(), cache: 'no-store' });
    const body = await res.json().catch(() => ({}));
    if (!res.ok) {
      out.textContent = `${file.name}: ${res.status} ${body.detail || body.title || res.statusText}`;
      out.className = 'bad';
      if (res.status === 401 || res.status === 403) tokenRejected();
      return;
    }
    out.textContent = body.unchanged ? `${file.name}: ${body.message} of route #${body.route_id} (no new version)`
      : `${file.name}: route #${body.route_id} version ${body.version}, ${body.node_count} nodes, ${fmt(body.length_m, 1)} m`;
    out.className = 'ok';
    await refreshLists();
    $('route').value = String(body.route_id);
    await refreshVersions();
    $('version').value = String(body.version);
    updateRouteExport();
  } catch (e) {
    out.textContent = `${file.name}: ${e.message}`;
    out.className = 'bad';
  }
}
$('route-import').addEventListener('change', (e) => {
  const f = e.target.files && e.target.files[0];
  if (f) importRouteFile(f);
  e.target.value = '';
});
const drop = $('route-drop');
for (const ev of ['dragenter', 'dragover']) drop.addEventListener(ev, (e) => { e.preventDefault(); if (auth.operator) drop.classList.add('over'); });
for (const ev of ['dragleave', 'drop']) drop.addEventListener(ev, () => drop.classList.remove('over'));
drop.addEventListener('drop', (e) => {
  e.preventDefault();
  const f = e.dataTransfer && e.dataTransfer.files && e.dataTransfer.files[0];
  if (!f) return;
  if (!auth.operator) { $('route-import-result').textContent = 'import needs the operator token'; $('route-import-result').className = 'bad'; return; }
  importRouteFile(f);
});

async function act(label, fn) {
  try {
    const r = await fn();
    return r;
  } catch (e) {
    addLocalAlert(`act-${label}`, 'error', `${label} failed: ${e.message}`, 15000);
    if (e.status === 401 || e.status === 403) tokenRejected();
    return undefined;
  } finally {
    updateControls();
  }
}

function tokenRejected() {
  addLocalAlert('token', 'error', 'The server refused the operator token: controls locked again.', 20000);
  auth.set(null);
}

const currentRunId = () => liveState && liveState.run && liveState.run.id;

// E-STOP: over the open WebSocket (fastest); if that is not acknowledged, over REST. Anyone may
// stop the robot (viewers too: the server takes e-stops without the token); only an operator
// releases it.
async function estop() {
  const r = await live.request('estop', undefined, 1000);
  if (r.ok) return;
  try {
    await api.post('/api/v1/robot/estop');
  } catch (e) {
    // Not an ordinary error: a blocking dialog that stays until acknowledged.
    const why = e && e.message ? e.message : String(e);
    $('estop-failed-why').textContent = `WebSocket: ${r.text || 'no answer'}; REST: ${why}`;
    addLocalAlert('estop-failed', 'critical', `E-STOP could not be sent (${why}).`);
    const dlg = $('estop-failed');
    if (!dlg.open) { if (dlg.showModal) dlg.showModal(); else dlg.setAttribute('open', ''); }
  }
}
$('estop-failed-ok').addEventListener('click', () => { $('estop-failed').close(); });

$('estop').addEventListener('click', estop);
$('release').addEventListener('click', () => act('Release', () => api.post('/api/v1/robot/release', { to: $('release-to').value })));
$('start').addEventListener('click', () => act('Start', async () => {
  const body = { route_id: Number($('route').value), method: $('method').value };
  if ($('speed').value) body.speed_mps = Number($('speed').value);
  if ($('version').value) body.version = Number($('version').value);
  // A controlled comparison: the same seed and day give the same world (the seed is recorded).
  if ($('seed').value !== '') body.seed = Number($('seed').value);
  if ($('day').value !== '') body.day = Number($('day').value);
  const route = routes.find((r) => r.id === body.route_id);
  const question = otherScenarioQuestion(route, liveState ? liveState.scenario : null);
  if (question) {
    if (!window.confirm(question)) return undefined;
    body.confirm_other_scenario = true;
  }
  try {
    return await api.post('/api/v1/runs', body);
  } catch (e) {
    // The list was older than the server's answer (another scenario loaded meanwhile): ask now.
    if (e.status !== 409 || body.confirm_other_scenario || !/confirm_other_scenario/.test(e.message)) throw e;
    if (!window.confirm(`${e.message}\n\nRun it anyway?`)) return undefined;
    body.confirm_other_scenario = true;
    return api.post('/api/v1/runs', body);
  }
}));
$('pause').addEventListener('click', () => act('Pause', () => api.post(`/api/v1/runs/${currentRunId()}/pause`)));
$('resume').addEventListener('click', () => act('Resume', () => api.post(`/api/v1/runs/${currentRunId()}/resume`)));
$('stop').addEventListener('click', () => act('Stop', () => (currentRunId() ? api.post(`/api/v1/runs/${currentRunId()}/stop`) : Promise.resolve(live.command('stop')))));
$('teach-start').addEventListener('click', () => act('Teach start', () => api.post('/api/v1/teach/start', { name: $('teach-name').value || 'route' })));
$('teach-stop').addEventListener('click', () => act('Teach stop', async () => {
  const r = await api.post('/api/v1/teach/stop');
  if (r && r.route_id) addLocalAlert('taught', 'info', `Stored route #${r.route_id} version ${r.version}.`, 10000);
  await refreshLists();
  // The route just taught is the one to repeat next: select it and its new version.
  if (r && r.route_id && routes.some((x) => x.id === r.route_id)) {
    $('route').value = String(r.route_id);
    await refreshVersions();
    if (r.version) $('version').value = String(r.version);
    updateRouteExport();
  }
  return r;
}));
$('scenario').addEventListener('change', () => { scenarioTouched = true; });
$('scenario-select').addEventListener('click', () => act('Scenario', async () => {
  await api.post('/api/v1/scenarios/select', { name: $('scenario').value });
  scenarioTouched = false;
  worldScenario = null;  // the next refresh loads the new world and re-fits
  model.resetRun();
  mapView.refit(true);
  refreshLists();
}));

function updateControls() {
  const op = auth.operator && !replay;
  const move = op && linkUp;  // nothing that moves the robot while the page cannot see it
  const mission = liveState ? liveState.mission : null;
  const idleLike = ['idle', 'done', 'failed'].includes(mission);
  const running = ['repeating', 'obstacle_stop'].includes(mission);
  const en = {
    'scenario-select': op && idleLike && !!$('scenario').value,
    start: move && idleLike && !!$('route').value,
    pause: op && running,
    resume: move && mission === 'paused',
    stop: op && (running || mission === 'paused'),
    'teach-start': move && idleLike,
    'teach-stop': op && mission === 'teaching',
  };
  for (const [id, on] of Object.entries(en)) $(id).disabled = !on;
  document.querySelectorAll('[data-teleop]').forEach((b) => { b.disabled = !(move && mission === 'teaching'); });
  for (const id of ['scenario', 'route', 'version', 'method', 'speed', 'seed', 'day', 'teach-name', 'route-import']) $(id).disabled = !op;
  $('route-drop').classList.toggle('disabled', !op);
  document.querySelectorAll('[data-delete]').forEach((b) => { b.disabled = !op || Number(b.dataset.delete) === currentRunId(); });
  updateRouteExport();
  $('estop').disabled = false;
  $('release').disabled = !(move && mission === 'estopped');
  $('release-to').disabled = !auth.operator;
  $('estop').setAttribute('aria-label', 'Emergency stop (Escape or Space)');
  $('controls-note').textContent = auth.operator ? (replay ? 'replaying: controls act on live only after "Back to live"' : 'operator')
    : tokenRequired ? 'read-only: enter the operator token' : 'read-only: this server has no token, Unlock with an empty field';
  const role = $('role');
  role.textContent = auth.operator ? 'Operator' : 'Viewer (read-only)';
  role.classList.toggle('operator', auth.operator);
  $('token').hidden = auth.operator;
  $('unlock').hidden = auth.operator;
  $('lock').hidden = !auth.operator;
}

$('unlock-form').addEventListener('submit', (e) => {
  e.preventDefault();
  auth.set($('token').value);
  $('token').value = '';
  live.rehello();
  updateControls();
});
$('lock').addEventListener('click', () => { auth.set(null); updateControls(); });
auth.on(() => updateControls());

// Teleop: hold buttons or keys while teaching; sent at 10 Hz (server deadman 0.5 s).
const TELEOP = { fwd: [0.5, 0], back: [-0.3, 0], left: [0, 0.5], right: [0, -0.5], stop: [0, 0] };
const held = new Set();
let teleopTimer = null;
function teleopSend() {
  let v = 0; let w = 0;
  for (const k of held) { v += TELEOP[k][0]; w += TELEOP[k][1]; }
  live.command('teleop', { v_mps: v, omega_radps: w });
}
function teleopPress(k) {
  if (!(auth.operator && linkUp && liveState && liveState.mission === 'teaching')) return;
  held.add(k);
  teleopSend();
  if (!teleopTimer) teleopTimer = setInterval(() => (held.size ? teleopSend() : teleopRelease()), 100);
}
function teleopRelease(k) {
  if (k) held.delete(k);
  if (held.size === 0 && teleopTimer) { clearInterval(teleopTimer); teleopTimer = null; live.command('teleop', { v_mps: 0, omega_radps: 0 }); }
}
document.querySelectorAll('[data-teleop]').forEach((b) => {
  const k = b.dataset.teleop;
  b.addEventListener('pointerdown', () => teleopPress(k));
  for (const ev of ['pointerup', 'pointerleave', 'pointercancel']) b.addEventListener(ev, () => teleopRelease(k));
});

const KEY_TELEOP = { ArrowUp: 'fwd', w: 'fwd', ArrowDown: 'back', s: 'back', ArrowLeft: 'left', a: 'left', ArrowRight: 'right', d: 'right' };
document.addEventListener('keydown', (e) => {
  const typing = e.target instanceof HTMLInputElement && e.target.type !== 'checkbox' && e.target.type !== 'range';
  if (e.key === 'Escape' || (e.key === ' ' && !typing && !(e.target instanceof HTMLSelectElement))) {
    e.preventDefault();
    estop();
    return;
  }
  if (typing || e.ctrlKey || e.metaKey || e.altKey) return;
  const k = KEY_TELEOP[e.key.length === 1 ? e.key.toLowerCase() : e.key];
  if (k && liveState && liveState.mission === 'teaching') { e.preventDefault(); if (!e.repeat) teleopPress(k); return; }
  if (e.key === 'f') $('follow').click();
  else if (e.key === 'l') $('show-lidar').click();
  else if (e.key === 'o') $('show-objects').click();
});
document.addEventListener('keyup', (e) => {
  const k = KEY_TELEOP[e.key.length === 1 ? e.key.toLowerCase() : e.key];
  if (k) teleopRelease(k);
});
window.addEventListener('blur', () => { held.clear(); teleopRelease(); });
// Space on a focused button would also click it: the E-STOP handler above already ran.
document.addEventListener('keyup', (e) => { if (e.key === ' ' && e.target instanceof HTMLButtonElement) e.preventDefault(); }, true);

$('fit').addEventListener('click', () => { $('follow').checked = false; mapView.refit(true); mapView.fit(); });
for (const id of ['follow', 'show-lidar', 'show-objects']) $(id).addEventListener('change', () => { mapView.dirty = true; });

// ---------------------------------------------------------------- runs and replay
function statOf(run, ...keys) {
  const s = run.stats || {};
  for (const k of keys) if (isNum(s[k])) return s[k];
  return null;
}
function driveShare(run) {
  const d = run.stats && run.stats.drive_share;
  if (!d) return '—';
  const v = NAVIGATORS.map((n) => d[n]);
  if (!v.some(isNum)) return '—';
  const scale = v.reduce((a, b) => a + (isNum(b) ? b : 0), 0) > 1.5 ? 1 : 100; // fractions or percent
  return v.map((x) => (isNum(x) ? (x * scale).toFixed(0) : '—')).join('/');
}
function completed(run) { return run.outcome === 'done' || run.outcome === 'completed' || (run.stats && run.stats.completed === true); }

const picked = new Set();     // run ids picked for Compare
function fillFilter(id, items, label) {
  const sel = $(id), prev = sel.value;
  sel.innerHTML = [`<option value="">${label}: all</option>`, ...items.map(([v, t]) => `<option value="${escapeHtml(v)}">${escapeHtml(t)}</option>`)].join('');
  if (items.some(([v]) => String(v) === prev)) sel.value = prev;
}
function renderRuns() {
  const routeName = (id) => { const x = routes.find((r) => r.id === id); return x ? x.name : `#${id}`; };
  const uniq = (xs) => [...new Set(xs)];
  fillFilter('filter-route', uniq(runs.map((r) => r.route_id)).sort((a, b) => a - b).map((id) => [id, routeName(id)]), 'route');
  fillFilter('filter-method', uniq(runs.map((r) => r.method)).sort().map((m) => [m, m]), 'method');
  fillFilter('filter-outcome', uniq(runs.map((r) => r.outcome)).sort().map((o) => [o, o]), 'outcome');
  const shown = filterRuns(runs, { route: $('filter-route').value, method: $('filter-method').value, outcome: $('filter-outcome').value });
  for (const id of [...picked]) if (!runs.some((r) => r.id === id)) picked.delete(id);
  $('runs-count').textContent = `${shown.length} of ${runs.length} runs`;
  const op = auth.operator && !replay;
  const dl = (id, path, fmtName, name) => `<a class="btn" href="/api/v1/runs/${id}${path}" download="${name}" data-testid="dl-${fmtName}-${id}">${fmtName.replace(/-/g, ' ')}</a>`;
  const sorted = [...shown].sort((a, b) => b.id - a.id);
  $('runs').innerHTML = sorted.length ? sorted.map((r) => `<tr data-run="${r.id}" class="${replay && replay.run.id === r.id ? 'selected' : ''}">
      <td><input type="checkbox" data-pick="${r.id}" data-testid="pick-${r.id}" aria-label="Compare run ${r.id}" ${picked.has(r.id) ? 'checked' : ''}></td>
      <td>${r.id}</td><td>${escapeHtml(routeName(r.route_id))} v${escapeHtml(r.version ?? '')}</td>
      <td>${escapeHtml(r.method || '')}</td><td>${escapeHtml(r.scenario || '')}${r.seed !== undefined && r.seed !== null ? ` (seed <button class="linkish" data-seed="${escapeHtml(r.seed)}" title="Use this seed for the next run" data-testid="use-seed-${r.id}">${escapeHtml(r.seed)}</button>)` : ''}</td>
      <td class="num" data-testid="day-${r.id}">${r.day === null || r.day === undefined ? '—' : escapeHtml(r.day)}</td>
      <td title="${escapeHtml(r.started || '')}" data-testid="started-${r.id}">${escapeHtml(localTime(r.started))}</td><td class="num" data-testid="duration-${r.id}">${durationText(runDurationS(r))}</td>
      <td>${escapeHtml(r.outcome || (r.ended ? '' : 'running'))}</td>
      <td class="num">${meanStd(statOf(r, 'mean_abs_lateral_error_m', 'lateral_error_mean_m'), statOf(r, 'std_lateral_error_m', 'std_abs_lateral_error_m', 'lateral_error_std_m'))}</td>
      <td class="num">${fmt(statOf(r, 'max_abs_lateral_error_m'), 3)}</td>
      <td class="num">${fmt(statOf(r, 'distance_m'), 1)}</td><td class="num">${fmt(statOf(r, 'switches'), 0)}</td>
      <td class="num">${fmt(statOf(r, 'obstacle_stops'), 0)}</td><td class="num">${driveShare(r)}</td>
      <td>${dl(r.id, '/samples?format=csv', 'samples-csv', `run${r.id}_samples.csv`)} ${dl(r.id, '/samples?format=json', 'samples-json', `run${r.id}_samples.json`)}
        ${dl(r.id, '/transitions?format=csv', 'transitions-csv', `run${r.id}_transitions.csv`)} ${dl(r.id, '/transitions?format=json', 'transitions-json', `run${r.id}_transitions.json`)}
        ${dl(r.id, '', 'summary-json', `run${r.id}_summary.json`)} ${runFileDownloads(r).map(([p, f, n]) => dl(r.id, p, f, n)).join(' ')}${r.scan_recording?.state === 'writing' ? ' <span class="muted" data-testid="scans-writing-' + r.id + '">scans: recording…</span>' : ''}</td>
      <td><button data-replay="${r.id}" data-testid="replay-run-${r.id}" aria-label="Replay run ${r.id}">Replay</button></td>
      <td><button data-delete="${r.id}" data-testid="delete-run-${r.id}" aria-label="Delete run ${r.id}" ${op && r.id !== currentRunId() ? '' : 'disabled'}>Delete</button></td></tr>`).join('')
    : `<tr><td colspan="18" class="muted">${runs.length ? 'No run matches the filters.' : 'No stored runs yet.'}</td></tr>`;
  $('compare-note').textContent = picked.size ? `${picked.size} picked` : 'pick runs with the cmp boxes';
  // Table 2: per method, the mean (std) over runs of each run's mean lateral error.
  const byMethod = new Map();
  for (const r of runs) {
    if (!byMethod.has(r.method)) byMethod.set(r.method, []);
    byMethod.get(r.method).push(r);
  }
  $('table2').innerHTML = [...byMethod.entries()].map(([m, rs]) => {
    const s = summarize(rs.map((r) => statOf(r, 'mean_abs_lateral_error_m', 'lateral_error_mean_m')));
    return `<tr><td>${escapeHtml(m)}</td><td class="num">${rs.length}</td><td class="num">${rs.filter(completed).length}/${rs.length}</td><td class="num">${meanStd(s.mean, s.std)}</td></tr>`;
  }).join('') || '<tr><td colspan="4" class="muted">—</td></tr>';
}
for (const id of ['filter-route', 'filter-method', 'filter-outcome']) $(id).addEventListener('change', () => renderRuns());
$('runs').addEventListener('change', (e) => {
  const id = e.target.dataset && e.target.dataset.pick;
  if (!id) return;
  if (e.target.checked) picked.add(Number(id)); else picked.delete(Number(id));
  $('compare-note').textContent = picked.size ? `${picked.size} picked` : 'pick runs with the cmp boxes';
});
$('runs').addEventListener('click', (e) => {
  const d = e.target.dataset || {};
  if (d.replay) startReplay(Number(d.replay));
  if (d.seed !== undefined) { $('seed').value = d.seed; }
  if (d.delete) {
    const id = Number(d.delete);
    if (!window.confirm(`Delete run ${id} with its samples and transitions? This cannot be undone.`)) return;
    act('Delete run', async () => {
      await api.request('DELETE', `/api/v1/runs/${id}`);
      picked.delete(id);
      addLocalAlert(`deleted-${id}`, 'info', `Run ${id} deleted.`, 8000);
      await refreshLists();
    });
  }
});

// Compare: Table 2 over the picked runs from their stored samples, their true paths over the
// world (Fig. 7) and the winner along d per run, one above the other (Fig. 8).
let compared = null;  // {runs, samples: Map}
$('compare').addEventListener('click', async () => {
  const chosen = runs.filter((r) => picked.has(r.id)).sort((a, b) => a.id - b.id);
  if (!chosen.length) { $('compare-note').textContent = 'pick at least one run'; return; }
  $('compare-note').textContent = `loading ${chosen.length} runs…`;
  try {
    const samples = new Map();
    await Promise.all(chosen.map(async (r) => { samples.set(r.id, (await api.get(`/api/v1/runs/${r.id}/samples?format=json`)) || []); }));
    compared = { runs: chosen, samples };
    renderCompare();
    $('compare-note').textContent = `${chosen.length} runs compared; ${controlNote(chosen)}`;
  } catch (e) {
    $('compare-note').textContent = `Compare failed: ${e.message}`;
  }
});
function renderCompare() {
  if (!compared) return;
  const rows = compareTable(compared.runs, compared.samples);
  $('compare-table').innerHTML = rows.map((r) => `<tr data-method="${escapeHtml(r.method)}">
    <td>${escapeHtml(r.method)}</td><td class="num">${r.completed.length ? r.completed.map((id) => `#${id}`).join(' ') : '—'}</td>
    <td class="num">${r.samples}</td><td class="num" data-testid="cmp-${escapeHtml(r.method)}">${meanStd(r.mean, r.std)}</td>
    <td class="num">${r.paper ? meanStd(r.paper.mean, r.paper.std) : '—'}</td>
    <td>${r.others.map((o) => `#${o.id} ${escapeHtml(o.outcome)}`).join(', ') || '—'}</td></tr>`).join('');
  $('compare-legend').innerHTML = compared.runs.map((r, i) => {
    const st = overlayStyle(i);
    return `<span><i style="background:${st.color}${st.dash.length ? ';background-image:repeating-linear-gradient(90deg,transparent 0 3px,var(--panel) 3px 5px)' : ''}"></i><span data-testid="compare-run-${r.id}">#${r.id} ${escapeHtml(r.method)} (${escapeHtml(r.outcome)}, day ${r.day === null || r.day === undefined ? '—' : escapeHtml(r.day)}, seed ${escapeHtml(r.seed ?? '—')})</span></span>`;
  }).join('');
  drawCompareMap();
  $('compare-timelines').innerHTML = compared.runs.map((r) => `<div class="timeline"><span class="lbl">#${r.id} ${escapeHtml(r.method)}</span><canvas data-timeline="${r.id}" width="600" height="18" aria-label="Winner along d, run ${r.id}"></canvas></div>`).join('')
    + `<div class="legend">${NAVIGATORS.map((n) => `<span><i style="background:${NAVIGATOR_COLORS[n]}"></i>${escapeHtml(NAVIGATOR_LABELS[n])}</span>`).join('')}<span>(winner along d, common scale)</span></div>`;
  const maxD = Math.max(1, ...compared.runs.flatMap((r) => (compared.samples.get(r.id) || []).map((s) => s.d_m).filter(isNum)));
  document.querySelectorAll('[data-timeline]').forEach((cv) => {
    const ctx = cv.getContext('2d');
    const rows = compared.samples.get(Number(cv.dataset.timeline)) || [];
    ctx.clearRect(0, 0, cv.width, cv.height);
    for (let i = 0; i < rows.length; i++) {
      const s = rows[i], next = rows[i + 1];
      if (!s.winner || !isNum(s.d_m)) continue;
      const x0 = (s.d_m / maxD) * cv.width, x1 = next && isNum(next.d_m) ? (next.d_m / maxD) * cv.width : x0 + 1;
      ctx.fillStyle = NAVIGATOR_COLORS[s.winner] || '#888';
      ctx.fillRect(x0, 0, Math.max(1, x1 - x0), cv.height);
    }
  });
}
function drawCompareMap() {
  const cv = $('compare-map');
  const ctx = cv.getContext('2d');
  const css = getComputedStyle(document.documentElement);
  ctx.fillStyle = css.getPropertyValue('--map-bg') || '#f7f7f2';
  ctx.fillRect(0, 0, cv.width, cv.height);
  const paths = compared.runs.map((r) => (compared.samples.get(r.id) || []).filter((s) => isNum(s.truth_x_m) && isNum(s.truth_y_m)).map((s) => [s.truth_x_m, s.truth_y_m]));
  const pts = paths.flat();
  if (!pts.length) { ctx.fillStyle = css.getPropertyValue('--muted'); ctx.fillText('no true paths stored (not a simulation)', 10, 20); return; }
  let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const [x, y] of pts) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
  const pad = 5, k = Math.min(cv.width / (x1 - x0 + 2 * pad), cv.height / (y1 - y0 + 2 * pad));
  const sx = (x) => (x - x0 + pad) * k, sy = (y) => cv.height - (y - y0 + pad) * k;
  const line = (p) => { ctx.beginPath(); p.forEach(([x, y], i) => (i ? ctx.lineTo(sx(x), sy(y)) : ctx.moveTo(sx(x), sy(y)))); ctx.stroke(); };
  const w = model.world;
  if (w) {
    ctx.strokeStyle = css.getPropertyValue('--muted') || '#888';
    ctx.lineWidth = 1;
    ctx.setLineDash([]);
    for (const p of w.polylines) line(p);
    ctx.setLineDash([4, 4]);
    if (w.desired_path.length) line(w.desired_path);
  }
  ctx.lineWidth = 2;
  paths.forEach((p, i) => { const st = overlayStyle(i); ctx.strokeStyle = st.color; ctx.setLineDash(st.dash); line(p); });
  ctx.setLineDash([]);
  ctx.fillStyle = css.getPropertyValue('--muted');
  ctx.fillText(`${(cv.width / k).toFixed(0)} m across`, 6, cv.height - 6);
}
$('runs-refresh').addEventListener('click', () => refreshLists());

async function startReplay(id) {
  const run = runs.find((r) => r.id === id) || { id };
  try {
    const [samples, transitions] = await Promise.all([
      api.get(`/api/v1/runs/${id}/samples?format=json`),
      api.get(`/api/v1/runs/${id}/transitions?format=json`).catch(() => []),
    ]);
    const rows = Array.isArray(samples) ? samples : (samples && (samples.samples || samples.rows)) || [];
    if (!rows.length) { addLocalAlert('replay', 'warning', `Run ${id} has no stored samples.`, 8000); return; }
    const route = routes.find((r) => r.id === run.route_id);
    replay = { run, states: rows.map((s) => sampleToState(s, run)), transitions: transitions || [], i: 0, playing: false, lastTick: 0 };
    for (const st of replay.states) if (!st.route && route) st.route = { id: route.id, name: route.name, version: run.version, length_m: route.length_m };
    model.source = 'replay';
    model.resetRun();
    if (replay.states[0].route) await ensureRoute(replay.states[0].route);
    $('replay-bar').hidden = false;
    $('replay-title').textContent = `REPLAY of run ${id} (${run.method || ''}) — live view paused`;
    $('replay-pos').max = String(replay.states.length - 1);
    $('transitions').innerHTML = replay.transitions.map((t, k) => `<tr data-tr="${k}"><td class="num">${fmt(t.t_s, 1)}</td><td class="num">${fmt(t.d_m, 1)}</td><td>${escapeHtml(t.from ?? '')}</td><td>${escapeHtml(t.to ?? '')}</td><td>${escapeHtml(t.reason ?? '')}</td></tr>`).join('') || '<tr><td colspan="5" class="muted">none</td></tr>';
    seekReplay(0);
    renderRuns();
    updateControls();
  } catch (e) {
    addLocalAlert('replay', 'error', `Replay of run ${id} failed: ${e.message}`, 10000);
  }
}

function seekReplay(i, setClock = true) {
  if (!replay) return;
  i = Math.max(0, Math.min(replay.states.length - 1, i));
  if (setClock) replay.clock = replay.states[i].t_s || 0;
  if (i < replay.i || i === 0) { model.resetRun(); model.resetProfile(); replay.applied = -1; }
  for (let k = (replay.applied ?? -1) + 1; k <= i; k++) model.applyState(replay.states[k]);
  replay.applied = i;
  replay.i = i;
  $('replay-pos').value = String(i);
  const s = replay.states[i];
  const t0 = replay.states[0].t_s || 0;
  const t1 = replay.states[replay.states.length - 1].t_s || 0;
  $('replay-time').textContent = `${fmt((s.t_s || 0) - t0, 1)} / ${fmt(t1 - t0, 1)} s`;
}
$('replay-pos').addEventListener('input', () => seekReplay(Number($('replay-pos').value)));
$('replay-play').addEventListener('click', () => {
  if (!replay) return;
  replay.playing = !replay.playing;
  replay.lastTick = performance.now();
  if (replay.playing && replay.i >= replay.states.length - 1) seekReplay(0);
  $('replay-play').textContent = replay.playing ? 'Pause' : 'Play';
});
$('transitions').addEventListener('click', (e) => {
  const tr = e.target.closest('tr[data-tr]');
  if (!tr || !replay) return;
  const t = replay.transitions[Number(tr.dataset.tr)];
  const k = replay.states.findIndex((s) => isNum(s.t_s) && s.t_s >= t.t_s);
  if (k >= 0) seekReplay(k);
});
function tickReplay(now) {
  if (!replay || !replay.playing) return;
  const dt = ((now - replay.lastTick) / 1000) * Number($('replay-speed').value);
  replay.lastTick = now;
  replay.clock += dt;
  let k = replay.i;
  while (k < replay.states.length - 1 && (!isNum(replay.states[k + 1].t_s) || replay.states[k + 1].t_s <= replay.clock)) k++;
  if (k !== replay.i) seekReplay(k, false);
  if (replay.i >= replay.states.length - 1) { replay.playing = false; $('replay-play').textContent = 'Play'; }
}
$('replay-exit').addEventListener('click', () => {
  replay = null;
  model.source = 'live';
  model.resetRun();
  $('replay-bar').hidden = true;
  $('transitions').innerHTML = '';
  backfilledKey = null;
  if (liveState) { ensureRoute(liveState.route); model.applyState(liveState); backfillRun(liveState); }
  renderRuns();
  updateControls();
});

// ---------------------------------------------------------------- render loop
let lastDom = 0;
let stateDirty = true;
model.on((what) => { if (what === 'state' || what === 'scan' || what === 'world' || what === 'route') { stateDirty = true; mapView.dirty = true; } });

function frame(now) {
  tickReplay(now);
  if (mapView.dirty) mapView.draw();
  if (now - lastDom > 100) {
    lastDom = now;
    if (stateDirty) {
      stateDirty = false;
      renderStatus(model.state);
      renderNavigators(model.state);
      if (charts) charts.update();
      updateControls();
    }
    renderConnection(live.status);
    renderAlerts();
  }
  requestAnimationFrame(frame);
}

async function main() {
  const theme = new Theme($('theme'));
  theme.onChange = () => { mapView.dirty = true; };
  buildCards();
  updateControls();
  renderAlerts();
  if (await loadCharts()) {
    charts = new Charts({ priority: $('chart-priority'), magnetic: $('chart-magnetic'), geometric: $('chart-geometric') }, model);
    model.on((what) => { if (what === 'route' && charts) charts.update(true); });
  } else {
    new Charts({ priority: $('chart-priority'), magnetic: $('chart-magnetic'), geometric: $('chart-geometric') }, model);
    addLocalAlert('charts', 'warning', 'Charts unavailable: web/vendor/uplot missing (run tools/install-deps.sh).');
  }
  live.start();
  refreshLists();
  requestAnimationFrame(frame);
  window.magnav = { model, live, auth, mapView }; // for debugging in the console (and the browser tests)
}
main();
