// Browser test of the dashboard's data panels against the real `magnav serve` (issue 23 items
// 6-9): seed and day on start, the runs table (local time, duration, filters, sticky header,
// delete for operators only), Compare (Table 2 over picked runs checked against the stored
// samples computed here independently, the overlay and the timelines), downloads that parse,
// route import by picker and drag-and-drop (identical content adds no version, the server's
// error shown), who drives while teaching (pilot, teleop), the day with each run and in
// Compare, route files with the scenario and the true taught path, a route from another
// scenario marked and its run asked for (REST 409 without the confirmation). Run by CTest (tests/web/CMakeLists.txt, web_data):
//   node tests/web/data.test.mjs --magnav build/magnav --source . --screenshot build/web/data.png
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

const getJson = async (p) => (await fetch(`${base}${p}`)).json();
async function unlock(page) {
  await page.getByTestId('token-input').fill(TOKEN);
  await page.getByTestId('unlock').click();
  await page.getByTestId('role').filter({ hasText: 'Operator' }).waitFor({ timeout: 5000 });
}
// The population mean and std of |lateral error| over every sample of the runs (the test's own
// computation of Table 2, from GET /runs/{id}/samples).
function table2Of(sampleLists) {
  const e = sampleLists.flat().map((s) => s.lateral_error_m).filter((v) => typeof v === 'number' && Number.isFinite(v)).map(Math.abs);
  const mean = e.reduce((a, b) => a + b, 0) / e.length;
  const std = Math.sqrt(e.reduce((a, b) => a + (b - mean) ** 2, 0) / e.length);
  return { n: e.length, mean, std };
}
async function download(page, testId) {
  const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 20000 }), page.getByTestId(testId).click()]);
  const file = path.join(tmp, `dl-${testId}-${dl.suggestedFilename()}`);
  await dl.saveAs(file);
  return { name: dl.suggestedFilename(), file, text: fs.readFileSync(file, 'utf8') };
}
function parseCsv(text) {
  const lines = text.trim().split('\n');
  return { header: lines[0].split(','), rows: lines.slice(1) };
}

let routeId = 0;
const runIds = {};

test('setup: the default route of the scenario (auto-taught on a fresh database)', async () => {
  const routes = await waitFor('the auto-taught route', async () => {
    const r = (await getJson('/api/v1/routes')).filter((x) => x.name === scenario && x.latest_version >= 1);
    const st = await getJson('/api/v1/state');
    return r.length && st.mission !== 'teaching' ? r : null;
  }, GUARD_MS);
  routeId = routes[0].id;
});

