// Binary scan frame (PROTOCOL.md): little-endian
//   0 magic "MNSC" | 4 uint32 version=1 | 8 f64 stamp_s | 16 f64 angle_min_rad
//   24 f64 angle_increment_rad | 32 uint32 N | 36 f32[N] ranges_m (NaN invalid)
// Pure: unit-tested in node.

export const SCAN_HEADER_BYTES = 36;

export function parseScan(buffer) {
  const ab = buffer instanceof ArrayBuffer ? buffer : buffer.buffer.slice(buffer.byteOffset, buffer.byteOffset + buffer.byteLength);
  if (ab.byteLength < SCAN_HEADER_BYTES) throw new Error(`scan frame too short: ${ab.byteLength} bytes`);
  const dv = new DataView(ab);
  const magic = String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3));
  if (magic !== 'MNSC') throw new Error(`scan frame: bad magic '${magic}'`);
  const version = dv.getUint32(4, true);
  if (version !== 1) throw new Error(`scan frame: unsupported version ${version}`);
  const stamp_s = dv.getFloat64(8, true);
  const angle_min_rad = dv.getFloat64(16, true);
  const angle_increment_rad = dv.getFloat64(24, true);
  const n = dv.getUint32(32, true);
  if (ab.byteLength < SCAN_HEADER_BYTES + 4 * n) throw new Error(`scan frame: ${n} beams need ${SCAN_HEADER_BYTES + 4 * n} bytes, got ${ab.byteLength}`);
  const ranges = new Float32Array(n);
  for (let i = 0; i < n; i++) ranges[i] = dv.getFloat32(SCAN_HEADER_BYTES + 4 * i, true);
  return { stamp_s, angle_min_rad, angle_increment_rad, ranges };
}

export function encodeScan({ stamp_s, angle_min_rad, angle_increment_rad, ranges }) {
  const n = ranges.length;
  const ab = new ArrayBuffer(SCAN_HEADER_BYTES + 4 * n);
  const dv = new DataView(ab);
  'MNSC'.split('').forEach((c, i) => dv.setUint8(i, c.charCodeAt(0)));
  dv.setUint32(4, 1, true);
  dv.setFloat64(8, stamp_s, true);
  dv.setFloat64(16, angle_min_rad, true);
  dv.setFloat64(24, angle_increment_rad, true);
  dv.setUint32(32, n, true);
  for (let i = 0; i < n; i++) dv.setFloat32(SCAN_HEADER_BYTES + 4 * i, ranges[i], true);
  return ab;
}

// Scan points in the world, given the pose the scan is drawn at. Returns Float64Array [x0,y0,...].
export function scanToWorld(scan, pose, forwardOffsetM = 0) {
  const out = [];
  const c = Math.cos(pose.theta_rad);
  const s = Math.sin(pose.theta_rad);
  const ox = pose.x_m + forwardOffsetM * c;
  const oy = pose.y_m + forwardOffsetM * s;
  for (let i = 0; i < scan.ranges.length; i++) {
    const r = scan.ranges[i];
    if (!Number.isFinite(r)) continue;
    const a = scan.angle_min_rad + i * scan.angle_increment_rad;
    const lx = r * Math.cos(a);
    const ly = r * Math.sin(a);
    out.push(ox + c * lx - s * ly, oy + s * lx + c * ly);
  }
  return out;
}
