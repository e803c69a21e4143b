/* MagNav base link v1: the base side (reference implementation, C99, no allocation, no OS).
 *
 * Flash it on the base's microcontroller or run it on the base's computer (posix_main.c): feed
 * it the bytes from the serial line, call magnav_base_tick() from a timer, and give it the two
 * hooks below. The protocol is documented in ../PROTOCOL.md; the supervisor side is
 * ../base_link.h.
 *
 * Watchdog: when no valid command (V or S) has been accepted for watchdog_us, the wheels are
 * stopped (set_wheel_speeds(0, 0)) and every telemetry line carries flag 1 until the next V.
 * Not thread-safe: call everything from one context (or mask the UART interrupt around tick).
 */
#ifndef MAGNAV_BASE_H
#define MAGNAV_BASE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MAGNAV_BASE_LINE_MAX 96

#define MAGNAV_BASE_FLAG_WATCHDOG 1u /* wheels stopped: commands stopped coming */
#define MAGNAV_BASE_FLAG_REFUSED 2u  /* the last command line was refused (checksum, seq, range) */

typedef struct magnav_base_config {
  const char* name;              /* identity reported by I (no ',' or '*') */
  uint32_t watchdog_us;          /* stop the wheels after this long without a command */
  uint32_t telemetry_period_us;  /* one T line per period */
  int32_t max_speed_mm_s;        /* |v| limit; a command beyond it is refused */
  int32_t max_turn_mrad_s;       /* |omega| limit */
  int32_t track_mm;              /* wheel separation, for (v, omega) -> wheel speeds */
  int32_t ticks_per_rev_left, ticks_per_rev_right;
  uint32_t battery_period_us;    /* one B line per period when read_battery is set; 0: none */
} magnav_base_config;

typedef struct magnav_base_hooks {
  /* Wheel surface speeds [mm/s], left and right; called on every change (and 0, 0 on stop). */
  void (*set_wheel_speeds)(void* user, int32_t left_mm_s, int32_t right_mm_s);
  /* Cumulative encoder ticks (wrapping int32 counters). */
  void (*read_ticks)(void* user, int32_t* left, int32_t* right);
  /* Bytes to the serial line (a whole line per call). */
  void (*write)(void* user, const char* bytes, size_t n);
  void* user;
  /* Optional (NULL: the base reports no battery). The battery's voltage [mV] and state of charge
   * [%], each -1 when not measured; return 0 when there is no reading now (no B line is sent). */
  int (*read_battery)(void* user, int32_t* voltage_mv, int32_t* charge_pct);
} magnav_base_hooks;

typedef struct magnav_base {
  magnav_base_config cfg;
  magnav_base_hooks hooks;
  char line[MAGNAV_BASE_LINE_MAX];
  size_t line_len;
  int line_overflow;
  int have_seq;
  uint32_t last_seq;
  uint32_t last_command_us;
  uint32_t next_telemetry_us;
  int watchdog_tripped;
  int refused;
  uint32_t lines_refused;
  uint32_t now_us;
  uint32_t next_battery_us;
} magnav_base;

void magnav_base_init(magnav_base* b, const magnav_base_config* cfg, const magnav_base_hooks* hooks,
                      uint32_t now_us);
/* Bytes from the serial line, any split. */
void magnav_base_feed(magnav_base* b, const char* bytes, size_t n);
/* Call often (every millisecond or faster) with the base's microsecond clock (wraps at 2^32). */
void magnav_base_tick(magnav_base* b, uint32_t now_us);

/* "*XX\n" checksum of a payload: XOR of its bytes, two uppercase hex digits. */
unsigned magnav_base_checksum(const char* payload, size_t n);

#ifdef __cplusplus
}
#endif

#endif
