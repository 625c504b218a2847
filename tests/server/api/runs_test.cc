// Over 500 lines: the run path end to end, plus the table of every bad request and its field.
// Runs through the server over loopback: start by REST, follow on WebSocket, find the samples
// and metrics through the API and in the SQLite file; live tuning; slow viewers; bad requests.

#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <thread>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/transport/http_server.h"
#include "server/live/run_manager.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "tests/server/transport/loopback_clients.h"
#include "tests/server/scratch_directory.h"
#include "tests/server/server_fixture.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using json = nlohmann::json;
using testing::HttpTestClient;
using testing::SendOnce;
using testing::WebSocketTestClient;
using Clock = std::chrono::steady_clock;

// kanayama-circle records at 100 Hz: 2001 samples over 20 s.
std::string KanayamaRun(double realtime_factor, double duration = 20) {
  return json{{"preset", "kanayama-circle"},
              {"overrides", {{"/realtime_factor", realtime_factor}, {"/duration", duration}}}}
      .dump();
}

class RunsServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::TestServerOptions options;
    options.http.websocket_queue_frames = 16;
    options.http.websocket_send_buffer = 8192;
    server_.Start(std::move(options));
  }
  unsigned short port() const { return server_.port(); }

  std::int64_t StartRun(const std::string& body) {
    auto response = SendOnce(port(), http::verb::post, "/api/runs", body);
    EXPECT_EQ(response.result_int(), 201) << response.body();
    const json created = json::parse(response.body());
    EXPECT_TRUE(created["status"] == "running" || created["status"] == "queued");
    return created["id"].get<std::int64_t>();
  }

  json GetJson(const std::string& target) {
    auto response = SendOnce(port(), http::verb::get, target);
    EXPECT_EQ(response.result_int(), 200) << target << ": " << response.body();
    return json::parse(response.body());
  }

  void WaitEnded(std::int64_t id) {
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < deadline) {
      const std::string status = GetJson("/api/runs/" + std::to_string(id))["status"];
      if (status != "queued" && status != "running") return;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    FAIL() << "run " << id << " did not end";
  }

  // Reads frames until the status frame or the close; counts sample frames.
  struct Followed {
    json hello, status;
    int samples = 0;
    std::uint64_t last_seq = 0;
    std::uint64_t dropped = 0;
    std::vector<json> others;  // ack, error, event frames
  };
  static Followed Follow(WebSocketTestClient& ws, const std::function<void(Followed&)>& after_hello = {}) {
    Followed followed;
    for (;;) {
      testing::beast::error_code ec;
      const std::string text = ws.Read(ec);
      if (ec) break;
      json frame = json::parse(text);
      const std::string type = frame["type"];
      if (type == "hello") {
        followed.hello = frame;
        if (after_hello) after_hello(followed);
      } else if (type == "sample") {
        EXPECT_TRUE(followed.samples == 0 || frame["seq"].get<std::uint64_t>() > followed.last_seq);
        followed.last_seq = frame["seq"];
        followed.dropped = frame["dropped"];
        EXPECT_EQ(frame["values"].size(), followed.hello["channels"].size());
        ++followed.samples;
      } else if (type == "status") {
        followed.status = frame;
      } else {
        followed.others.push_back(frame);
      }
    }
    return followed;
  }

  testing::TestServer server_;
};

