/* MagNav base link v1, base side. See magnav_base.h and ../PROTOCOL.md. */
#include "magnav_base.h"

#include <stdio.h>
#include <string.h>

unsigned magnav_base_checksum(const char* p, size_t n) {
  unsigned x = 0;
  size_t i;
  for (i = 0; i < n; ++i) x ^= (unsigned char)p[i];
  return x;
}

static void send_line(magnav_base* b, const char* payload) {
  char buf[MAGNAV_BASE_LINE_MAX + 8];
  const size_t n = strlen(payload);
  const int len = snprintf(buf, sizeof buf, "%s*%02X\n", payload, magnav_base_checksum(payload, n));
  if (len > 0 && (size_t)len < sizeof buf) b->hooks.write(b->hooks.user, buf, (size_t)len);
}

static void stop_wheels(magnav_base* b) { b->hooks.set_wheel_speeds(b->hooks.user, 0, 0); }

void magnav_base_init(magnav_base* b, const magnav_base_config* cfg, const magnav_base_hooks* hooks,
                      uint32_t now_us) {
  memset(b, 0, sizeof *b);
  b->cfg = *cfg;
  b->hooks = *hooks;
  b->now_us = now_us;
  b->last_command_us = now_us;
  b->next_telemetry_us = now_us + cfg->telemetry_period_us;
  b->next_battery_us = now_us + cfg->battery_period_us;
  b->watchdog_tripped = 1; /* no command yet: stopped */
  stop_wheels(b);
}

static int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

/* Parses a decimal integer field; returns the position after it or NULL. */
static const char* parse_long(const char* p, const char* end, long long* out) {
  int neg = 0, digits = 0;
  long long v = 0;
  if (p < end && (*p == '-' || *p == '+')) neg = (*p++ == '-');
  while (p < end && *p >= '0' && *p <= '9') {
    if (v > 100000000000LL) return NULL;
    v = v * 10 + (*p++ - '0');
    ++digits;
  }
  if (!digits) return NULL;
  *out = neg ? -v : v;
  return p;
}

static void refuse(magnav_base* b, const char* why) {
  char msg[MAGNAV_BASE_LINE_MAX];
  ++b->lines_refused;
  b->refused = 1;
  snprintf(msg, sizeof msg, "E,%s", why);
  send_line(b, msg);
}

/* Accepts seq when it is newer than the last accepted one (mod 2^32, within half the range). */
static int seq_is_new(const magnav_base* b, uint32_t seq) {
  if (!b->have_seq) return 1;
  {
    const uint32_t d = seq - b->last_seq;
    return d != 0 && d < 0x80000000u;
  }
}

static void handle_line(magnav_base* b, const char* s, size_t n) {
  const char* star;
  const char* end;
  long long seq = 0, v = 0, w = 0;
  const char* p;
  int hi, lo;
  if (n > 0 && s[n - 1] == '\r') --n;
  if (n < 4 || s[n - 3] != '*') {
    refuse(b, "no checksum");
    return;
  }
  star = s + n - 3;
  hi = hex_digit(star[1]);
  lo = hex_digit(star[2]);
  if (hi < 0 || lo < 0 || (unsigned)(hi * 16 + lo) != magnav_base_checksum(s, (size_t)(star - s))) {
    refuse(b, "checksum");
    return;
  }
  end = star;
  if (end - s < 3 || s[1] != ',') {
    refuse(b, "malformed");
    return;
  }
  p = parse_long(s + 2, end, &seq);
  if (!p || seq < 0 || seq > 0xFFFFFFFFLL) {
    refuse(b, "bad seq");
    return;
  }
  switch (s[0]) {
    case 'V':
      if (*p++ != ',' || !(p = parse_long(p, end, &v)) || *p++ != ',' || !(p = parse_long(p, end, &w)) ||
          p != end) {
        refuse(b, "malformed V");
        return;
      }
      if (v > b->cfg.max_speed_mm_s || v < -b->cfg.max_speed_mm_s || w > b->cfg.max_turn_mrad_s ||
          w < -b->cfg.max_turn_mrad_s) {
        refuse(b, "out of range");
        return;
      }
      break;
    case 'S':
    case 'Q':
      if (p != end) {
        refuse(b, "malformed");
        return;
      }
      break;
    default:
      refuse(b, "unknown");
      return;
  }
  if (!seq_is_new(b, (uint32_t)seq)) {
    refuse(b, "stale seq");
    return;
  }
  b->have_seq = 1;
  b->last_seq = (uint32_t)seq;
  b->refused = 0;
  if (s[0] == 'Q') {
    char msg[MAGNAV_BASE_LINE_MAX];
    snprintf(msg, sizeof msg, "I,1,%s,%ld,%ld,%ld", b->cfg.name, (long)b->cfg.ticks_per_rev_left,
             (long)b->cfg.ticks_per_rev_right, (long)b->cfg.track_mm);
    send_line(b, msg);
    return;
  }
  b->last_command_us = b->now_us;
  b->watchdog_tripped = 0;
  if (s[0] == 'S') {
    stop_wheels(b);
  } else {
    /* Differential drive: left = v - omega * track / 2, right = v + omega * track / 2. */
    const long long half = (w * b->cfg.track_mm) / 2000; /* mrad/s * mm / 1000 / 2 = mm/s */
    b->hooks.set_wheel_speeds(b->hooks.user, (int32_t)(v - half), (int32_t)(v + half));
  }
}

