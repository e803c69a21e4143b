// Pure formatting helpers (no DOM): numbers, units, navigator reasons. Unit-tested in node.

export const NAVIGATORS = ['odometry', 'geometric', 'magnetic', 'mnpc'];
export const NAVIGATOR_LABELS = {
  odometry: 'Odometry', geometric: 'Geometric', magnetic: 'Magnetic', mnpc: 'MNPC',
};
export const NAVIGATOR_COLORS = {
  odometry: '#8c6d1f', geometric: '#1f77b4', magnetic: '#d62728', mnpc: '#2ca02c',
};
// The paper's order of priority constants (config nav.arbiter.alpha_*), for stored samples that
// record only the winner.
export const METHODS = [
  ['dcs', 'DCS (paper: highest priority drives)'],
  ['dcs_hysteresis', 'DCS + hysteresis (extension)'],
  ['dcs_recovery', 'DCS + recovery (extension)'],
  ['mnpc', 'MNPC only'],
  ['magnetic', 'Magnetic only'],
  ['geometric', 'Geometric only'],
  ['odometry', 'Odometry only'],
];
// What each method is, in a short label, and what it adds to the paper (the status line's
// tooltip). Unknown names are shown as they are.
export const METHOD_INFO = {
  dcs: ['DCS (paper)', 'The paper\'s method: the eligible navigator with the highest priority drives (Akai et al. 2014, eqs. 5-6).'],
  dcs_hysteresis: ['DCS + hysteresis', 'The paper\'s rule plus a dwell time: a higher-priority navigator takes control back only after it has been eligible for a while (against chattering).'],
  dcs_recovery: ['DCS + recovery', 'The paper\'s rule plus three extensions: more than 1.0 m off the path, the robot re-acquires its lateral offset when the last 3 m of both windows agree on one offset that drift can explain, and the LIDAR navigators steer it back; returns that moved into space an earlier scan saw free (people walking alongside) are left out of the windows; the compass bias learned along walls is taken out where only the compass steers (nav/README.md "Recovery", "Moving returns", "Compass bias").'],
  mnpc: ['MNPC only', 'One navigator always drives (the paper\'s comparison run).'],
  magnetic: ['Magnetic only', 'One navigator always drives (the paper\'s comparison run).'],
  geometric: ['Geometric only', 'One navigator always drives (the paper\'s comparison run).'],
  odometry: ['Odometry only', 'One navigator always drives (the paper\'s comparison run).'],
};

// {label, adds} of a method name; `isDefault` marks the server's default (server.default_method).
export function methodInfo(name, isDefault = false) {
  const [label, adds] = METHOD_INFO[name] || [String(name || '—'), ''];
  return { label: isDefault ? `${label} (default)` : label, adds };
}

export const MISSION_LABELS = {
  idle: 'Idle', teaching: 'Teaching', repeating: 'Repeating', paused: 'Paused',
  obstacle_stop: 'Obstacle stop', estopped: 'E-STOPPED', done: 'Done', failed: 'Failed',
};

export function isNum(v) {
  return typeof v === 'number' && Number.isFinite(v);
}

// fmt(1.23456, 2) -> "1.23"; null/NaN -> "—".
export function fmt(v, digits = 2, unit = '') {
  if (!isNum(v)) return '—';
  return v.toFixed(digits) + (unit ? ' ' + unit : '');
}

export function deg(rad) {
  return isNum(rad) ? (rad * 180) / Math.PI : null;
}