TEST_F(RunsServerTest, StartedByRestFollowedOnWebSocketFoundInApiAndSqlite) {
  const std::int64_t id = StartRun(KanayamaRun(20));  // 20 s simulated in about 1 s
  WebSocketTestClient ws(port(), "/ws/runs/" + std::to_string(id) + "?rate=30");
  const Clock::time_point start = Clock::now();
  const Followed followed = Follow(ws);
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();

  EXPECT_EQ(followed.hello["run"]["id"], id);
  EXPECT_GT(followed.hello["channels"].size(), 10u);
  ASSERT_FALSE(followed.status.is_null());
  EXPECT_EQ(followed.status["status"], "finished");
  EXPECT_TRUE(followed.status["metrics"].contains("errors"));
  // Decimated: at most one frame per 1/30 s slot of the time the viewer watched (a loaded machine
  // only lengthens that time and loosens the bound), far fewer than the 2001 samples recorded.
  EXPECT_GE(followed.samples, 1) << wall;
  EXPECT_LE(followed.samples, 30.0 * wall + 3) << wall;
  EXPECT_LT(followed.samples, 2001 / 2) << wall;
  EXPECT_EQ(followed.dropped, 0u);

  WaitEnded(id);
  const json run = GetJson("/api/runs/" + std::to_string(id));
  EXPECT_EQ(run["status"], "finished");
  EXPECT_EQ(run["sample_count"], 2001);
  EXPECT_EQ(run["preset"], "kanayama-circle");
  EXPECT_LT(run["metrics"]["errors"]["position_error"]["final"].get<double>(), 1e-3);
  const json series = GetJson("/api/runs/" + std::to_string(id) + "/series?channels=x,y");
  EXPECT_EQ(series["values"]["x"].size(), 2001u);
  auto csv = SendOnce(port(), http::verb::get, "/api/runs/" + std::to_string(id) + "/series?format=csv&channels=x");
  EXPECT_EQ(csv.result_int(), 200);
  EXPECT_EQ(std::count(csv.body().begin(), csv.body().end(), '\n'), 2002);
  EXPECT_EQ(csv.body().rfind("t,x\n", 0), 0u);
  // The binary form holds the same numbers bit for bit, t first, channel after channel.
  auto f64 = SendOnce(port(), http::verb::get, "/api/runs/" + std::to_string(id) + "/series?format=f64&channels=x,y");
  EXPECT_EQ(f64.result_int(), 200);
  EXPECT_EQ(f64[http::field::content_type], "application/octet-stream");
  EXPECT_EQ(f64["X-Wmrlab-Channels"], "t,x,y");
  EXPECT_EQ(f64["X-Wmrlab-Rows"], "2001");
  ASSERT_EQ(f64.body().size(), 3u * 2001u * sizeof(double));
  std::vector<double> columns(3 * 2001);
  std::memcpy(columns.data(), f64.body().data(), f64.body().size());
  for (std::size_t i = 0; i < 2001; i += 250) {
    EXPECT_EQ(columns[i], series["values"]["t"][i].get<double>());
    EXPECT_EQ(columns[2001 + i], series["values"]["x"][i].get<double>());
    EXPECT_EQ(columns[2 * 2001 + i], series["values"]["y"][i].get<double>());
  }

  // The SQLite file itself, through its own connection.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2((server_.directory() / "wmrlab.db").c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* statement = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db,
                               "SELECT r.status, r.sample_count, (SELECT count(*) FROM metrics m WHERE m.run_id = r.id),"
                               " (SELECT count(*) FROM samples s WHERE s.run_id = r.id) FROM runs r WHERE r.id = ?",
                               -1, &statement, nullptr),
            SQLITE_OK);
  sqlite3_bind_int64(statement, 1, id);
  ASSERT_EQ(sqlite3_step(statement), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(statement, 0)), "finished");
  EXPECT_EQ(sqlite3_column_int64(statement, 1), 2001);
  EXPECT_EQ(sqlite3_column_int64(statement, 2), 1);
  EXPECT_GT(sqlite3_column_int64(statement, 3), 0);
  sqlite3_finalize(statement);
  sqlite3_close(db);

  // A viewer joining the finished run gets hello with the stored history, then the status.
  WebSocketTestClient late(port(), "/ws/runs/" + std::to_string(id));
  const Followed replay = Follow(late);
  EXPECT_EQ(replay.hello["live"], false);
  EXPECT_LE(replay.hello["history"]["values"]["x"].size(), kHistoryRows);
  EXPECT_GT(replay.hello["history"]["values"]["x"].size(), 1000u);
  EXPECT_EQ(replay.status["status"], "finished");
  EXPECT_EQ(replay.samples, 0);
}

