// libFuzzer target over the HTTP request path: bytes -> Beast's request parser (the limits
// server/transport/http_server.h uses) -> Router::Handle (or Router::Upgrade for a WebSocket handshake) of
// the real ApiRoutes, over a real Store in a temporary directory, with a RunManager, batches and
// tunings as `wmrlab serve` wires them (server/cli/serve_command.cc). Whatever a request starts is
// stopped or cancelled at once, so that inputs do not pile up work. A crash, a sanitizer report
// or an exception out of Router::Handle (which must never throw) is a finding.
//
// Built by scripts/fuzz (-DWMRLAB_FUZZ=ON, clang); seed corpus in tests/fuzz/corpus/http_request_fuzz/.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>

#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "server/api/api_routes.h"
#include "server/api/catalog_json.h"
#include "server/common/version.h"
#include "server/live/run_manager.h"
#include "server/research/batch_manager.h"
#include "server/research/tuning_manager.h"
#include "server/scenarios/preset_directory.h"
#include "server/scenarios/scenario_source.h"
#include "server/storage/research_store.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/http_server.h"
#include "server/transport/router.h"

namespace {

namespace beast = boost::beast;
using json = nlohmann::json;

// Everything `wmrlab serve` builds, made once per fuzzing process.
struct Server {
  std::filesystem::path directory;
  std::unique_ptr<wmrlab::Store> store;
  std::unique_ptr<wmrlab::StoreWriter> writer;
  std::unique_ptr<wmrlab::RunManager> runs;
  std::unique_ptr<wmrlab::ResearchStore> research;
  std::unique_ptr<wmrlab::BatchManager> batches;
  std::unique_ptr<wmrlab::TuningManager> tunings;
  std::shared_ptr<const wmrlab::Router> router;
  wmrlab::HttpServerOptions limits;

  Server() {
    std::string pattern = (std::filesystem::temp_directory_path() / "wmrlab-fuzz-XXXXXX").string();
    if (!mkdtemp(pattern.data())) std::abort();
    directory = pattern;
    store = std::make_unique<wmrlab::Store>((directory / "wmrlab.db").string());
    writer = std::make_unique<wmrlab::StoreWriter>(*store);
    runs = std::make_unique<wmrlab::RunManager>(*store, *writer, wmrlab::RunManagerOptions{1});
    research = std::make_unique<wmrlab::ResearchStore>(*store);
    auto presets = std::make_shared<const wmrlab::PresetLibrary>(wmrlab::FindPresetsDirectory());
    batches = std::make_unique<wmrlab::BatchManager>(*research, *runs, wmrlab::MakePresetLoader(presets, research.get()));
    tunings = std::make_unique<wmrlab::TuningManager>(*research, *runs, wmrlab::MakePresetLoader(presets, research.get()));
    auto context = std::make_shared<wmrlab::ApiContext>();
    context->store = store.get();
    context->writer = writer.get();
    context->catalog = [] { return wmrlab::BuiltInCatalog(); };
    context->version = wmrlab::CodeVersion();
    context->runs = runs.get();
    context->presets = presets;
    context->research = research.get();
    context->batches = batches.get();
    context->tunings = tunings.get();
    router = std::make_shared<const wmrlab::Router>(wmrlab::ApiRoutes(context), wmrlab::ApiWebSocketRoutes(context),
                                                    wmrlab::RouterOptions{});
    std::atexit([] { std::filesystem::remove_all(Instance().directory); });
  }

  static Server& Instance() {
    static Server* server = new Server();  // never destroyed: the workers may still run at exit
    return *server;
  }

  // Stops what a 201 started, through the API itself.
  void StopStarted(const std::string& path, const wmrlab::Response& response) {
    if (response.result() != beast::http::status::created) return;
    const json body = json::parse(response.body(), nullptr, false);
    if (!body.is_object() || !body.contains("id") || !body["id"].is_number_integer()) return;
    const std::string id = std::to_string(body["id"].get<std::int64_t>());
    std::string stop;
    if (path.rfind("/api/batches", 0) == 0) stop = "/api/batches/" + id + "/cancel";
    else if (path.rfind("/api/tunings", 0) == 0) stop = "/api/tunings/" + id + "/cancel";
    else stop = "/api/runs/" + id + "/stop";
    wmrlab::Request request{beast::http::verb::post, stop, 11};
    request.set(beast::http::field::host, "127.0.0.1");
    request.set(beast::http::field::content_type, "application/json");
    request.prepare_payload();
    (void)router->Handle(request);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Server& server = Server::Instance();
  beast::http::request_parser<beast::http::string_body> parser;
  parser.header_limit(static_cast<std::uint32_t>(server.limits.header_limit));
  parser.body_limit(server.limits.body_limit);
  parser.eager(true);
  beast::error_code ec;
  std::size_t offset = 0;
  while (offset < size && !parser.is_done()) {
    const std::size_t used = parser.put(boost::asio::buffer(data + offset, size - offset), ec);
    if (ec == beast::http::error::need_more) {
      ec = {};
      break;
    }
    if (ec) return 0;  // the session answers 400/413/431 without the router
    if (used == 0) break;
    offset += used;
  }
  if (!parser.is_done()) {
    if (!parser.got_some()) return 0;  // put_eof asserts that some bytes came first
    parser.put_eof(ec);
    if (ec || !parser.is_done()) return 0;
  }
  wmrlab::Request request = parser.release();
  if (beast::websocket::is_upgrade(request)) {
    (void)server.router->Upgrade(request);
    return 0;
  }
  const wmrlab::Response response = server.router->Handle(request);
  if (request.method() == beast::http::verb::post)
    server.StopStarted(std::string(request.target()), response);
  return 0;
}
