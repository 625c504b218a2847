// Heavy reads (defect 6 of the trust issue): series and exports streamed from the store piece by
// piece, equal to the whole-body forms; a large export's memory bounded; heavy routes on the
// request pool so that health answers while they work; 503 busy beyond the pool's queue.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <future>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "server/api/api_routes.h"
#include "server/api/series_stream.h"
#include "server/common/json_response.h"
#include "server/storage/store.h"
#include "server/transport/http_server.h"
#include "tests/server/scratch_directory.h"
#include "tests/server/server_fixture.h"
#include "tests/server/transport/loopback_clients.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;
using testing::HttpTestClient;

// Writes a finished run of `samples` samples over `channels` channels (t first: t = i * 0.01;
// channel c: sin(c * t) + i, a NaN and an infinity in the middle) and `events` events, chunked
// as the StoreWriter chunks.
std::int64_t StoreRun(Store& store, std::size_t samples, std::size_t channels, int events = 3) {
  const std::int64_t id = store.CreateRun(
      NewRun{"stored", std::nullopt, "kanayama", json{{"name", "stored"}, {"duration", 1.0}}, "test-1"});
  std::vector<std::string> names = {"t"};
  for (std::size_t c = 1; c < channels; ++c) names.push_back(c % 2 ? "x" + std::to_string(c) : "a" + std::to_string(c));
  auto tx = store.BeginWrite();
  tx->MarkRunning(id, names, UnixMillisNow());
  std::vector<std::vector<double>> columns(channels);
  std::int64_t chunk = 0;
  for (std::size_t first = 0; first < samples; first += kSamplesPerChunk, ++chunk) {
    const std::size_t count = std::min(kSamplesPerChunk, samples - first);
    for (std::size_t c = 0; c < channels; ++c) {
      columns[c].resize(count);
      for (std::size_t i = 0; i < count; ++i) {
        const double t = static_cast<double>(first + i) * 0.01;
        columns[c][i] = c == 0 ? t : std::sin(static_cast<double>(c) * t) + static_cast<double>(first + i);
      }
    }
    if (first == 0 && channels > 2 && count > 7) {
      columns[1][5] = std::numeric_limits<double>::quiet_NaN();
      columns[2][7] = -std::numeric_limits<double>::infinity();
    }
    tx->PutChunk(id, ChunkData{chunk, static_cast<std::int64_t>(first), columns});
  }
  tx->SetSampleCount(id, static_cast<std::int64_t>(samples), 0);
  for (int e = 0; e < events; ++e) tx->AddEvent(id, 0.5 * e, "params", json{{"k", e}, {"note", "ev"}});
  tx->Finish(id, "finished", "done", static_cast<double>(samples) * 0.01, 10, 0.5, json{{"rms", 0.25}},
             UnixMillisNow());
  tx->Commit();
  return id;
}

// The export as the handler built it before it streamed: one DOM, dumped whole.
json ExportAsBuiltInMemory(Store& store, std::int64_t id) {
  const RunRecord run = *store.GetRun(id);
  json events = json::array();
  for (const auto& event : store.ListEvents(id, std::nullopt, std::numeric_limits<int>::max(), 0))
    events.push_back({{"id", event.id}, {"t", event.t}, {"kind", event.kind}, {"data", event.data}});
  auto series = store.GetSeries(id, SeriesQuery{});
  json values = json::object();
  for (std::size_t c = 0; c < series->channels.size(); ++c) values[series->channels[c]] = series->columns[c];
  return json::parse(SafeDump(json{{"run", RunToJson(run, true)},
                                   {"events", std::move(events)},
                                   {"series", {{"channels", series->channels}, {"values", std::move(values)}}}}));
}

class HeavyReadsTest : public ::testing::Test {
 protected:
  void StartServer(HttpServerOptions options, std::vector<Route> extra_routes = {}) {
    testing::TestServerOptions server_options;
    server_options.runs = std::nullopt;
    server_options.websocket = false;
    server_options.http = std::move(options);
    server_options.extra_routes = std::move(extra_routes);
    server_.Start(std::move(server_options));
  }

  testing::TestServer server_{"heavy.db"};
};

