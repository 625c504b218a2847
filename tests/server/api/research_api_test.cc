// Over 500 lines: one end-to-end scenario per research route, all on the one server fixture.
// The research loop over loopback REST (docs/research-api.md): compare, golden checks, reruns
// and event replay, batches (progress, cancel, divergence), Monte Carlo bands, tuning, promote,
// exports, bad input.

#include <chrono>
#include <cstdio>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/research/batch_manager.h"
#include "server/transport/http_server.h"
#include "server/storage/research_store.h"
#include "server/live/run_manager.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/research/tuning_manager.h"
#include "tests/server/transport/loopback_clients.h"
#include "tests/server/scratch_directory.h"
#include "tests/server/server_fixture.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using json = nlohmann::json;
using testing::SendOnce;
using Clock = std::chrono::steady_clock;

class ResearchApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::TestServerOptions options;
    options.research = true;
    server_.Start(std::move(options));
  }

  struct Answer {
    int status = 0;
    json body;
    std::string text;
  };
  Answer Send(http::verb method, const std::string& target, const json& body = nullptr) {
    auto response = SendOnce(server_.port(), method, target, body.is_null() ? std::string() : body.dump());
    Answer answer{static_cast<int>(response.result_int()), nullptr, response.body()};
    answer.body = json::parse(response.body(), nullptr, false);
    return answer;
  }
  json Get(const std::string& target) {
    Answer answer = Send(http::verb::get, target);
    EXPECT_EQ(answer.status, 200) << target << ": " << answer.text;
    return answer.body;
  }
  std::int64_t StartRun(const json& overrides) {
    Answer answer = Send(http::verb::post, "/api/runs", {{"preset", "kanayama-circle"}, {"overrides", overrides}});
    EXPECT_EQ(answer.status, 201) << answer.text;
    return answer.body["id"].get<std::int64_t>();
  }
  json WaitRun(std::int64_t id) {
    const auto deadline = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < deadline) {
      json run = Get("/api/runs/" + std::to_string(id));
      if (run["status"] != "queued" && run["status"] != "running") return run;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "run " << id << " did not end";
    return nullptr;
  }
  json WaitBatch(std::int64_t id, std::vector<json>* progress = nullptr) {
    const auto deadline = Clock::now() + std::chrono::seconds(60);
    while (Clock::now() < deadline) {
      json batch = Get("/api/batches/" + std::to_string(id) + "?members=0");
      if (progress) progress->push_back(batch["progress"]);
      if (batch["status"] != "running") return Get("/api/batches/" + std::to_string(id));
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "batch " << id << " did not end";
    return nullptr;
  }
  json WaitTuning(std::int64_t id) {
    EXPECT_TRUE(server_.tunings().WaitUntilEnded(id, 60));
    return Get("/api/tunings/" + std::to_string(id));
  }
  json Series(std::int64_t id) { return Get("/api/runs/" + std::to_string(id) + "/series")["values"]; }

  testing::TestServer server_;
};

const json kShort = {{"/duration", 2}};

