#pragma once
// The fixture of the REST handler tests (api_test.cc, api_runs_test.cc) and the includes the
// runtime tests beside them (api_runtime_test.cc) share: the handlers and the runtime as
// functions, no sockets. The control loop runs paced at 20x with the fake corridor robot.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <thread>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "db/route_file.h"
#include "server/storage/db_store.h"
#include "server/api/handlers.h"
#include "server/storage/memory_store.h"
#include "server/api/state_json.h"
#include "server/runtime/sim_backend.h"
#include "tests/server/fake_robot.h"
#include "tests/server/eventually.h"

namespace magnav::api {

class ApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    world_ = std::make_shared<testing::FakeWorld>();
    runtime::RuntimeOptions ro;
    ro.speed_factor = 20.0;
    runtime_ = std::make_unique<runtime::Runtime>(ro, nav_, store_, clock_, testing::fake_backend(world_));
    cache_ = std::make_unique<StateCache>(nav_);
    ApiContext c;
    c.runtime = runtime_.get();
    c.store = &store_;
    c.state_cache = cache_.get();
    c.metrics_text = [] { return std::string("magnav_test 1\n"); };
    // Scan recordings are looked for here (the runtime records none: tests plant files).
    scan_dir_ = std::filesystem::path(::testing::TempDir()) /
                ("api_test_scans_" + std::to_string(::getpid()) + "_" +
                 ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(scan_dir_);
    std::filesystem::create_directories(scan_dir_);
    c.scan_recording_dir = scan_dir_.string();
    c.list_scenarios = [] {
      return std::vector<runtime::ScenarioInfo>{{"corridor", "x/corridor.json", "test", true, ""},
                                       {"wide", "x/wide.json", "", false, "wheel base 0.7 m"}};
    };
    register_handlers(router_, c);
    runtime_->start();
  }
  void TearDown() override {
    runtime_->shutdown();
    std::filesystem::remove_all(scan_dir_);
  }

  Response call(const std::string& method, const std::string& target, const std::string& body = "",
                const std::string& auth = "") {
    Request r;
    r.method = method;
    r.target = target;
    EXPECT_TRUE(parse_target(target, &r.path, &r.query));
    r.body = body;
    r.authorization = auth;
    // As the dashboard and curl send them: JSON, or the import's format.
    if (method != "GET" && method != "HEAD") {
      r.content_type = target.find("format=csv") != std::string::npos       ? "text/csv"
                       : target.find("format=geojson") != std::string::npos ? "application/geo+json"
                                                                            : "application/json";
    }
    return router_.dispatch(r);
  }
  nlohmann::json call_json(const std::string& method, const std::string& target, const std::string& body, int status) {
    const Response r = call(method, target, body);
    EXPECT_EQ(r.status, status) << method << " " << target << " " << body << " -> " << r.body;
    return r.body.empty() ? nlohmann::json() : nlohmann::json::parse(r.body);
  }
  std::string mission() {
    auto s = runtime_->latest();
    return s ? std::string(runtime::to_string(s->mission)) : "";
  }
  std::int64_t import_corridor(const std::string& name, double length_m = 30.0) {
    db::RouteDocument doc{name, "", {}, std::nullopt, "corridor", {}};  // taught in the fake's world
    doc.map = testing::teach_corridor(nav_, length_m);
    const auto j = call_json("POST", "/api/v1/routes/import?format=json", db::export_route(doc, db::RouteFormat::kJson), 201);
    return j["route_id"].get<std::int64_t>();
  }

  nav::NavOptions nav_;
  storage::MemoryStore store_;
  runtime::SteadyClock clock_;  // paced at 20x: teleop deadman and rate limit are wall-clock rules
  std::shared_ptr<testing::FakeWorld> world_;
  std::unique_ptr<runtime::Runtime> runtime_;
  std::unique_ptr<StateCache> cache_;
  std::filesystem::path scan_dir_;
  Router router_;
};

}  // namespace magnav::api