// Every series form, streamed in small pieces (many chunks, pieces cutting through them), and
// with a time window cutting chunks, is byte for byte the whole-body form of the same series.
TEST_F(HeavyReadsTest, StreamedSeriesEqualsTheWholeBodyByteForByte) {
  const std::int64_t id = StoreRun(server_.store(), 5321, 4);
  for (const SeriesFormat format : {SeriesFormat::kJson, SeriesFormat::kCsv, SeriesFormat::kFloat64}) {
    for (const auto& [from, to] : std::vector<std::pair<std::optional<double>, std::optional<double>>>{
             {std::nullopt, std::nullopt}, {1.234, 41.5}, {0.0, 0.0}, {100.0, 200.0}}) {
      SeriesQuery query;
      query.t_from = from;
      query.t_to = to;
      const Series whole = *server_.store().GetSeries(id, query);
      const Response expected = SeriesResponse(id, whole, format);
      // 700 values a piece: a CSV piece holds 175 rows, a column piece part of a chunk's.
      const Response streamed = StreamedSeriesResponse(server_.store(), id, *server_.store().PlanSeries(id, query), format, 700);
      EXPECT_EQ(streamed.body(), expected.body()) << "format " << static_cast<int>(format);
      for (const char* header : {"Content-Type", "X-Wmrlab-Channels", "X-Wmrlab-Rows", "X-Wmrlab-Total-Samples"})
        EXPECT_EQ(streamed[header], expected[header]) << header;
    }
  }
}

// Downsampling a few chunks at a time gives the rows GetSeries gives from the whole window
// (NaN and -Inf among them), in every form.
TEST_F(HeavyReadsTest, DownsamplingPieceByPieceEqualsTheWholeWindowForm) {
  const std::int64_t id = StoreRun(server_.store(), 5321, 4);
  for (const std::size_t max_points : {2u, 3u, 100u, 999u, 5000u}) {
    for (const auto& [from, to] : std::vector<std::pair<std::optional<double>, std::optional<double>>>{
             {std::nullopt, std::nullopt}, {0.02, 41.5}}) {
      SeriesQuery query;
      query.t_from = from;
      query.t_to = to;
      query.max_points = max_points;
      const Series whole = *server_.store().GetSeries(id, query);
      if (!whole.downsampled) continue;  // the window fits: streamed instead (the test above)
      const Series reduced = DownsampleSeries(server_.store(), id, *server_.store().PlanSeries(id, query), max_points, 700);
      for (const SeriesFormat format : {SeriesFormat::kJson, SeriesFormat::kCsv, SeriesFormat::kFloat64})
        EXPECT_EQ(SeriesResponse(id, reduced, format).body(), SeriesResponse(id, whole, format).body())
            << "max_points " << max_points << " format " << static_cast<int>(format);
    }
  }
}

// Over the wire: the chunked bodies equal the whole-body forms; the export equals the document
// the handler built in memory before it streamed.
TEST_F(HeavyReadsTest, ChunkedResponsesOverTheWireEqualTheWholeBodies) {
  const std::int64_t id = StoreRun(server_.store(), 2500, 5, 1500);  // events span two pieces
  StartServer({});
  HttpTestClient client(server_.port());
  const std::string base = "/api/runs/" + std::to_string(id);
  for (const auto& [target, format] : std::vector<std::pair<std::string, SeriesFormat>>{
           {"/series", SeriesFormat::kJson}, {"/series?format=csv", SeriesFormat::kCsv},
           {"/series?format=f64", SeriesFormat::kFloat64}}) {
    const auto response = client.Send(http::verb::get, base + target);
    ASSERT_EQ(response.result(), http::status::ok) << response.body();
    EXPECT_TRUE(response.chunked()) << target;
    EXPECT_EQ(response.body(), SeriesResponse(id, *server_.store().GetSeries(id, {}), format).body()) << target;
  }
  const auto exported = client.Send(http::verb::get, base + "/export");
  ASSERT_EQ(exported.result(), http::status::ok);
  EXPECT_TRUE(exported.chunked());
  EXPECT_EQ(json::parse(exported.body()), ExportAsBuiltInMemory(server_.store(), id));
  EXPECT_EQ(json::parse(exported.body())["events"].size(), 1500u);
  // The connection stays usable after a chunked body.
  EXPECT_EQ(client.Send(http::verb::get, "/api/health").result(), http::status::ok);
}

// A large export never holds more than a few MiB, counted by the producer itself.
TEST_F(HeavyReadsTest, LargeExportHoldsABoundedAmount) {
  const std::int64_t id = StoreRun(server_.store(), 300000, 8, 10);
  auto producer = MakeExportProducer(server_.store(), *server_.store().GetRun(id), *server_.store().PlanSeries(id, {}));
  std::size_t total = 0, pieces = 0;
  while (auto piece = producer->Next()) {
    total += piece->size();
    ++pieces;
  }
  std::printf("export of 300000 x 8 samples: %zu bytes in %zu pieces, producer peak %zu bytes\n", total, pieces,
              producer->peak_bytes());
  EXPECT_GT(total, std::size_t{30} << 20);
  EXPECT_LE(producer->peak_bytes(), std::size_t{4} << 20);
  EXPECT_GT(pieces, 10u);
}