TEST_F(RunsServerTest, LiveTuningOverWebSocketAndPatchIsRecordedAsEvents) {
  const std::int64_t id = StartRun(KanayamaRun(10, 20));  // 2 s of wall time
  WebSocketTestClient ws(port(), "/ws/runs/" + std::to_string(id));
  const Followed followed = Follow(ws, [&](Followed&) {
    ws.Write(R"({"type":"set_params","request_id":"a","params":{"k1":2.5}})");
    ws.Write(R"({"type":"set_params","request_id":"b","params":{"k1":-1}})");
    auto patched = SendOnce(port(), http::verb::patch, "/api/runs/" + std::to_string(id) + "/params",
                            R"({"params":{"k2":3.0}})");
    EXPECT_EQ(patched.result_int(), 200) << patched.body();
    auto refused = SendOnce(port(), http::verb::patch, "/api/runs/" + std::to_string(id) + "/params",
                            R"({"params":{"k3":"fast"}})");
    EXPECT_EQ(refused.result_int(), 400);
    EXPECT_EQ(json::parse(refused.body())["error"]["field"], "/params/k3");
    ws.Write(R"({"type":"set_rate","rate":10})");
  });
  ASSERT_EQ(followed.status["status"], "finished");
  int acks = 0, errors = 0, events = 0;
  double ack_t = std::nan(""), applied_t = std::nan("");
  for (const json& frame : followed.others) {
    if (frame["type"] == "ack") ++acks;
    // The set_params ack waits for the tick that applied the change and says when.
    if (frame["type"] == "ack" && frame["request_id"] == "a") ack_t = frame.at("t").get<double>();
    if (frame["type"] == "event" && frame["kind"] == "params_changed" && frame["data"]["params"].contains("k1"))
      applied_t = frame["t"].get<double>();
    if (frame["type"] == "error") {
      ++errors;
      EXPECT_EQ(frame["request_id"], "b");
      EXPECT_EQ(frame["error"]["field"], "/params/k1");
    }
    if (frame["type"] == "event" && frame["kind"] == "params_changed") ++events;
  }
  EXPECT_EQ(acks, 2);  // set_params a, set_rate
  EXPECT_GT(ack_t, 0.0);
  EXPECT_EQ(ack_t, applied_t);
  EXPECT_EQ(errors, 1);
  EXPECT_EQ(events, 2);

  WaitEnded(id);
  const json stored = GetJson("/api/runs/" + std::to_string(id) + "/events?kind=params_changed");
  ASSERT_EQ(stored["events"].size(), 2u);
  for (const json& event : stored["events"]) {
    EXPECT_GT(event["t"].get<double>(), 0.0);
    EXPECT_LT(event["t"].get<double>(), 20.0);
  }
  EXPECT_EQ(GetJson("/api/runs/" + std::to_string(id))["events"].size(), 2u);
  const std::string both = stored["events"].dump();
  EXPECT_NE(both.find("2.5"), std::string::npos) << both;
  EXPECT_NE(both.find("k2"), std::string::npos) << both;
}

TEST_F(RunsServerTest, ViewerThatStopsReadingSlowsNeitherTheRunNorTheOthers) {
  const std::int64_t id = StartRun(KanayamaRun(10, 20));  // 2 s of wall time
  const std::string target = "/ws/runs/" + std::to_string(id) + "?rate=120";
  WebSocketTestClient stalled(port(), target, 4096);  // reads nothing until the run ended
  std::vector<Followed> results(2);
  std::vector<std::thread> readers;
  for (auto& result : results)
    readers.emplace_back([&, target] {
      WebSocketTestClient ws(port(), target);
      result = Follow(ws);
    });
  for (auto& reader : readers) reader.join();
  WaitEnded(id);
  // The run ended while the stalled viewer had read nothing at all: it did not wait for it.
  EXPECT_EQ(GetJson("/api/runs/" + std::to_string(id))["status"], "finished");
  for (const Followed& result : results) {
    EXPECT_EQ(result.status["status"], "finished");
    // Paced at 10x, the run lasts at least 2 s, i.e. at least 240 slots at 120 Hz: well above
    // the 16-frame queue a reader held back by the stalled one would be left with.
    EXPECT_GE(result.samples, 120);
    EXPECT_EQ(result.dropped, 0u);
  }
  const Followed late = Follow(stalled);
  EXPECT_EQ(late.status["status"], "finished");  // the status frame is never dropped
  // ~240 frames of ~350 bytes against 8 KiB of socket buffers and a 16-frame queue: most were
  // dropped, the count reported to the viewer, and what it got is the newest.
  EXPECT_GT(late.dropped, 100u);
  EXPECT_LT(late.samples, 140);
  std::printf("stalled viewer: %d sample frames received, last reported dropped=%llu; readers got %d and %d\n",
              late.samples, static_cast<unsigned long long>(late.dropped), results[0].samples, results[1].samples);
}

