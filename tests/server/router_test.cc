#include "server/api/router.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/http/server.h"

namespace magnav::api {
namespace {

Request req(std::string method, std::string target, std::string body = "", std::string auth = "") {
  Request r;
  r.method = std::move(method);
  r.target = target;
  EXPECT_TRUE(parse_target(target, &r.path, &r.query));
  r.body = std::move(body);
  r.authorization = std::move(auth);
  if (r.method != "GET" && r.method != "HEAD") r.content_type = "application/json";
  return r;
}

Router sample_router() {
  Router r;
  r.add("GET", "/api/v1/routes/{id}", [](const Request&, const PathParams& p) {
    return json_response(200, std::to_string(p.id("id")));
  });
  r.add("POST", "/api/v1/routes/{id}/versions/{version}/x", [](const Request& q, const PathParams& p) {
    return json_response(201, p.text("id") + "/" + p.text("version") + "/" + q.body);
  });
  r.add("POST", "/api/v1/throws", [](const Request& q, const PathParams&) -> Response {
    if (q.body == "api") throw ApiError(409, "conflict here");
    if (q.body == "json") {
      const auto j = nlohmann::json::parse("{oops");
      return json_response(200, j.dump());
    }
    if (q.body == "type") {
      const auto j = nlohmann::json::parse("1");
      return json_response(200, j.get<std::string>());
    }
    throw std::runtime_error("boom");
  });
  return r;
}

TEST(Router, MatchesPatternsAndParams) {
  PathParams p;
  EXPECT_TRUE(match_pattern("/a/{id}/b", "/a/12/b", &p));
  EXPECT_EQ(p.text("id"), "12");
  EXPECT_FALSE(match_pattern("/a/{id}/b", "/a//b", &p));
  EXPECT_FALSE(match_pattern("/a/{id}", "/a/1/2", &p));
  EXPECT_FALSE(match_pattern("/a/{id}", "/a", &p));
  EXPECT_TRUE(match_pattern("/healthz", "/healthz", &p));
  auto r = sample_router();
  EXPECT_EQ(r.dispatch(req("GET", "/api/v1/routes/7")).body, "7");
  EXPECT_EQ(r.dispatch(req("POST", "/api/v1/routes/3/versions/2/x", "b")).body, "3/2/b");
}

TEST(Router, ErrorsAreProblemJson) {
  auto r = sample_router();
  auto check = [&](const Request& q, int status) {
    const Response res = r.dispatch(q);
    EXPECT_EQ(res.status, status) << q.method << " " << q.target << ": " << res.body;
    EXPECT_EQ(res.content_type, "application/problem+json");
    auto j = nlohmann::json::parse(res.body);
    EXPECT_EQ(j["status"], status);
    EXPECT_TRUE(j.contains("title") && j.contains("detail") && j.contains("type"));
  };
  check(req("GET", "/api/v1/nothing"), 404);
  check(req("DELETE", "/api/v1/routes/7"), 405);
  check(req("GET", "/api/v1/routes/abc"), 400);
  check(req("GET", "/api/v1/routes/0"), 400);
  check(req("GET", "/api/v1/routes/-1"), 400);
  check(req("GET", "/api/v1/routes/99999999999999999999"), 400);
  check(req("POST", "/api/v1/throws", "api"), 409);
  check(req("POST", "/api/v1/throws", "json"), 400);
  check(req("POST", "/api/v1/throws", "type"), 422);
  check(req("POST", "/api/v1/throws", "other"), 500);
}

TEST(Router, HeadIsServedAsGet) {
  auto r = sample_router();
  EXPECT_EQ(r.dispatch(req("HEAD", "/api/v1/routes/5")).status, 200);
}

TEST(Router, OperatorTokenGuardsMutations) {
  auto r = sample_router();
  r.set_operator_token("s3cret");
  EXPECT_EQ(r.dispatch(req("GET", "/api/v1/routes/1")).status, 200);  // viewers read
  const auto missing = r.dispatch(req("POST", "/api/v1/routes/1/versions/1/x"));
  EXPECT_EQ(missing.status, 401);
  EXPECT_EQ(r.dispatch(req("POST", "/api/v1/routes/1/versions/1/x", "", "Bearer wrong")).status, 403);
  EXPECT_EQ(r.dispatch(req("POST", "/api/v1/routes/1/versions/1/x", "", "Bearer s3cre")).status, 403);
  EXPECT_EQ(r.dispatch(req("POST", "/api/v1/routes/1/versions/1/x", "", "Basic s3cret")).status, 403);
  EXPECT_EQ(r.dispatch(req("POST", "/api/v1/routes/1/versions/1/x", "", "Bearer s3cret")).status, 201);
}

TEST(Router, ParsesTargets) {
  std::string path;
  std::map<std::string, std::string> q;
  EXPECT_TRUE(parse_target("/a%20b?x=1&y=two+words&z=%2F&flag", &path, &q));
  EXPECT_EQ(path, "/a b");
  EXPECT_EQ(q["x"], "1");
  EXPECT_EQ(q["y"], "two words");
  EXPECT_EQ(q["z"], "/");
  EXPECT_TRUE(q.count("flag"));
  EXPECT_FALSE(parse_target("/bad%2", &path, &q));
  EXPECT_FALSE(parse_target("/bad%zz", &path, &q));
  EXPECT_FALSE(parse_target("/x?a=%", &path, &q));
}

TEST(StaticFiles, CannotLeaveTheWebRoot) {
  using http::static_file_path;
  EXPECT_EQ(static_file_path("web", "/"), "web/index.html");
  EXPECT_EQ(static_file_path("web/", "/js/app.js"), "web/js/app.js");
  EXPECT_FALSE(static_file_path("web", "../etc/passwd"));
  EXPECT_FALSE(static_file_path("web", "/../etc/passwd"));
  EXPECT_FALSE(static_file_path("web", "/a/../../b"));
  EXPECT_FALSE(static_file_path("web", "/a\\b"));
  EXPECT_FALSE(static_file_path("web", std::string("/a\0b", 4)));
  EXPECT_FALSE(static_file_path("web", ""));
  EXPECT_EQ(http::mime_type("x/app.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(http::mime_type("x/noext"), "application/octet-stream");
}

TEST(StaticFiles, OnlyTheDashboardsAssets) {
  using http::static_asset_allowed;
  for (const char* ok : {"/", "/index.html", "/fleet.html", "/js/main.js", "/css/dashboard.css",
                         "/vendor/uplot/uPlot.esm.js", "/vendor/uplot/uPlot.min.css"})
    EXPECT_TRUE(static_asset_allowed(ok)) << ok;
  for (const char* no : {"/package.json", "/package-lock.json", "/README.md", "/node_modules/ws/package.json",
                         "/node_modules/x/index.js", "/tools/vendor.sh", "/js/../package.json", "/js/a/b.js",
                         "/vendor/uplot/LICENSE", "/css/x.js", "/index.htm"})
    EXPECT_FALSE(static_asset_allowed(no)) << no;
}

TEST(WebSocketUpgrade, HostOriginAndKeyChecked) {
  using http::upgrade_refusal;
  const RequestPolicy policy{{"robot.lab"}, {"http://ops.example"}};
  const std::string key = "dGhlIHNhbXBsZSBub25jZQ==";  // RFC 6455's example
  EXPECT_FALSE(upgrade_refusal(policy, "127.0.0.1:8080", "", key));
  EXPECT_FALSE(upgrade_refusal(policy, "127.0.0.1:8080", "http://127.0.0.1:8080", key));
  EXPECT_FALSE(upgrade_refusal(policy, "robot.lab:8080", "http://robot.lab:8080", key));
  EXPECT_FALSE(upgrade_refusal(policy, "127.0.0.1:8080", "http://ops.example", key));
  // DNS rebinding: Host and Origin both the attacker's name.
  EXPECT_TRUE(upgrade_refusal(policy, "evil.example:8080", "http://evil.example:8080", key));
  EXPECT_TRUE(upgrade_refusal(policy, "127.0.0.1:8080", "http://evil.example", key));
  EXPECT_TRUE(upgrade_refusal(policy, "127.0.0.1:8080", "", "short"));
  EXPECT_TRUE(upgrade_refusal(policy, "127.0.0.1:8080", "", "dGhlIHNhbXBsZSBub25jZQ"));    // no padding
  EXPECT_TRUE(upgrade_refusal(policy, "127.0.0.1:8080", "", "dGhlIHNhbXBsZSBub25j*Q=="));  // not base64
  EXPECT_TRUE(upgrade_refusal(policy, "127.0.0.1:8080", "", "dGhlIHNhbXBsZSBub25jZR=="));  // 17th byte bits
}

TEST(RequestPolicy, HostsThatPass) {
  const RequestPolicy policy{{"Robot.Lab"}, {}};
  for (const char* ok : {"", "127.0.0.1", "127.0.0.1:8080", "10.0.0.7:80", "[::1]:8080", "[::1]", "localhost:8080",
                         "LOCALHOST", "robot.lab:8080", "ROBOT.LAB"})
    EXPECT_FALSE(host_refusal(policy, ok)) << ok;
  for (const char* no : {"evil.example", "evil.example:8080", "127.0.0.1.evil.example", "localhost.evil:80",
                         "[::1", "robot.lab.evil", "a b"})
    EXPECT_TRUE(host_refusal(policy, no)) << no;
  const auto why = host_refusal(policy, "evil.example:8080");
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("evil.example"), std::string::npos);
  EXPECT_NE(why->find("server.allowed_hosts"), std::string::npos);
  EXPECT_EQ(host_name("[::1]:8080"), "[::1]");
  EXPECT_EQ(host_name("Lab.Local:80"), "lab.local");
  EXPECT_EQ(media_type(" Application/JSON ; charset=utf-8"), "application/json");
}

TEST(RequestPolicy, OriginsThatPass) {
  const RequestPolicy none{};
  EXPECT_FALSE(origin_refusal(none, "", "127.0.0.1:8080"));
  EXPECT_FALSE(origin_refusal(none, "http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_FALSE(origin_refusal(none, "https://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_TRUE(origin_refusal(none, "http://evil.example", "127.0.0.1:8080"));
  EXPECT_TRUE(origin_refusal(none, "http://127.0.0.1:9999", "127.0.0.1:8080"));
  EXPECT_TRUE(origin_refusal(none, "null", "127.0.0.1:8080"));
  const RequestPolicy ops{{}, {"http://ops.example"}};
  EXPECT_FALSE(origin_refusal(ops, "http://ops.example", "127.0.0.1:8080"));
  EXPECT_FALSE(origin_refusal(ops, "http://127.0.0.1:8080", "127.0.0.1:8080"));  // the same host always
  EXPECT_TRUE(origin_refusal(ops, "http://ops.example.evil", "127.0.0.1:8080"));
  const RequestPolicy any{{}, {"*"}};
  EXPECT_FALSE(origin_refusal(any, "http://any", "h"));
  EXPECT_TRUE(origin_refusal(any, "null", "h"));
}

// The cross-site cases of the safety issue, as the router sees them.
TEST(Router, CrossSiteRequestsCannotMoveTheRobot) {
  Router r;
  int moved = 0, stopped = 0;
  r.add("POST", "/api/v1/robot/release", [&](const Request&, const PathParams&) {
    ++moved;
    return json_response(200, "{}");
  });
  r.add_stop("POST", "/api/v1/robot/estop", [&](const Request&, const PathParams&) {
    ++stopped;
    return json_response(200, "{}");
  });
  r.add("POST", "/api/v1/routes/import", [&](const Request&, const PathParams&) {
    return json_response(201, "{}");
  }).accepting({"application/json", "text/csv"});
  auto post = [&](const std::string& path, const std::string& type, const std::string& origin,
                  const std::string& host = "127.0.0.1:8080") {
    Request q = req("POST", path, "");
    q.content_type = type;
    q.origin = origin;
    q.host = host;
    return r.dispatch(q).status;
  };
  // The curl: Origin evil, text/plain, no token on loopback.
  EXPECT_EQ(post("/api/v1/robot/release", "text/plain", "http://evil.example"), 403);
  EXPECT_EQ(post("/api/v1/robot/release", "text/plain", ""), 415);  // a form-like body, even without Origin
  EXPECT_EQ(post("/api/v1/robot/release", "application/x-www-form-urlencoded", ""), 415);
  EXPECT_EQ(post("/api/v1/robot/release", "multipart/form-data; boundary=x", ""), 415);
  EXPECT_EQ(post("/api/v1/robot/release", "", ""), 415);
  EXPECT_EQ(post("/api/v1/robot/release", "application/json", "http://evil.example"), 403);
  EXPECT_EQ(post("/api/v1/robot/release", "application/json", "", "evil.example:8080"), 421);  // rebinding
  EXPECT_EQ(moved, 0);
  EXPECT_EQ(post("/api/v1/robot/release", "application/json; charset=utf-8", "http://127.0.0.1:8080"), 200);
  EXPECT_EQ(post("/api/v1/robot/release", "application/json", ""), 200);  // curl, scripts
  EXPECT_EQ(moved, 2);
  // Import takes its formats, still not the CORS-simple ones.
  EXPECT_EQ(post("/api/v1/routes/import", "text/csv", ""), 201);
  EXPECT_EQ(post("/api/v1/routes/import", "text/plain", ""), 415);
  // Stopping: any body, no token; a foreign origin or host is still refused.
  r.set_operator_token("s3cret");
  EXPECT_EQ(post("/api/v1/robot/estop", "", ""), 200);
  EXPECT_EQ(post("/api/v1/robot/estop", "text/plain", "http://127.0.0.1:8080"), 200);
  EXPECT_EQ(post("/api/v1/robot/estop", "application/json", "http://evil.example"), 403);
  EXPECT_EQ(post("/api/v1/robot/estop", "application/json", "", "evil.example"), 421);
  EXPECT_EQ(stopped, 2);
  EXPECT_EQ(post("/api/v1/robot/release", "application/json", ""), 401);
}

TEST(Token, BearerSchemeIsCaseInsensitive) {
  Router r;
  r.set_operator_token("s3cret");
  EXPECT_TRUE(r.authorized("Bearer s3cret"));
  EXPECT_TRUE(r.authorized("bearer s3cret"));
  EXPECT_TRUE(r.authorized("BEARER  s3cret"));
  EXPECT_FALSE(r.authorized("Bearers3cret"));
  EXPECT_FALSE(r.authorized("Bearer"));
  EXPECT_FALSE(r.authorized("Basic s3cret"));
  EXPECT_FALSE(r.authorized("bearer s3cret "));
}

TEST(Token, ConstantTimeEqual) {
  EXPECT_TRUE(constant_time_equal("abc", "abc"));
  EXPECT_FALSE(constant_time_equal("abd", "abc"));
  EXPECT_FALSE(constant_time_equal("ab", "abc"));
  EXPECT_FALSE(constant_time_equal("abcd", "abc"));
  EXPECT_FALSE(constant_time_equal("", "abc"));
  EXPECT_FALSE(constant_time_equal("abc", ""));
}

}  // namespace
}  // namespace magnav::api
