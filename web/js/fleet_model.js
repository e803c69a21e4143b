// The fleet view's model, pure (no DOM, no network): MQTT messages of protocol magnav-fleet/1
// (server/PROTOCOL.md "Fleet (MQTT)") in, one row per robot out. Unit-tested in node.

// "<prefix>/<version>/<manufacturer>/<serial>/<topic>[/estop]" -> parts, or null.
export function parseTopic(topic, prefix) {
  if (!topic.startsWith(prefix + '/')) return null;
  const rest = topic.slice(prefix.length + 1).split('/');
  if (rest.length < 3) return null;
  const [manufacturer, serial, ...kind] = rest;
  return { manufacturer, serial, key: `${manufacturer}/${serial}`, kind: kind.join('/') };
}

// A robot is offline when its connection says so, stale when no state came for staleS.
export function robotStatus(robot, nowMs, staleS = 3.5) {
  if (!robot.connection || robot.connection === 'OFFLINE' || robot.connection === 'CONNECTIONBROKEN') return 'offline';
  if (!robot.stateAtMs || nowMs - robot.stateAtMs > staleS * 1000) return 'stale';
  return 'online';
}

// The battery cell: what a real base reports (percent and/or volts); '—' when none does
// (always in simulation: batteryState is null).
export function batteryText(state) {
  const b = state && state.batteryState;
  if (!b) return '—';
  const parts = [];
  if (typeof b.batteryCharge === 'number') parts.push(`${b.batteryCharge.toFixed(0)} %`);
  if (typeof b.batteryVoltage === 'number') parts.push(`${b.batteryVoltage.toFixed(1)} V`);
  return parts.length ? parts.join(' · ') : '—';
}

export class FleetModel {
  constructor(prefix = 'magnav/v2') {
    this.prefix = prefix;
    this.robots = new Map(); // key -> row
  }

  robot(parts) {
    let r = this.robots.get(parts.key);
    if (!r) {
      r = { key: parts.key, manufacturer: parts.manufacturer, serial: parts.serial, connection: null, state: null,
        stateAtMs: 0, pose: null, mapId: '', lastRun: null };
      this.robots.set(parts.key, r);
    }
    return r;
  }

  // Applies one message; returns the row it changed, or null (not ours, unreadable).
  apply(topic, text, nowMs) {
    const parts = parseTopic(topic, this.prefix);
    if (!parts) return null;
    let msg;
    try { msg = JSON.parse(text); } catch { return null; }
    if (!msg || typeof msg !== 'object') return null;
    const r = this.robot(parts);
    if (parts.kind === 'connection') {
      r.connection = msg.connectionState || null;
    } else if (parts.kind === 'state') {
      r.state = msg;
      r.stateAtMs = nowMs;
      if (msg.agvPosition && msg.agvPosition.positionInitialized) {
        r.pose = msg.agvPosition;
        r.mapId = msg.agvPosition.mapId || '';
      }
    } else if (parts.kind === 'visualization') {
      if (msg.agvPosition && msg.agvPosition.positionInitialized) {
        r.pose = msg.agvPosition;
        r.mapId = msg.agvPosition.mapId || '';
      }
    } else if (parts.kind === 'runs') {
      r.lastRun = msg;
    } else {
      return null;
    }
    return r;
  }

  rows() {
    return [...this.robots.values()].sort((a, b) => a.key.localeCompare(b.key));
  }

  // The map is drawn when every robot with a pose is on the same map (route); else null.
  sharedMap() {
    const ids = new Set(this.rows().filter((r) => r.pose).map((r) => r.mapId));
    return ids.size === 1 ? [...ids][0] : null;
  }

  estopTopic(key) { return `${this.prefix}/${key}/instantActions/estop`; }
}

// The e-stop instant action (any payload on instantActions/estop stops; this one is readable).
export function estopMessage(actionId, nowMs) {
  return JSON.stringify({
    headerId: 0, timestamp: new Date(nowMs).toISOString(), version: '2.0.0', protocol: 'magnav-fleet/1',
    actions: [{ actionId, actionType: 'estop', blockingType: 'HARD', actionParameters: [] }],
  });
}