// A route that blocks until released: a handler that takes as long as the test wants.
struct Gate {
  std::mutex mutex;
  std::condition_variable changed;
  int entered = 0;
  bool open = false;
  void Wait() {
    std::unique_lock lock(mutex);
    ++entered;
    changed.notify_all();
    changed.wait_for(lock, std::chrono::seconds(30), [this] { return open; });
  }
  bool AwaitEntered(int count) {
    std::unique_lock lock(mutex);
    return changed.wait_for(lock, std::chrono::seconds(20), [&] { return entered >= count; });
  }
  void Open() {
    std::lock_guard lock(mutex);
    open = true;
    changed.notify_all();
  }
};

Route SlowRoute(std::shared_ptr<Gate> gate) {
  Route route{http::verb::get, "/api/slow", [gate](const RouteRequest&) {
                gate->Wait();
                return JsonResponse(http::status::ok, {{"slow", true}});
              }};
  route.offload = true;
  return route;
}

// With one I/O thread and two heavy requests in progress, health still answers, before either
// of them completes.
TEST_F(HeavyReadsTest, HealthAnswersWhileHeavyRequestsWork) {
  auto gate = std::make_shared<Gate>();
  HttpServerOptions options;
  options.threads = 1;
  options.request_threads = 2;
  StartServer(options, {SlowRoute(gate)});
  const unsigned short port = server_.port();
  auto slow = [port] { return HttpTestClient(port).Send(http::verb::get, "/api/slow").result(); };
  auto first = std::async(std::launch::async, slow);
  auto second = std::async(std::launch::async, slow);
  ASSERT_TRUE(gate->AwaitEntered(2));
  // Both heavy handlers hold their threads; the I/O thread is free.
  const auto health = HttpTestClient(port).Send(http::verb::get, "/api/health");
  EXPECT_EQ(health.result(), http::status::ok);
  EXPECT_EQ(first.wait_for(std::chrono::seconds(0)), std::future_status::timeout) << "health came after an export";
  EXPECT_EQ(second.wait_for(std::chrono::seconds(0)), std::future_status::timeout);
  gate->Open();
  EXPECT_EQ(first.get(), http::status::ok);
  EXPECT_EQ(second.get(), http::status::ok);
}

// Beyond the pool's queue, heavy requests get 503 busy with Retry-After; light ones still answer.
TEST_F(HeavyReadsTest, FullRequestQueueAnswersBusy) {
  auto gate = std::make_shared<Gate>();
  HttpServerOptions options;
  options.request_threads = 1;
  options.request_queue = 1;
  StartServer(options, {SlowRoute(gate)});
  const unsigned short port = server_.port();
  auto slow = [port] { return HttpTestClient(port).Send(http::verb::get, "/api/slow"); };
  auto running = std::async(std::launch::async, slow);
  ASSERT_TRUE(gate->AwaitEntered(1));
  // Two more: one waits in the queue, the other finds it full and is answered at once.
  auto second = std::async(std::launch::async, slow);
  auto third = std::async(std::launch::async, slow);
  std::future<http::response<http::string_body>>* answered = nullptr;
  for (int poll = 0; poll < 1000 && !answered; ++poll) {
    if (second.wait_for(std::chrono::milliseconds(10)) == std::future_status::ready) answered = &second;
    else if (third.wait_for(std::chrono::milliseconds(10)) == std::future_status::ready) answered = &third;
  }
  ASSERT_NE(answered, nullptr) << "neither request was refused while the pool was full";
  const auto refused = answered->get();
  EXPECT_EQ(refused.result(), http::status::service_unavailable);
  EXPECT_EQ(json::parse(refused.body())["error"]["code"], "busy");
  EXPECT_EQ(refused[http::field::retry_after], "1");
  EXPECT_EQ(HttpTestClient(port).Send(http::verb::get, "/api/health").result(), http::status::ok);
  gate->Open();
  EXPECT_EQ(running.get().result(), http::status::ok);
  EXPECT_EQ((answered == &second ? third : second).get().result(), http::status::ok);
}

}  // namespace
}  // namespace wmrlab