TEST_F(ResearchApiTest, CompareThreeRunsGivesDifferencesParametersAndTheBestMetric) {
  const std::int64_t a = StartRun({{"/duration", 2}});
  const std::int64_t b = StartRun({{"/duration", 2}, {"/controller/params/k1", 3.0}});
  const std::int64_t c = StartRun({{"/duration", 2}, {"/controller/params/k2", 6.0}});
  std::vector<json> runs = {WaitRun(a), WaitRun(b), WaitRun(c)};
  const std::string ids = std::to_string(a) + "," + std::to_string(b) + "," + std::to_string(c);
  const json compare = Get("/api/compare?ids=" + ids);
  ASSERT_EQ(compare["runs"].size(), 3u);
  std::map<std::string, json> differences;
  for (const json& d : compare["differences"]) differences[d["pointer"]] = d["values"];
  EXPECT_EQ(differences.size(), 2u) << compare["differences"].dump();
  EXPECT_EQ(differences["/controller/params/k1"], json({1.0, 3.0, 1.0}));
  EXPECT_EQ(differences["/controller/params/k2"], json({4.0, 4.0, 6.0}));
  bool saw_k3 = false;
  for (const json& p : compare["parameters"])
    if (p["pointer"] == "/controller/params/k3") {
      saw_k3 = true;
      EXPECT_FALSE(p["differs"]);
    }
  EXPECT_TRUE(saw_k3);
  // The metric table agrees with each run's metrics, and best is the lowest.
  bool checked = false;
  for (const json& metric : compare["metrics"]) {
    if (metric["pointer"] != "/errors/position_error/itae") continue;
    checked = true;
    std::size_t best = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      const double value = runs[i]["metrics"]["errors"]["position_error"]["itae"];
      EXPECT_EQ(metric["values"][i].get<double>(), value);
      if (value < runs[best]["metrics"]["errors"]["position_error"]["itae"].get<double>()) best = i;
    }
    EXPECT_EQ(metric["best"], best);
    EXPECT_TRUE(metric["differs"]);
  }
  EXPECT_TRUE(checked);
  // The same selection by filter, and the exports.
  EXPECT_EQ(Get("/api/compare?preset=kanayama-circle")["ids"].size(), 3u);
  const Answer csv = Send(http::verb::get, "/api/compare?ids=" + ids + "&format=csv&metrics=/errors/position_error/itae");
  EXPECT_EQ(csv.status, 200);
  EXPECT_EQ(csv.text.substr(0, csv.text.find('\n')),
            "id,name,status,/controller/params/k1,/controller/params/k2,metrics/errors/position_error/itae");
  EXPECT_EQ(std::count(csv.text.begin(), csv.text.end(), '\n'), 4);
  const Answer latex = Send(http::verb::get, "/api/compare?ids=" + ids + "&format=latex&metrics=/errors/position_error/itae");
  EXPECT_NE(latex.text.find("\\begin{tabular}"), std::string::npos);
  EXPECT_EQ(std::count(latex.text.begin(), latex.text.end(), '\n'), 10) << latex.text;  // 3 rows + 7 lines of frame
  EXPECT_NE(latex.text.find("\\textbf{"), std::string::npos);
  // Bad selections name the parameter.
  EXPECT_EQ(Send(http::verb::get, "/api/compare?ids=1&batch=1").body["error"]["field"], "ids");
  EXPECT_EQ(Send(http::verb::get, "/api/compare?ids=" + ids + "&format=xml").body["error"]["field"], "format");
}

TEST_F(ResearchApiTest, GoldenCheckPassesOnARerunAndFailsOnAChangedGainNamingChannelAndTime) {
  const std::int64_t golden = StartRun(kShort);
  WaitRun(golden);
  ASSERT_EQ(Send(http::verb::put, "/api/presets/kanayama-circle/golden", {{"run_id", golden}}).status, 200);
  EXPECT_EQ(Get("/api/presets/kanayama-circle/golden")["run_id"], golden);

  const Answer rerun = Send(http::verb::post, "/api/runs/" + std::to_string(golden) + "/rerun");
  ASSERT_EQ(rerun.status, 201) << rerun.text;
  const std::int64_t again = rerun.body["id"];
  WaitRun(again);
  const json pass = Send(http::verb::post, "/api/runs/" + std::to_string(again) + "/check").body;
  EXPECT_TRUE(pass["pass"]) << pass.dump();
  EXPECT_EQ(pass["baseline"], golden);
  EXPECT_GT(pass["channels"].size(), 10u);
  EXPECT_GT(pass["metrics"].size(), 10u);
  // Bit for bit: the same manifest hash, and every sample equal.
  const json original_manifest = Get("/api/runs/" + std::to_string(golden) + "/manifest");
  const json rerun_manifest = Get("/api/runs/" + std::to_string(again) + "/manifest");
  EXPECT_EQ(original_manifest["scenario_hash"], rerun_manifest["scenario_hash"]);
  EXPECT_EQ(original_manifest["scenario_hash"].get<std::string>().size(), 64u);
  EXPECT_EQ(rerun_manifest["replayed_from"], golden);
  EXPECT_TRUE(rerun_manifest["solvers"].contains("nlopt"));
  EXPECT_EQ(Series(golden), Series(again));

  const std::int64_t changed = StartRun({{"/duration", 2}, {"/controller/params/k1", 1.5}});
  WaitRun(changed);
  const json fail = Send(http::verb::post, "/api/runs/" + std::to_string(changed) + "/check",
                         {{"default", {{"abs", 1e-6}, {"rel", 1e-6}}}, {"channels", {{"x", {{"abs", 1e-4}}}}}})
                        .body;
  EXPECT_FALSE(fail["pass"]);
  const std::set<std::string> failed = fail["failed_channels"].get<std::set<std::string>>();
  EXPECT_TRUE(failed.count("x")) << fail["failed_channels"].dump();
  EXPECT_FALSE(failed.count("x_ref"));  // the reference does not depend on k1
  for (const json& channel : fail["channels"])
    if (channel["channel"] == "x") {
      const double t = channel["first_violation"]["t"];
      EXPECT_GT(t, 0.0);
      EXPECT_LT(t, 1.0);
      EXPECT_EQ(channel["first_violation"]["reason"], "value");
    }
  EXPECT_FALSE(fail["failed_metrics"].empty());
  // An explicit baseline, and bad tolerances named by pointer.
  EXPECT_TRUE(Send(http::verb::post, "/api/runs/" + std::to_string(again) + "/check", {{"baseline", golden}}).body["pass"]);
  const Answer bad = Send(http::verb::post, "/api/runs/" + std::to_string(again) + "/check", {{"channels", {{"x", {{"abs", -1}}}}}});
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(bad.body["error"]["field"], "/channels/x/abs");
}