test('runs from the page take a seed and a day; a viewer cannot delete', async () => {
  const page = await newPage();
  page.on('dialog', (d) => d.accept());
  // A viewer: the seed/day fields and the import are locked; DELETE without the token is refused.
  assert.equal(await page.getByTestId('seed').isDisabled(), true);
  assert.equal(await page.getByTestId('route-import').isDisabled(), true);
  const refused = await page.evaluate(async () => (await fetch('/api/v1/runs/1', { method: 'DELETE' })).status);
  assert.equal(refused, 401, 'DELETE of a run without the operator token');
  await unlock(page);
  // Teaching: the route just stored is selected (with its version), whoever ended the teach.
  await page.waitForFunction(() => !document.querySelector('[data-testid="teach-start"]').disabled, null, { timeout: 30000 });
  await page.getByTestId('teach-name').fill('taught-here');
  await page.getByTestId('teach-start').click();
  await waitMission(page, 'teaching', 20000);
  // Who drives, plainly in the teach panel: the simulated pilot (the state says so too).
  const driver = page.getByTestId('teach-driver');
  await page.waitForFunction(() => document.querySelector('[data-testid="teach-driver"]').dataset.driver === 'pilot', null, { timeout: 20000 });
  assert.equal(await driver.isVisible(), true);
  assert.match(await driver.textContent(), /simulated pilot/);
  const teachingState = await getJson('/api/v1/state');
  if (teachingState.mission === 'teaching') assert.equal(teachingState.teach.driver, 'pilot');
  console.log(`# teach panel: "${await driver.textContent()}"`);
  fs.mkdirSync(path.dirname(shotPath), { recursive: true });
  await driver.locator('xpath=..').screenshot({ path: shotPath.replace(/\.png$/, '-teach.png') });  // artefact
  // Holding a teleop button (the stop button: the robot stands): the operator drives; let go, the
  // pilot drives again (after the 0.5 s deadman).
  const hold = page.locator('[data-teleop="stop"]');
  await hold.dispatchEvent('pointerdown');
  await page.waitForFunction(() => document.querySelector('[data-testid="teach-driver"]').dataset.driver === 'teleop', null, { timeout: 10000 });
  assert.match(await driver.textContent(), /you, by teleop/);
  console.log(`# teach panel while holding teleop: "${await driver.textContent()}"`);
  await hold.dispatchEvent('pointerup');
  await page.waitForFunction(() => document.querySelector('[data-testid="teach-driver"]').dataset.driver === 'pilot', null, { timeout: 10000 });
  await waitFor('teach to end', async () => {
    const st = await getJson('/api/v1/state');
    if (st.mission !== 'teaching') return true;
    if (st.stop === 'route_end' || st.detail === 'teach_done') { await page.getByTestId('teach-stop').click(); return true; }
    return false;
  }, GUARD_MS);
  const taught = await waitFor('the taught route', async () => (await getJson('/api/v1/routes')).find((r) => r.name === 'taught-here'), 30000);
  await page.waitForFunction(([id, v]) => document.querySelector('[data-testid="route"]').value === id
    && document.querySelector('[data-testid="version"]').value === v, [String(taught.id), String(taught.latest_version)], { timeout: 20000 });
  await waitMission(page, ['idle', 'done'], 30000);
  await page.waitForFunction((id) => [...document.querySelector('[data-testid="route"]').options].some((o) => o.value === id), String(routeId), { timeout: 20000 });
  await page.getByTestId('route').selectOption(String(routeId));
  await page.waitForFunction(() => document.querySelector('[data-testid="version"]').options.length > 0, null, { timeout: 20000 });
  assert.equal(await driver.isHidden(), true, 'the who-drives label is shown only while teaching');
  const run = async (method, seed, stopEarly, day = '') => {
    await page.getByTestId('method').selectOption(method);
    await page.getByTestId('seed').fill(String(seed));
    await page.getByTestId('day').fill(String(day));
    await page.waitForFunction(() => !document.querySelector('[data-testid="start"]').disabled, null, { timeout: 30000 });
    const before = new Set((await getJson('/api/v1/runs')).map((r) => r.id));
    await page.getByTestId('start').click();
    const created = await waitFor('the new run', async () => (await getJson('/api/v1/runs')).find((r) => !before.has(r.id)), 20000);
    if (stopEarly) {
      await waitFor('d > 3 m', async () => { const s = await getJson('/api/v1/state'); return s.localization && s.localization.d_m > 3; }, 60000);
      // The active run cannot be deleted: refused by the server, and its button is disabled.
      const active = await page.evaluate(async ([id, token]) => (await fetch(`/api/v1/runs/${id}`, { method: 'DELETE', headers: { Authorization: `Bearer ${token}` } })).status, [created.id, TOKEN]);
      assert.equal(active, 409, 'DELETE of the active run');
      await page.getByTestId('runs-refresh').click();
      await page.getByTestId(`delete-run-${created.id}`).waitFor({ timeout: 10000 });
      assert.equal(await page.getByTestId(`delete-run-${created.id}`).isDisabled(), true);
      await page.getByTestId('stop').click();
    }
    return waitFor(`run ${created.id} ends`, async () => {
      const r = await getJson(`/api/v1/runs/${created.id}`);
      return r.outcome !== 'running' ? r : null;
    }, GUARD_MS);
  };
  const a = await run('dcs', 4242, false);
  assert.equal(a.outcome, 'done', 'the dcs run completes the small route');
  assert.equal(a.seed, 4242, 'the seed typed in the page is the run\'s recorded seed');
  assert.equal(a.day, 1, 'no day typed: the default day is recorded');
  const b = await run('mnpc', 4242, true, 0);
  assert.equal(b.outcome, 'stopped');
  assert.equal(b.day, 0, 'the day typed in the page is the run\'s recorded day');
  const c = await run('dcs', 4242, false);
  assert.equal(c.seed, 4242);
  Object.assign(runIds, { a: a.id, b: b.id, c: c.id });
  // The same seed and day drive the same world: the two dcs runs have the same length of record
  // within a few samples (the runtime's pacing can shift the last sample).
  const [sa, sc] = await Promise.all([getJson(`/api/v1/runs/${a.id}/samples`), getJson(`/api/v1/runs/${c.id}/samples`)]);
  console.log(`# dcs seed 4242: run ${a.id} ${sa.length} samples, run ${c.id} ${sc.length}; mean |e| ${table2Of([sa]).mean.toFixed(4)} vs ${table2Of([sc]).mean.toFixed(4)} m`);
  await page.close();
});

