#include "db/sample_columns.h"

#include <charconv>
#include <cmath>
#include <cstddef>

namespace magnav::db {

namespace {

std::string num_text(double v) {
  if (std::isnan(v)) return {};
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

using Get = std::function<double(const Sample&)>;
using Set = std::function<void(Sample&, double)>;

SampleColumn real(std::string name, Get get, Set set) {
  return {std::move(name),
          [get](sql::Statement& st, int i, const Sample& s) { st.bind(i, get(s)); },
          [set](const sql::Statement& st, int c, Sample& s) { set(s, st.column_double(c)); },
          [get](const Sample& s) { return num_text(get(s)); }};
}

// A member double of Sample.
SampleColumn real(std::string name, double Sample::*m) {
  return real(std::move(name), [m](const Sample& s) { return s.*m; },
              [m](Sample& s, double v) { s.*m = v; });
}

// A 0/1 flag with kFlagUnknown stored as NULL.
SampleColumn flag(std::string name, std::function<std::uint8_t&(Sample&)> ref) {
  auto cref = [ref](const Sample& s) { return ref(const_cast<Sample&>(s)); };
  return {std::move(name),
          [cref](sql::Statement& st, int i, const Sample& s) {
            const std::uint8_t v = cref(s);
            if (v == kFlagUnknown) st.bind_null(i); else st.bind(i, static_cast<std::int64_t>(v != 0));
          },
          [ref](const sql::Statement& st, int c, Sample& s) {
            ref(s) = st.is_null(c) ? kFlagUnknown : static_cast<std::uint8_t>(st.column_int(c) != 0);
          },
          [cref](const Sample& s) {
            const std::uint8_t v = cref(s);
            return v == kFlagUnknown ? std::string() : std::string(v ? "1" : "0");
          }};
}

// Schema 2 and 4: the sample as first stored (run, time, pose, truth, winner, priorities, g, the
// command, the stop), then the true along-track position.
void add_first_columns(std::vector<SampleColumn>& c) {
  c.push_back({"run_id", [](sql::Statement& st, int i, const Sample& s) { st.bind(i, s.run_id); },
               [](const sql::Statement& st, int k, Sample& s) { s.run_id = st.column_int(k); },
               [](const Sample& s) { return std::to_string(s.run_id); }});
  c.push_back({"seq", [](sql::Statement& st, int i, const Sample& s) { st.bind(i, s.seq); },
               [](const sql::Statement& st, int k, Sample& s) { s.seq = st.column_int(k); },
               [](const Sample& s) { return std::to_string(s.seq); }});
  c.push_back(real("t_s", &Sample::t_s));
  c.push_back(real("d_m", &Sample::d_m));
  c.push_back({"node_index",
               [](sql::Statement& st, int i, const Sample& s) {
                 st.bind(i, static_cast<std::int64_t>(s.node_index));
               },
               [](const sql::Statement& st, int k, Sample& s) {
                 s.node_index = static_cast<std::uint32_t>(st.column_int(k));
               },
               [](const Sample& s) { return std::to_string(s.node_index); }});
  c.push_back(real("x_m", &Sample::x_m));
  c.push_back(real("y_m", &Sample::y_m));
  c.push_back(real("theta_rad", &Sample::theta_rad));
  c.push_back(real("true_x_m", &Sample::true_x_m));
  c.push_back(real("true_y_m", &Sample::true_y_m));
  c.push_back(real("lateral_error_m", &Sample::lateral_error_m));
  c.push_back({"winner",
               [](sql::Statement& st, int i, const Sample& s) {
                 if (auto n = navigator_name(s.winner)) st.bind_static(i, *n); else st.bind_null(i);
               },
               [](const sql::Statement& st, int k, Sample& s) { s.winner = navigator_id(st.column_text(k)); },
               [](const Sample& s) { return std::string(navigator_name(s.winner).value_or("")); }});
  for (std::size_t n = 0; n < nav::kNavigatorCount; ++n) {
    const std::string name(nav::to_string(static_cast<nav::NavigatorId>(n)));
    c.push_back(real("p_" + name, [n](const Sample& s) { return s.priority[n]; },
                     [n](Sample& s, double v) { s.priority[n] = v; }));
  }
  c.push_back(real("pm", &Sample::pm));
  c.push_back(real("dgl_m", &Sample::dgl_m));
  c.push_back(real("dgr_m", &Sample::dgr_m));
  c.push_back(real("v_mps", &Sample::v_mps));
  c.push_back(real("omega_radps", &Sample::omega_radps));
  c.push_back({"stop",
               [](sql::Statement& st, int i, const Sample& s) { st.bind_static(i, nav::to_string(s.stop)); },
               [](const sql::Statement& st, int k, Sample& s) { s.stop = stop_reason_from(st.column_text(k)); },
               [](const Sample& s) { return std::string(nav::to_string(s.stop)); }});
  c.push_back(real("confidence", &Sample::confidence));
  c.push_back(real("true_along_m", &Sample::true_along_m));  // schema 4
}

// Schema 5 (migration 6): per navigator its alpha, eligibility, why-not, proposal and terms.
void add_navigator_columns(std::vector<SampleColumn>& c) {
  for (std::size_t n = 0; n < nav::kNavigatorCount; ++n) {
    const std::string name(nav::to_string(static_cast<nav::NavigatorId>(n)));
    auto nav_real = [&](const std::string& col, double NavigatorSample::*m) {
      c.push_back(real(col, [n, m](const Sample& s) { return s.navigators[n].*m; },
                       [n, m](Sample& s, double v) { s.navigators[n].*m = v; }));
    };
    nav_real("alpha_" + name, &NavigatorSample::alpha);
    c.push_back(flag("eligible_" + name, [n](Sample& s) -> std::uint8_t& { return s.navigators[n].eligible; }));
    c.push_back({"why_not_" + name,
                 [n](sql::Statement& st, int i, const Sample& s) {
                   st.bind_static(i, nav::to_string(s.navigators[n].why_not));
                 },
                 [n](const sql::Statement& st, int k, Sample& s) {
                   s.navigators[n].why_not = ineligible_reason_from(st.column_text(k));
                 },
                 [n](const Sample& s) { return std::string(nav::to_string(s.navigators[n].why_not)); }});
    nav_real("why_not_value_" + name, &NavigatorSample::why_not_value);
    nav_real("why_not_threshold_" + name, &NavigatorSample::why_not_threshold);
    nav_real("omega_" + name + "_radps", &NavigatorSample::omega_radps);
    nav_real("offset_" + name + "_m", &NavigatorSample::lateral_offset_m);
    nav_real("integral_" + name + "_rad", &NavigatorSample::integral_correction_rad);
  }
}

// Schema 5 (migration 6), after the navigators: the filter, the evidence, the sensors' state,
// the obstacle box, the true heading.
void add_evidence_columns(std::vector<SampleColumn>& c) {
  c.push_back(real("loc_theta_rad", &Sample::loc_theta_rad));
  c.push_back(real("d_sigma_m", &Sample::d_sigma_m));
  c.push_back(real("odometry_d_m", &Sample::odometry_d_m));
  c.push_back(real("bz_t_gauss", &Sample::bz_t_gauss));
  c.push_back(real("bz_n_gauss", &Sample::bz_n_gauss));
  c.push_back(real("gl_t_m", &Sample::gl_t_m));
  c.push_back(real("gl_n_m", &Sample::gl_n_m));
  c.push_back(real("gr_t_m", &Sample::gr_t_m));
  c.push_back(real("gr_n_m", &Sample::gr_n_m));
  c.push_back(real("gl_gain", &Sample::gl_gain));
  c.push_back(real("gr_gain", &Sample::gr_gain));
  c.push_back(flag("lidar_reliable", [](Sample& s) -> std::uint8_t& { return s.lidar_reliable; }));
  c.push_back(flag("magnetometer_reliable", [](Sample& s) -> std::uint8_t& { return s.magnetometer_reliable; }));
  c.push_back(real("odometry_age_s", &Sample::odometry_age_s));
  c.push_back(real("magnetometer_age_s", &Sample::magnetometer_age_s));
  c.push_back(real("lidar_age_s", &Sample::lidar_age_s));
  c.push_back(flag("obstacle", [](Sample& s) -> std::uint8_t& { return s.obstacle; }));
  c.push_back(real("obstacle_distance_m", &Sample::obstacle_distance_m));
  c.push_back({"obstacle_points",
               [](sql::Statement& st, int i, const Sample& s) {
                 if (s.obstacle_points < 0) st.bind_null(i); else st.bind(i, static_cast<std::int64_t>(s.obstacle_points));
               },
               [](const sql::Statement& st, int k, Sample& s) {
                 s.obstacle_points = st.is_null(k) ? -1 : static_cast<std::int32_t>(st.column_int(k));
               },
               [](const Sample& s) { return s.obstacle_points < 0 ? std::string() : std::to_string(s.obstacle_points); }});
  c.push_back(real("true_theta_rad", &Sample::true_theta_rad));
}

std::vector<SampleColumn> build() {
  std::vector<SampleColumn> c;
  add_first_columns(c);
  add_navigator_columns(c);
  add_evidence_columns(c);
  return c;
}

}  // namespace

const std::vector<SampleColumn>& sample_columns() {
  static const std::vector<SampleColumn> columns = build();
  return columns;
}

std::string sample_column_list() {
  std::string out;
  for (const SampleColumn& c : sample_columns()) {
    if (!out.empty()) out += ", ";
    out += c.name;
  }
  return out;
}

}  // namespace magnav::db