TEST_F(ResearchApiTest, EventReplayReproducesTheSamplesAndPromoteKeepsTheFinalGains) {
  // Paced so that the live changes land mid-run.
  const std::int64_t id = StartRun({{"/duration", 3}, {"/realtime_factor", 6}});
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (Get("/api/runs/" + std::to_string(id))["status"] != "running" && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_EQ(Send(http::verb::patch, "/api/runs/" + std::to_string(id) + "/params", {{"params", {{"k1", 2.5}}}}).status, 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_EQ(Send(http::verb::patch, "/api/runs/" + std::to_string(id) + "/params", {{"params", {{"k2", 7.0}}}}).status, 200);
  WaitRun(id);
  const json events = Get("/api/runs/" + std::to_string(id) + "/events?kind=params_changed")["events"];
  ASSERT_EQ(events.size(), 2u);

  const Answer replay = Send(http::verb::post, "/api/runs/" + std::to_string(id) + "/rerun", {{"replay_events", true}});
  ASSERT_EQ(replay.status, 201) << replay.text;
  EXPECT_EQ(replay.body["events_replayed"], 2);
  const std::int64_t replayed = replay.body["id"];
  WaitRun(replayed);
  EXPECT_EQ(Series(id), Series(replayed));
  const json replayed_events = Get("/api/runs/" + std::to_string(replayed) + "/events?kind=params_changed")["events"];
  ASSERT_EQ(replayed_events.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(replayed_events[i]["t"], events[i]["t"]);
    EXPECT_EQ(replayed_events[i]["data"], events[i]["data"]);
  }
  // Without the events the samples differ (the edits mattered).
  const Answer plain = Send(http::verb::post, "/api/runs/" + std::to_string(id) + "/rerun", {{"replay_events", false}});
  const std::int64_t unedited = plain.body["id"];
  WaitRun(unedited);
  EXPECT_NE(Series(id)["x"], Series(unedited)["x"]);

  const Answer promoted = Send(http::verb::post, "/api/runs/" + std::to_string(id) + "/promote", {{"name", "kanayama-edited"}});
  ASSERT_EQ(promoted.status, 201) << promoted.text;
  EXPECT_EQ(Get("/api/presets/kanayama-edited")["controller"]["params"]["k1"], 2.5);
  EXPECT_EQ(Get("/api/presets/kanayama-edited")["controller"]["params"]["k2"], 7.0);
  bool listed = false;
  const json presets = Get("/api/presets");
  for (const json& preset : presets["presets"]) listed = listed || (preset["name"] == "kanayama-edited" && preset["source"] == "promoted");
  EXPECT_TRUE(listed);
  EXPECT_EQ(Send(http::verb::post, "/api/runs/" + std::to_string(id) + "/promote", {{"name", "kanayama-edited"}}).status, 409);
  EXPECT_EQ(Send(http::verb::post, "/api/runs/" + std::to_string(id) + "/promote", {{"name", "../x"}}).body["error"]["field"], "/name");
  const Answer from_promoted = Send(http::verb::post, "/api/runs", {{"preset", "kanayama-edited"}, {"overrides", {{"/duration", 0.5}, {"/realtime_factor", 0}}}});
  EXPECT_EQ(from_promoted.status, 201) << from_promoted.text;

  // The whole run as one document.
  const json exported = Get("/api/runs/" + std::to_string(id) + "/export");
  EXPECT_EQ(exported["series"]["values"]["t"].size(), exported["run"]["sample_count"].get<std::size_t>());
  EXPECT_EQ(exported["events"].size(), 2u);
  EXPECT_TRUE(exported["run"]["manifest"].is_object());
}

TEST_F(ResearchApiTest, AHundredRunGridCompletesWithMonotoneProgress) {
  json k1 = json::array(), k2 = json::array();
  for (int i = 0; i < 10; ++i) {
    k1.push_back(0.5 + 0.25 * i);
    k2.push_back(2.0 + 0.5 * i);
  }
  const Answer started = Send(http::verb::post, "/api/batches",
                              {{"name", "grid"},
                               {"base", {{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 0.5}, {"/record/rate", 20}}}}},
                               {"mode", "grid"},
                               {"parameters", {{{"pointer", "/controller/params/k1"}, {"values", k1}},
                                               {{"pointer", "/controller/params/k2"}, {"values", k2}}}}});
  ASSERT_EQ(started.status, 201) << started.text;
  EXPECT_EQ(started.body["total"], 100);
  std::vector<json> progress;
  const json batch = WaitBatch(started.body["id"], &progress);
  EXPECT_EQ(batch["status"], "finished");
  EXPECT_EQ(batch["progress"]["done"], 100);
  EXPECT_EQ(batch["progress"]["fraction"], 1.0);
  std::set<std::int64_t> ids;
  for (const json& member : batch["members"]) {
    EXPECT_EQ(member["status"], "finished");
    ids.insert(member["run_id"].get<std::int64_t>());
  }
  EXPECT_EQ(ids.size(), 100u);
  EXPECT_EQ(Get("/api/runs?preset=kanayama-circle&status=finished&limit=500")["total"], 100);
  double fraction = 0;
  std::int64_t done = 0;
  for (const json& p : progress) {
    EXPECT_GE(p["fraction"].get<double>(), fraction);
    EXPECT_GE(p["done"].get<std::int64_t>(), done);
    EXPECT_EQ(p["done"].get<int>() + p["failed"].get<int>() + p["running"].get<int>() + p["queued"].get<int>(), 100);
    fraction = p["fraction"];
    done = p["done"];
  }
  EXPECT_GT(progress.size(), 1u);
  // The batch is a comparison too.
  const json compare = Get("/api/compare?batch=" + std::to_string(started.body["id"].get<int>()));
  EXPECT_EQ(compare["runs"].size(), 100u);
  EXPECT_EQ(Get("/api/batches")["batches"][0]["progress"]["total"], 100);
}

