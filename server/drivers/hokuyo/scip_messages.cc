#include "server/drivers/hokuyo/scip_messages.h"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace magnav::drivers::hokuyo {
namespace {

bool whole_number(std::string_view s, int* out) {
  if (s.empty()) return false;
  long long v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || v < -1000000000 || v > 1000000000) {
    return false;
  }
  *out = static_cast<int>(v);
  return true;
}

bool digits(std::string_view s, int* out) {
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  return whole_number(s, out);
}

}  // namespace

bool parse_parameters(const ScipResponse& r, ScipParameters* out, std::string* error) {
  ScipParameters p;
  for (const std::string& line : r.lines) {
    const auto colon = line.find(':');
    if (colon == std::string::npos || colon == 0) {
      *error = r.code + ": line '" + line + "' has no 'KEY:' prefix";
      return false;
    }
    std::string key = line.substr(0, colon);
    if (!p.emplace(key, line.substr(colon + 1)).second) {
      *error = r.code + ": key " + key + " appears twice";
      return false;
    }
  }
  *out = std::move(p);
  return true;
}

double SensorParameters::step_angle_rad(double step) const {
  return (step - afrt) * 2.0 * M_PI / ares;
}

bool parse_sensor_parameters(const ScipParameters& pp, SensorParameters* out, std::string* error) {
  SensorParameters s;
  struct Key {
    const char* name;
    int* field;
  };
  const Key keys[] = {{"DMIN", &s.dmin_mm}, {"DMAX", &s.dmax_mm}, {"ARES", &s.ares},
                      {"AMIN", &s.amin},    {"AMAX", &s.amax},    {"AFRT", &s.afrt},
                      {"SCAN", &s.scan_rpm}};
  for (const Key& k : keys) {
    const auto it = pp.find(k.name);
    if (it == pp.end()) {
      *error = std::string("PP: ") + k.name + " is missing";
      return false;
    }
    if (!whole_number(it->second, k.field)) {
      *error = std::string("PP: ") + k.name + " '" + it->second + "' is not a whole number";
      return false;
    }
  }
  if (const auto it = pp.find("MODL"); it != pp.end()) s.model = it->second;
  if (!(s.ares > 0 && s.amin >= 0 && s.amin <= s.afrt && s.afrt <= s.amax && s.amax < s.ares)) {
    *error = "PP: steps inconsistent (need 0 <= AMIN <= AFRT <= AMAX < ARES; got AMIN " +
             std::to_string(s.amin) + " AFRT " + std::to_string(s.afrt) + " AMAX " +
             std::to_string(s.amax) + " ARES " + std::to_string(s.ares) + ")";
    return false;
  }
  if (!(s.dmin_mm > 0 && s.dmin_mm < s.dmax_mm)) {
    *error = "PP: need 0 < DMIN < DMAX (got DMIN " + std::to_string(s.dmin_mm) + " DMAX " +
             std::to_string(s.dmax_mm) + ")";
    return false;
  }
  if (s.scan_rpm <= 0) {
    *error = "PP: SCAN " + std::to_string(s.scan_rpm) + " rpm is not positive";
    return false;
  }
  *out = std::move(s);
  return true;
}

std::string md_command(int start_step, int end_step, int cluster, int interval, int count) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "MD%04d%04d%02d%01d%02d\n", start_step, end_step, cluster,
                interval, count);
  return buf;
}

std::string gd_command(int start_step, int end_step, int cluster) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "GD%04d%04d%02d\n", start_step, end_step, cluster);
  return buf;
}

bool parse_scan_echo(std::string_view echo, ScanRequest* out, std::string* error) {
  ScanRequest q;
  const auto semi = echo.find(';');  // an optional ";tag" the host added
  std::string_view e = echo.substr(0, semi);
  q.code = std::string(e.substr(0, 2));
  const bool streaming = q.code == "MD" || q.code == "MS";
  const bool single = q.code == "GD" || q.code == "GS";
  const std::size_t want = streaming ? 15 : 12;
  if ((!streaming && !single) || e.size() != want) {
    *error = "echo '" + std::string(echo) + "' is not an MD/MS/GD/GS request";
    return false;
  }
  if (!digits(e.substr(2, 4), &q.start_step) || !digits(e.substr(6, 4), &q.end_step) ||
      !digits(e.substr(10, 2), &q.cluster)) {
    *error = "echo '" + std::string(echo) + "': steps and cluster must be digits";
    return false;
  }
  if (streaming && !digits(e.substr(13, 2), &q.remaining)) {
    *error = "echo '" + std::string(echo) + "': scan count must be digits";
    return false;
  }
  if (q.cluster == 0) q.cluster = 1;  // SCIP: 00 means no grouping
  if (q.end_step < q.start_step) {
    *error = "echo '" + std::string(echo) + "': end step before start step";
    return false;
  }
  *out = std::move(q);
  return true;
}