void magnav_base_feed(magnav_base* b, const char* bytes, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) {
    const char c = bytes[i];
    if (c == '\n') {
      if (b->line_overflow) {
        refuse(b, "line too long");
      } else if (b->line_len > 0) {
        handle_line(b, b->line, b->line_len);
      }
      b->line_len = 0;
      b->line_overflow = 0;
    } else if (b->line_len < MAGNAV_BASE_LINE_MAX) {
      b->line[b->line_len++] = c;
    } else {
      b->line_overflow = 1;
    }
  }
}

/* The optional B line: only with a read_battery hook, a period and a reading in range. */
static void battery_tick(magnav_base* b, uint32_t now_us) {
  int32_t mv = -1, pct = -1;
  char msg[MAGNAV_BASE_LINE_MAX];
  if (!b->hooks.read_battery || b->cfg.battery_period_us == 0) return;
  if ((int32_t)(now_us - b->next_battery_us) < 0) return;
  b->next_battery_us = now_us + b->cfg.battery_period_us;
  if (!b->hooks.read_battery(b->hooks.user, &mv, &pct)) return;
  if (mv < -1 || mv > 1000000) mv = -1;
  if (pct < -1 || pct > 100) pct = -1;
  if (mv == -1 && pct == -1) return;
  snprintf(msg, sizeof msg, "B,%ld,%ld", (long)mv, (long)pct);
  send_line(b, msg);
}

void magnav_base_tick(magnav_base* b, uint32_t now_us) {
  b->now_us = now_us;
  if (!b->watchdog_tripped && now_us - b->last_command_us > b->cfg.watchdog_us) {
    b->watchdog_tripped = 1;
    stop_wheels(b);
  }
  if ((int32_t)(now_us - b->next_telemetry_us) >= 0) {
    char msg[MAGNAV_BASE_LINE_MAX];
    int32_t l = 0, r = 0;
    unsigned flags = (b->watchdog_tripped ? MAGNAV_BASE_FLAG_WATCHDOG : 0u) |
                     (b->refused ? MAGNAV_BASE_FLAG_REFUSED : 0u);
    b->hooks.read_ticks(b->hooks.user, &l, &r);
    snprintf(msg, sizeof msg, "T,%lu,%ld,%ld,%lu,%u", (unsigned long)now_us, (long)l, (long)r,
             (unsigned long)b->last_seq, flags);
    send_line(b, msg);
    b->next_telemetry_us += b->cfg.telemetry_period_us;
    /* After a long stall, do not send a burst: resynchronise the schedule. */
    if ((int32_t)(now_us - b->next_telemetry_us) > (int32_t)b->cfg.telemetry_period_us) {
      b->next_telemetry_us = now_us + b->cfg.telemetry_period_us;
    }
  }
  battery_tick(b, now_us);
}
