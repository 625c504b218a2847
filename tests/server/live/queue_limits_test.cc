// Limits on queued work over loopback REST (docs/research-api.md, "Queues and limits"): the cap
// on queued interactive runs (429 too_many_queued with Retry-After), the cap on active batches
// and tunings, a bounded set of tuning driver threads, and interactive runs taken before batch
// members (a worker kept for them when there are two or more).
//
// Every run here is long (a day of simulated time at real-time pace) so that nothing ends by
// itself during a test: the assertions are on statuses and counts, never on durations.

#include <chrono>
#include <filesystem>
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
using Clock = std::chrono::steady_clock;

const json kLongOverrides = {{"/duration", 86400}, {"/realtime_factor", 1}, {"/record/rate", 10}};

std::size_t ThreadCount() {
  std::size_t count = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator("/proc/self/task")) ++count;
  return count;
}

class QueueLimitsTest : public ::testing::Test {
 protected:
  void StartServer(int workers) {
    testing::TestServerOptions options;
    options.runs = RunManagerOptions{workers};
    options.research = true;
    server_.Start(std::move(options));
    client_ = std::make_unique<testing::HttpTestClient>(server_.port());
  }

  struct Answer {
    int status = 0;
    json body;
    std::string text;
    std::string retry_after;
  };
  Answer Send(http::verb method, const std::string& target, const json& body = nullptr) {
    auto response = client_->Send(method, target, body.is_null() ? std::string() : body.dump());
    Answer answer{static_cast<int>(response.result_int()), nullptr, response.body(), {}};
    answer.body = json::parse(response.body(), nullptr, false);
    if (auto it = response.find(http::field::retry_after); it != response.end()) answer.retry_after = std::string(it->value());
    return answer;
  }
  json Get(const std::string& target) {
    Answer answer = Send(http::verb::get, target);
    EXPECT_EQ(answer.status, 200) << target << ": " << answer.text;
    return answer.body;
  }
  Answer PostLongRun() {
    return Send(http::verb::post, "/api/runs", {{"preset", "kanayama-circle"}, {"overrides", kLongOverrides}});
  }
  // The run's stored status once it is no longer "queued" (bounded wait); "queued" if it never left.
  std::string WaitUntilStarted(std::int64_t id) {
    std::string status = "queued";
    for (int i = 0; i < 500 && status == "queued"; ++i) {
      status = Get("/api/runs/" + std::to_string(id))["status"].get<std::string>();
      if (status == "queued") std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return status;
  }
  json BatchProgress(std::int64_t id) { return Get("/api/batches/" + std::to_string(id) + "?members=0")["progress"]; }
  // Bounded wait for at least one member of the batch to be running.
  bool WaitForARunningMember(std::int64_t id) {
    for (int i = 0; i < 500; ++i) {
      if (BatchProgress(id)["running"].get<int>() >= 1) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  static void ExpectTooManyQueued(const Answer& answer, const std::string& figure) {
    ASSERT_EQ(answer.status, 429) << answer.text;
    EXPECT_EQ(answer.body["error"]["code"], "too_many_queued") << answer.text;
    EXPECT_NE(answer.body["error"]["message"].get<std::string>().find(figure), std::string::npos) << answer.text;
    ASSERT_FALSE(answer.retry_after.empty());
    EXPECT_GE(std::stoi(answer.retry_after), 1);
  }

  testing::TestServer server_;
  std::unique_ptr<testing::HttpTestClient> client_;
};

TEST_F(QueueLimitsTest, RunsBeyondTheDefaultQueueCapAre429WithRetryAfter) {
  StartServer(2);
  int accepted = 0;
  Answer refused;
  std::int64_t first = 0;
  for (int i = 0; i < 1010; ++i) {
    Answer answer = PostLongRun();
    if (answer.status != 201) {
      refused = answer;
      break;
    }
    if (first == 0) first = answer.body["id"].get<std::int64_t>();
    ++accepted;
  }
  std::printf("queued-run cap: %d accepted, then HTTP %d (Retry-After %s)\n", accepted, refused.status,
              refused.retry_after.c_str());
  // 1000 queued plus the ones the threads had already taken (two workers and the interactive one).
  EXPECT_GE(accepted, 1000);
  EXPECT_LE(accepted, 1003);
  ExpectTooManyQueued(refused, "1000");
  // Rerun is an interactive submission too.
  ExpectTooManyQueued(Send(http::verb::post, "/api/runs/" + std::to_string(first) + "/rerun"), "1000");
  // Batches do not count against the interactive queue: one is still accepted.
  const Answer batch = Send(http::verb::post, "/api/batches",
                            {{"base", {{"preset", "kanayama-circle"}, {"overrides", kLongOverrides}}},
                             {"seeds", {{"first", 1}, {"count", 2}}}});
  EXPECT_EQ(batch.status, 201) << batch.text;
}

TEST_F(QueueLimitsTest, FiftyTuningsShareABoundedSetOfDriverThreads) {
  StartServer(2);
  const std::size_t baseline = ThreadCount();
  const json tuning = {{"base", {{"preset", "kanayama-circle"}, {"overrides", kLongOverrides}}},
                       {"gains", {{{"pointer", "/controller/params/k1"}, {"min", 0.5}, {"max", 3}}}},
                       {"objective", {{"terms", {{{"metric", "/errors/position/itae"}}}}}},
                       {"budget", {{"trials", 3}}}};
  std::vector<std::int64_t> started;
  Answer refused;
  int refusals = 0;
  for (int i = 0; i < 50; ++i) {
    Answer answer = Send(http::verb::post, "/api/tunings", tuning);
    if (answer.status == 201) started.push_back(answer.body["id"].get<std::int64_t>());
    else {
      ++refusals;
      refused = answer;
    }
  }
  const std::size_t threads = ThreadCount();
  std::printf("50 tunings: %zu accepted, %d refused; threads %zu -> %zu\n", started.size(), refusals, baseline, threads);
  // The drivers are a fixed set (started with the manager), so nothing grows with the tunings.
  EXPECT_LE(threads, baseline + 2);
  EXPECT_EQ(started.size(), 16u);
  ExpectTooManyQueued(refused, "16");
  // The cap is shared with batches.
  const Answer batch = Send(http::verb::post, "/api/batches",
                            {{"base", {{"preset", "kanayama-circle"}, {"overrides", kLongOverrides}}},
                             {"seeds", {{"first", 1}, {"count", 2}}}});
  ExpectTooManyQueued(batch, "16");
  for (std::int64_t id : started)
    EXPECT_EQ(Send(http::verb::post, "/api/tunings/" + std::to_string(id) + "/cancel").status, 202);
  for (std::int64_t id : started) {
    EXPECT_TRUE(server_.tunings().WaitUntilEnded(id, 30));
    EXPECT_EQ(Get("/api/tunings/" + std::to_string(id))["status"], "cancelled");
  }
  EXPECT_EQ(Get("/api/runs?status=running,queued")["total"], 0);
  // Slots come back once tunings end.
  EXPECT_EQ(Send(http::verb::post, "/api/tunings", tuning).status, 201);
}

TEST_F(QueueLimitsTest, AnInteractiveRunStartsAheadOfTwoHundredQueuedBatchMembers) {
  StartServer(2);
  const Answer batch = Send(http::verb::post, "/api/batches",
                            {{"base", {{"preset", "kanayama-circle"}, {"overrides", kLongOverrides}}},
                             {"seeds", {{"first", 1}, {"count", 200}}},
                             {"max_parallel", 200}});
  ASSERT_EQ(batch.status, 201) << batch.text;
  const std::int64_t batch_id = batch.body["id"].get<std::int64_t>();
  ASSERT_TRUE(WaitForARunningMember(batch_id));
  const Answer run = PostLongRun();
  ASSERT_EQ(run.status, 201) << run.text;
  const std::int64_t run_id = run.body["id"].get<std::int64_t>();
  const std::string status = WaitUntilStarted(run_id);
  const json progress = BatchProgress(batch_id);
  std::printf("interactive run: answered %s, then %s; batch members running %d, queued %d\n",
              run.body["status"].get<std::string>().c_str(), status.c_str(), progress["running"].get<int>(),
              progress["queued"].get<int>());
  // The batch has both workers; the thread kept for interactive runs takes the run at once.
  EXPECT_EQ(run.body["status"], "running");
  EXPECT_EQ(status, "running");
  EXPECT_EQ(progress["running"], 2);
  EXPECT_EQ(progress["queued"], 198);
  EXPECT_EQ(Send(http::verb::post, "/api/batches/" + std::to_string(batch_id) + "/cancel").status, 202);
  EXPECT_EQ(Send(http::verb::post, "/api/runs/" + std::to_string(run_id) + "/stop").status, 202);
}

TEST_F(QueueLimitsTest, WithOneWorkerAnInteractiveRunStillStartsAtOnce) {
  StartServer(1);
  const Answer batch = Send(http::verb::post, "/api/batches",
                            {{"base", {{"preset", "kanayama-circle"}, {"overrides", kLongOverrides}}},
                             {"seeds", {{"first", 1}, {"count", 3}}},
                             {"max_parallel", 3}});
  ASSERT_EQ(batch.status, 201) << batch.text;
  const std::int64_t batch_id = batch.body["id"].get<std::int64_t>();
  ASSERT_TRUE(WaitForARunningMember(batch_id));
  const Answer run = PostLongRun();
  ASSERT_EQ(run.status, 201) << run.text;
  EXPECT_EQ(run.body["status"], "running");  // the thread kept for interactive runs
  const std::int64_t run_id = run.body["id"].get<std::int64_t>();
  const json progress = BatchProgress(batch_id);
  std::printf("one worker: the interactive run is %s; batch members running %d, queued %d\n",
              run.body["status"].get<std::string>().c_str(), progress["running"].get<int>(),
              progress["queued"].get<int>());
  EXPECT_EQ(progress["running"], 1);
  EXPECT_EQ(progress["queued"], 2);
  EXPECT_EQ(Send(http::verb::post, "/api/batches/" + std::to_string(batch_id) + "/cancel").status, 202);
  EXPECT_EQ(Send(http::verb::post, "/api/runs/" + std::to_string(run_id) + "/stop").status, 202);
}

}  // namespace
}  // namespace wmrlab