bool is_scan_response(const ScipResponse& r) {
  if (r.code == "MD" || r.code == "MS") return r.status == "99" && !r.lines.empty();
  if (r.code == "GD" || r.code == "GS") return r.status == "00" && !r.lines.empty();
  return false;
}

bool decode_scan(const ScipResponse& r, RawScan* out, std::string* error) {
  if (!r.ok()) {
    *error = r.error;
    return false;
  }
  if (!is_scan_response(r)) {
    *error = "echo '" + r.echo + "' status " + r.status + ": not a scan";
    return false;
  }
  if (!parse_scan_echo(r.echo, &out->request, error)) return false;
  const std::string& ts = r.lines[0];
  const auto t = ts.size() == 4 ? scip_decode(ts) : std::nullopt;
  if (!t) {
    *error = "echo '" + r.echo + "': timestamp line '" + ts + "' is not 4 SCIP characters";
    return false;
  }
  out->timestamp_ms24 = *t;
  const int w = out->request.chars_per_value();
  const std::size_t beams = static_cast<std::size_t>(out->request.beam_count());
  std::size_t chars = 0;
  for (std::size_t i = 1; i < r.lines.size(); ++i) chars += r.lines[i].size();
  if (chars != beams * static_cast<std::size_t>(w)) {
    *error = "echo '" + r.echo + "': " + std::to_string(chars) + " data characters for " +
             std::to_string(beams) + " beams of " + std::to_string(w);
    return false;
  }
  out->values_mm.resize(beams);
  // A value may straddle a line break: decode from the concatenated lines without copying.
  std::size_t line = 1, col = 0;
  for (std::size_t b = 0; b < beams; ++b) {
    std::uint32_t v = 0;
    for (int k = 0; k < w; ++k) {
      while (col >= r.lines[line].size()) {
        ++line;
        col = 0;
      }
      const int d = static_cast<unsigned char>(r.lines[line][col++]) - 0x30;
      if (d < 0 || d > 0x3F) {
        *error = "echo '" + r.echo + "': beam " + std::to_string(b) + " has a character outside 0x30..0x6F";
        return false;
      }
      v = (v << 6) | static_cast<std::uint32_t>(d);
    }
    out->values_mm[b] = v;
  }
  return true;
}

bool decode_tm1(const ScipResponse& r, std::uint32_t* time_ms24, std::string* error) {
  if (!r.ok()) {
    *error = r.error;
    return false;
  }
  if (r.code != "TM" || r.status != "00" || r.lines.size() != 1 || r.lines[0].size() != 4) {
    *error = "echo '" + r.echo + "' status " + r.status + ": not a TM1 time response";
    return false;
  }
  const auto t = scip_decode(r.lines[0]);
  if (!t) {
    *error = "TM1: time '" + r.lines[0] + "' is not SCIP characters";
    return false;
  }
  *time_ms24 = *t;
  return true;
}

std::string describe_status(std::string_view code, std::string_view status) {
  std::string s = std::string(code) + " status " + std::string(status);
  if (status == "00") return s + " (ok)";
  if (status == "99") return s + " (data)";
  if (code == "SCIP2.0" && status == "0E") return s + " (already in SCIP 2.0)";
  if (code == "BM" && status == "02") return s + " (laser already on)";
  if (code == "TM" && (status == "02" || status == "03")) return s + " (time adjust mode state)";
  if ((code == "MD" || code == "GD" || code == "MS" || code == "GS") && status == "50") {
    return s + " (hardware trouble)";
  }
  if (status == "0L" || status == "0M") return s + " (command not valid now)";
  return s + " (refused)";
}

}  // namespace magnav::drivers::hokuyo
