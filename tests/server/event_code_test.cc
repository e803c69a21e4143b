// The event codes are one list: the server's enum (server/runtime/event_code.h), the table in
// server/PROTOCOL.md "Event codes" and the dashboard's web/js/events.js name the same codes, and
// no other web/js file compares an event code with a literal of its own.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "server/runtime/event_code.h"

namespace magnav::runtime {
namespace {

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in.good()) << p;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::set<std::string> server_codes() {
  std::set<std::string> out;
  for (EventCode c : kAllEventCodes) out.insert(std::string(to_string(c)));
  return out;
}

TEST(EventCodes, EveryCodeHasItsOwnName) {
  EXPECT_EQ(server_codes().size(), kAllEventCodes.size());
  EXPECT_EQ(server_codes().count("unknown"), 0u);
  for (const char* outcome : {"done", "stopped", "failed", "estopped", "interrupted"}) {
    ASSERT_TRUE(run_end_code(outcome)) << outcome;
    EXPECT_EQ(to_string(*run_end_code(outcome)), std::string("run_") + outcome);
  }
  EXPECT_FALSE(run_end_code("running"));
}

TEST(EventCodes, TheDashboardHandlesExactlyTheCodesTheServerEmits) {
  const std::string js = read(std::filesystem::path(MAGNAV_SOURCE_DIR) / "web/js/events.js");
  const auto begin = js.find("export const EVENT_CODES = {");
  ASSERT_NE(begin, std::string::npos);
  const auto end = js.find("\n};", begin);
  ASSERT_NE(end, std::string::npos);
  const std::string body = js.substr(begin, end - begin);
  std::set<std::string> dashboard;
  const std::regex key(R"(\n\s+([a-z_]+):\s*\{)");
  for (auto it = std::sregex_iterator(body.begin(), body.end(), key); it != std::sregex_iterator(); ++it)
    dashboard.insert((*it)[1]);
  for (const auto& c : dashboard) EXPECT_TRUE(server_codes().count(c)) << "web/js handles '" << c << "', which the server never emits";
  for (const auto& c : server_codes()) EXPECT_TRUE(dashboard.count(c)) << "the server emits '" << c << "', missing in web/js/events.js";
}

TEST(EventCodes, NoOtherDashboardFileNamesAnEventCode) {
  // An event code outside events.js would be a second list (the old one named run_ended,
  // teach_stored and route_stored, which the server never emitted).
  const std::regex literal(R"(msg\.code\s*===\s*'([a-z_]+)'|\[([^\]]*)\]\.includes\(msg\.code\))");
  for (const auto& f : std::filesystem::directory_iterator(std::filesystem::path(MAGNAV_SOURCE_DIR) / "web/js")) {
    if (f.path().filename() == "events.js" || f.path().extension() != ".js") continue;
    const std::string text = read(f.path());
    for (auto it = std::sregex_iterator(text.begin(), text.end(), literal); it != std::sregex_iterator(); ++it) {
      const std::string code = (*it)[1];
      // WebSocket `error` messages carry their own codes (forbidden, unauthorized, HTTP status).
      if (code == "forbidden" || code == "unauthorized") continue;
      ADD_FAILURE() << f.path().filename() << " compares an event code with a literal: " << (*it)[0];
    }
  }
}

TEST(EventCodes, ProtocolListsExactlyTheCodesTheServerEmits) {
  const std::string md = read(std::filesystem::path(MAGNAV_SOURCE_DIR) / "server/PROTOCOL.md");
  const auto begin = md.find("### Event codes");
  ASSERT_NE(begin, std::string::npos);
  const auto end = md.find("\n### ", begin + 1);
  const std::string section = md.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
  std::set<std::string> listed;
  std::istringstream lines(section);
  const std::regex code("`([a-z_]+)`");
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("| `", 0) != 0) continue;
    const std::string first_cell = line.substr(0, line.find('|', 1));
    for (auto it = std::sregex_iterator(first_cell.begin(), first_cell.end(), code); it != std::sregex_iterator(); ++it)
      listed.insert((*it)[1]);
  }
  EXPECT_EQ(listed, server_codes());
}

}  // namespace
}  // namespace magnav::runtime
