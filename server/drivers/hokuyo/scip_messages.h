#pragma once
// SCIP 2.0 messages on top of the framing (scip_parser.h): parameter lists (VV/PP/II), the
// sensor parameters from PP, command strings, and scans (MD/GD 3-character, MS/GS 2-character).
// Pure functions: values or an error string that names what is wrong.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/drivers/hokuyo/scip_parser.h"

namespace magnav::drivers::hokuyo {

// KEY -> VALUE of a VV/PP/II response, in the sensor's order of keys lost (map).
using ScipParameters = std::map<std::string, std::string>;

// Parses the body of a VV/PP/II response (lines "KEY:VALUE", checksums already checked).
// false and *error on a line without ':' or a repeated key.
bool parse_parameters(const ScipResponse& r, ScipParameters* out, std::string* error);

// The geometry and limits a scan is decoded with, from PP. Steps count counter-clockwise seen
// from above; step AFRT points forward; ARES steps make a full turn.
struct SensorParameters {
  std::string model;        // MODL
  int dmin_mm = 0;          // DMIN: readings below are invalid (error codes on the UTM-30LX)
  int dmax_mm = 0;          // DMAX: readings above are invalid
  int ares = 0;             // ARES: steps per 360 deg
  int amin = 0;             // AMIN: first measurable step
  int amax = 0;             // AMAX: last measurable step
  int afrt = 0;             // AFRT: the forward step
  int scan_rpm = 0;         // SCAN: motor speed [rpm]; scan rate = SCAN / 60 [Hz]

  double step_angle_rad(double step) const;
  double scan_rate_hz() const { return scan_rpm / 60.0; }
};

// Takes the seven PP keys; every one must be present, a whole number, and consistent
// (0 <= AMIN <= AFRT <= AMAX < ARES, 0 < DMIN < DMAX, SCAN > 0).
bool parse_sensor_parameters(const ScipParameters& pp, SensorParameters* out, std::string* error);

// Command strings (with their LF). start/end are steps, cluster 1..99 steps per beam,
// interval 0..9 scans skipped between sent ones, count 0..99 scans (0 = until QT).
std::string md_command(int start_step, int end_step, int cluster, int interval, int count);
std::string gd_command(int start_step, int end_step, int cluster);

// What an MD/GD/MS/GS echo asked for.
struct ScanRequest {
  std::string code;  // MD, MS, GD, GS
  int start_step = 0;
  int end_step = 0;
  int cluster = 1;
  int remaining = -1;  // MD/MS: the echo's scan count (00 = unbounded); -1 for GD/GS
  int chars_per_value() const { return code == "MS" || code == "GS" ? 2 : 3; }
  int beam_count() const { return (end_step - start_step) / cluster + 1; }
};
bool parse_scan_echo(std::string_view echo, ScanRequest* out, std::string* error);

// A decoded scan in the sensor's terms plus the geometry from PP.
struct RawScan {
  ScanRequest request;
  std::uint32_t timestamp_ms24 = 0;  // the sensor's 24-bit millisecond counter
  std::vector<std::uint32_t> values_mm;  // raw readings (error codes included)
};

// True when r is a data response of MD/MS (status 99) or GD/GS (status 00) with a body.
bool is_scan_response(const ScipResponse& r);
// Decodes a checked data response: the echo's request, the timestamp line, and exactly
// beam_count() values. false and *error when the sizes do not match or a character is invalid.
bool decode_scan(const ScipResponse& r, RawScan* out, std::string* error);

// Decodes the TM1 response's 24-bit time.
bool decode_tm1(const ScipResponse& r, std::uint32_t* time_ms24, std::string* error);

// The meaning of a status code for a command (for error messages): "00" ok, "0E"/"02"...
std::string describe_status(std::string_view code, std::string_view status);

}  // namespace magnav::drivers::hokuyo
