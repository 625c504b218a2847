// Over 500 lines: every router rule (targets, patterns, host, origin, token, media type) as a pure function.
// The router and the API handlers as pure functions: a Beast request in, a response out, no
// sockets. The runs routes read a real store on a temporary file.

#include "server/transport/router.h"

#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/api/catalog_json.h"
#include "server/common/json_response.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/frame_queue.h"
#include "tests/server/scratch_directory.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;
using ::testing::HasSubstr;

Request MakeRequest(http::verb method, const std::string& target, std::string body = {}) {
  Request request{method, target, 11};
  request.set(http::field::host, "127.0.0.1:8080");
  if (!body.empty()) {
    request.set(http::field::content_type, "application/json");
    request.body() = std::move(body);
    request.prepare_payload();
  }
  return request;
}

json Body(const Response& response) { return json::parse(response.body()); }

// Asserts the error shape and returns the error object.
json ExpectError(const Response& response, http::status status, const std::string& code) {
  EXPECT_EQ(response.result(), status) << response.body();
  EXPECT_THAT(std::string(ToStd(response[http::field::content_type])), HasSubstr("application/json"));
  const json body = Body(response);
  EXPECT_TRUE(body.contains("error")) << body;
  const json& error = body["error"];
  for (const char* key : {"code", "message", "field", "hint"}) EXPECT_TRUE(error.contains(key)) << key << " in " << body;
  EXPECT_EQ(error["code"], code) << body;
  EXPECT_TRUE(error["message"].is_string());
  return error;
}

TEST(ParseTargetTest, DecodesPathAndQuery) {
  auto parsed = ParseTarget("/api/runs%2Dx?name=a%20b+c&limit=5&limit=9&flag");
  ASSERT_TRUE(parsed);
  EXPECT_EQ(parsed->path, "/api/runs-x");
  EXPECT_EQ(parsed->query.at("name"), "a b c");
  EXPECT_EQ(parsed->query.at("limit"), "5");  // first wins
  EXPECT_EQ(parsed->query.at("flag"), "");
}

TEST(ParseTargetTest, RefusesBadEscapesEncodedSlashAndNul) {
  EXPECT_FALSE(ParseTarget("api/runs"));
  EXPECT_FALSE(ParseTarget("/a%2Fb"));
  EXPECT_FALSE(ParseTarget("/a%00"));
  EXPECT_FALSE(ParseTarget("/a%4"));
  EXPECT_FALSE(ParseTarget("/a%zz"));
  EXPECT_FALSE(ParseTarget("/a?x=%00"));
  EXPECT_TRUE(ParseTarget("/a?x=%2F"));  // a '/' inside a query value is fine
}

TEST(MatchPatternTest, CapturesSegments) {
  auto params = MatchPattern("/api/runs/{id}/series", "/api/runs/42/series");
  ASSERT_TRUE(params);
  EXPECT_EQ(params->at("id"), "42");
  EXPECT_FALSE(MatchPattern("/api/runs/{id}", "/api/runs/"));
  EXPECT_FALSE(MatchPattern("/api/runs/{id}", "/api/runs/1/series"));
  EXPECT_FALSE(MatchPattern("/api/runs", "/api/runs/"));
  EXPECT_TRUE(MatchPattern("/", "/"));
}

Router MakeRouter(std::vector<Route> routes, std::string token = {}) {
  RouterOptions options;
  options.token = std::move(token);
  return Router(std::move(routes), {}, options);
}

Response Echo(const RouteRequest& request) {
  return JsonResponse(http::status::ok, {{"path", request.path}, {"id", request.Param("id")}});
}

