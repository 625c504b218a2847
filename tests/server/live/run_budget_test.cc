// Budgets per run and for the store (defect 3 of issue 10): the sample count computed at submit
// equals what the loop records; a run over --max-samples-per-run is refused with the figure; a
// store at its --max-store-bytes cap refuses new runs with 507 and ends a run that pushes it over
// as `storage_full`; a run past --run-time-limit ends as `timeout`.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include <gtest/gtest.h>

#include "controllers/assembly/simulation_builder.h"
#include "server/api/api_routes.h"
#include "server/cli/serve_command.h"
#include "server/common/json_response.h"
#include "server/live/run_budget.h"
#include "server/live/run_manager.h"
#include "server/scenarios/presets.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/http_server.h"
#include "sim/sample_recorder.h"
#include "tests/server/scratch_directory.h"
#include "tests/server/server_fixture.h"
#include "tests/server/transport/loopback_clients.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab {
namespace {

using json = nlohmann::json;

json Kanayama(const json& overrides) {
  const PresetLibrary presets(std::string(WMRLAB_SOURCE_DIR) + "/presets");
  json scenario = presets.Load("kanayama-circle");
  for (const auto& [pointer, value] : overrides.items()) scenario[json::json_pointer(pointer)] = value;
  return scenario;
}

std::size_t SamplesTheLoopRecords(const json& scenario) {
  auto simulation = PrepareRun(scenario).simulation;
  SampleRecorder recorder;
  SampleSink* const sinks[] = {&recorder};
  simulation->Run(sinks);
  return recorder.size();
}

TEST(RunBudgetTest, RecordedSamplesIsWhatTheLoopRecords) {
  const json cases[] = {
      {{"/duration", 0.5}},                                             // every control tick (10 steps)
      {{"/duration", 1.05}, {"/record/rate", 7}},                       // a rate that does not divide
      {{"/duration", 0.2}, {"/controller/params/period", 0}},           // every step
      {{"/duration", 0.2}, {"/controller/params/period", 0.0033}},      // a period rounded to 3 steps
      {{"/duration", 0.3}, {"/dt", 0.002}, {"/record/rate", 300}},      // 1.67 steps per sample, rounded
  };
  for (const json& overrides : cases) {
    const json scenario = Kanayama(overrides);
    EXPECT_EQ(RecordedSamples(PrepareRun(scenario)), SamplesTheLoopRecords(scenario)) << overrides.dump();
  }
  EXPECT_EQ(RecordedSamples(PrepareRun(Kanayama({{"/duration", 2000}, {"/dt", 1e-5}, {"/controller/params/period", 0}}))),
            200000001u);
  EXPECT_EQ(GroupedNumber(200000001), "200,000,001");
  EXPECT_EQ(GroupedNumber(999), "999");
  EXPECT_EQ(GroupedNumber(1000), "1,000");
}

TEST(RunBudgetTest, ServeOptionsSetTheBudgetsFromTheCommandLineOverTheEnvironment) {
  const ServeOptions defaults = ParseServeOptions({});
  EXPECT_EQ(defaults.max_samples_per_run, 20000000u);
  EXPECT_EQ(defaults.max_store_bytes, std::int64_t{8589934592});
  EXPECT_EQ(defaults.run_time_limit_seconds, 3600);
  ::setenv("WMRLAB_MAX_SAMPLES_PER_RUN", "7", 1);
  ::setenv("WMRLAB_MAX_STORE_BYTES", "0", 1);
  ::setenv("WMRLAB_RUN_TIME_LIMIT", "9", 1);
  const std::vector<std::string> args = {"--max-samples-per-run", "5", "--run-time-limit=2"};
  const ServeOptions options = ParseServeOptions(args);
  ::unsetenv("WMRLAB_MAX_SAMPLES_PER_RUN");
  ::unsetenv("WMRLAB_MAX_STORE_BYTES");
  ::unsetenv("WMRLAB_RUN_TIME_LIMIT");
  EXPECT_EQ(options.max_samples_per_run, 5u);
  EXPECT_EQ(options.max_store_bytes, 0);
  EXPECT_EQ(options.run_time_limit_seconds, 2);
  const std::vector<std::string> negative = {"--max-store-bytes", "-1"};
  EXPECT_THROW(ParseServeOptions(negative), std::invalid_argument);
}

class RunBudgetServerTest : public ::testing::Test {
 protected:
  void Start(RunManagerOptions options) {
    testing::TestServerOptions server_options;
    server_options.runs = options;
    server_.Start(std::move(server_options));
  }
  http::response<http::string_body> Post(const json& body) {
    return testing::SendOnce(server_.port(), http::verb::post, "/api/runs", body.dump());
  }
  // Waits (bounded) until the run has ended; returns its record.
  RunRecord WaitEnded(std::int64_t id) {
    for (int i = 0; i < 1200; ++i) {
      auto run = server_.store().GetRun(id);
      if (run && run->status != "queued" && run->status != "running" && !server_.runs().IsActive(id)) return *run;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ADD_FAILURE() << "run " << id << " did not end";
    return *server_.store().GetRun(id);
  }
  std::int64_t StoredSamples(std::int64_t id) {
    auto series = server_.store().GetSeries(id, SeriesQuery{{"t"}, std::nullopt, std::nullopt, std::nullopt});
    return series ? static_cast<std::int64_t>(series->columns[0].size()) : -1;
  }

  testing::TestServer server_;
};

TEST_F(RunBudgetServerTest, ARunOverTheSampleBudgetIsRefusedWithTheFigure) {
  Start(RunManagerOptions{1});  // the default budget: 20,000,000 samples
  const json attack = {{"preset", "kanayama-circle"},
                       {"overrides", {{"/duration", 2000}, {"/dt", 1e-5}, {"/controller/params/period", 0}}}};
  auto response = Post(attack);
  std::printf("over budget: %d %s\n", response.result_int(), response.body().c_str());
  ASSERT_EQ(response.result_int(), 400) << response.body();
  const json error = json::parse(response.body())["error"];
  EXPECT_EQ(error["code"], "over_budget");
  EXPECT_EQ(error["field"], "/duration");
  EXPECT_NE(error["message"].get<std::string>().find("200,000,001"), std::string::npos);
  EXPECT_NE(error["message"].get<std::string>().find("20,000,000"), std::string::npos);
  EXPECT_EQ(server_.store().ListRuns(RunQuery{}).total, 0);  // nothing was stored
}

TEST_F(RunBudgetServerTest, TheSampleBudgetIsExactAtItsEdge) {
  RunManagerOptions options{1};
  options.max_samples_per_run = 100;
  Start(options);
  // 0.99 s at one sample per 10 ms control tick: steps 0..990, 100 samples; 1 s: 101.
  EXPECT_EQ(Post({{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 0.99}}}}).result_int(), 201);
  auto refused = Post({{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 1.0}}}});
  EXPECT_EQ(refused.result_int(), 400) << refused.body();
  EXPECT_NE(refused.body().find("would record 101 samples; the limit is 100"), std::string::npos) << refused.body();
  // Through RunManager too (batches and tunings submit there).
  try {
    server_.runs().Submit(Kanayama({{"/duration", 5}}), std::optional<std::string>());
    ADD_FAILURE() << "Submit accepted a run over budget";
  } catch (const ApiError& e) {
    EXPECT_EQ(e.status(), http::status::bad_request);
    EXPECT_EQ(e.code(), "over_budget");
  }
}

