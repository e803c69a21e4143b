// Profiles along the travel distance d (uPlot, vendored): priorities (paper Fig. 8), magnetic
// profile map bz vs measured bz with pm (Fig. 11), and the g profile (gl, gr map vs scan).
import { NAVIGATORS, NAVIGATOR_COLORS, NAVIGATOR_LABELS } from './format.js';

let uPlot = null;
export async function loadCharts() {
  try {
    uPlot = (await import('../vendor/uplot/uPlot.esm.js')).default;
    return true;
  } catch (e) {
    console.warn('uPlot not available (run tools/install-deps.sh):', e.message);
    return false;
  }
}

const axisX = { label: 'travel distance d [m]', size: 36 };

function makeChart(el, opts) {
  if (!uPlot) {
    el.textContent = 'Charts unavailable: web/vendor/uplot is missing (run tools/install-deps.sh).';
    return null;
  }
  const w = Math.max(200, el.clientWidth);
  const chart = new uPlot({ width: w, height: opts.height || 170, scales: { x: { time: false }, ...opts.scales }, axes: opts.axes, series: opts.series, legend: { live: true }, cursor: { drag: { x: true, y: false } } }, opts.empty, el);
  new ResizeObserver(() => {
    const ww = Math.max(200, el.clientWidth);
    if (Math.abs(ww - chart.width) > 4) chart.setSize({ width: ww, height: opts.height || 170 });
  }).observe(el);
  return chart;
}

export class Charts {
  constructor(els, model) {
    this.model = model;
    this.version = -1;
    const stepped = uPlot ? uPlot.paths.stepped({ align: 1 }) : undefined;
    this.priority = makeChart(els.priority, {
      height: 190,
      scales: { p: { range: [-0.2, 4.6] } },
      axes: [axisX, { scale: 'p', label: 'priority p_i', size: 50 }],
      series: [
        { label: 'd [m]', value: (u, v) => (v == null ? '—' : v.toFixed(1)) },
        ...NAVIGATORS.map((n, i) => ({ label: NAVIGATOR_LABELS[n], scale: 'p', stroke: NAVIGATOR_COLORS[n], width: 2, paths: stepped, spanGaps: false, points: { show: false }, value: (u, v) => (v == null ? '—' : v.toFixed(0)), _idx: i })),
        { label: 'winner', scale: 'p', stroke: '#000', width: 1, dash: [4, 3], paths: stepped, points: { show: false } },
      ],
      empty: [[], [], [], [], [], []],
    });
    this.magnetic = makeChart(els.magnetic, {
      height: 190,
      scales: { bz: { auto: true }, pm: { range: [0.99, 1.0005] } },
      axes: [axisX, { scale: 'bz', label: 'bz [G]', size: 60 }, { scale: 'pm', side: 1, label: 'pm', size: 60, grid: { show: false } }],
      series: [
        { label: 'd [m]' },
        { label: 'bz map', scale: 'bz', stroke: '#1f4e9a', width: 2, points: { show: false } },
        { label: 'bz measured', scale: 'bz', stroke: '#d62728', width: 1.5, points: { show: false } },
        { label: 'pm', scale: 'pm', stroke: '#2ca02c', width: 1, points: { show: false } },
        { label: 'pm threshold', scale: 'pm', stroke: '#2ca02c', dash: [6, 4], width: 1, points: { show: false } },
      ],
      empty: [[], [], [], [], []],
    });
    this.geometric = makeChart(els.geometric, {
      height: 170,
      scales: { g: { auto: true } },
      axes: [axisX, { scale: 'g', label: 'g [m]', size: 50 }],
      series: [
        { label: 'd [m]' },
        { label: 'gl map', scale: 'g', stroke: '#1f77b4', width: 2, points: { show: false } },
        { label: 'gl scan', scale: 'g', stroke: '#1f77b4', dash: [3, 2], width: 1.5, points: { show: false } },
        { label: 'gr map', scale: 'g', stroke: '#ff7f0e', width: 2, points: { show: false } },
        { label: 'gr scan', scale: 'g', stroke: '#ff7f0e', dash: [3, 2], width: 1.5, points: { show: false } },
      ],
      empty: [[], [], [], [], []],
    });
  }

  update(force = false) {
    const pr = this.model.profile;
    if (!force && pr.version === this.version) return;
    this.version = pr.version;
    const x = pr.x;
    const th = (this.model.state && this.model.state.evidence && this.model.state.evidence.pm_threshold) || 0.998;
    if (this.priority) this.priority.setData([x, ...pr.p, pr.winner]);
    if (this.magnetic) this.magnetic.setData([x, pr.bz_n, pr.bz_t, pr.pm, x.map(() => th)]);
    if (this.geometric) this.geometric.setData([x, pr.gl_n, pr.gl_t, pr.gr_n, pr.gr_t]);
  }
}