TEST_F(RunsServerTest, StopEndsARunAndDeleteWaitsForIt) {
  const std::int64_t id = StartRun(KanayamaRun(1, 100));
  const std::string path = "/api/runs/" + std::to_string(id);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(SendOnce(port(), http::verb::delete_, path).result_int(), 409);
  EXPECT_EQ(SendOnce(port(), http::verb::post, path + "/stop").result_int(), 202);
  WaitEnded(id);
  const json run = GetJson(path);
  EXPECT_EQ(run["status"], "stopped");
  EXPECT_LT(run["end_time"].get<double>(), 10.0);
  EXPECT_EQ(SendOnce(port(), http::verb::post, path + "/stop").result_int(), 409);
  EXPECT_EQ(SendOnce(port(), http::verb::delete_, path).result_int(), 200);
  EXPECT_EQ(SendOnce(port(), http::verb::get, path).result_int(), 404);
}

TEST_F(RunsServerTest, ComparePresetsAndOpenApi) {
  const std::int64_t a = StartRun(KanayamaRun(0, 5));
  const std::int64_t b = StartRun(json{{"preset", "kanayama-circle"},
                                       {"overrides", {{"/duration", 5}, {"/controller/params/k1", 3}}}}
                                      .dump());
  WaitEnded(a);
  WaitEnded(b);
  const json compare = GetJson("/api/compare?ids=" + std::to_string(a) + "," + std::to_string(b));
  ASSERT_EQ(compare["runs"].size(), 2u);
  EXPECT_TRUE(compare["runs"][0]["metrics"].contains("errors"));
  ASSERT_EQ(compare["differences"].size(), 1u) << compare["differences"].dump();
  EXPECT_EQ(compare["differences"][0]["pointer"], "/controller/params/k1");
  EXPECT_EQ(compare["differences"][0]["values"], json::array({1.0, 3}));

  const json presets = GetJson("/api/presets");
  ASSERT_GE(presets["presets"].size(), 3u);
  EXPECT_EQ(GetJson("/api/presets/rmpc-cascade")["controller"]["type"], "cascade");

  const json openapi = GetJson("/api/openapi.json");
  EXPECT_EQ(openapi["openapi"], "3.1.0");
  for (const char* path : {"/api/runs", "/api/runs/{id}/stop", "/api/runs/{id}/params", "/api/compare",
                           "/api/presets/{name}", "/api/openapi.json", "/ws/runs/{id}"})
    EXPECT_TRUE(openapi["paths"].contains(path)) << path;
  EXPECT_TRUE(openapi["paths"]["/api/runs/{id}/params"].contains("patch"));
  EXPECT_TRUE(openapi["paths"]["/api/runs/{id}"].contains("delete"));
}