TEST_F(ResearchApiTest, CancelStopsABatchWithinASecondAndLeavesNoRunRunning) {
  const Answer started = Send(http::verb::post, "/api/batches",
                              {{"base", {{"preset", "kanayama-circle"}, {"overrides", {{"/realtime_factor", 5}}}}},
                               {"seeds", {{"first", 1}, {"count", 40}}}});
  ASSERT_EQ(started.status, 201) << started.text;
  const std::string path = "/api/batches/" + std::to_string(started.body["id"].get<int>());
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (Get(path + "?members=0")["progress"]["running"] == 0 && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const auto cancel_at = Clock::now();
  ASSERT_EQ(Send(http::verb::post, path + "/cancel").status, 202);
  json batch;
  do {
    batch = Get(path);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  } while (batch["status"] == "running" && Clock::now() - cancel_at < std::chrono::seconds(2));
  const double seconds = std::chrono::duration<double>(Clock::now() - cancel_at).count();
  EXPECT_EQ(batch["status"], "cancelled");
  EXPECT_LT(seconds, 1.0);
  EXPECT_EQ(Get("/api/runs?status=running,queued")["total"], 0);
  EXPECT_EQ(batch["progress"]["running"], 0);
  EXPECT_GT(batch["statuses"]["cancelled"].get<int>(), 30);
  EXPECT_GE(batch["statuses"]["stopped"].get<int>(), 1);
  EXPECT_EQ(Send(http::verb::post, path + "/cancel").status, 409);
}

TEST_F(ResearchApiTest, DivergingMembersEndDivergedAndTheBatchStillFinishes) {
  const Answer started = Send(http::verb::post, "/api/batches",
                              {{"base", {{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 1}}}}},
                               {"mode", "list"},
                               {"points", {{{"/controller/params/k1", 1.0}}, {{"/controller/params/k1", 1000.0}},
                                           {{"/controller/params/k1", 2.0}}, {{"/controller/params/k1", 5000.0}}}}});
  ASSERT_EQ(started.status, 201) << started.text;
  const json batch = WaitBatch(started.body["id"]);
  EXPECT_EQ(batch["status"], "finished");
  EXPECT_EQ(batch["statuses"], json({{"diverged", 2}, {"finished", 2}}));
  EXPECT_EQ(batch["progress"]["failed"], 2);
  EXPECT_EQ(batch["members"][1]["status"], "diverged");
  EXPECT_EQ(batch["members"][3]["status"], "diverged");
}