TEST(RouterTest, DispatchesByMethodAndPattern) {
  Router router = MakeRouter({{http::verb::get, "/api/things/{id}", Echo, false},
                              {http::verb::delete_, "/api/things/{id}", Echo, true}});
  Response response = router.Handle(MakeRequest(http::verb::get, "/api/things/7"));
  EXPECT_EQ(response.result(), http::status::ok);
  EXPECT_EQ(Body(response)["id"], "7");
  EXPECT_EQ(ToStd(response[http::field::cache_control]), "no-store");

  response = router.Handle(MakeRequest(http::verb::put, "/api/things/7"));
  ExpectError(response, http::status::method_not_allowed, "method_not_allowed");
  EXPECT_EQ(ToStd(response[http::field::allow]), "GET, DELETE, HEAD");

  ExpectError(router.Handle(MakeRequest(http::verb::get, "/api/nothing")), http::status::not_found, "not_found");
  const json error = ExpectError(router.Handle(MakeRequest(http::verb::get, "/api/a%zz")), http::status::bad_request,
                                 "bad_target");
  EXPECT_EQ(error["field"], "target");
}

TEST(RouterTest, HeadAnswersLikeGetWithoutBody) {
  Router router = MakeRouter({{http::verb::get, "/api/things/{id}", Echo, false}});
  const Response get = router.Handle(MakeRequest(http::verb::get, "/api/things/1"));
  const Response head = router.Handle(MakeRequest(http::verb::head, "/api/things/1"));
  EXPECT_EQ(head.result(), http::status::ok);
  EXPECT_TRUE(head.body().empty());
  EXPECT_EQ(ToStd(head[http::field::content_length]), std::to_string(get.body().size()));
}

TEST(RouterTest, HandlerExceptionsBecomeErrorResponses) {
  Router router = MakeRouter({
      {http::verb::get, "/api/api-error",
       [](const RouteRequest&) -> Response {
         throw ApiError(http::status::conflict, "busy", "it is busy", "thing", "try later");
       },
       false},
      {http::verb::post, "/api/invalid",
       [](const RouteRequest&) -> Response {
         ValidationIssues issues;
         issues.Add("/controller/params/k1", "must be > 0", nullptr);
         issues.Add("/duration", "must be > 0", nullptr);
         issues.ThrowIfAny();
         return JsonResponse(http::status::ok, {});
       },
       true},
      {http::verb::get, "/api/crash", [](const RouteRequest&) -> Response { throw std::runtime_error("boom"); }, false},
  });
  json error = ExpectError(router.Handle(MakeRequest(http::verb::get, "/api/api-error")), http::status::conflict, "busy");
  EXPECT_EQ(error["field"], "thing");
  EXPECT_EQ(error["hint"], "try later");

  error = ExpectError(router.Handle(MakeRequest(http::verb::post, "/api/invalid")), http::status::bad_request, "invalid");
  EXPECT_EQ(error["field"], "/controller/params/k1");
  ASSERT_EQ(error["issues"].size(), 2u);
  EXPECT_EQ(error["issues"][1]["pointer"], "/duration");

  error = ExpectError(router.Handle(MakeRequest(http::verb::get, "/api/crash")), http::status::internal_server_error,
                      "internal");
  EXPECT_EQ(error["message"], "boom");
}

TEST(RouterTest, TokenGuardsEveryRouteButHealth) {
  Router router = MakeRouter({{http::verb::get, "/api/things/{id}", Echo, false},
                              {http::verb::delete_, "/api/things/{id}", Echo, true},
                              {http::verb::get, "/api/health", Echo, false}},
                             "s3cret");
  EXPECT_EQ(router.Handle(MakeRequest(http::verb::get, "/api/health")).result(), http::status::ok);
  ExpectError(router.Handle(MakeRequest(http::verb::get, "/api/things/1")), http::status::unauthorized,
              "unauthorized");
  Request read = MakeRequest(http::verb::get, "/api/things/1");
  read.set(http::field::authorization, "Bearer s3cret");
  EXPECT_EQ(router.Handle(read).result(), http::status::ok);
  read.target("/api/things/1?token=s3cret");  // REST takes the header only
  EXPECT_EQ(ExpectError(router.Handle(read), http::status::unauthorized, "unauthorized")["field"], "token");
  ExpectError(router.Handle(MakeRequest(http::verb::delete_, "/api/things/1")), http::status::unauthorized,
              "unauthorized");
  Request wrong = MakeRequest(http::verb::delete_, "/api/things/1");
  wrong.set(http::field::authorization, "Bearer s3cres");
  ExpectError(router.Handle(wrong), http::status::unauthorized, "unauthorized");
  Request right = MakeRequest(http::verb::delete_, "/api/things/1");
  right.set(http::field::authorization, "Bearer s3cret");
  EXPECT_EQ(router.Handle(right).result(), http::status::ok);
}