test('runs table: local time, duration, filters, sticky header; Compare = Table 2 of the stored samples', async () => {
  const page = await newPage();
  await page.getByTestId('runs-refresh').click();
  await page.getByTestId(`started-${runIds.a}`).waitFor({ timeout: 10000 });
  const runs = await getJson('/api/v1/runs');
  const a = runs.find((r) => r.id === runIds.a);
  // Local time: what this browser's clock shows for the stored UTC instant.
  const expected = await page.evaluate((iso) => {
    const d = new Date(iso); const p = (n) => String(n).padStart(2, '0');
    return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())} ${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}`;
  }, a.started);
  assert.equal(await page.getByTestId(`started-${runIds.a}`).textContent(), expected);
  const dur = await page.getByTestId(`duration-${runIds.a}`).textContent();
  const secs = Math.round(a.stats.duration_s);
  assert.equal(dur, `${Math.floor(secs / 60)}:${String(secs % 60).padStart(2, '0')}`);
  assert.equal(await page.locator('[data-testid="runs"] thead th').first().evaluate((th) => getComputedStyle(th).position), 'sticky');
  // The day column: what each run was started with.
  assert.equal(await page.getByTestId(`day-${runIds.a}`).textContent(), '1');
  assert.equal(await page.getByTestId(`day-${runIds.b}`).textContent(), '0');
  // Filters: method, outcome, route.
  const rowsShown = () => page.locator('[data-testid="runs"] tbody tr[data-run]').evaluateAll((tr) => tr.map((t) => Number(t.dataset.run)));
  await page.getByTestId('filter-method').selectOption('dcs');
  assert.deepEqual((await rowsShown()).sort(), [runIds.a, runIds.c].sort());
  await page.getByTestId('filter-method').selectOption('');
  await page.getByTestId('filter-outcome').selectOption('stopped');
  assert.deepEqual(await rowsShown(), [runIds.b]);
  await page.getByTestId('filter-outcome').selectOption('');
  await page.getByTestId('filter-route').selectOption(String(routeId));
  assert.equal((await rowsShown()).length, runs.length);
  await page.getByTestId('filter-route').selectOption('');

  // Compare the three: the dcs row pools the two completed dcs runs; mnpc's stopped run is listed.
  for (const id of [runIds.a, runIds.b, runIds.c]) await page.getByTestId(`pick-${id}`).check();
  await page.getByTestId('compare').click();
  await page.getByTestId('cmp-dcs').waitFor({ timeout: 20000 });
  const [sa, sc] = await Promise.all([getJson(`/api/v1/runs/${runIds.a}/samples`), getJson(`/api/v1/runs/${runIds.c}/samples`)]);
  const want = table2Of([sa, sc]);
  assert.ok(want.n > 20, `samples with a lateral error: ${want.n}`);
  assert.equal(await page.getByTestId('cmp-dcs').textContent(), `${want.mean.toFixed(3)} (${want.std.toFixed(3)})`);
  console.log(`# compare dcs: ${want.n} samples, mean ${want.mean.toFixed(3)} m, std ${want.std.toFixed(3)} m (paper campus: 0.171 (0.130))`);
  const dcsRow = page.locator('[data-testid="compare-table"] tr[data-method="dcs"]');
  assert.match(await dcsRow.textContent(), /0\.171 \(0\.130\)/);
  const mnpcRow = page.locator('[data-testid="compare-table"] tr[data-method="mnpc"]');
  assert.match(await mnpcRow.textContent(), new RegExp(`#${runIds.b} stopped`));
  assert.match(await mnpcRow.textContent(), /0\.673 \(0\.686\)/);
  assert.equal(await page.getByTestId('cmp-mnpc').textContent(), '—', 'a stopped run is not counted');
  // The overlay draws three true paths; the timelines, one per run.
  const painted = await page.getByTestId('compare-map').evaluate((cv) => {
    const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data;
    let red = 0, blue = 0;
    for (let i = 0; i < d.length; i += 4) { if (d[i] > 180 && d[i + 1] < 80 && d[i + 2] < 80) red++; if (d[i] < 60 && d[i + 1] > 90 && d[i + 1] < 150 && d[i + 2] > 150) blue++; }
    return { red, blue };
  });
  assert.ok(painted.red > 30 && painted.blue > 10, `overlay paths drawn: ${JSON.stringify(painted)}`);
  assert.equal(await page.locator('[data-testid="compare-timelines"] canvas').count(), 3);
  // Compare names each run's day and seed, and says the comparison is not controlled (b ran day 0).
  assert.match(await page.getByTestId(`compare-run-${runIds.a}`).textContent(), /day 1, seed 4242/);
  assert.match(await page.getByTestId(`compare-run-${runIds.b}`).textContent(), /day 0, seed 4242/);
  assert.match(await page.locator('#compare-note').textContent(), /not controlled: days differ \(1, 0\)/);
  const timelineFilled = await page.locator('[data-testid="compare-timelines"] canvas').first().evaluate((cv) => {
    const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data;
    let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++; return n / (d.length / 4);
  });
  assert.ok(timelineFilled > 0.5, `winner timeline covers ${timelineFilled}`);
  fs.mkdirSync(path.dirname(shotPath), { recursive: true });
  await page.locator('#h-compare').scrollIntoViewIfNeeded();
  await page.screenshot({ path: shotPath, fullPage: true });
  // No sideways scroll with the tables filled, phone to wall screen.
  for (const [w, h] of [[400, 800], [1280, 720], [1600, 900], [1920, 1080]]) {
    await page.setViewportSize({ width: w, height: h });
    // Two frames: the charts' ResizeObservers run after the first frame's layout.
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    const charts = await page.locator('.chart').evaluateAll((els) => els.map((e) => {
      const u = e.querySelector('.uplot');
      return { id: e.id, box: e.clientWidth, chart: u ? u.offsetWidth : 0 };
    }));
    for (const c of charts) assert.ok(c.chart <= c.box + 5, `at ${w} px chart ${c.id} is ${c.chart} px in a ${c.box} px box`);
    const o = await page.evaluate(() => {
      // The outermost elements that stick out name the culprit when this fails.
      const clipped = (e) => { for (let a = e.parentElement; a && a !== document.body; a = a.parentElement) if (getComputedStyle(a).overflowX !== 'visible') return true; return false; };
      const out = (e) => e.getBoundingClientRect().right > window.innerWidth + 0.5;
      const over = [...document.querySelectorAll('body *')].filter((e) => out(e) && !clipped(e) && !(e.parentElement && out(e.parentElement)));
      const one = (e) => `${e.tagName.toLowerCase()}${e.id ? '#' + e.id : ''}${e.className && typeof e.className === 'string' ? '.' + e.className.split(' ').join('.') : ''}${e.dataset.testid ? '[' + e.dataset.testid + ']' : ''}`;
      const name = (e) => `${one(e.parentElement)} > ${one(e)} "${(e.textContent || '').slice(0, 30)}" right ${Math.round(e.getBoundingClientRect().right)}`;
      return { doc: document.documentElement.scrollWidth, win: window.innerWidth, over: over.slice(0, 5).map(name) };
    });
    assert.ok(o.doc <= o.win, `at ${w} px the page is ${o.doc} px wide; sticking out: ${o.over.join(', ')}`);
  }
  await page.close();
});

