// ?wait=S on GET /api/runs/{id}, /api/batches/{id} and /api/tunings/{id}
// (server/api/end_waiters.h), over loopback: a waiter answers once the object has ended (and
// finds its end in the store), or after S seconds with the current state, or at once when the
// server stops; bad values name `wait`; no waiter is left registered. Order and counts only.

#include <atomic>
#include <chrono>
#include <future>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/api/end_waiters.h"
#include "tests/server/server_fixture.h"
#include "tests/server/transport/loopback_clients.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;
using testing::SendOnce;
using Clock = std::chrono::steady_clock;

class WaitTest : public ::testing::Test {
 protected:
  void Start(int workers) {
    testing::TestServerOptions options;
    options.runs = RunManagerOptions{workers};
    options.runs->keep_worker_for_interactive = false;  // one worker: the second run queues
    options.research = true;
    server_.Start(std::move(options));
  }

  struct Answer {
    int status = 0;
    json body;
  };
  Answer Send(http::verb method, const std::string& target, const json& body = nullptr) {
    auto response = SendOnce(server_.port(), method, target, body.is_null() ? std::string() : body.dump());
    return {static_cast<int>(response.result_int()), json::parse(response.body(), nullptr, false)};
  }
  // kanayama-circle at `realtime_factor` x real time for `duration` simulated seconds.
  std::int64_t StartRun(double duration, double realtime_factor) {
    const Answer created = Send(http::verb::post, "/api/runs",
                                {{"preset", "kanayama-circle"},
                                 {"overrides", {{"/duration", duration}, {"/realtime_factor", realtime_factor}}}});
    EXPECT_EQ(created.status, 201) << created.body.dump();
    return created.body["id"].get<std::int64_t>();
  }
  std::string RunPath(std::int64_t id) { return "/api/runs/" + std::to_string(id); }
  void WaitForWaiters(std::size_t count) {
    const auto deadline = Clock::now() + std::chrono::seconds(10);
    while (server_.context().end_waiters->waiting() < count && Clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ASSERT_EQ(server_.context().end_waiters->waiting(), count);
  }

  testing::TestServer server_;
};

TEST_F(WaitTest, AWaiterOnAQueuedRunAnswersOnlyOnceItHasEndedWithItsEndStored) {
  Start(1);
  const std::int64_t first = StartRun(1, 2);   // about 0.5 s of wall time
  const std::int64_t second = StartRun(1, 2);  // queued behind it
  EXPECT_EQ(Send(http::verb::get, RunPath(second)).body["status"], "queued");
  const Answer waited = Send(http::verb::get, RunPath(second) + "?wait=60");
  ASSERT_EQ(waited.status, 200) << waited.body.dump();
  EXPECT_EQ(waited.body["status"], "finished");
  EXPECT_FALSE(waited.body["ended_at_ms"].is_null());
  EXPECT_TRUE(waited.body["metrics"].is_object());
  EXPECT_GT(waited.body["sample_count"].get<int>(), 0);
  EXPECT_EQ(Send(http::verb::get, RunPath(first)).body["status"], "finished");  // it ran first
  EXPECT_EQ(server_.context().end_waiters->waiting(), 0u);
}

TEST_F(WaitTest, AShortWaitOnALongRunAnswersRunningAndAnEndedRunAnswersAtOnce) {
  Start(2);
  const std::int64_t id = StartRun(60, 1);
  const Answer waited = Send(http::verb::get, RunPath(id) + "?wait=0.2");
  ASSERT_EQ(waited.status, 200);
  EXPECT_EQ(waited.body["status"], "running");
  EXPECT_EQ(server_.context().end_waiters->waiting(), 0u);  // the timed-out waiter is gone
  ASSERT_EQ(Send(http::verb::post, RunPath(id) + "/stop").status, 202);
  EXPECT_EQ(Send(http::verb::get, RunPath(id) + "?wait=300").body["status"], "stopped");
  EXPECT_EQ(Send(http::verb::get, RunPath(id) + "?wait=300").body["status"], "stopped");  // ended: at once
  EXPECT_EQ(Send(http::verb::get, RunPath(id) + "?wait=0").body["status"], "stopped");
  EXPECT_EQ(Send(http::verb::get, "/api/runs/999999?wait=5").status, 404);
}

TEST_F(WaitTest, ManyWaitersOnOneRunAllAnswerWhenItEndsWhileHealthAnswers) {
  Start(2);
  const std::int64_t id = StartRun(60, 1);
  constexpr int kWaiters = 20;  // under the 32 connections one client address may hold
  std::vector<std::future<Answer>> waiters;
  for (int i = 0; i < kWaiters; ++i)
    waiters.push_back(std::async(std::launch::async, [&] { return Send(http::verb::get, RunPath(id) + "?wait=30"); }));
  WaitForWaiters(kWaiters);
  EXPECT_EQ(Send(http::verb::get, "/api/health").status, 200);
  EXPECT_EQ(Send(http::verb::get, "/api/runs").status, 200);  // the request pool is not held by them
  ASSERT_EQ(Send(http::verb::post, RunPath(id) + "/stop").status, 202);
  for (auto& waiter : waiters) {
    const Answer answer = waiter.get();
    EXPECT_EQ(answer.status, 200);
    EXPECT_EQ(answer.body["status"], "stopped");
  }
  EXPECT_EQ(server_.context().end_waiters->waiting(), 0u);
}

TEST_F(WaitTest, StoppingTheServerReleasesEveryWaiterWithTheCurrentState) {
  Start(2);
  const std::int64_t id = StartRun(60, 1);
  std::vector<std::future<Answer>> waiters;
  for (int i = 0; i < 3; ++i)
    waiters.push_back(std::async(std::launch::async, [&] { return Send(http::verb::get, RunPath(id) + "?wait=300"); }));
  WaitForWaiters(3);
  server_.Stop();  // the HTTP server first (as `wmrlab serve` on SIGTERM): the run is still running then
  for (auto& waiter : waiters) {
    const Answer answer = waiter.get();
    EXPECT_EQ(answer.status, 200);
    EXPECT_EQ(answer.body["status"], "running");
  }
}

TEST_F(WaitTest, AWaiterThatGoesAwayIsForgottenWhileTheRunGoesOn) {
  Start(2);
  const std::int64_t id = StartRun(60, 1);
  {
    net::io_context io;
    tcp::socket socket(io);
    socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server_.port()));
    const std::string request = "GET " + RunPath(id) + "?wait=60 HTTP/1.1\r\nHost: 127.0.0.1:" +
                                std::to_string(server_.port()) + "\r\n\r\n";
    net::write(socket, net::buffer(request));
    WaitForWaiters(1);
  }  // the client closes its connection without waiting for the answer
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (server_.context().end_waiters->waiting() > 0 && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(server_.context().end_waiters->waiting(), 0u);
  EXPECT_TRUE(server_.runs().IsActive(id));  // long before the run's end
  // A request pipelined behind a parked one is kept while the first waits, and answered after it.
  {
    net::io_context io;
    tcp::socket socket(io);
    socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server_.port()));
    const std::string host = "Host: 127.0.0.1:" + std::to_string(server_.port()) + "\r\n\r\n";
    const std::string requests =
        "GET " + RunPath(id) + "?wait=0.2 HTTP/1.1\r\n" + host + "GET /api/health HTTP/1.1\r\n" + host;
    net::write(socket, net::buffer(requests));
    beast::flat_buffer buffer;
    http::response<http::string_body> first, second;
    http::read(socket, buffer, first);
    http::read(socket, buffer, second);
    EXPECT_EQ(json::parse(first.body())["status"], "running");
    EXPECT_EQ(json::parse(second.body())["status"], "ok");
  }
  ASSERT_EQ(Send(http::verb::post, RunPath(id) + "/stop").status, 202);
}