TEST(RouterTest, CrossOriginMutationsAreRefused) {
  Router router = MakeRouter({{http::verb::delete_, "/api/things/{id}", Echo, true}});
  Request foreign = MakeRequest(http::verb::delete_, "/api/things/1");
  foreign.set(http::field::origin, "http://evil.example");
  ExpectError(router.Handle(foreign), http::status::forbidden, "cross_origin");
  // Origin equal to Host proves nothing (the attacker sets both): Host must be one of ours.
  Request rebound = MakeRequest(http::verb::delete_, "/api/things/1");
  rebound.set(http::field::host, "evil.example:8080");
  rebound.set(http::field::origin, "http://evil.example:8080");
  EXPECT_EQ(ExpectError(router.Handle(rebound), http::status::misdirected_request, "misdirected_host")["field"], "Host");
  Request same = MakeRequest(http::verb::delete_, "/api/things/1");
  same.set(http::field::origin, "http://127.0.0.1:8080");
  EXPECT_EQ(router.Handle(same).result(), http::status::ok);
}

TEST(RouterTest, UnsafeHeaderValuesNeverLeave) {
  Router router = MakeRouter({{http::verb::get, "/api/header",
                               [](const RouteRequest& request) {
                                 Response response = JsonResponse(http::status::ok, {});
                                 // A handler that (wrongly) copies a query value into a header.
                                 response.set("X-Echo", ToBeast(request.Query("v").value_or("")));
                                 return response;
                               },
                               false}});
  const Response response = router.Handle(MakeRequest(http::verb::get, "/api/header?v=a%0D%0ASet-Cookie:%20x=1"));
  ExpectError(response, http::status::internal_server_error, "internal");
  EXPECT_TRUE(HeadersAreSafe(response));
  EXPECT_EQ(SanitizeHeaderValue("a\r\nSet-Cookie: x\t1\x7f"), "aSet-Cookie: x\t1");
}

TEST(RouterTest, WebSocketPathsAnswerPlainRequestsWith426) {
  RouterOptions options;
  Router router({}, {WebSocketRoute{"/ws/runs/{id}", nullptr, nullptr, nullptr, nullptr, nullptr, {}}}, options);
  ExpectError(router.Handle(MakeRequest(http::verb::get, "/ws/runs/1")), http::status::upgrade_required,
              "upgrade_required");
  ExpectError(router.Handle(MakeRequest(http::verb::get, "/ws/other")), http::status::not_found, "not_found");
}

TEST(RouterTest, UpgradeChecksTokenOriginAndRoute) {
  RouterOptions options;
  options.token = "tok";
  WebSocketRoute route{"/ws/runs/{id}",
                       [](const RouteRequest& request) -> std::optional<Response> {
                         if (request.Param("id") != "1")
                           return ErrorResponse(http::status::not_found, "run_not_found", "no run", "id");
                         return std::nullopt;
                       },
                       nullptr, nullptr, nullptr, nullptr, {}};
  Router router({}, {route}, options);
  auto decision = router.Upgrade(MakeRequest(http::verb::get, "/ws/runs/1"));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::unauthorized);
  decision = router.Upgrade(MakeRequest(http::verb::get, "/ws/runs/2?token=tok"));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::not_found);
  Request foreign = MakeRequest(http::verb::get, "/ws/runs/1?token=tok");
  foreign.set(http::field::origin, "https://elsewhere");
  decision = router.Upgrade(foreign);
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::forbidden);
  decision = router.Upgrade(MakeRequest(http::verb::get, "/ws/runs/1?token=tok"));
  EXPECT_FALSE(decision.refusal);
  ASSERT_NE(decision.route, nullptr);
  EXPECT_EQ(decision.path_params.at("id"), "1");
  decision = router.Upgrade(MakeRequest(http::verb::get, "/ws/none?token=tok"));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->result(), http::status::not_found);
}