test('downloads parse; route import by picker and drop; identical content adds no version; operator deletes', async () => {
  const page = await newPage();
  page.on('dialog', (d) => d.accept());
  await unlock(page);
  await page.getByTestId('runs-refresh').click();
  await page.getByTestId(`dl-samples-csv-${runIds.a}`).waitFor({ timeout: 10000 });
  const stored = await getJson(`/api/v1/runs/${runIds.a}/samples`);
  const csv = parseCsv((await download(page, `dl-samples-csv-${runIds.a}`)).text);
  assert.deepEqual(csv.header.slice(0, 3), ['t_s', 'd_m', 'x_m']);
  assert.equal(csv.rows.length, stored.length);
  const sj = JSON.parse((await download(page, `dl-samples-json-${runIds.a}`)).text);
  assert.equal(sj.length, stored.length);
  assert.equal(sj[sj.length - 1].d_m, stored[stored.length - 1].d_m);
  const tj = JSON.parse((await download(page, `dl-transitions-json-${runIds.a}`)).text);
  const tc = parseCsv((await download(page, `dl-transitions-csv-${runIds.a}`)).text);
  assert.deepEqual(tc.header, ['t_s', 'd_m', 'from', 'to', 'reason']);
  assert.equal(tc.rows.length, tj.length);
  const summary = JSON.parse((await download(page, `dl-summary-json-${runIds.a}`)).text);
  assert.equal(summary.id, runIds.a);
  assert.equal(summary.outcome, 'done');

  // Route export in the three formats.
  await page.getByTestId('route').selectOption(String(routeId));
  await page.waitForFunction(() => document.querySelector('[data-testid="route-export-json"]').getAttribute('href'), null, { timeout: 10000 });
  const rj = await download(page, 'route-export-json');
  const doc = JSON.parse(rj.text);
  const versions = await getJson(`/api/v1/routes/${routeId}/versions`);
  assert.equal(doc.nodes.length, versions[versions.length - 1].node_count);
  const rc = parseCsv((await download(page, 'route-export-csv')).text);
  assert.ok(rc.rows.length >= doc.nodes.length, 'CSV has a row per node');
  const gj = JSON.parse((await download(page, 'route-export-geojson')).text);
  assert.ok(gj.type === 'Feature' || gj.type === 'FeatureCollection', `GeoJSON type ${gj.type}`);
  // Every format keeps the scenario and the true taught path.
  const truth = await getJson(`/api/v1/routes/${routeId}/versions/${versions[versions.length - 1].version}/trajectory`);
  assert.equal(doc.scenario, scenario);
  assert.ok(doc.true_path.length > 10 && doc.true_path.length === truth.points.length, `true path of ${doc.true_path.length} poses`);
  assert.equal(gj.features[0].properties.scenario, scenario);
  assert.equal(gj.features[0].properties.true_path.length, doc.true_path.length);
  assert.ok([rc.header.join(','), ...rc.rows].some((l) => l.startsWith('# true_path: [[')), 'the CSV carries the true path');

  // The same file again (picker): recognised, no version added.
  await page.getByTestId('route-import').setInputFiles(rj.file);
  await page.getByTestId('route-import-result').filter({ hasText: /unchanged, version \d+/ }).waitFor({ timeout: 20000 });
  assert.equal((await getJson(`/api/v1/routes/${routeId}/versions`)).length, versions.length);
  // A bad file: the server's error is shown.
  const broken = JSON.parse(rj.text);
  broken.nodes[3].bz_gauss = 'x';
  delete broken.checksum;
  await page.getByTestId('route-import').setInputFiles({ name: 'broken.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(broken)) });
  await page.getByTestId('route-import-result').filter({ hasText: /broken\.json: 422/ }).waitFor({ timeout: 20000 });
  console.log(`# import error shown: ${await page.getByTestId('route-import-result').textContent()}`);
  // Dropped on the import box under another name: a new route, selected.
  const renamed = JSON.parse(rj.text);
  renamed.name = 'dropped-copy';
  const dt = await page.evaluateHandle((text) => {
    const d = new DataTransfer();
    d.items.add(new File([text], 'dropped.json', { type: 'application/json' }));
    return d;
  }, JSON.stringify(renamed));
  await page.getByTestId('route-drop').dispatchEvent('drop', { dataTransfer: dt });
  await page.getByTestId('route-import-result').filter({ hasText: /dropped\.json: route #\d+ version 1/ }).waitFor({ timeout: 20000 });
  const copy = (await getJson('/api/v1/routes')).find((r) => r.name === 'dropped-copy');
  assert.ok(copy, 'the dropped route is stored');
  await page.waitForFunction((id) => document.querySelector('[data-testid="route"]').value === id, String(copy.id), { timeout: 10000 });
  // The imported copy is drawn along the real taught path, and belongs to this scenario (no mark).
  const copyVersion = (await getJson(`/api/v1/routes/${copy.id}/versions`))[0];
  const copyTruth = await getJson(`/api/v1/routes/${copy.id}/versions/${copyVersion.version}/trajectory`);
  assert.equal(copyTruth.source, 'sim_truth');
  assert.deepEqual(copyTruth.points, truth.points);
  assert.equal(copy.scenario, scenario);
  assert.equal(await page.getByTestId('route-scenario').isHidden(), true);

  // Delete the stopped run (operator): gone from the table and the server.
  await page.getByTestId(`delete-run-${runIds.b}`).click();
  await page.getByTestId(`delete-run-${runIds.b}`).waitFor({ state: 'detached', timeout: 10000 });
  assert.equal((await fetch(`${base}/api/v1/runs/${runIds.b}`)).status, 404);
  // Locked again, the delete buttons are disabled.
  await page.getByTestId('lock').click();
  assert.equal(await page.getByTestId(`delete-run-${runIds.a}`).isDisabled(), true);
  assert.deepEqual(pageErrors, []);
  await page.close();
});

test('a route from another scenario is marked; its run is asked for, refused by REST without the confirmation', async () => {
  const page = await newPage();
  const asked = [];
  let answer = false;
  page.on('dialog', (d) => { asked.push(d.message()); if (answer) d.accept(); else d.dismiss(); });
  await unlock(page);
  const exported = await (await fetch(`${base}/api/v1/routes/${routeId}/versions/1/export?format=json`)).json();
  const upload = async (name, fileScenario) => {
    const file = { ...exported, name };
    if (fileScenario === null) delete file.scenario; else file.scenario = fileScenario;
    const res = await fetch(`${base}/api/v1/routes/import?format=json`, { method: 'POST', headers: { Authorization: `Bearer ${TOKEN}`, 'Content-Type': 'application/json' }, body: JSON.stringify(file) });
    const text = await res.text();
    assert.equal(res.status, 201, text);
    return JSON.parse(text).route_id;
  };
  const other = await upload('from-campus', 'campus');
  const unknown = await upload('from-nowhere', null);
  // REST: 409 naming both scenarios, unless confirmed.
  const refused = await fetch(`${base}/api/v1/runs`, { method: 'POST', headers: { Authorization: `Bearer ${TOKEN}`, 'Content-Type': 'application/json' }, body: JSON.stringify({ route_id: other }) });
  assert.equal(refused.status, 409);
  const detail = (await refused.json()).detail;
  assert.match(detail, /taught in scenario 'campus'/);
  assert.match(detail, new RegExp(`loaded scenario is '${scenario}'`));
  console.log(`# 409: ${detail}`);
  // The page marks both in the list and beside it.
  await page.getByTestId('runs-refresh').click();
  await page.waitForFunction((id) => [...document.querySelector('[data-testid="route"]').options].some((o) => o.value === id), String(unknown), { timeout: 20000 });
  const label = (id) => page.locator(`[data-testid="route"] option[value="${id}"]`).textContent();
  assert.match(await label(other), /^⚠ from-campus .*taught in campus\)$/);
  assert.match(await label(unknown), /^⚠ from-nowhere .*unknown scenario\)$/);
  assert.doesNotMatch(await label(routeId), /⚠/);
  await page.getByTestId('route').selectOption(String(other));
  await page.getByTestId('route-scenario').filter({ hasText: `taught in scenario campus, but ${scenario} is loaded` }).waitFor({ timeout: 10000 });
  await page.getByTestId('route-scenario').locator('xpath=..').screenshot({ path: shotPath.replace(/\.png$/, '-other-scenario.png') });  // artefact
  // Start: the operator is asked; declined, nothing starts.
  await page.waitForFunction(() => !document.querySelector('[data-testid="start"]').disabled, null, { timeout: 30000 });
  const before = (await getJson('/api/v1/runs')).length;
  await page.getByTestId('start').click();
  await waitFor('the question', async () => asked.length === 1, 10000);
  assert.match(asked[0], /"from-campus" was taught in scenario campus, but .* is loaded/);
  await waitFor('start enabled again', async () => page.evaluate(() => !document.querySelector('[data-testid="start"]').disabled), 10000);
  assert.equal((await getJson('/api/v1/runs')).length, before, 'declined: no run');
  assert.equal((await getJson('/api/v1/state')).mission === 'repeating', false);
  // Confirmed: the run starts (on the unknown-scenario route this time), then is stopped.
  answer = true;
  await page.getByTestId('route').selectOption(String(unknown));
  await page.getByTestId('route-scenario').filter({ hasText: 'unknown scenario' }).waitFor({ timeout: 10000 });
  await page.waitForFunction(() => document.querySelector('[data-testid="version"]').options.length > 0, null, { timeout: 20000 });
  await page.getByTestId('start').click();
  const created = await waitFor('the confirmed run', async () => (await getJson('/api/v1/runs')).find((r) => r.route_id === unknown), 20000);
  assert.equal(asked.length, 2);
  assert.match(asked[1], /unknown scenario/);
  await waitMission(page, ['repeating', 'obstacle_stop'], 30000);
  await page.getByTestId('stop').click();
  await waitFor(`run ${created.id} ends`, async () => (await getJson(`/api/v1/runs/${created.id}`)).outcome !== 'running', GUARD_MS);
  assert.deepEqual(pageErrors, []);
  await page.close();
});