// A digest of every stored run that has ended: its record, events and samples.
std::string StoredDigest(Store& store, std::int64_t skip_id) {
  std::string digest;
  RunQuery query;
  query.limit = 500;
  for (const RunRecord& listed : store.ListRuns(query).runs) {
    if (listed.id == skip_id) continue;
    const RunRecord run = *store.GetRun(listed.id);
    digest += RunToJson(run, true).dump();
    for (const EventRecord& event : store.ListEvents(run.id, std::nullopt, 100000, 0))
      digest += event.kind + event.data.dump() + std::to_string(event.t);
    const Series series = *store.GetSeries(run.id, SeriesQuery{});
    for (const auto& column : series.columns) digest += json(column).dump();
  }
  return digest;
}

// error.field's form (server/common/json_response.h, docs/research-api.md "Errors"): a JSON Pointer
// ("" or "/...") only for a request that has a body to point into; otherwise a query parameter
// of the target (or the one a missing_parameter error asks for), a path parameter, a header's
// name, "method" or "target".
bool FieldFollowsTheHouseRule(const std::string& field, const std::string& code, http::verb method,
                              const std::string& target) {
  if (field.empty() || field.front() == '/')
    return method == http::verb::post || method == http::verb::patch || method == http::verb::put;
  if (code == "missing_parameter") return true;
  for (const char* name : {"method", "target", "id", "name", "Host", "Origin", "Content-Type", "Authorization", "Upgrade"})
    if (field == name) return true;
  const auto query = target.find('?');
  if (query == std::string::npos) return false;
  const std::string parameters = "&" + target.substr(query + 1);
  return parameters.find("&" + field + "=") != std::string::npos;
}

struct BadRequest {
  http::verb method;
  std::string target;
  std::string body;
  int status;
  std::string field;  // expected error.field
};

