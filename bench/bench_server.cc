// Server benchmarks over loopback, ending with one JSON line of the figures:
//
//   live      the rmpc-cascade preset run through the server (POST /api/runs) as fast as it
//             goes, every control tick recorded (record.rate 0) and stored, one WebSocket
//             viewer at 30 Hz: real-time factor (simulated / wall seconds, from the run's
//             record), against the same scenario built and run in-process without sinks; then
//             the same with the outer MPC on the Gauss-Newton real-time iteration.
//   fanout    100 WebSocket viewers at 30 Hz on one paced run (kanayama-circle, real time):
//             frames per viewer and the age of each frame on arrival. A paced run's sample at
//             simulated time t is produced at wall time t0 + t (realtime_factor 1), so a
//             frame's age is (arrival - t) - min over all frames of (arrival - t): measured
//             from the freshest delivery, which itself lags its production by well under 1 ms.
//   idle      resident memory (VmRSS) of a `wmrlab serve` process (the binary next to this one)
//             after it started and answered /api/health, and after one finished run.
//
// Usage: bench_server [viewers (default 100)] [fanout seconds (default 5)]

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/assembly/simulation_builder.h"
#include "server/api/api_routes.h"
#include "server/common/beast.h"
#include "server/live/run_manager.h"
#include "server/scenarios/preset_directory.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/http_server.h"
#include "tests/server/transport/loopback_clients.h"

