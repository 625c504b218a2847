// `wmrlab serve` as a separate process: killed with SIGKILL during a run, then restarted on the
// same data directory; stopped with SIGTERM. The binary is the one this build made.

#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>
#include <thread>

#include <gtest/gtest.h>

#include "server/cli/serve_command.h"
#include "server/storage/store.h"
#include "tests/server/transport/loopback_clients.h"
#include "tests/server/scratch_directory.h"
#include "wmrlab_binary_path.h"  // generated: WMRLAB_BINARY

namespace wmrlab {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// Starts the server; the port and data directory come from the environment (WMRLAB_PORT,
// WMRLAB_DATA_DIR) when `through_environment`, else from the options.
pid_t StartServer(unsigned short port, const std::string& data_dir, const std::string& log, bool through_environment) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (!std::freopen(log.c_str(), "w", stdout) || !std::freopen(log.c_str(), "a", stderr)) _exit(127);
    const std::string port_text = std::to_string(port);
    if (through_environment) {
      setenv("WMRLAB_PORT", port_text.c_str(), 1);
      setenv("WMRLAB_DATA_DIR", data_dir.c_str(), 1);
      execl(WMRLAB_BINARY, WMRLAB_BINARY, "serve", "--workers", "1", static_cast<char*>(nullptr));
    } else {
      execl(WMRLAB_BINARY, WMRLAB_BINARY, "serve", "--port", port_text.c_str(), "--data-dir", data_dir.c_str(),
            "--workers", "1", static_cast<char*>(nullptr));
    }
    _exit(127);
  }
  return pid;
}

std::int64_t StartSlowRun(unsigned short port) {
  // 20 s simulated at 5x: 4 s of wall time, 100 samples per simulated second.
  const auto response = testing::SendOnce(
      port, http::verb::post, "/api/runs",
      R"({"preset": "kanayama-circle", "overrides": {"/realtime_factor": 5, "/duration": 20}})");
  EXPECT_EQ(response.result_int(), 201) << response.body();
  return json::parse(response.body())["id"].get<std::int64_t>();
}

std::string RawIntegrityCheck(const std::string& path) {
  sqlite3* db = nullptr;
  std::string result = "cannot open";
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) == SQLITE_OK) {
    sqlite3_stmt* statement = nullptr;
    if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &statement, nullptr) == SQLITE_OK &&
        sqlite3_step(statement) == SQLITE_ROW)
      result = reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
    sqlite3_finalize(statement);
  }
  sqlite3_close(db);
  return result;
}

void ExpectInterruptedWithSamples(Store& store, std::int64_t id) {
  const auto run = store.GetRun(id);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, "interrupted");
  // 1.5 s at 5x and 100 Hz is ~750 samples; the last flush (<= 250 ms + 200 ms batching) lags.
  EXPECT_GT(run->sample_count, 200);
  EXPECT_LT(run->sample_count, 2001);
  const auto series = store.GetSeries(id, SeriesQuery{{"t"}, std::nullopt, std::nullopt, std::nullopt});
  ASSERT_TRUE(series);
  ASSERT_EQ(static_cast<std::int64_t>(series->columns[0].size()), run->sample_count);
  for (std::size_t i = 0; i < series->columns[0].size(); ++i)
    ASSERT_NEAR(series->columns[0][i], 0.01 * static_cast<double>(i), 1e-9) << i;
}

TEST(ServeProcess, SigkillDuringARunThenRestartKeepsTheStoreAndMarksTheRunInterrupted) {
  testing::ScratchDirectory dir("wmrlab_serve_kill");
  const std::string data = (dir / "data").string(), database = data + "/wmrlab.db";
  const unsigned short port = testing::FreePort();
  const pid_t server = StartServer(port, data, (dir / "serve.log").string(), false);
  ASSERT_TRUE(testing::WaitHealthy(port));
  const std::int64_t id = StartSlowRun(port);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_EQ(kill(server, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(server, &status, 0), server);
  EXPECT_TRUE(WIFSIGNALED(status));

  EXPECT_EQ(RawIntegrityCheck(database), "ok");
  // Restarted on the same directory: the run left running becomes interrupted.
  const unsigned short port2 = testing::FreePort();
  const pid_t restarted = StartServer(port2, data, (dir / "serve2.log").string(), false);
  ASSERT_TRUE(testing::WaitHealthy(port2));
  const json run = json::parse(testing::SendOnce(port2, http::verb::get, "/api/runs/" + std::to_string(id)).body());
  EXPECT_EQ(run["status"], "interrupted");
  ASSERT_EQ(kill(restarted, SIGTERM), 0);
  ASSERT_EQ(waitpid(restarted, &status, 0), restarted);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);

  Store store(database);
  EXPECT_EQ(store.IntegrityCheck(), "ok");
  ExpectInterruptedWithSamples(store, id);
}