TEST_F(ResearchApiTest, MonteCarloBandsOverSeeds) {
  const Answer started = Send(http::verb::post, "/api/batches",
                              {{"base", {{"preset", "kanayama-circle"},
                                         {"overrides", {{"/duration", 1}, {"/sensor_noise/position_std", 0.02}}}}},
                               {"seeds", {1, 2, 3, 4, 5, 6}}});
  ASSERT_EQ(started.status, 201) << started.text;
  WaitBatch(started.body["id"]);
  const json bands = Get("/api/compare/bands?batch=" + std::to_string(started.body["id"].get<int>()) + "&channel=x_e&points=50");
  EXPECT_EQ(bands["n"], 6);
  ASSERT_EQ(bands["t"].size(), 50u);
  double widest = 0;
  for (std::size_t i = 0; i < 50; ++i) {
    EXPECT_LE(bands["lower"][i].get<double>(), bands["mean"][i].get<double>());
    EXPECT_LE(bands["mean"][i].get<double>(), bands["upper"][i].get<double>());
    EXPECT_LE(bands["min"][i].get<double>(), bands["mean"][i].get<double>() + 1e-12);
    widest = std::max(widest, bands["upper"][i].get<double>() - bands["lower"][i].get<double>());
  }
  EXPECT_GT(widest, 0.0);  // the seeds give different noise
  EXPECT_EQ(Send(http::verb::get, "/api/compare/bands?batch=1&channel=nope").body["error"]["field"], "channel");
}

// Compare at scale (issue 12): GET /api/compare/series answers every run's samples at once,
// the same values as GET /api/runs/{id}/series, and refuses what it cannot bound.
TEST_F(ResearchApiTest, CompareSeriesAnswersEveryRunAsTheSeriesRouteDoes) {
  const std::int64_t a = StartRun({{"/duration", 1}, {"/record/rate", 50}});
  const std::int64_t b = StartRun({{"/duration", 1}, {"/record/rate", 50}, {"/controller/params/k1", 2.0}});
  WaitRun(a);
  WaitRun(b);
  const std::string ids = std::to_string(a) + "," + std::to_string(b);
  const json answer = Get("/api/compare/series?ids=" + ids + "&channels=t,x,x_e,nope&max_points=20");
  ASSERT_EQ(answer["runs"].size(), 2u) << answer.dump();
  EXPECT_EQ(answer["max_points"], 20);
  for (std::size_t i = 0; i < 2; ++i) {
    const json& run = answer["runs"][i];
    const std::int64_t id = i == 0 ? a : b;
    EXPECT_EQ(run["id"], id);
    EXPECT_EQ(run["missing"], json::array({"nope"}));
    const json single = Get("/api/runs/" + std::to_string(id) + "/series?channels=x,x_e&max_points=20");
    for (const char* channel : {"t", "x", "x_e"}) EXPECT_EQ(run["values"][channel], single["values"][channel]) << channel;
    EXPECT_EQ(run["values"]["t"].size(), 20u);
    EXPECT_TRUE(run["downsampled"]);
  }
  EXPECT_NE(answer["runs"][0]["values"]["x"], answer["runs"][1]["values"]["x"]);  // k1 differs
  // Bounds, each naming its field.
  EXPECT_EQ(Send(http::verb::get, "/api/compare/series?ids=" + ids).body["error"]["field"], "channels");
  EXPECT_EQ(Send(http::verb::get, "/api/compare/series?ids=" + ids + "&channels=x&max_points=1").body["error"]["field"], "max_points");
  EXPECT_EQ(Send(http::verb::get, "/api/compare/series?ids=" + ids + "&channels=x&max_points=5001").body["error"]["field"], "max_points");
  std::string many = "x";
  for (int i = 0; i < 32; ++i) many += ",x_e";
  EXPECT_EQ(Send(http::verb::get, "/api/compare/series?ids=" + ids + "&channels=" + many).body["error"]["field"], "channels");
  std::string ten_columns = "x";
  for (int i = 0; i < 9; ++i) ten_columns += ",y";
  std::string hundreds = ids;
  const std::string again = std::to_string(a);
  for (int i = 0; i < 98; ++i) {
    hundreds += ',';
    hundreds += again;
  }
  const Answer too_many = Send(http::verb::get, "/api/compare/series?ids=" + hundreds + "&channels=" + ten_columns + "&max_points=5000");
  EXPECT_EQ(too_many.status, 400);
  EXPECT_EQ(too_many.body["error"]["code"], "too_many_values") << too_many.text;
  EXPECT_EQ(Send(http::verb::get, "/api/compare/series?ids=999999&channels=x").status, 404);
  EXPECT_TRUE(Get("/api/openapi.json")["paths"].contains("/api/compare/series"));
}