TEST_F(RunsServerTest, BadRequestsGetTheirErrorWithTheFieldAndChangeNothing) {
  const std::int64_t done = StartRun(KanayamaRun(0, 5));
  WaitEnded(done);
  // Tuned once, so that its events are part of the digest too.
  const std::int64_t live = StartRun(KanayamaRun(1, 100));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::string before = StoredDigest(server_.store(), live);
  ASSERT_FALSE(before.empty());

  const std::string d = std::to_string(done), l = std::to_string(live);
  auto preset = [](const json& overrides) {
    return json{{"preset", "kanayama-circle"}, {"overrides", overrides}}.dump();
  };
  const std::string deep_array = std::string(100, '[') + std::string(100, ']');
  std::string deep_object;
  for (int i = 0; i < 70; ++i) deep_object += "{\"a\":";
  deep_object += "1" + std::string(70, '}');
  const std::string huge = "{\"name\":\"" + std::string(2u << 20, 'x') + "\"}";
  using V = http::verb;
  const std::vector<BadRequest> cases = {
      // bad JSON
      {V::post, "/api/runs", "", 400, ""},
      {V::post, "/api/runs", "{", 400, ""},
      {V::post, "/api/runs", "{\"a\":}", 400, ""},
      {V::post, "/api/runs", "nul", 400, ""},
      {V::post, "/api/runs", "[1,2", 400, ""},
      {V::post, "/api/runs", "\xff\xfe", 400, ""},
      {V::post, "/api/runs", "{'a':1}", 400, ""},
      {V::post, "/api/runs", "{\"plant\":1,}", 400, ""},
      {V::patch, "/api/runs/" + l + "/params", "{\"params\":", 400, ""},
      {V::post, "/api/runs/" + l + "/stop", "not json", 400, ""},
      // too deep, too big
      {V::post, "/api/runs", deep_array, 400, ""},
      {V::post, "/api/runs", deep_object, 400, ""},
      {V::patch, "/api/runs/" + l + "/params", deep_object, 400, ""},
      {V::post, "/api/runs", huge, 413, ""},
      {V::patch, "/api/runs/" + l + "/params", huge, 413, ""},
      // wrong types
      {V::post, "/api/runs", "[]", 400, ""},
      {V::post, "/api/runs", "3", 400, ""},
      {V::post, "/api/runs", "{\"preset\":3}", 400, "/preset"},
      {V::post, "/api/runs", "{\"preset\":\"kanayama-circle\",\"overrides\":[]}", 400, "/overrides"},
      {V::post, "/api/runs", preset({{"duration", 1}}), 400, "/overrides/duration"},
      {V::post, "/api/runs", preset({{"/duration", "long"}}), 400, "/duration"},
      {V::post, "/api/runs", preset({{"/dt", true}}), 400, "/dt"},
      {V::post, "/api/runs", preset({{"/seed", -1}}), 400, "/seed"},
      {V::post, "/api/runs", preset({{"/plant", "unicycle"}}), 400, "/plant"},
      {V::post, "/api/runs", preset({{"/controller/params/k1", "x"}}), 400, "/controller/params/k1"},
      {V::post, "/api/runs", preset({{"/record/channels", "x"}}), 400, "/record/channels"},
      {V::post, "/api/runs", preset({{"/disturbances", json::object()}}), 400, "/disturbances"},
      {V::post, "/api/runs", preset({{"/name/x", 1}}), 400, "/overrides/~1name~1x"},
      {V::patch, "/api/runs/" + l + "/params", "{\"params\":[]}", 400, "/params"},
      {V::patch, "/api/runs/" + l + "/params", "[]", 400, ""},
      {V::patch, "/api/runs/" + l + "/params", "{\"params\":{\"k1\":\"x\"}}", 400, "/params/k1"},
      // unknown fields
      {V::post, "/api/runs", "{\"preset\":\"kanayama-circle\",\"extra\":1}", 400, "/extra"},
      {V::post, "/api/runs", preset({{"/bogus", 1}}), 400, "/bogus"},
      {V::post, "/api/runs", preset({{"/controller/params/k9", 1}}), 400, "/controller/params/k9"},
      {V::post, "/api/runs", preset({{"/plant/params/wheels", 1}}), 400, "/plant/params/wheels"},
      {V::post, "/api/runs", preset({{"/controller/type", "nope"}}), 400, "/controller/type"},
      {V::post, "/api/runs", preset({{"/plant/type", "tank"}}), 400, "/plant/type"},
      {V::post, "/api/runs", preset({{"/reference/type", "zigzag"}}), 400, "/reference/type"},
      {V::patch, "/api/runs/" + l + "/params", "{\"params\":{\"k9\":1}}", 400, "/params/k9"},
      {V::patch, "/api/runs/" + l + "/params", "{\"params\":{\"k1\":1},\"x\":1}", 400, "/x"},
      {V::get, "/api/runs?limt=5", "", 400, "limt"},
      {V::get, "/api/presets?x=1", "", 400, "x"},
      // out of range
      {V::post, "/api/runs", preset({{"/duration", -1}}), 400, "/duration"},
      {V::post, "/api/runs", preset({{"/duration", 1e9}}), 400, "/duration"},
      {V::post, "/api/runs", preset({{"/dt", 0}}), 400, "/dt"},
      {V::post, "/api/runs", preset({{"/dt", 1}}), 400, "/dt"},
      {V::post, "/api/runs", preset({{"/controller/params/k1", -2}}), 400, "/controller/params/k1"},
      {V::post, "/api/runs", preset({{"/realtime_factor", -1}}), 400, "/realtime_factor"},
      {V::post, "/api/runs", preset({{"/sensor_noise/position_std", -1}}), 400, "/sensor_noise/position_std"},
      {V::patch, "/api/runs/" + l + "/params", "{\"params\":{\"k1\":-1}}", 400, "/params/k1"},
      {V::patch, "/api/runs/" + l + "/params", "{\"params\":{\"k2\":0}}", 400, "/params/k2"},
      {V::get, "/api/runs?limit=0", "", 400, "limit"},
      {V::get, "/api/runs?status=bogus", "", 400, "status"},
      {V::get, "/api/runs/" + d + "/series?max_points=1", "", 400, "max_points"},
      {V::get, "/api/runs/" + d + "/series?format=xml", "", 400, "format"},
      {V::get, "/api/runs/" + d + "/series?channels=nope", "", 400, "channels"},
      // unknown ids and names
      {V::post, "/api/runs", "{\"preset\":\"nope\"}", 404, "/preset"},
      {V::post, "/api/runs", "{\"preset\":\"../etc/passwd\"}", 404, "/preset"},
      {V::get, "/api/presets/nope", "", 404, "name"},
      {V::get, "/api/runs/999999", "", 404, "id"},
      {V::get, "/api/runs/abc", "", 400, "id"},
      {V::get, "/api/runs/0", "", 400, "id"},
      {V::post, "/api/runs/999999/stop", "", 404, "id"},
      {V::patch, "/api/runs/999999/params", "{\"params\":{\"k1\":1}}", 404, "id"},
      {V::delete_, "/api/runs/999999", "", 404, "id"},
      {V::get, "/api/runs/999999/series", "", 404, "id"},
      {V::get, "/api/runs/999999/events", "", 404, "id"},
      {V::get, "/api/compare?ids=" + d + ",999999", "", 404, "ids"},
      {V::get, "/api/compare?ids=a,b", "", 400, "ids"},
      {V::get, "/api/compare", "", 400, "ids"},
      {V::get, "/api/nope", "", 404, "target"},
      // overrides that would create or resize (defect 1): the override's own field
      {V::post, "/api/runs", preset({{"/disturbances/100000000", 1}}), 400, "/overrides/~1disturbances~1100000000"},
      {V::post, "/api/runs", preset({{"/disturbances/01", 1}}), 400, "/overrides/~1disturbances~101"},
      {V::post, "/api/runs", preset({{"/plant/extra/k", 1}}), 400, "/overrides/~1plant~1extra~1k"},
      {V::post, "/api/runs", preset({{"/controller/params/k1/x", 1}}), 400, "/overrides/~1controller~1params~1k1~1x"},
      {V::post, "/api/runs", preset({{"/a~2", 1}}), 400, "/overrides/~1a~02"},
      {V::post, "/api/runs", preset({{"", 1}}), 400, "/overrides/"},
      // query parameters of other routes
      {V::get, "/api/runs?offset=-1", "", 400, "offset"},
      {V::get, "/api/runs/" + d + "/series?from=2&to=1", "", 400, "from"},
      {V::get, "/api/runs/" + d + "/events?limit=x", "", 400, "limit"},
      {V::get, "/api/compare?ids=" + d + "&format=xml", "", 400, "format"},
      {V::get, "/api/compare?ids=" + d + "&limit=5", "", 400, "limit"},
      // the request line
      {V::get, "/api/runs/%zz", "", 400, "target"},
      {V::get, "/nope/file.txt", "", 404, "target"},
      // bad methods and states
      {V::put, "/api/runs", "{}", 405, "method"},
      {V::delete_, "/api/presets", "", 405, "method"},
      {V::post, "/api/runs/" + d, "{}", 405, "method"},
      {V::get, "/api/runs/" + d + "/stop", "", 405, "method"},
      {V::patch, "/api/compare", "{}", 405, "method"},
      {V::get, "/ws/runs/" + d, "", 426, "Upgrade"},
      {V::patch, "/api/runs/" + d + "/params", "{\"params\":{\"k1\":1}}", 409, "id"},
      {V::post, "/api/runs/" + d + "/stop", "", 409, "id"},
      {V::delete_, "/api/runs/" + l, "", 409, "id"},
  };
  ASSERT_GE(cases.size(), 60u);
  int checked = 0;
  for (const BadRequest& bad : cases) {
    auto response = SendOnce(port(), bad.method, bad.target, bad.body);
    const std::string label = std::string(ToStd(http::to_string(bad.method))) + " " + bad.target + " " +
                              bad.body.substr(0, 80);
    EXPECT_EQ(response.result_int(), bad.status) << label << " -> " << response.body().substr(0, 300);
    const json body = json::parse(response.body(), nullptr, false);
    ASSERT_TRUE(body.is_object() && body.contains("error")) << label;
    const json& error = body["error"];
    EXPECT_TRUE(error["code"].is_string() && error["message"].is_string() && error.contains("hint")) << label;
    EXPECT_EQ(error["field"], bad.field) << label << " -> " << response.body().substr(0, 300);
    EXPECT_TRUE(FieldFollowsTheHouseRule(bad.field, error["code"].get<std::string>(), bad.method, bad.target))
        << label << ": field " << bad.field;
    ++checked;
  }

  // Bad WebSocket messages: an error frame naming the field each, the connection stays open.
  WebSocketTestClient ws(port(), "/ws/runs/" + l);
  const std::vector<std::pair<std::string, std::string>> messages = {
      {"not json", ""},
      {"[1]", ""},
      {"{\"type\":3}", "/type"},
      {"{\"type\":\"dance\"}", "/type"},
      {"{\"type\":\"set_rate\"}", "/rate"},
      {"{\"type\":\"set_rate\",\"rate\":1000}", "/rate"},
      {"{\"type\":\"set_rate\",\"rate\":\"fast\"}", "/rate"},
      {"{\"type\":\"set_params\"}", "/params"},
      {"{\"type\":\"set_params\",\"params\":{\"k1\":-3}}", "/params/k1"},
      {"{\"type\":\"set_params\",\"params\":{\"k1\":1},\"extra\":1}", "/extra"},
      {"{\"type\":\"set_params\",\"request_id\":[1],\"params\":{\"k1\":1}}", "/request_id"},
      {deep_object, ""},
  };
  for (const auto& [message, field] : messages) ws.Write(message);
  std::size_t answered = 0;
  while (answered < messages.size()) {
    testing::beast::error_code ec;
    const json frame = json::parse(ws.Read(ec), nullptr, false);
    ASSERT_FALSE(ec) << ec.message();
    if (frame["type"] != "error") continue;  // hello, samples
    EXPECT_EQ(frame["error"]["field"], messages[answered].second) << messages[answered].first;
    ++answered;
    ++checked;
  }
  // Refused upgrades answer with the error too.
  for (const auto& [target, status, field] : std::vector<std::tuple<std::string, int, std::string>>{
           {"/ws/runs/999999", 404, "id"}, {"/ws/runs/abc", 400, "id"}, {"/ws/runs/" + d + "?rate=0", 400, "rate"},
           {"/ws/runs/" + d + "?bogus=1", 400, "bogus"}, {"/ws/nope", 404, "target"}}) {
    testing::net::io_context context;
    testing::beast::tcp_stream stream(context);
    stream.expires_after(std::chrono::seconds(10));
    stream.connect(testing::tcp::endpoint(testing::net::ip::make_address("127.0.0.1"), port()));
    Request upgrade{http::verb::get, target, 11};
    upgrade.set(http::field::host, "127.0.0.1:" + std::to_string(port()));
    upgrade.set(http::field::connection, "Upgrade");
    upgrade.set(http::field::upgrade, "websocket");
    upgrade.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
    upgrade.set(http::field::sec_websocket_version, "13");
    http::write(stream, upgrade);
    testing::beast::flat_buffer buffer;
    http::response<http::string_body> response;
    http::read(stream, buffer, response);
    EXPECT_EQ(response.result_int(), status) << target;
    EXPECT_EQ(json::parse(response.body())["error"]["field"], field) << target;
    ++checked;
  }
  EXPECT_GE(checked, 90);

  // Still up, the live run untouched (no change accepted) and running, the stored runs unchanged.
  EXPECT_EQ(GetJson("/api/health")["status"], "ok");
  EXPECT_EQ(GetJson("/api/runs/" + l)["status"], "running");
  EXPECT_EQ(GetJson("/api/runs/" + l + "/events")["events"].size(), 0u);
  EXPECT_EQ(server_.store().ListRuns(RunQuery{}).total, 2);
  EXPECT_EQ(StoredDigest(server_.store(), live), before);
  EXPECT_EQ(SendOnce(port(), http::verb::post, "/api/runs/" + l + "/stop").result_int(), 202);
  WaitEnded(live);
}

}  // namespace
}  // namespace wmrlab
