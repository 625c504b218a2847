// Defect 1 against a real `wmrlab serve` process: JSON-Pointer overrides whose array index is a
// client's number ({"/disturbances/100000000": 1}, 74 bytes) once made nlohmann-json resize the
// array to it (3.1 GB, 12 s; three in one body ended in std::bad_alloc). The server runs under
// an address-space limit, and each request of every route that takes pointers (runs, a batch's
// base and axes, a tuning's base and gains) must answer 400 naming the pointer's field, leave
// the server alive, and keep its peak memory (VmHWM) small.

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <csignal>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server/common/http_types.h"
#include "tests/server/scratch_directory.h"
#include "tests/server/transport/loopback_clients.h"
#include "wmrlab_binary_path.h"  // generated: WMRLAB_BINARY

namespace wmrlab {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// Peak resident memory of `pid` in KiB (VmHWM of /proc/<pid>/status), -1 when unreadable.
long PeakResidentKib(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (status >> key) {
    if (key == "VmHWM:") {
      long kib = -1;
      status >> kib;
      return kib;
    }
    status.ignore(1 << 12, '\n');
  }
  return -1;
}

struct Attack {
  const char* name;
  const char* target;
  std::string body;
  const char* field;  // expected error.field
};

TEST(PointerAttack, HugeArrayIndicesInOverridesAnswer400WithoutAllocating) {
  testing::ScratchDirectory dir("wmrlab_pointer_attack");
  const unsigned short port = testing::FreePort();
  const std::string port_text = std::to_string(port), data = (dir / "data").string(), log = (dir / "serve.log").string();
  const pid_t server = fork();
  if (server == 0) {
    if (!std::freopen(log.c_str(), "w", stdout) || !std::freopen(log.c_str(), "a", stderr)) _exit(127);
#if !defined(__SANITIZE_ADDRESS__)
    // 2 GiB of address space: the 3.1 GB the first request once took cannot be had, and a
    // regression shows as a failed request or a dead server rather than a swapping machine.
    const rlimit limit{2ul << 30, 2ul << 30};
    setrlimit(RLIMIT_AS, &limit);
#endif
    execl(WMRLAB_BINARY, WMRLAB_BINARY, "serve", "--port", port_text.c_str(), "--data-dir", data.c_str(), "--workers", "1",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  ASSERT_GT(server, 0);
  // A failed request throws out of the test: the server must not outlive it.
  struct KillOnExit {
    pid_t pid;
    bool reaped = false;
    ~KillOnExit() {
      if (reaped) return;
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  } guard{server};
  ASSERT_TRUE(testing::WaitHealthy(port));
  const long baseline_kib = PeakResidentKib(server);

  const std::string objective = R"("objective": {"terms": [{"metric": "/errors/position/itae", "weight": 1}]})";
  const std::vector<Attack> attacks = {
      {"run, one pointer (the 74-byte body)", "/api/runs",
       R"({"preset":"kanayama-circle","overrides":{"/disturbances/100000000":1}})", "/overrides/~1disturbances~1100000000"},
      {"run, three pointers", "/api/runs",
       R"({"preset":"kanayama-circle","overrides":{"/disturbances/100000000":1,"/disturbances/200000000":1,)"
       R"("/disturbances/300000000":1}})",
       "/overrides/~1disturbances~1100000000"},
      {"run, index through an object that is not there", "/api/runs",
       R"({"preset":"kanayama-circle","overrides":{"/plant/extra/100000000":1}})", "/overrides/~1plant~1extra~1100000000"},
      {"batch, base.overrides", "/api/batches",
       R"({"base":{"preset":"kanayama-circle","overrides":{"/disturbances/100000000":1}},)"
       R"("parameters":[{"pointer":"/controller/params/k1","values":[1]}]})",
       "/base/overrides/~1disturbances~1100000000"},
      {"batch, an axis", "/api/batches",
       R"({"base":{"preset":"kanayama-circle"},"parameters":[{"pointer":"/disturbances/100000000","values":[1]}]})",
       "/parameters/0/pointer"},
      {"batch, a list point", "/api/batches",
       R"({"base":{"preset":"kanayama-circle"},"mode":"list","points":[{"/disturbances/100000000":1}]})",
       "/points/0/~1disturbances~1100000000"},
      {"tuning, base.overrides", "/api/tunings",
       R"({"base":{"preset":"kanayama-circle","overrides":{"/disturbances/100000000":1}},)"
       R"("gains":[{"pointer":"/controller/params/k1","min":0.5,"max":2}],)" + objective + "}",
       "/base/overrides/~1disturbances~1100000000"},
      {"tuning, a gain", "/api/tunings",
       R"({"base":{"preset":"kanayama-circle"},"gains":[{"pointer":"/disturbances/100000000","min":0.5,"max":2}],)" +
           objective + "}",
       "/gains/0/pointer"},
  };
  for (const Attack& attack : attacks) {
    const auto started = Clock::now();
    const auto response = testing::SendOnce(port, http::verb::post, attack.target, attack.body);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - started).count();
    const long peak_kib = PeakResidentKib(server);
    std::printf("[pointer attack] %-50s %zu bytes -> %d in %.1f ms, server VmHWM %ld KiB\n", attack.name,
                attack.body.size(), response.result_int(), ms, peak_kib);
    EXPECT_EQ(response.result_int(), 400) << attack.name << ": " << response.body().substr(0, 400);
    const json body = json::parse(response.body(), nullptr, false);
    ASSERT_TRUE(body.is_object() && body.contains("error")) << attack.name << ": " << response.body().substr(0, 400);
    EXPECT_EQ(body["error"]["field"], attack.field) << attack.name << ": " << response.body().substr(0, 400);
  }
  EXPECT_EQ(testing::SendOnce(port, http::verb::get, "/api/health").result_int(), 200);
  const long peak_kib = PeakResidentKib(server);
  std::printf("[pointer attack] server VmHWM %ld KiB at start, %ld KiB after %zu attacks\n", baseline_kib, peak_kib,
              attacks.size());
  // The server idles at a few MiB; 3.1 GB per request was the defect. 256 MiB leaves room for
  // allocator slack without letting a proportional allocation through.
  EXPECT_LT(peak_kib, 256 * 1024);

  ASSERT_EQ(kill(server, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(server, &status, 0), server);
  guard.reaped = true;
  EXPECT_TRUE(WIFEXITED(status)) << "the server did not exit by itself: it died of signal " << WTERMSIG(status);
}

}  // namespace
}  // namespace wmrlab