TEST_F(RunBudgetServerTest, ARunPastTheWallClockLimitEndsAsTimeoutWithItsSamplesStored) {
  RunManagerOptions options{1};
  options.run_time_limit_seconds = 1;
  Start(options);
  auto created = Post({{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 30}, {"/realtime_factor", 1}}}});
  ASSERT_EQ(created.result_int(), 201) << created.body();
  const RunRecord run = WaitEnded(json::parse(created.body())["id"]);
  std::printf("timeout: status %s, sample_count %lld, end_time %.3f s of 30, message \"%s\"\n", run.status.c_str(),
              static_cast<long long>(run.sample_count), run.end_time.value_or(-1), run.message.c_str());
  EXPECT_EQ(run.status, "timeout");
  EXPECT_GT(run.sample_count, 0);
  EXPECT_LT(run.sample_count, 3001);
  EXPECT_EQ(run.sample_count, StoredSamples(run.id));
  EXPECT_NE(run.message.find("--run-time-limit"), std::string::npos);
}

TEST_F(RunBudgetServerTest, TheStoreSizeCapRefusesNewRunsAndEndsTheRunThatCrossesIt) {
  Start(RunManagerOptions{1});
  // A cap just above what the store holds now: one heavy run crosses it. Its 100,001 samples
  // fit the submit-time lower bound (t and one channel, 1.6 MB) but not the cap once its ~17
  // channels are stored.
  const std::int64_t empty = server_.store().MeasureSize();
  server_.store().SetMaxBytes(empty + (std::int64_t{2} << 20));
  auto created = Post({{"preset", "kanayama-circle"},
                       {"overrides", {{"/duration", 100}, {"/controller/params/period", 0}}}});  // 100,001 samples
  ASSERT_EQ(created.result_int(), 201) << created.body();
  const std::int64_t id = json::parse(created.body())["id"];
  const RunRecord run = WaitEnded(id);
  std::printf("size cap %lld bytes: status %s, sample_count %lld of 100001, stored %lld, store %lld bytes\n",
              static_cast<long long>(server_.store().max_bytes()), run.status.c_str(), static_cast<long long>(run.sample_count),
              static_cast<long long>(StoredSamples(id)), static_cast<long long>(server_.store().last_size()));
  EXPECT_EQ(run.status, "storage_full") << run.message;
  EXPECT_LT(run.sample_count, 100001);
  EXPECT_EQ(run.sample_count, StoredSamples(id));

  auto refused = Post({{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 0.5}}}});
  std::printf("POST at the cap: %d %s\n", refused.result_int(), refused.body().c_str());
  ASSERT_EQ(refused.result_int(), 507);
  const json error = json::parse(refused.body())["error"];
  EXPECT_EQ(error["code"], "storage_full");
  EXPECT_NE(error["message"].get<std::string>().find("--max-store-bytes"), std::string::npos);

  // Deleting the run makes room: accepted again.
  EXPECT_EQ(server_.store().DeleteRun(id), Store::DeleteResult::kDeleted);
  auto accepted = Post({{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 0.5}}}});
  EXPECT_EQ(accepted.result_int(), 201) << accepted.body() << " (store " << server_.store().last_size() << " bytes)";
}

}  // namespace
}  // namespace wmrlab