TEST(ServeProcess, SigtermStopsCleanlyAndRecordsTheRunningRunAsInterrupted) {
  testing::ScratchDirectory dir("wmrlab_serve_term");
  const std::string data = (dir / "data").string();
  const unsigned short port = testing::FreePort();
  const pid_t server = StartServer(port, data, (dir / "serve.log").string(), /*through_environment=*/true);
  ASSERT_TRUE(testing::WaitHealthy(port));
  const std::int64_t id = StartSlowRun(port);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_EQ(kill(server, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(server, &status, 0), server);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);

  Store store(data + "/wmrlab.db");
  EXPECT_EQ(store.recovered_interrupted(), 0);  // the server recorded it itself
  EXPECT_EQ(store.IntegrityCheck(), "ok");
  ExpectInterruptedWithSamples(store, id);
}

TEST(ServeOptions, DocumentedOptionsAndEnvironment) {
  const std::vector<std::string> none;
  ServeOptions defaults = ParseServeOptions(none);
  EXPECT_EQ(defaults.http.address, "127.0.0.1");
  EXPECT_EQ(defaults.http.port, 8080);
  EXPECT_EQ(defaults.database, "data/wmrlab.db");

  setenv("WMRLAB_HOST", "127.0.0.2", 1);
  setenv("WMRLAB_PORT", "9001", 1);
  setenv("WMRLAB_DATA_DIR", "/tmp/somewhere", 1);
  ServeOptions from_environment = ParseServeOptions(none);
  EXPECT_EQ(from_environment.http.address, "127.0.0.2");
  EXPECT_EQ(from_environment.http.port, 9001);
  EXPECT_EQ(from_environment.database, "/tmp/somewhere/wmrlab.db");
  // The command line wins.
  const std::vector<std::string> args = {"--host", "127.0.0.3", "--port=9002", "--data-dir", "d"};
  ServeOptions overridden = ParseServeOptions(args);
  EXPECT_EQ(overridden.http.address, "127.0.0.3");
  EXPECT_EQ(overridden.http.port, 9002);
  EXPECT_EQ(overridden.database, "d/wmrlab.db");
  setenv("WMRLAB_PORT", "http", 1);
  EXPECT_THROW(ParseServeOptions(none), std::invalid_argument);
  unsetenv("WMRLAB_HOST");
  unsetenv("WMRLAB_PORT");
  unsetenv("WMRLAB_DATA_DIR");
  const std::vector<std::string> bad = {"--data-dir", ""};
  EXPECT_THROW(ParseServeOptions(bad), std::invalid_argument);
}

TEST(ServeOptions, MaxQueuedRunsFromTheCommandLineOrTheEnvironment) {
  const std::vector<std::string> none;
  EXPECT_EQ(ParseServeOptions(none).max_queued_runs, 1000u);
  setenv("WMRLAB_MAX_QUEUED_RUNS", "40", 1);
  EXPECT_EQ(ParseServeOptions(none).max_queued_runs, 40u);
  const std::vector<std::string> args = {"--max-queued-runs", "7"};
  EXPECT_EQ(ParseServeOptions(args).max_queued_runs, 7u);  // the command line wins
  setenv("WMRLAB_MAX_QUEUED_RUNS", "lots", 1);
  EXPECT_THROW(ParseServeOptions(none), std::invalid_argument);
  unsetenv("WMRLAB_MAX_QUEUED_RUNS");
  for (const char* bad : {"0", "-1", "1000001", "x"}) {
    const std::vector<std::string> refused = {"--max-queued-runs", bad};
    EXPECT_THROW(ParseServeOptions(refused), std::invalid_argument) << bad;
  }
}

}  // namespace
}  // namespace wmrlab