TEST_F(ResearchApiTest, BadBatchesAndTuningsNameEveryField) {
  const Answer batch = Send(http::verb::post, "/api/batches",
                            {{"base", {{"preset", "kanayama-circle"}}},
                             {"parameters", {{{"pointer", "/controller/params/k9"}, {"values", {1}}},
                                             {{"pointer", "/controller/params/k1"}, {"values", {-1.0}}}}}});
  EXPECT_EQ(batch.status, 400);
  std::set<std::string> pointers;
  for (const json& issue : batch.body["error"]["issues"]) pointers.insert(issue["pointer"]);
  EXPECT_TRUE(pointers.count("/parameters/0/pointer")) << batch.text;  // named where the document says it
  EXPECT_EQ(Send(http::verb::post, "/api/batches", {{"base", {{"preset", "nope"}}}, {"seeds", {1}}}).body["error"]["field"],
            "/base/preset");
  const Answer tuning = Send(http::verb::post, "/api/tunings",
                             {{"base", {{"preset", "kanayama-circle"}}},
                              {"gains", {{{"pointer", "/controller/params/k1"}, {"min", -5.0}, {"max", 2.0}}}},
                              {"objective", {{"terms", {{{"metric", "/errors/position_error/itae"}}}}}},
                              {"algorithm", "gradient"}});
  EXPECT_EQ(tuning.status, 400);
  pointers.clear();
  for (const json& issue : tuning.body["error"]["issues"]) pointers.insert(issue["pointer"]);
  EXPECT_TRUE(pointers.count("/gains/0/min")) << tuning.text;  // k1 must be > 0 by its schema
  EXPECT_TRUE(pointers.count("/algorithm"));
}

TEST_F(ResearchApiTest, TuningKanayamaImprovesTheObjectiveDeterministically) {
  const json document = {
      {"name", "kanayama circle"},
      {"base", {{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 6}, {"/record/rate", 10}}}}},
      {"gains", {{{"pointer", "/controller/params/k1"}, {"min", 0.2}, {"max", 6.0}},
                 {{"pointer", "/controller/params/k2"}, {"min", 0.5}, {"max", 20.0}},
                 {{"pointer", "/controller/params/k3"}, {"min", 0.5}, {"max", 8.0}}}},
      {"objective", {{"terms", {{{"metric", "/errors/position_error/itae"}, {"weight", 1.0}},
                                {{"metric", "/effort"}, {"weight", 0.001}}}}}},
      {"algorithm", "bobyqa"},
      {"budget", {{"trials", 25}}},
      {"seed", 3}};
  const Answer first = Send(http::verb::post, "/api/tunings", document);
  ASSERT_EQ(first.status, 201) << first.text;
  const json one = WaitTuning(first.body["id"]);
  EXPECT_EQ(one["status"], "finished") << one["message"];
  EXPECT_LE(one["trials"].size(), 25u);
  EXPECT_GE(one["trials"].size(), 10u);
  EXPECT_EQ(one["trials"][0]["gains"]["/controller/params/k1"], 1.0);  // trial 0: the preset's gains
  EXPECT_LT(one["best"]["objective"].get<double>(), one["initial"]["objective"].get<double>());
  EXPECT_GT(one["improvement"].get<double>(), 0.05);
  double best_so_far = one["trials"][0]["objective"];
  for (const json& trial : one["trials"]) {
    EXPECT_LE(trial["best_so_far"].get<double>(), best_so_far);
    best_so_far = trial["best_so_far"];
    EXPECT_EQ(trial["run_ids"].size(), 1u);
  }
  const Answer second = Send(http::verb::post, "/api/tunings", document);
  const json two = WaitTuning(second.body["id"]);
  ASSERT_EQ(two["trials"].size(), one["trials"].size());
  for (std::size_t i = 0; i < one["trials"].size(); ++i) {
    EXPECT_EQ(two["trials"][i]["gains"], one["trials"][i]["gains"]);
    EXPECT_EQ(two["trials"][i]["objective"], one["trials"][i]["objective"]);
  }
  // One click: a run with the best gains.
  const Answer applied = Send(http::verb::post, "/api/tunings/" + std::to_string(first.body["id"].get<int>()) + "/apply");
  ASSERT_EQ(applied.status, 201) << applied.text;
  const json run = WaitRun(applied.body["id"]);
  EXPECT_EQ(run["scenario"]["controller"]["params"]["k1"], one["best"]["gains"]["/controller/params/k1"]);
  EXPECT_EQ(Get("/api/compare?tuning=" + std::to_string(first.body["id"].get<int>()))["runs"].size(), one["trials"].size());
}