namespace {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
namespace net = boost::asio;
namespace http = beast::http;
using tcp = net::ip::tcp;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// One request on a connection of its own (the tests' loopback client, with its deadlines).
http::response<http::string_body> Send(unsigned short port, http::verb method, const std::string& target,
                                       const std::string& body = {}) {
  return wmrlab::testing::SendOnce(port, method, target, body);
}

json RunRecord(unsigned short port, std::int64_t id) {
  return json::parse(Send(port, http::verb::get, "/api/runs/" + std::to_string(id)).body());
}

void WaitEnded(unsigned short port, std::int64_t id) {
  for (;;) {
    const std::string status = RunRecord(port, id)["status"];
    if (status != "queued" && status != "running") return;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// One viewer read asynchronously: arrival time and simulated t of each sample frame.
struct Viewer {
  explicit Viewer(net::io_context& context) : ws(context) {}
  websocket::stream<beast::tcp_stream> ws;
  beast::flat_buffer buffer;
  std::vector<std::pair<double, double>> arrivals;  // (wall s since epoch_, t)
  std::uint64_t dropped = 0;
  bool got_status = false;
};

void ReadLoop(const std::shared_ptr<Viewer>& viewer, Clock::time_point epoch) {
  viewer->ws.async_read(viewer->buffer, [viewer, epoch](beast::error_code ec, std::size_t) {
    if (ec) return;
    const double now = Seconds(Clock::now() - epoch);
    const std::string text = beast::buffers_to_string(viewer->buffer.data());
    viewer->buffer.consume(viewer->buffer.size());
    // Cheap field reads: the frame's type, t and dropped without a full parse of values.
    if (text.rfind("{\"type\":\"sample\"", 0) == 0) {
      const std::size_t t_at = text.find("\"t\":");
      viewer->arrivals.emplace_back(now, std::strtod(text.c_str() + t_at + 4, nullptr));
      const std::size_t d_at = text.rfind("\"dropped\":");
      viewer->dropped = std::strtoull(text.c_str() + d_at + 10, nullptr, 10);
    } else if (text.find("\"type\":\"status\"") != std::string::npos) {
      viewer->got_status = true;
    }
    ReadLoop(viewer, epoch);
  });
}

std::shared_ptr<Viewer> Connect(net::io_context& context, unsigned short port, const std::string& target) {
  auto viewer = std::make_shared<Viewer>(context);
  beast::get_lowest_layer(viewer->ws).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  viewer->ws.read_message_max(64u << 20);
  viewer->ws.handshake("127.0.0.1:" + std::to_string(port), target);
  return viewer;
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  return values[std::min(values.size() - 1, static_cast<std::size_t>(p * static_cast<double>(values.size())))];
}

long RssKiB(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  return -1;
}

unsigned short FreePort() {
  net::io_context context;
  tcp::acceptor acceptor(context, tcp::endpoint(net::ip::make_address("127.0.0.1"), 0));
  return acceptor.local_endpoint().port();
}

}  // namespace

int main(int argc, char** argv) {
  const int viewer_count = argc > 1 ? std::atoi(argv[1]) : 100;
  const double fanout_seconds = argc > 2 ? std::atof(argv[2]) : 5.0;
  std::random_device random;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("wmrlab_bench_server_" + std::to_string(random()));
  std::filesystem::create_directories(dir);
  json figures = {{"bench", "server"}};

  {
    wmrlab::Store store((dir / "wmrlab.db").string());
    wmrlab::StoreWriter writer(store);
    wmrlab::RunManager runs(store, writer, wmrlab::RunManagerOptions{1});
    auto context = std::make_shared<wmrlab::ApiContext>();
    context->store = &store;
    context->writer = &writer;
    context->version = "bench";
    context->runs = &runs;
    context->presets = std::make_shared<const wmrlab::PresetLibrary>(wmrlab::FindPresetsDirectory());
    // The fan-out watches one run with all its viewers: above the server's default cap per run.
    context->max_viewers_per_run = static_cast<std::size_t>(std::max(viewer_count, 1));
    auto router = std::make_shared<const wmrlab::Router>(wmrlab::ApiRoutes(context), wmrlab::ApiWebSocketRoutes(context),
                                                         wmrlab::RouterOptions{});
    wmrlab::HttpServerOptions options;
    options.port = 0;
    options.websocket_send_buffer = 32u << 10;
    // All of the fan-out's viewers come from this one address: above the default cap per client.
    options.max_connections_per_client = std::max(options.max_connections_per_client,
                                                  static_cast<std::size_t>(viewer_count) + 16);
    wmrlab::HttpServer server(options, router);
    server.Start();
    const unsigned short port = server.port();

    // ---- live: rmpc-cascade, every control tick stored, one viewer ----
    json scenario = context->presets->Load("rmpc-cascade");
    scenario["record"]["rate"] = 0;
    scenario["duration"] = 120;
    scenario["realtime_factor"] = 0;
    auto measure_live = [&](const json& live_scenario, const std::string& prefix) {
      auto simulation = wmrlab::PrepareRun(live_scenario).simulation;
      const wmrlab::RunOutcome bare = simulation->Run({});
      figures[prefix + "no_sinks_realtime_factor"] = bare.end_time / bare.wall_seconds;
      std::printf("%s in-process, no sinks: %.0fx real time (%llu samples)\n", prefix.c_str(),
                  bare.end_time / bare.wall_seconds, static_cast<unsigned long long>(bare.samples));
      std::vector<double> factors;
      double ingest = 0;
      std::int64_t stored = 0, dropped_samples = 0;
      std::size_t viewer_frames = 0;
      for (int repeat = 0; repeat < 3; ++repeat) {
        auto created = Send(port, http::verb::post, "/api/runs", live_scenario.dump());
        const std::int64_t id = json::parse(created.body())["id"];
        net::io_context client;
        auto viewer = Connect(client, port, "/ws/runs/" + std::to_string(id) + "?rate=30");
        ReadLoop(viewer, Clock::now());
        client.run();  // until the server closes after the status frame
        WaitEnded(port, id);
        const json run = RunRecord(port, id);
        const double wall = run["wall_seconds"];
        factors.push_back(run["end_time"].get<double>() / wall);
        stored = run["sample_count"];
        dropped_samples = run["samples_dropped"];
        ingest = static_cast<double>(stored) / wall;
        viewer_frames = viewer->arrivals.size();
        std::printf("%s run %lld: %.0fx real time, %lld samples stored (%lld dropped), viewer got %zu frames%s\n",
                    prefix.c_str(), static_cast<long long>(id), factors.back(), static_cast<long long>(stored),
                    static_cast<long long>(dropped_samples), viewer_frames, viewer->got_status ? " + status" : "");
      }
      std::sort(factors.begin(), factors.end());
      figures[prefix + "realtime_factor_median"] = factors[factors.size() / 2];
      figures[prefix + "realtime_factor_min"] = factors.front();
      figures[prefix + "samples_stored"] = stored;
      figures[prefix + "samples_dropped"] = dropped_samples;
      figures[prefix + "store_samples_per_s"] = ingest;
      figures[prefix + "viewer_frames"] = viewer_frames;
    };
    // The preset as shipped (outer MPC on the Gauss-Newton real-time iteration), then with
    // NLopt's SLSQP outer (bench_sim's slower variant).
    measure_live(scenario, "live_");
    json slsqp = scenario;
    slsqp["controller"]["params"]["outer"]["params"]["solver"] = "nlopt";
    measure_live(slsqp, "live_slsqp_");

    // ---- fanout: N viewers at 30 Hz on one paced run ----
    json paced = context->presets->Load("kanayama-circle");
    paced["duration"] = fanout_seconds;
    paced["realtime_factor"] = 1;
    const std::int64_t id = json::parse(Send(port, http::verb::post, "/api/runs", paced.dump()).body())["id"];
    net::io_context client;
    std::vector<std::shared_ptr<Viewer>> viewers;
    const Clock::time_point epoch = Clock::now();
    for (int i = 0; i < viewer_count; ++i) viewers.push_back(Connect(client, port, "/ws/runs/" + std::to_string(id)));
    const double connected_after = Seconds(Clock::now() - epoch);
    for (auto& viewer : viewers) ReadLoop(viewer, epoch);
    client.run();
    WaitEnded(port, id);
    double offset = 1e300;
    for (auto& viewer : viewers)
      for (auto [arrival, t] : viewer->arrivals) offset = std::min(offset, arrival - t);
    std::vector<double> ages, counts;
    std::uint64_t dropped = 0;
    int with_status = 0;
    for (auto& viewer : viewers) {
      // Frames after every viewer had connected (the earliest ones raced the connects).
      std::size_t counted = 0;
      for (auto [arrival, t] : viewer->arrivals) {
        if (arrival < connected_after + 0.2) continue;
        ages.push_back((arrival - t - offset) * 1e3);
        ++counted;
      }
      counts.push_back(static_cast<double>(counted) / (fanout_seconds - connected_after - 0.2));
      dropped += viewer->dropped;
      with_status += viewer->got_status ? 1 : 0;
    }
    figures["fanout_viewers"] = viewer_count;
    figures["fanout_connect_s"] = connected_after;
    figures["fanout_frame_age_ms_p50"] = Percentile(ages, 0.5);
    figures["fanout_frame_age_ms_p99"] = Percentile(ages, 0.99);
    figures["fanout_frame_age_ms_max"] = Percentile(ages, 1.0);
    figures["fanout_rate_hz_min"] = Percentile(counts, 0.0);
    figures["fanout_rate_hz_median"] = Percentile(counts, 0.5);
    figures["fanout_frames_dropped_total"] = dropped;
    figures["fanout_viewers_with_status"] = with_status;
    std::printf("fanout: %d viewers (connected in %.2f s), frame age p50 %.1f ms p99 %.1f ms max %.1f ms, "
                "rate min %.1f median %.1f Hz, %llu dropped, %d got the status\n",
                viewer_count, connected_after, Percentile(ages, 0.5), Percentile(ages, 0.99), Percentile(ages, 1.0),
                Percentile(counts, 0.0), Percentile(counts, 0.5), static_cast<unsigned long long>(dropped), with_status);
    server.Stop();
    server.Wait();
    runs.Shutdown();
    writer.Stop();
  }

  // ---- idle: a separate `wmrlab serve` ----
  {
    const std::string binary = (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "wmrlab").string();
    const unsigned short port = FreePort();
    const std::string data = (dir / "idle").string();
    std::fflush(stdout);  // the child must not repeat what is buffered
    const pid_t pid = fork();
    if (pid == 0) {
      if (!std::freopen("/dev/null", "w", stdout) || !std::freopen("/dev/null", "w", stderr)) _exit(127);
      execl(binary.c_str(), binary.c_str(), "serve", "--port", std::to_string(port).c_str(), "--data-dir", data.c_str(),
            static_cast<char*>(nullptr));
      _exit(127);
    }
    bool up = false;
    for (int i = 0; i < 400 && !up; ++i) {
      try {
        up = Send(port, http::verb::get, "/api/health").result_int() == 200;
      } catch (const std::exception&) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const long idle = up ? RssKiB(pid) : -1;
    long after_run = -1;
    if (up) {
      const std::int64_t id = json::parse(Send(port, http::verb::post, "/api/runs", R"({"preset": "kanayama-circle"})").body())["id"];
      WaitEnded(port, id);
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      after_run = RssKiB(pid);
    }
    kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    figures["idle_rss_kib"] = idle;
    figures["rss_after_one_run_kib"] = after_run;
    std::printf("idle wmrlab serve: %ld KiB resident; after one finished run: %ld KiB\n", idle, after_run);
  }
  std::error_code ignored;
  std::filesystem::remove_all(dir, ignored);
  std::printf("%s\n", figures.dump().c_str());
  return 0;
}