TEST_F(WaitTest, BadWaitValuesAreRefusedNamingWait) {
  Start(1);
  const std::int64_t id = StartRun(0.5, 0);
  for (const std::string value : {"-1", "300.5", "abc", "nan", "1e9"}) {
    for (const std::string& path : {RunPath(id), std::string("/api/batches/1"), std::string("/api/tunings/1")}) {
      const Answer answer = Send(http::verb::get, path + "?wait=" + value);
      EXPECT_EQ(answer.status, 400) << path << " wait=" << value;
      EXPECT_EQ(answer.body["error"]["field"], "wait") << answer.body.dump();
    }
  }
  EXPECT_EQ(Send(http::verb::get, "/api/runs?wait=1").body["error"]["code"], "unknown_parameter");  // not on lists
}

TEST_F(WaitTest, BatchAndTuningWaitersAnswerWhenTheyHaveEnded) {
  Start(2);
  const Answer batch = Send(http::verb::post, "/api/batches",
                            {{"base", {{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 1}, {"/realtime_factor", 4}}}}},
                             {"seeds", {1, 2, 3}}});
  ASSERT_EQ(batch.status, 201) << batch.body.dump();
  const std::string batch_path = "/api/batches/" + std::to_string(batch.body["id"].get<int>());
  EXPECT_EQ(Send(http::verb::get, batch_path + "?members=0&wait=0.05").body["status"], "running");
  const Answer batch_ended = Send(http::verb::get, batch_path + "?members=0&wait=60");
  EXPECT_EQ(batch_ended.body["status"], "finished") << batch_ended.body.dump();
  EXPECT_EQ(batch_ended.body["progress"]["done"], 3);
  EXPECT_FALSE(batch_ended.body.contains("members"));  // members=0 is kept while waiting

  const Answer tuning = Send(http::verb::post, "/api/tunings",
                             {{"base", {{"preset", "kanayama-circle"}, {"overrides", {{"/duration", 1}, {"/record/rate", 10}}}}},
                              {"gains", {{{"pointer", "/controller/params/k1"}, {"min", 0.2}, {"max", 6.0}}}},
                              {"objective", {{"terms", {{{"metric", "/errors/position_error/itae"}}}}}},
                              {"algorithm", "bobyqa"},
                              {"budget", {{"trials", 4}}}});
  ASSERT_EQ(tuning.status, 201) << tuning.body.dump();
  const std::string tuning_path = "/api/tunings/" + std::to_string(tuning.body["id"].get<int>());
  const Answer tuning_ended = Send(http::verb::get, tuning_path + "?wait=60");
  EXPECT_EQ(tuning_ended.body["status"], "finished") << tuning_ended.body.dump();
  EXPECT_FALSE(server_.tunings().IsActive(tuning.body["id"].get<std::int64_t>()));
  EXPECT_EQ(Send(http::verb::get, "/api/tunings/999999?wait=1").status, 404);
  EXPECT_EQ(server_.context().end_waiters->waiting(), 0u);
}

TEST_F(WaitTest, AHandlerCalledWithoutASessionWaitsOnItsOwnThread) {
  Start(1);
  const std::int64_t id = StartRun(1, 2);
  Request http_request{http::verb::get, RunPath(id) + "?wait=60", 11};
  RouteRequest request{http_request, RunPath(id), {{"id", std::to_string(id)}}, {{"wait", "60"}}};
  const Response response = HandleGetRun(server_.context(), request);
  EXPECT_EQ(json::parse(response.body())["status"], "finished");
}

}  // namespace
}  // namespace wmrlab