// A batch may have up to kMaxBatchMembers members; its compare is paged (offset, limit <= 500)
// rather than refused with field "ids" (defect 10).
TEST_F(ResearchApiTest, CompareOfABatchOverFiveHundredMembersIsPaged) {
  // The batch's records are written straight into the store: 501 simulations would only cost
  // time, the compare reads nothing but the records.
  const std::int64_t batch_id = server_.research().CreateBatch("wide", json::object(), json::array());
  for (std::int64_t i = 0; i < 501; ++i) {
    const std::int64_t run = server_.store().CreateRun({"member", std::string("kanayama-circle"), "kanayama",
                                                {{"seed", i}, {"controller", {{"params", {{"k1", 1.0 + static_cast<double>(i)}}}}}}, "test"});
    server_.research().AddBatchMember(batch_id, i, run);
  }
  const std::string batch = std::to_string(batch_id);

  const Answer first = Send(http::verb::get, "/api/compare?batch=" + batch + "&metrics=/errors/position_error/rms");
  std::printf("[compare] batch of 501: status %d, page %s\n", first.status,
              first.body.is_object() && first.body.contains("page") ? first.body["page"].dump().c_str() : first.text.substr(0, 200).c_str());
  ASSERT_EQ(first.status, 200) << first.text.substr(0, 300);
  EXPECT_EQ(first.body["runs"].size(), 500u);
  EXPECT_EQ(first.body["page"], json({{"offset", 0}, {"limit", 500}, {"total", 501}, {"returned", 500}}));
  const Answer rest = Send(http::verb::get, "/api/compare?batch=" + batch + "&offset=500&format=json");
  ASSERT_EQ(rest.status, 200) << rest.text.substr(0, 300);
  EXPECT_EQ(rest.body["runs"].size(), 1u);
  EXPECT_EQ(rest.body["page"]["returned"], 1);
  // The two pages together are the batch's runs, each once.
  std::set<std::int64_t> ids;
  for (const json& id : first.body["ids"]) ids.insert(id.get<std::int64_t>());
  ids.insert(rest.body["ids"][0].get<std::int64_t>());
  EXPECT_EQ(ids.size(), 501u);
  const json middle = Send(http::verb::get, "/api/compare?batch=" + batch + "&limit=20&offset=10").body;
  EXPECT_EQ(middle["runs"].size(), 20u);
  EXPECT_EQ(middle["ids"][0], first.body["ids"][10]);

  // Out of bounds: each names its query parameter.
  EXPECT_EQ(Send(http::verb::get, "/api/compare?batch=" + batch + "&limit=501").body["error"]["field"], "limit");
  EXPECT_EQ(Send(http::verb::get, "/api/compare?batch=" + batch + "&offset=-1").body["error"]["field"], "offset");
  EXPECT_EQ(Send(http::verb::get, "/api/compare?batch=" + batch + "&offset=501").body["error"]["field"], "offset");
  std::string many;
  for (int i = 1; i <= 501; ++i) {
    if (!many.empty()) many += ',';
    many += std::to_string(i);
  }
  const Answer explicit_list = Send(http::verb::get, "/api/compare?ids=" + many);
  EXPECT_EQ(explicit_list.status, 400);
  EXPECT_EQ(explicit_list.body["error"]["field"], "ids");
  EXPECT_NE(explicit_list.body["error"]["message"].get<std::string>().find("at most 500"), std::string::npos);
  EXPECT_EQ(Send(http::verb::get, "/api/compare?ids=1,2&offset=1").body["error"]["field"], "offset");
}

// True when `value` holds null anywhere (what a number field must never be).
bool HasNull(const json& value, std::string& where, const std::string& at = "") {
  if (value.is_null()) {
    where = at;
    return true;
  }
  if (value.is_object())
    for (const auto& [key, item] : value.items())
      if (HasNull(item, where, at + "/" + key)) return true;
  if (value.is_array())
    for (std::size_t i = 0; i < value.size(); ++i)
      if (HasNull(value[i], where, at + "/" + std::to_string(i))) return true;
  return false;
}

// Counts the strings "NaN", "Infinity", "-Infinity" in `value`.
int NonFiniteStrings(const json& value) {
  if (value.is_string()) return value == "NaN" || value == "Infinity" || value == "-Infinity";
  int n = 0;
  if (value.is_structured())
    for (const json& item : value) n += NonFiniteStrings(item);
  return n;
}