TEST(JsonResponseTest, InvalidUtf8IsReplacedAndNonFiniteIsNamedNeverNull) {
  const Response response = JsonResponse(
      http::status::ok, {{"name", std::string("a\xff\xfe" "b")}, {"nan", std::nan("")},
                         {"inf", std::numeric_limits<double>::infinity()},
                         {"values", {1.5, -std::numeric_limits<double>::infinity()}}});
  const json body = Body(response);
  EXPECT_EQ(body["name"], "a\xef\xbf\xbd\xef\xbf\xbd" "b");
  EXPECT_EQ(body["nan"], "NaN");
  EXPECT_EQ(body["inf"], "Infinity");
  EXPECT_EQ(body["values"], json::parse(R"([1.5, "-Infinity"])"));
  EXPECT_EQ(response.body().find("null"), std::string::npos);
}

TEST(JsonResponseTest, NumberArraysNameNonFiniteValues) {
  std::string text;
  const double values[] = {0.25, std::nan(""), std::numeric_limits<double>::infinity()};
  AppendJsonNumbers(text, values);
  EXPECT_EQ(text, R"([0.25,"NaN","Infinity"])");
}

TEST(JsonResponseTest, NumberArraysRoundTripAndWriteNonFiniteAsStrings) {
  const std::vector<double> values = {0.1, -2.5e-300, 1.0 / 3.0, std::nan(""), -std::numeric_limits<double>::infinity(), 3};
  std::string text;
  AppendJsonNumbers(text, values);
  const json parsed = json::parse(text);
  ASSERT_EQ(parsed.size(), values.size());
  EXPECT_EQ(parsed[0].get<double>(), 0.1);
  EXPECT_EQ(parsed[1].get<double>(), -2.5e-300);
  EXPECT_EQ(parsed[2].get<double>(), 1.0 / 3.0);  // shortest round-trip representation
  EXPECT_EQ(parsed[3], "NaN");  // never null (docs/research-api.md, "Non-finite numbers")
  EXPECT_EQ(parsed[4], "-Infinity");
  EXPECT_EQ(parsed[5].get<double>(), 3.0);
}

TEST(JsonResponseTest, NegativeZeroKeepsItsSignThroughAJsonParser) {
  // to_chars writes −0 as "-0", which nlohmann-json (the Foxglove endpoint's reader of viewer
  // frames) and Python's json read as the integer 0, i.e. +0.
  std::string text;
  const double values[] = {-0.0, 0.0};
  AppendJsonNumbers(text, values);
  EXPECT_EQ(text, "[-0.0,0]");
  const json parsed = json::parse(text);
  EXPECT_TRUE(std::signbit(parsed[0].get<double>()));
  EXPECT_FALSE(std::signbit(parsed[1].get<double>()));
}

TEST(JsonResponseTest, ParseJsonBodyRejectsDeepMalformedAndEmptyInput) {
  EXPECT_EQ(ParseJsonBody(R"({"a": [1, {"b": null}]})")["a"][1]["b"], nullptr);
  // 100 000 levels would crash nlohmann-json 3.11.2 when copied or dumped; it must never parse.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  try {
    ParseJsonBody(deep);
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.code(), "too_deep");
    EXPECT_EQ(e.status(), http::status::bad_request);
  }
  const std::string at_limit = std::string(kMaxJsonDepth, '[') + std::string(kMaxJsonDepth, ']');
  EXPECT_NO_THROW(ParseJsonBody(at_limit));
  EXPECT_THROW(ParseJsonBody("[" + at_limit + "]"), ApiError);
  try {
    ParseJsonBody(R"({"a": 1,})");
    FAIL();
  } catch (const ApiError& e) {
    EXPECT_EQ(e.code(), "invalid_json");
    EXPECT_THAT(e.what(), HasSubstr("at byte"));
  }
  EXPECT_THROW(ParseJsonBody(""), ApiError);
}