// Why a navigator is ineligible, in words, with the evidence against the threshold.
// n: one entry of state.navigators. Returns {short, evidence}.
export function reasonText(n) {
  if (!n || n.eligible) return { short: 'eligible', evidence: '' };
  if (n.eligible === null || n.eligible === undefined) return { short: 'not recorded', evidence: '' };
  const v = n.why_not_value;
  const th = n.why_not_threshold;
  switch (n.why_not) {
    case 'lidar_left_difference':
      return { short: 'LIDAR left differs from map', evidence: `|dgl| ${fmt(v, 2)} m > ${fmt(th, 1)} m` };
    case 'lidar_right_difference':
      return { short: 'LIDAR right differs from map', evidence: `|dgr| ${fmt(v, 2)} m > ${fmt(th, 1)} m` };
    case 'lidar_left_presence':
      return { short: 'Left landmark present in only one of map/scan', evidence: 'gl absent on one side' };
    case 'lidar_right_presence':
      return { short: 'Right landmark present in only one of map/scan', evidence: 'gr absent on one side' };
    case 'lidar_stale':
      return { short: 'LIDAR stale', evidence: `age ${fmt(v, 2)} s > ${fmt(th, 2)} s` };
    case 'magnetometer_pm':
      return { short: 'Magnetic concordance too low', evidence: `pm ${fmt(v, 4)} < ${fmt(th, 3)}` };
    case 'magnetometer_stale':
      return { short: 'Magnetometer stale', evidence: `age ${fmt(v, 2)} s > ${fmt(th, 2)} s` };
    case 'odometry_stale':
      return { short: 'Odometry stale', evidence: `age ${fmt(v, 2)} s > ${fmt(th, 2)} s` };
    case 'no_lateral_offset':
      return { short: 'No lateral landmark on either side', evidence: 'gl, gr absent in map and scan' };
    default:
      return { short: String(n.why_not || 'ineligible'), evidence: isNum(v) ? `${fmt(v, 3)} vs ${fmt(th, 3)}` : '' };
  }
}

// Which sensors each navigator uses (method.md §5), for the card's evidence lines.
export const USES = {
  odometry: ['odometry'],
  geometric: ['lidar', 'odometry'],
  magnetic: ['magnetometer'],
  mnpc: ['magnetometer', 'lidar'],
};

// Exponential backoff for reconnects: 0.5 s, 1, 2, 4, 8, capped at maxS.
// The front-edge gain of one window (state evidence.gl_gain / gr_gain, PROTOCOL.md): '' for the
// paper's difference (gain 1 or unknown), else how the side's offset was read.
export function edgeNote(gain) {
  if (!isNum(gain) || gain === 1) return '';
  return gain === 0 ? ' (front edge: no offset)' : ` (front edge: offset = diff / ${gain.toFixed(2)})`;
}

export function backoffDelayS(attempt, baseS = 0.5, maxS = 8) {
  return Math.min(maxS, baseS * 2 ** Math.max(0, attempt));
}

// Run statistics in the paper's Table 2 form, "mean (std)".
export function meanStd(mean, std, digits = 3) {
  if (!isNum(mean)) return '—';
  return isNum(std) ? `${mean.toFixed(digits)} (${std.toFixed(digits)})` : mean.toFixed(digits);
}

// Mean and population standard deviation of the finite numbers in xs.
export function summarize(xs) {
  const v = xs.filter(isNum);
  if (v.length === 0) return { n: 0, mean: null, std: null };
  const mean = v.reduce((a, b) => a + b, 0) / v.length;
  const std = Math.sqrt(v.reduce((a, b) => a + (b - mean) ** 2, 0) / v.length);
  return { n: v.length, mean, std };
}

export function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}

// A point given as [x, y], {x_m, y_m} or {x, y}.
export function pt(p) {
  if (Array.isArray(p)) return [p[0], p[1]];
  if (p && isNum(p.x_m)) return [p.x_m, p.y_m];
  if (p && isNum(p.x)) return [p.x, p.y];
  return [NaN, NaN];
}

// Why dcs_recovery drives as it does: the recovered offset, the moving returns left out of the
// windows and the compass bias taken out (nav/README.md "Recovery", "Moving returns", "Compass bias").
export function recoveryWhy(s) {
  const parts = [s.recovery && s.recovery.state === 'active' ? `recovered offset ${fmt(s.recovery.offset_m, 2)} m` : 'highest eligible priority, recovery ready'];
  const dr = s.dynamic_returns;
  if (dr && isNum(dr.moved_in) && dr.moved_in > 0) parts.push(`${dr.moved_in} moving returns ignored`);
  const cb = s.compass_bias;
  if (cb && cb.state !== 'off' && cb.state !== 'learning' && isNum(cb.bias_rad)) {
    // Faded with travel since it was learned (nav.compass_bias.fade_length_meters): say so.
    const faded = isNum(cb.learned_bias_rad) && isNum(cb.travel_since_learned_m) && Math.abs(cb.learned_bias_rad - cb.bias_rad) >= 0.05 * Math.PI / 180;
    parts.push(`compass bias ${fmt(cb.bias_rad * 180 / Math.PI, 1)}°` +
      (faded ? ` (learned ${fmt(cb.learned_bias_rad * 180 / Math.PI, 1)}° ${fmt(cb.travel_since_learned_m, 0)} m back)` : ''));
  }
  return parts.join(', ');
}