// Defect 9: a diverged run's non-finite metrics (k1 = 1e200: the effort overflows to infinity)
// are the strings "NaN" / "Infinity" / "-Infinity" in every read (the run, compare, export, the
// WebSocket hello), stored that way rather than as null; no sample reads back as null; and a
// golden check of the run against itself passes on those metrics.
TEST_F(ResearchApiTest, ADivergedRunReadsBackNonFiniteNumbersAsStringsNeverNull) {
  const std::int64_t id = StartRun({{"/duration", 1}, {"/controller/params/k1", 1e200}, {"/record/rate", 0}});
  const json run = WaitRun(id);
  ASSERT_EQ(run["status"], "diverged") << run.dump().substr(0, 300);
  std::string where;
  json metrics = run["metrics"];
  // settling_time is documented as null for "never settled" (docs/research-api.md); every other
  // metric is a number or one of the three strings.
  for (const char* error : {"position_error", "x_e", "y_e", "theta_e"})
    if (metrics["errors"].contains(error)) metrics["errors"][error].erase("settling_time");
  EXPECT_FALSE(HasNull(metrics, where)) << "metrics" << where << " is null: " << run["metrics"].dump();
  const int in_metrics = NonFiniteStrings(run["metrics"]);
  std::printf("[non-finite] run %lld: %d non-finite metrics as strings\n", static_cast<long long>(id), in_metrics);
  EXPECT_GT(in_metrics, 0) << run["metrics"].dump();

  // The simulator stops before it records a non-finite state, so the samples here are finite;
  // what matters is that no sample reads back as null.
  const json series = Series(id);
  EXPECT_FALSE(HasNull(series, where)) << "series" << where;

  const Answer exported = Send(http::verb::get, "/api/runs/" + std::to_string(id) + "/export");
  ASSERT_EQ(exported.status, 200) << exported.text.substr(0, 300);
  EXPECT_EQ(NonFiniteStrings(exported.body["run"]["metrics"]), in_metrics);
  EXPECT_FALSE(HasNull(exported.body["series"], where)) << "export series" << where;

  const std::int64_t fine = StartRun({{"/duration", 1}});
  WaitRun(fine);
  const json compare = Get("/api/compare?ids=" + std::to_string(fine) + "," + std::to_string(id));
  bool compared = false;
  for (const json& metric : compare["metrics"])
    if (metric["pointer"] == "/effort") {
      compared = true;
      EXPECT_TRUE(metric["values"][0].is_number());
      EXPECT_TRUE(metric["values"][1].is_string()) << metric.dump();  // "NaN" or "Infinity", not null
      EXPECT_EQ(metric["best"], 0);
    }
  EXPECT_TRUE(compared) << compare["metrics"].dump().substr(0, 400);

  const Answer check = Send(http::verb::post, "/api/runs/" + std::to_string(id) + "/check",
                            {{"baseline", id}, {"only_listed", true}, {"metrics", {{"/effort", json::object()}}}});
  ASSERT_EQ(check.status, 200) << check.text.substr(0, 300);
  EXPECT_TRUE(check.body["failed_metrics"].empty()) << check.body["failed_metrics"].dump();

  testing::WebSocketTestClient ws(server_.port(), "/ws/runs/" + std::to_string(id));
  boost::beast::error_code ec;
  const json hello = json::parse(ws.Read(ec), nullptr, false);
  ASSERT_FALSE(ec) << ec.message();
  ASSERT_EQ(hello["type"], "hello");
  EXPECT_FALSE(HasNull(hello["history"]["values"], where)) << "history" << where;
  EXPECT_EQ(NonFiniteStrings(hello["run"]["metrics"]), in_metrics) << hello["run"].dump().substr(0, 300);
}

TEST_F(ResearchApiTest, OpenApiListsEveryResearchRoute) {
  const json paths = Get("/api/openapi.json")["paths"];
  for (const char* path : {"/api/compare", "/api/compare/bands", "/api/golden", "/api/presets/{name}/golden",
                           "/api/runs/{id}/check", "/api/runs/{id}/rerun", "/api/runs/{id}/manifest",
                           "/api/runs/{id}/promote", "/api/runs/{id}/export", "/api/batches", "/api/batches/{id}",
                           "/api/batches/{id}/cancel", "/api/tunings", "/api/tunings/{id}", "/api/tunings/{id}/cancel",
                           "/api/tunings/{id}/apply"})
    EXPECT_TRUE(paths.contains(path)) << path;
}

}  // namespace
}  // namespace wmrlab