TEST(FrameQueueTest, DropsOldestWaitingFrameNeverTheOneInFlight) {
  BoundedFrameQueue queue(3);
  auto frame = [](const char* text) { return std::make_shared<const std::string>(text); };
  EXPECT_FALSE(queue.Push(frame("1")));
  EXPECT_EQ(*queue.BeginWrite(), "1");  // "1" in flight
  EXPECT_FALSE(queue.Push(frame("2")));
  EXPECT_FALSE(queue.Push(frame("3")));
  EXPECT_TRUE(queue.Push(frame("4")));  // full: "2" goes, "1" stays in flight
  EXPECT_EQ(queue.size(), 3u);
  queue.EndWrite();
  EXPECT_EQ(*queue.BeginWrite(), "3");
  queue.EndWrite();
  EXPECT_EQ(*queue.BeginWrite(), "4");
  queue.EndWrite();
  EXPECT_TRUE(queue.empty());
  EXPECT_EQ(queue.dropped(), 1u);
}

// ---- API handlers over a real store ----

class ApiTest : public ::testing::Test {
 protected:
  ApiTest()
      : store_((dir_ / "api.db").string()),
        writer_(store_),
        context_(std::make_shared<ApiContext>(ApiContext{&store_, &writer_, [] {
                                                            return json{{"plants", json::array({{{"name", "unicycle"}}})}};
                                                          },
                                                          "1.2.3", nullptr, nullptr})),
        router_(ApiRoutes(context_), {}, RouterOptions{}) {}

  std::int64_t AddRun(const std::string& name, const std::string& controller, std::size_t samples,
                      RunStatus status = RunStatus::kFinished) {
    const std::int64_t id = store_.CreateRun({name, std::nullopt, controller, json{{"name", name}}, "test"});
    StoreSink sink(writer_, id);
    sink.OnStart(ChannelLayout{{"t", "x", "y"}});
    std::vector<double> values(3);
    for (std::size_t i = 0; i < samples; ++i) {
      values = {0.01 * static_cast<double>(i), static_cast<double>(i % 7), -static_cast<double>(i)};
      sink.OnSample(Sample{i, values[0], values, {}});
    }
    sink.OnEvent(RunEvent{0.5, "params_changed", json{{"k1", 3}}});
    RunOutcome outcome;
    outcome.status = status;
    outcome.samples = samples;
    outcome.end_time = 0.01 * static_cast<double>(samples);
    outcome.metrics = json{{"errors", {{"x_e", {{"rms", 0.1}}}}}};
    sink.OnFinish(outcome);
    writer_.Flush();
    return id;
  }

  Response Get(const std::string& target) { return router_.Handle(MakeRequest(http::verb::get, target)); }

  testing::ScratchDirectory dir_{"wmrlab_api_test"};
  Store store_;
  StoreWriter writer_;
  std::shared_ptr<ApiContext> context_;
  Router router_;
};

TEST_F(ApiTest, HealthReportsStatusVersionAndWriter) {
  const Response response = Get("/api/health");
  ASSERT_EQ(response.result(), http::status::ok);
  const json body = Body(response);
  EXPECT_EQ(body["status"], "ok");
  EXPECT_EQ(body["version"], "1.2.3");
  EXPECT_EQ(body["store"]["writer"]["failed_transactions"], 0);
  ExpectError(Get("/api/health?verbose=1"), http::status::bad_request, "unknown_parameter");
}

TEST_F(ApiTest, CatalogComesFromTheContext) {
  const Response response = Get("/api/catalog");
  ASSERT_EQ(response.result(), http::status::ok);
  EXPECT_EQ(Body(response)["plants"][0]["name"], "unicycle");
}

