#pragma once
// One in-process wmrlab server for the loopback tests, built the way `wmrlab serve` builds it:
// a store in a scratch directory, its writer, a run manager, optionally the research loop
// (research store, batch and tuning managers), the API routes behind a router and an HttpServer
// on an ephemeral loopback port. The store exists from construction (a test may fill it before
// Start); the destructor stops what Start started, in reverse order.

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/api/api_routes.h"
#include "server/foxglove/foxglove_server.h"
#include "server/research/batch_manager.h"
#include "server/research/tuning_manager.h"
#include "server/storage/research_store.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/live/run_manager.h"
#include "server/transport/http_server.h"
#include "server/transport/static_files.h"
#include "tests/server/scratch_directory.h"
#include "wmrlab_source_dir.h"  // generated: WMRLAB_SOURCE_DIR

namespace wmrlab::testing {

struct TestServerOptions {
  // nullopt: no run manager (the store-only API: reads of stored runs).
  std::optional<RunManagerOptions> runs = RunManagerOptions{2};
  bool research = false;      // research store, batches and tunings
  bool static_files = false;  // serve web/ (the dashboard) for GETs outside /api/
  bool api = true;            // the API's routes (false: only the extra ones)
  bool websocket = true;      // the /ws/runs/{id} endpoint
  bool foxglove = false;      // the /foxglove endpoint, with this channel set (null: MakeRunChannelSet)
  RunChannelSetFactory foxglove_channels;
  std::vector<Route> extra_routes;
  std::vector<WebSocketRoute> extra_websocket_routes;
  RouterOptions router;       // token, allowed hosts
  HttpServerOptions http;     // address and port are forced to 127.0.0.1:0
  std::string version = "test";  // what /api/health reports
  std::size_t max_viewers_per_run = 16;
  std::chrono::seconds viewer_idle_timeout{300};
};

class TestServer {
 public:
  explicit TestServer(const std::string& db_name = "wmrlab.db")
      : store_(std::make_unique<Store>((dir_ / db_name).string())) {}
  TestServer(const TestServer&) = delete;
  TestServer& operator=(const TestServer&) = delete;
  ~TestServer() { Stop(); }

  void Start(TestServerOptions options = {}) {
    writer_ = std::make_unique<StoreWriter>(*store_);
    auto presets = std::make_shared<const PresetLibrary>(std::string(WMRLAB_SOURCE_DIR) + "/presets");
    context_ = std::make_shared<ApiContext>();
    context_->store = store_.get();
    context_->writer = writer_.get();
    context_->version = options.version;
    context_->presets = presets;
    context_->max_viewers_per_run = options.max_viewers_per_run;
    context_->viewer_idle_timeout = options.viewer_idle_timeout;
    if (options.runs) {
      runs_ = std::make_unique<RunManager>(*store_, *writer_, *options.runs);
      context_->runs = runs_.get();
    }
    if (options.research) {
      research_ = std::make_unique<ResearchStore>(*store_);
      context_->research = research_.get();
      if (runs_) {
        batches_ = std::make_unique<BatchManager>(*research_, *runs_, MakePresetLoader(presets, research_.get()));
        tunings_ = std::make_unique<TuningManager>(*research_, *runs_, MakePresetLoader(presets, research_.get()));
        context_->batches = batches_.get();
        context_->tunings = tunings_.get();
      }
    }
    std::vector<Route> routes = options.api ? ApiRoutes(context_) : std::vector<Route>{};
    for (Route& route : options.extra_routes) routes.push_back(std::move(route));
    std::vector<WebSocketRoute> websocket_routes =
        options.api && options.websocket ? ApiWebSocketRoutes(context_) : std::vector<WebSocketRoute>{};
    if (options.foxglove)
      websocket_routes.push_back(FoxgloveWebSocketRoute(
          {runs_.get(), store_.get(), options.foxglove_channels ? options.foxglove_channels : MakeRunChannelSet,
           options.max_viewers_per_run, options.viewer_idle_timeout, options.version}));
    for (WebSocketRoute& route : options.extra_websocket_routes) websocket_routes.push_back(std::move(route));
    if (options.static_files)
      options.router.static_files = std::make_shared<const StaticFiles>(std::string(WMRLAB_SOURCE_DIR) + "/web");
    auto router = std::make_shared<const Router>(std::move(routes), std::move(websocket_routes), options.router);
    options.http.address = "127.0.0.1";
    options.http.port = 0;
    server_ = std::make_unique<HttpServer>(options.http, router);
    server_->Start();
  }

  // Stops the server, then the managers and the writer (idempotent).
  void Stop() {
    if (stopped_) return;
    stopped_ = true;
    if (server_) {
      server_->Stop();
      server_->Wait();
    }
    if (batches_) batches_->Shutdown();
    if (tunings_) tunings_->Shutdown();
    if (runs_) runs_->Shutdown();
    if (writer_) writer_->Stop();
  }

  unsigned short port() const { return server_->port(); }
  const ScratchDirectory& directory() const { return dir_; }
  Store& store() { return *store_; }
  StoreWriter& writer() { return *writer_; }
  RunManager& runs() { return *runs_; }
  ResearchStore& research() { return *research_; }
  BatchManager& batches() { return *batches_; }
  TuningManager& tunings() { return *tunings_; }
  HttpServer& http() { return *server_; }
  ApiContext& context() { return *context_; }

 private:
  ScratchDirectory dir_;
  std::unique_ptr<Store> store_;
  std::unique_ptr<StoreWriter> writer_;
  std::unique_ptr<RunManager> runs_;
  std::unique_ptr<ResearchStore> research_;
  std::unique_ptr<BatchManager> batches_;
  std::unique_ptr<TuningManager> tunings_;
  std::shared_ptr<ApiContext> context_;
  std::unique_ptr<HttpServer> server_;
  bool stopped_ = false;
};

}  // namespace wmrlab::testing
