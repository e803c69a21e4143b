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

TEST(Origin, SameHostOrConfigured) {
  using http::origin_allowed;
  EXPECT_TRUE(origin_allowed({}, "", "127.0.0.1:8080"));
  EXPECT_TRUE(origin_allowed({}, "http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_FALSE(origin_allowed({}, "http://evil.example", "127.0.0.1:8080"));
  EXPECT_TRUE(origin_allowed({"http://ops.example"}, "http://ops.example", "127.0.0.1:8080"));
  EXPECT_FALSE(origin_allowed({"http://ops.example"}, "http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_TRUE(origin_allowed({"*"}, "http://any", "h"));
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