TEST_F(ApiTest, ListRunsPagesAndFilters) {
  const std::int64_t a = AddRun("circle one", "rmpc", 10);
  const std::int64_t b = AddRun("line", "kanayama", 10, RunStatus::kDiverged);
  const std::int64_t c = AddRun("circle two", "rmpc", 10);
  json body = Body(Get("/api/runs?limit=2"));
  EXPECT_EQ(body["total"], 3);
  ASSERT_EQ(body["runs"].size(), 2u);
  EXPECT_EQ(body["runs"][0]["id"], c);
  EXPECT_EQ(body["runs"][1]["id"], b);
  EXPECT_FALSE(body["runs"][0].contains("scenario"));  // the list stays light
  body = Body(Get("/api/runs?limit=2&offset=2"));
  ASSERT_EQ(body["runs"].size(), 1u);
  EXPECT_EQ(body["runs"][0]["id"], a);
  body = Body(Get("/api/runs?status=diverged"));
  ASSERT_EQ(body["total"], 1);
  EXPECT_EQ(body["runs"][0]["name"], "line");
  body = Body(Get("/api/runs?controller=rmpc&name=Circle"));
  EXPECT_EQ(body["total"], 2);
}

TEST_F(ApiTest, ListRunsNamesTheBadParameter) {
  json error = ExpectError(Get("/api/runs?limit=abc"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "limit");
  error = ExpectError(Get("/api/runs?limit=0"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "limit");
  error = ExpectError(Get("/api/runs?limit=100000"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "limit");
  error = ExpectError(Get("/api/runs?status=done"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "status");
  EXPECT_THAT(error["hint"].get<std::string>(), HasSubstr("finished"));
  error = ExpectError(Get("/api/runs?limt=5"), http::status::bad_request, "unknown_parameter");
  EXPECT_EQ(error["field"], "limt");
  EXPECT_THAT(error["hint"].get<std::string>(), HasSubstr("limit"));
}

TEST_F(ApiTest, GetRunHasDetail) {
  const std::int64_t id = AddRun("circle", "rmpc", 25);
  const json body = Body(Get("/api/runs/" + std::to_string(id)));
  EXPECT_EQ(body["status"], "finished");
  EXPECT_EQ(body["scenario"]["name"], "circle");
  EXPECT_EQ(body["channels"], json({"t", "x", "y"}));
  EXPECT_EQ(body["metrics"]["errors"]["x_e"]["rms"], 0.1);
  EXPECT_EQ(body["sample_count"], 25);
  EXPECT_EQ(body["event_count"], 1);
  json error = ExpectError(Get("/api/runs/999"), http::status::not_found, "run_not_found");
  EXPECT_EQ(error["field"], "id");
  error = ExpectError(Get("/api/runs/-1"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "id");
  ExpectError(Get("/api/runs/1x"), http::status::bad_request, "invalid_parameter");
}

TEST_F(ApiTest, SeriesReturnsChosenChannelsAndDownsamples) {
  const std::int64_t id = AddRun("circle", "rmpc", 5000);
  json body = Body(Get("/api/runs/" + std::to_string(id) + "/series?channels=y"));
  EXPECT_EQ(body["channels"], json({"t", "y"}));
  ASSERT_EQ(body["values"]["y"].size(), 5000u);
  EXPECT_EQ(body["values"]["y"][4999], -4999.0);
  EXPECT_EQ(body["downsampling"], "none");
  EXPECT_EQ(body["total_samples"], 5000);

  body = Body(Get("/api/runs/" + std::to_string(id) + "/series?channels=x,y&max_points=100&from=9.995&to=40.005"));
  EXPECT_EQ(body["downsampled"], true);
  EXPECT_EQ(body["downsampling"], "minmax");
  EXPECT_EQ(body["window_samples"], 3001);
  ASSERT_EQ(body["values"]["t"].size(), 100u);
  EXPECT_NEAR(body["values"]["t"][0].get<double>(), 10.0, 1e-9);
  EXPECT_NEAR(body["values"]["t"][99].get<double>(), 40.0, 1e-9);
  double x_max = 0;
  for (const auto& v : body["values"]["x"]) x_max = std::max(x_max, v.get<double>());
  EXPECT_EQ(x_max, 6.0);  // i % 7 peaks survive
}

TEST_F(ApiTest, SeriesNamesBadParameters) {
  const std::int64_t id = AddRun("circle", "rmpc", 10);
  const std::string base = "/api/runs/" + std::to_string(id) + "/series";
  json error = ExpectError(Get(base + "?channels=x,nope"), http::status::bad_request, "unknown_channel");
  EXPECT_EQ(error["field"], "channels");
  EXPECT_EQ(error["hint"], "available: t, x, y");
  error = ExpectError(Get(base + "?channels=x,,y"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "channels");
  error = ExpectError(Get(base + "?max_points=1"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "max_points");
  error = ExpectError(Get(base + "?from=nan"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "from");
  error = ExpectError(Get(base + "?from=5&to=1"), http::status::bad_request, "invalid_parameter");
  EXPECT_EQ(error["field"], "from");
  ExpectError(Get("/api/runs/12345/series"), http::status::not_found, "run_not_found");
}

TEST_F(ApiTest, EventsAreListedInTimeOrder) {
  const std::int64_t id = AddRun("circle", "rmpc", 10);
  const json body = Body(Get("/api/runs/" + std::to_string(id) + "/events"));
  ASSERT_EQ(body["events"].size(), 1u);
  EXPECT_EQ(body["events"][0]["kind"], "params_changed");
  EXPECT_EQ(body["events"][0]["data"]["k1"], 3);
  EXPECT_EQ(Body(Get("/api/runs/" + std::to_string(id) + "/events?kind=status"))["events"].size(), 0u);
  ExpectError(Get("/api/runs/777/events"), http::status::not_found, "run_not_found");
}

TEST_F(ApiTest, DeleteRemovesTheRunThenReports404) {
  const std::int64_t id = AddRun("circle", "rmpc", 10);
  const std::string target = "/api/runs/" + std::to_string(id);
  Response response = router_.Handle(MakeRequest(http::verb::delete_, target));
  ASSERT_EQ(response.result(), http::status::ok) << response.body();
  EXPECT_EQ(Body(response)["deleted"], id);
  ExpectError(Get(target), http::status::not_found, "run_not_found");
  ExpectError(router_.Handle(MakeRequest(http::verb::delete_, target)), http::status::not_found, "run_not_found");

  const std::int64_t queued = store_.CreateRun({"waiting", std::nullopt, "rmpc", json::object(), "test"});
  const json error = ExpectError(router_.Handle(MakeRequest(http::verb::delete_, "/api/runs/" + std::to_string(queued))),
                                 http::status::conflict, "run_active");
  EXPECT_EQ(error["field"], "id");
}

TEST(CatalogTest, BuiltInCatalogListsTheRegistries) {
  const json& catalog = BuiltInCatalog();
  for (const char* key : {"plants", "references", "disturbances", "controllers"}) {
    ASSERT_TRUE(catalog.contains(key)) << key;
    ASSERT_TRUE(catalog[key].is_array()) << key;
    EXPECT_FALSE(catalog[key].empty()) << key;
  }
  std::vector<std::string> plants;
  for (const auto& entry : catalog["plants"]) {
    plants.push_back(entry["name"]);
    EXPECT_TRUE(entry["parameters"].is_array());
    EXPECT_TRUE(entry["description"].is_string());
  }
  EXPECT_THAT(plants, ::testing::IsSupersetOf({"unicycle", "diffdrive"}));
  // The catalog route serves it whole.
  ApiContext context{nullptr, nullptr, [] { return BuiltInCatalog(); }, "v", nullptr, nullptr};
  Request request{http::verb::get, "/api/catalog", 11};
  const Response response = HandleCatalog(context, RouteRequest{request, "/api/catalog", {}, {}});
  EXPECT_EQ(json::parse(response.body()), catalog);
}

}  // namespace
}  // namespace wmrlab
