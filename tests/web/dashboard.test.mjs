// Browser test of the dashboard against the real `magnav serve` (node:test + playwright-core,
// Debian's chromium). Run by CTest (tests/web/CMakeLists.txt):
//   node tests/web/dashboard.test.mjs --magnav build/magnav --source . --screenshot build/web/dashboard.png
// With --fake it runs against tests/web/fake_server.mjs instead (development only).
// No sleeps for synchronisation: every wait polls a condition with a failure-guard timeout.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import {
  here, arg, source, magnav, fake, scenario, shotPath, chromiumPath, TOKEN, GUARD_MS, chromium, tmp,
  server, serverLog, port, base, browser, freePort, waitFor, startServer, stopServer, newPage,
  pageErrors, mission, waitMission,
} from './harness.mjs';

test('a viewer without the token cannot move the robot but can stop it', async () => {
  const page = await newPage();
  await assert.doesNotReject(page.getByTestId('role').filter({ hasText: 'Viewer' }).waitFor({ timeout: 5000 }));
  for (const id of ['start', 'pause', 'resume', 'stop', 'teach-start', 'teach-stop', 'release', 'scenario-select']) {
    assert.equal(await page.getByTestId(id).isDisabled(), true, `${id} must be disabled for a viewer`);
  }
  // Stopping is everyone's: the E-STOP button and its shortcut work for a viewer.
  assert.equal(await page.getByTestId('estop').isDisabled(), false, 'E-STOP must be enabled for a viewer');
  await page.keyboard.press('Escape');
  await waitMission(page, 'estopped', 10000);
  // A page-wide banner and the tab title say so (issue: safety state you cannot miss).
  await page.getByTestId('estop-banner').waitFor({ state: 'visible', timeout: 5000 });
  assert.match(await page.title(), /E-STOPPED/);
  const marks = await page.evaluate(() => ['magnav:estop-state', 'magnav:estop-banner'].map((n) => {
    const e = performance.getEntriesByName(n); return e.length ? e[e.length - 1].startTime : null;
  }));
  assert.ok(marks[0] !== null && marks[1] !== null && marks[1] >= marks[0], `e-stop marks ${marks}`);
  console.log(`# e-stop state arrived -> banner shown: ${(marks[1] - marks[0]).toFixed(1)} ms (target <= 100 ms)`);
  // Release stays an operator's act: refused without the token, and without a JSON body.
  const refused = await page.evaluate(async () => (await fetch('/api/v1/robot/release', { method: 'POST',
    headers: { 'Content-Type': 'application/json' }, body: '{"to":"idle"}' })).status);
  assert.ok(refused === 401 || refused === 403, `POST /robot/release without token must be refused (got ${refused})`);
  const simple = await page.evaluate(async (token) => (await fetch('/api/v1/robot/release', { method: 'POST',
    headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'text/plain' }, body: '{"to":"idle"}' })).status, TOKEN);
  if (!fake) assert.equal(simple, 415, 'a text/plain release (a CORS-simple request) must be refused');
  assert.equal(await mission(page), 'estopped');
  const released = await page.evaluate(async (token) => (await fetch('/api/v1/robot/release', { method: 'POST',
    headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json' }, body: '{"to":"idle"}' })).status, TOKEN);
  assert.equal(released, 200);
  await waitMission(page, 'idle', 10000);
  await page.getByTestId('estop-banner').waitFor({ state: 'hidden', timeout: 5000 });
  assert.doesNotMatch(await page.title(), /E-STOPPED/);
  if (!fake) {
    // A scenario whose robot does not fit the nav config is listed, disabled, with the reason.
    const misfit = page.locator('[data-testid="scenario"] option[value="misfit"]');
    await misfit.waitFor({ state: 'attached', timeout: 10000 });
    assert.equal(await misfit.isDisabled(), true, 'the misfit scenario must be disabled');
    assert.match(await misfit.getAttribute('title'), /wheel_base/);
  }
  await page.close();
});

test('operator: teach if needed, run (server at x10), winner changes, E-STOP, release, stop, replay; reconnects after a network loss', async () => {
  const proxy = { down: false, sockets: [] };
  const page = await newPage({ proxy });
  // Every live state of a run the page draws, for the live-vs-replayed comparison below.
  await page.evaluate(() => {
    window.__liveStates = [];
    window.magnav.model.on((what, m) => {
      if (what !== 'state' || m.source !== 'live' || !m.state || !m.state.run || m.state.telemetry_live === false) return;
      if (window.__liveStates.length < 20000) window.__liveStates.push(JSON.parse(JSON.stringify(m.state)));
    });
  });
  await page.getByTestId('token-input').fill(TOKEN);
  await page.getByTestId('unlock').click();
  await page.getByTestId('role').filter({ hasText: 'Operator' }).waitFor({ timeout: 5000 });
  // The server may be teaching its default route on a fresh database (auto-teach): wait for it.
  await waitMission(page, ['idle', 'done', 'failed'], GUARD_MS);

  // The scenario: if the server runs another one, load ours through the dashboard.
  const scenarios = await (await fetch(`${base}/api/v1/scenarios`)).json();
  const selected = scenarios.find((x) => x.selected);
  if (!fake && scenarios.some((x) => x.name === scenario) && selected && selected.name !== scenario) {
    await page.getByTestId('scenario').selectOption(scenario);
    await page.getByTestId('scenario-select').click();
    await waitFor(`scenario ${scenario} selected`, async () => (await (await fetch(`${base}/api/v1/scenarios`)).json()).some((x) => x.selected && x.name === scenario), 60000);
    await waitMission(page, ['idle', 'done', 'failed'], GUARD_MS);
  }
  // A route for this scenario (the server auto-teaches one named after it); teach one if none.
  const routeName = fake ? 'web-test' : scenario;
  let routes = (await (await fetch(`${base}/api/v1/routes`)).json()).filter((r) => fake || r.name === routeName);
  if (!routes.length) {
    await page.getByTestId('teach-name').fill(routeName);
    await page.getByTestId('teach-start').click();
    await waitMission(page, 'teaching', 20000);
    // The sim teach driver drives the desired path; the server stores the route when it ends (or
    // we stop it once the robot stands still at the end of the path).
    await waitFor('teach to end', async () => {
      const st = await (await fetch(`${base}/api/v1/state`)).json();
      if (st.mission !== 'teaching') return true;
      if (fake && st.localization.d_m > 60) { await page.getByTestId('teach-stop').click(); return true; }
      if (st.stop === 'route_end' || st.detail === 'teach_done') { await page.getByTestId('teach-stop').click(); return true; }
      return false;
    }, GUARD_MS);
    await waitMission(page, ['idle', 'done'], 30000);
    routes = await waitFor('a stored route', async () => { const r = (await (await fetch(`${base}/api/v1/routes`)).json()).filter((x) => fake || x.name === routeName); return r.length ? r : null; }, 20000);
  }
  await page.getByRole('button', { name: 'Refresh runs' }).click();
  const routeId = String(routes[routes.length - 1].id);
  await page.waitForFunction((id) => [...document.querySelector('[data-testid="route"]').options].some((o) => o.value === id), routeId, { timeout: 20000 });
  await page.getByTestId('route').selectOption(routeId);
  await page.waitForFunction(() => document.querySelector('[data-testid="version"]').options.length > 0, null, { timeout: 20000 });
  const startRun = async () => {
    await page.getByTestId('method').selectOption('dcs');
    await page.waitForFunction(() => !document.querySelector('[data-testid="start"]').disabled, null, { timeout: 20000 });
    await page.getByTestId('start').click();
    await waitMission(page, ['repeating', 'obstacle_stop'], 20000);
  };
  await startRun();

  // The navigator panel updates: its time stamp moves and the cards show priorities.
  const t0 = await page.getByTestId('nav-time').textContent();
  await page.waitForFunction((t) => document.querySelector('[data-testid="nav-time"]').textContent !== t, t0, { timeout: 10000 });
  await page.waitForFunction(() => [...document.querySelectorAll('[data-testid^="nav-card-"]')].every((c) => c.dataset.eligible !== ''), null, { timeout: 10000 });
  assert.equal(await page.getByTestId('nav-card-odometry').getAttribute('data-eligible'), 'true', 'odometry is always eligible');
  // The along-track error (d minus the true along-track position) is shown while there is truth.
  await page.waitForFunction(() => /^-?\d+\.\d\d m$/.test(document.querySelector('[data-testid="status-along-error"]').textContent), null, { timeout: 10000 });

  // The winner changes at least once during the run.
  await page.waitForFunction(() => Number(document.querySelector('[data-testid="winner-changes"]').textContent) >= 1, null, { timeout: GUARD_MS, polling: 200 });
  assert.equal(await page.locator('[data-testid^="nav-card-"][data-winner="true"]').count() <= 1, true);
  // In sim the route is drawn where it was taught (the true teach path), with the estimate d on it.
  if (!fake) {
    await page.getByTestId('legend-route').filter({ hasText: 'sim truth' }).waitFor({ timeout: 10000 });
    // The legend names the frame the core measures g in (config nav.lateral_window.frame).
    await page.getByTestId('legend-windows').filter({ hasText: 'node frame' }).waitFor({ timeout: 10000 });
    await page.waitForFunction(() => window.magnav.model.routeWorld && window.magnav.model.trailEstWorld.length > 1, null, { timeout: 10000 });
  }
  // The header shows the speed the server runs at (--speed 10), not the config file's.
  if (!fake) await page.getByTestId('status-sim').filter({ hasText: 'x10' }).waitFor({ timeout: 10000 });
  // A second page joining the run under way (paused meanwhile, so it cannot end first): the
  // stored samples fill the along-route profile and the trail from before it joined.
  if (!fake && ['repeating', 'obstacle_stop'].includes(await mission(page))) {
    await page.getByTestId('pause').click();
    await waitMission(page, 'paused', 10000);
    const late = await newPage();
    await late.waitForFunction(() => window.magnav.model.joinedAt && window.magnav.model.joinedAt.d_m > 0.5, null, { timeout: 10000 });
    await late.waitForFunction(() => {
      const m = window.magnav.model;
      const early = (key) => m.profile.x.filter((d, i) => d < m.joinedAt.d_m - 0.2 && m.profile[key][i] !== null).length;
      const first = m.trailEst[0], last = m.trailEst[m.trailEst.length - 1];
      return early('winner') > 0 && early('pm') > 0 && first && last && Math.hypot(last[0] - first[0], last[1] - first[1]) > 0.5 * m.joinedAt.d_m;
    }, null, { timeout: 15000 });
    await late.close();
    await page.getByTestId('resume').click();
    await waitMission(page, ['repeating', 'obstacle_stop', 'done'], 10000);
  }
  fs.mkdirSync(path.dirname(shotPath), { recursive: true });
  await page.evaluate(() => window.scrollTo(0, 0));
  await page.screenshot({ path: shotPath, fullPage: true });

  // E-STOP (button), state e-stopped and speed 0. If the first switch came so late that the run
  // has already ended, E-STOP a second run.
  if (!['repeating', 'obstacle_stop', 'paused'].includes(await mission(page))) await startRun();
  await page.getByTestId('estop').click();
  await waitMission(page, 'estopped', 10000);
  await page.waitForFunction(() => Number(document.querySelector('[data-testid="status-speed"]').dataset.value) === 0, null, { timeout: 10000 });
  await page.getByTestId('alert').filter({ hasText: /e-?stop/i }).first().waitFor({ timeout: 10000 }).catch(() => {});
  await page.screenshot({ path: shotPath.replace(/\.png$/, '-estopped.png'), fullPage: false });
  assert.equal(await page.getByTestId('start').isDisabled(), true, 'no start while e-stopped');

  // Release to paused, then stop the run.
  await page.getByTestId('release-to').selectOption('paused');
  await page.getByTestId('release').click();
  await waitMission(page, ['paused', 'idle'], 10000);
  if ((await mission(page)) === 'paused') {
    await page.getByTestId('stop').click();
  }
  await waitMission(page, ['idle', 'done', 'failed'], 20000);

  // The run is in the history; the keyboard shortcut E-STOPs too.
  await page.getByRole('button', { name: 'Refresh runs' }).click();
  await page.locator('[data-testid="runs"] tbody tr[data-run]').first().waitFor({ timeout: 10000 });

  // Replay the stored run through the same panels: a winner, a trail, the transitions.
  const runId = await page.locator('[data-testid="runs"] tbody tr[data-run]').last().getAttribute('data-run');
  await page.getByTestId(`replay-run-${runId}`).click();
  await page.getByTestId('replay-bar').waitFor({ state: 'visible', timeout: 10000 });
  await page.getByTestId('replay-position').fill(String(await page.getByTestId('replay-position').getAttribute('max')));
  await page.waitForFunction(() => window.magnav.model.trailEst.length > 1, null, { timeout: 10000 });
  await page.locator('[data-testid="transitions"] tr[data-tr]').first().waitFor({ timeout: 10000 });
  if (!fake) {
    // The replayed run shows what the live run showed: for every live state that is also a stored
    // sample (the same cycle: the same t_s and d_m; a state published by a command between two
    // cycles, e.g. the pause's, carries the last cycle's telemetry with the new command and the
    // new mission, so only states of a repeating cycle are compared), every field the panels draw
    // (REPLAYED_FIELDS) is there in both and has the same value.
    const cmp = await page.evaluate(async (id) => {
      const { sampleToState, REPLAYED_FIELDS, fieldAt } = await import('/js/model.js');
      const run = await (await fetch(`/api/v1/runs/${id}`)).json();
      const rows = await (await fetch(`/api/v1/runs/${id}/samples`)).json();
      const replayed = rows.map((r) => sampleToState(r, run));
      const live = window.__liveStates.filter((s) => String(s.run.id) === String(id));
      const byD = new Map(replayed.map((s) => [s.localization.d_m, s]));
      const problems = [];
      let matched = 0;
      for (const l of live) {
        const r = byD.get(l.localization.d_m);
        if (!r || Math.abs(r.t_s - l.t_s) > 1e-6 || l.mission !== 'repeating') continue;
        matched++;
        for (const p of REPLAYED_FIELDS) {
          const a = fieldAt(l, p), b = fieldAt(r, p);
          if (a === undefined || b === undefined) { problems.push(`${p}: live ${a} replayed ${b}`); continue; }
          const same = (typeof a === 'number' && typeof b === 'number') ? Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(a)) : a === b;
          if (!same) problems.push(`${p} at t=${l.t_s}: live ${JSON.stringify(a)} replayed ${JSON.stringify(b)}`);
        }
      }
      return { live: live.length, samples: rows.length, matched, problems: problems.slice(0, 20) };
    }, runId);
    assert.ok(cmp.matched >= 3, `live states that are stored samples: ${JSON.stringify(cmp)}`);
    assert.deepEqual(cmp.problems, [], `live vs replayed fields (${cmp.matched} states compared)`);
  }
  await page.getByTestId('replay-exit').click();
  await page.getByTestId('replay-bar').waitFor({ state: 'hidden', timeout: 5000 });
  await page.keyboard.press('Escape');
  await waitMission(page, 'estopped', 10000);
  // A page-wide banner and the tab title say so (issue: safety state you cannot miss).
  await page.getByTestId('estop-banner').waitFor({ state: 'visible', timeout: 5000 });
  assert.match(await page.title(), /E-STOPPED/);
  await page.getByTestId('release-to').selectOption('idle');
  await page.getByTestId('release').click();
  await waitMission(page, ['idle', 'done', 'failed'], 10000);

  // Network loss: the link is cut and new connections are refused for a while; the dashboard
  // says so, retries with backoff and reconnects by itself once the network is back.
  proxy.down = true;
  const cutAt = Date.now();
  for (const ws of proxy.sockets.splice(0)) await ws.close({ code: 4000, reason: 'test: network lost' });
  await page.waitForFunction(() => ['offline', 'reconnecting'].includes(document.querySelector('[data-testid="connection"]').dataset.state), null, { timeout: 15000 });
  // Every live value greyed and stamped with its age; nothing that moves the robot can be pressed,
  // the E-STOP can.
  await page.waitForFunction(() => Number(getComputedStyle(document.querySelector('[data-testid="navigators"]')).opacity) < 0.6, null, { timeout: 15000, polling: 20 });
  console.log(`# link cut -> live values greyed: ${Date.now() - cutAt} ms (target <= 1000 ms)`);
  await page.getByTestId('stale-age').filter({ hasText: /old|no live/ }).waitFor({ timeout: 5000 });
  for (const id of ['start', 'resume', 'teach-start', 'release']) assert.equal(await page.getByTestId(id).isDisabled(), true, `${id} must be disabled while the link is lost`);
  assert.equal(await page.getByTestId('estop').isDisabled(), false, 'E-STOP stays enabled while the link is lost');
  // An E-STOP that cannot be sent at all (WebSocket down, REST failing) is a blocking dialog.
  await page.route('**/api/v1/robot/estop', (route) => route.abort('connectionfailed'));
  await page.getByTestId('estop').click();
  await page.getByTestId('estop-failed').waitFor({ state: 'visible', timeout: 10000 });
  assert.match(await page.getByTestId('estop-failed').innerText(), /could not be sent/);
  await page.getByTestId('estop-failed-ok').click();
  await page.getByTestId('estop-failed').waitFor({ state: 'hidden', timeout: 5000 });
  await page.unroute('**/api/v1/robot/estop');
  await page.getByTestId('alert').filter({ hasText: /reconnect/i }).first().waitFor({ timeout: 5000 });
  await page.getByTestId('connection').filter({ hasText: /attempt [2-9]/ }).waitFor({ timeout: 20000 });
  proxy.down = false;
  await page.waitForFunction(() => document.querySelector('[data-testid="connection"]').dataset.state === 'live', null, { timeout: 30000 });
  await page.getByTestId('alert').filter({ hasText: 'Reconnected' }).first().waitFor({ timeout: 5000 });
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
  await page.close();
});

// Layout (issue: the operator's screen): no horizontal overflow at four widths; on a 1280x720
// laptop the state, E-STOP, Start/Pause/Stop and the map in the first screen; on a phone the
// sticky header at most 15 % of the height; in follow mode the robot's hull at least 12 px; the
// dark theme on its toggle. Prints the first load to a live state.
test('layout at 400, 1280, 1600 and 1920 px; follow scale; dark theme', async () => {
  const sizes = [[400, 800], [1280, 720], [1600, 900], [1920, 1080]];
  for (const [width, height] of sizes) {
    const page = await browser.newPage();
    page.on('pageerror', (e) => { pageErrors.push(String(e)); });
    await page.setViewportSize({ width, height });
    const t0 = Date.now();
    await page.goto(`${base}/`);
    await page.getByTestId('connection').and(page.locator('[data-state="live"]')).waitFor({ timeout: 20000 });
    console.log(`# ${width}x${height}: first load to a live state ${Date.now() - t0} ms (target <= 1000 ms)`);
    // Lists (long scenario descriptions) loaded before measuring.
    await page.locator('[data-testid="scenario"] option').first().waitFor({ state: 'attached', timeout: 10000 });
    // "live" comes with the first state frame; the robot is drawn on the next animation frame.
    const drawn = await page.waitForFunction(() => window.magnav.mapView.hullPx != null, null, { timeout: 10000 })
      .then(() => true, () => false);
    if (!drawn) assert.fail(`${width}px: no robot drawn on the map within 10 s of the live state`);
    const m = await page.evaluate(() => {
      const r = (id) => { const b = document.querySelector(`[data-testid="${id}"]`).getBoundingClientRect(); return { top: b.top, bottom: b.bottom, left: b.left, right: b.right, h: b.height }; };
      return {
        docWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth,
        header: r('status-bar'),
        items: Object.fromEntries(['mission-state', 'estop', 'start', 'pause', 'stop', 'map'].map((id) => [id, r(id)])),
        hull: window.magnav.mapView.hullPx,
      };
    });
    assert.ok(m.docWidth <= m.innerWidth, `${width}px: the page is ${m.docWidth} px wide (no horizontal overflow)`);
    if (width === 1280) {
      for (const [id, b] of Object.entries(m.items)) {
        const limit = id === 'map' ? height - 150 : height;
        assert.ok(b.top >= 0 && (id === 'map' ? b.top : b.bottom) <= limit, `1280x720: ${id} must be in the first screen (${JSON.stringify(b)})`);
      }
    }
    if (width === 400) assert.ok(m.header.h <= 0.15 * height, `phone: the sticky header takes ${m.header.h} of ${height} px`);
    if (m.hull !== null && m.hull !== undefined) assert.ok(m.hull >= 12, `${width}px: robot hull ${m.hull} px in follow mode`);
    else assert.fail(`${width}px: no robot drawn on the map`);
    if (width === 1920) {
      const before = await page.evaluate(() => getComputedStyle(document.documentElement).backgroundColor);
      const themes = [];
      for (let k = 0; k < 3; k++) {
        await page.getByTestId('theme').click();
        themes.push(await page.evaluate(() => [document.documentElement.dataset.theme, getComputedStyle(document.documentElement).backgroundColor]));
      }
      assert.ok(themes.some(([t, bg]) => t === 'dark' && bg !== before), `a dark theme: ${JSON.stringify(themes)} (light ${before})`);
      assert.ok(themes.some(([t]) => t === 'light'), 'and back to light');
      await page.screenshot({ path: shotPath.replace(/\.png$/, '-1920.png') });
    }
    if (width === 400 || width === 1280) await page.screenshot({ path: shotPath.replace(/\.png$/, `-${width}.png`) });
    await page.close();
  }
  assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
});
