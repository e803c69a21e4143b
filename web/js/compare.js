// Comparing stored runs (pure, no DOM): the paper's Table 2 over chosen runs, the runs table's
// filters, local time and duration, and the colours of the overlay. Fed by GET /api/v1/runs and
// each run's GET /api/v1/runs/{id}/samples.
import { isNum, summarize } from './format.js';

// Akai et al. 2014, Table 2 "Trajectory tracking errors from the desired path" (campus course):
// average and standard deviation [m] per method.
export const PAPER_TABLE2 = {
  dcs: { mean: 0.171, std: 0.130 },
  mnpc: { mean: 0.673, std: 0.686 },
  magnetic: { mean: 0.481, std: 0.586 },
  geometric: { mean: 0.479, std: 0.643 },
  odometry: { mean: 0.720, std: 0.620 },
};

export const completedRun = (run) => run.outcome === 'done';

// The paper's Table 2 over `runs`: per method, the mean and (population) standard deviation of
// |lateral error| over every stored sample along the completed runs (samples pooled, not a
// mean of run means); runs that did not complete are counted apart and listed by id.
// samplesById: Map(run id -> samples of GET /runs/{id}/samples).
export function compareTable(runs, samplesById) {
  const byMethod = new Map();
  for (const r of runs) {
    if (!byMethod.has(r.method)) byMethod.set(r.method, { method: r.method, completed: [], others: [], errors: [] });
    const row = byMethod.get(r.method);
    if (!completedRun(r)) { row.others.push({ id: r.id, outcome: r.outcome }); continue; }
    row.completed.push(r.id);
    for (const s of samplesById.get(r.id) || []) if (isNum(s.lateral_error_m)) row.errors.push(Math.abs(s.lateral_error_m));
  }
  return [...byMethod.values()].map((row) => {
    const s = summarize(row.errors);
    const base = row.method && row.method.startsWith('dcs') ? 'dcs' : row.method;
    return { method: row.method, completed: row.completed, others: row.others, samples: s.n, mean: s.mean, std: s.std,
      paper: PAPER_TABLE2[base] || null };
  });
}

// Filters of the runs table: '' for any.
export function filterRuns(runs, { route = '', method = '', outcome = '' } = {}) {
  return runs.filter((r) => (!route || String(r.route_id) === String(route)) && (!method || r.method === method)
    && (!outcome || r.outcome === outcome));
}

// An ISO-8601 UTC time in the browser's local time, "2026-12-18 03:04:05".
export function localTime(iso) {
  if (!iso) return '';
  const d = new Date(iso);
  if (Number.isNaN(d.getTime())) return String(iso);
  const p = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())} ${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}`;
}

// The run's duration: the run's own clock (stats.duration_s, simulated), else ended - started.
export function runDurationS(run) {
  const s = run.stats && run.stats.duration_s;
  if (isNum(s) && s > 0) return s;
  if (run.started && run.ended) {
    const d = (Date.parse(run.ended) - Date.parse(run.started)) / 1000;
    if (Number.isFinite(d)) return d;
  }
  return null;
}

export function durationText(s) {
  if (!isNum(s)) return '—';
  const t = Math.round(s);
  const h = Math.floor(t / 3600), m = Math.floor((t % 3600) / 60), sec = t % 60;
  return h ? `${h}:${String(m).padStart(2, '0')}:${String(sec).padStart(2, '0')}` : `${m}:${String(sec).padStart(2, '0')}`;
}

// Distinct colours and dash patterns for overlaid runs (legend and map agree).
const OVERLAY = [['#d62728', []], ['#1f77b4', [6, 3]], ['#2ca02c', [2, 2]], ['#9467bd', [8, 2, 2, 2]], ['#ff7f0e', []], ['#17becf', [6, 3]]];
export const overlayStyle = (i) => ({ color: OVERLAY[i % OVERLAY.length][0], dash: OVERLAY[i % OVERLAY.length][1] });

// A route file's format from its name: json, csv or geojson (null when unknown).
export function routeFormatOf(fileName) {
  const n = String(fileName).toLowerCase();
  if (n.endsWith('.geojson')) return 'geojson';
  if (n.endsWith('.csv')) return 'csv';
  if (n.endsWith('.json')) return 'json';
  return null;
}
export const ROUTE_CONTENT_TYPE = { json: 'application/json', csv: 'text/csv', geojson: 'application/geo+json' };

// Whether the compared runs are a controlled comparison: the same scenario, day and seed. Text
// naming what differs (a run without a recorded day counts as "—").
export function controlNote(runs) {
  if (!runs.length) return '';
  const differ = [];
  for (const [key, label] of [['scenario', 'scenarios'], ['day', 'days'], ['seed', 'seeds']]) {
    const values = [...new Set(runs.map((r) => (r[key] === null || r[key] === undefined || r[key] === '' ? '—' : String(r[key]))))];
    if (values.length > 1) differ.push(`${label} differ (${values.join(', ')})`);
  }
  return differ.length ? `not controlled: ${differ.join('; ')}` : 'controlled: same scenario, day and seed';
}

// A stored run's MCAP files for the runs table: [path under /api/v1/runs/{id}, test id name,
// download file name]. The run's export always; its live scan recording (GET .../scans.mcap,
// server/PROTOCOL.md "Scan recording") when the runs JSON says the file is complete.
export function runFileDownloads(r) {
  const out = [['/export?format=mcap', 'run-mcap', `run${r.id}.mcap`]];
  if (r.scan_recording && r.scan_recording.state === 'complete') out.push(['/scans.mcap', 'scans-mcap', `run-${r.id}-scans.mcap`]);
  return out;
}
