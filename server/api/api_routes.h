#pragma once
// The wmrlab HTTP API: the route table and its handlers. Each handler is a plain function of
// (context, request) -> response; the table binds them to methods and paths in one place.
//
//   GET    /api/health                 {"status": "ok", "version": ..., "store": {...}}
//   GET    /api/catalog                plants, references, disturbances, controllers with schemas
//   GET    /api/runs                   ?limit=50&offset=0&status=a,b&controller=&preset=&name=
//   GET    /api/runs/{id}              one run with scenario, channels, metrics; ?wait=S: once it ended or after S s
//   GET    /api/runs/{id}/series       ?channels=x,y&max_points=2000&from=0&to=10
//   GET    /api/runs/{id}/events       ?kind=&limit=1000&offset=0
//   PATCH  /api/runs/{id}              {"name", "tags", "note"} (any of them)
//   DELETE /api/runs/{id}              with its samples, metrics and events (409 while active)
//   POST   /api/runs                   a scenario, or {"preset": name, "overrides": {"/ptr": v}} -> 201
//   POST   /api/runs/{id}/stop         202
//   PATCH  /api/runs/{id}/params       {"params": {...}} live tuning -> 200 {"accepted": true}
//   GET    /api/runs/{id}/series?format=csv
//   GET    /api/presets, /api/presets/{name}
//   GET    /api/compare?ids=1,2        (or batch=, tuning=, a filter) differences, parameters, metric table
//   ... and the research loop: bands, golden, check, rerun, manifest, promote, export, batches,
//   tunings (docs/research-api.md)
//   GET    /api/openapi.json           this table, as OpenAPI 3.1 (server/api/openapi_document.h)
//   WS     /ws/runs/{id}?rate=30       live frames (see server/api/run_viewer.cc)
//   WS     /ws/runs/{id}/control       an external controller's link (server/api/controller_socket.cc)
//
// Query parameters are checked strictly, by the router from the table's query lists: an unknown
// one is a 400 naming it (a typo such as ?limt=5 is reported, not silently ignored).

#include <chrono>
#include <functional>
#include <string_view>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/api/end_waiters.h"
#include "server/common/json_response.h"
#include "server/live/run_manager.h"
#include "server/scenarios/presets.h"
#include "server/storage/store.h"
#include "server/storage/store_writer.h"
#include "server/transport/router.h"

namespace wmrlab {

class ResearchStore;
class RequestPool;
class BatchManager;
class TuningManager;
class SlurmBatches;
class StudyManager;
struct OperationDeclaration;

struct ApiContext {
  Store* store = nullptr;                      // required by the runs routes
  const StoreWriter* writer = nullptr;         // optional: its counters appear in /api/health
  std::function<nlohmann::json()> catalog;     // the catalog document (see catalog_json.h)
  std::string version;                         // reported by /api/health
  RunManager* runs = nullptr;                  // required by POST /api/runs, stop, params, /ws/runs
  std::shared_ptr<const PresetLibrary> presets;  // required by /api/presets and {"preset": ...}
  ResearchStore* research = nullptr;             // golden runs, batches, tunings, promoted presets
  BatchManager* batches = nullptr;               // required by POST /api/batches
  TuningManager* tunings = nullptr;              // required by POST /api/tunings
  SlurmBatches* slurm_batches = nullptr;         // POST /api/batches with "executor": "slurm"
  StudyManager* studies = nullptr;               // /api/studies (server/api/study_handlers.cc)
  // /ws/runs/{id}: live viewers of one run beyond this are refused (503 too_many_viewers), and
  // a viewer connection with no message either way for this long is closed.
  std::size_t max_viewers_per_run = 16;
  std::chrono::seconds viewer_idle_timeout{300};
  // Optional: stored runs are sent to their viewers from these threads, not an I/O thread.
  RequestPool* history_pool = nullptr;
  // The parked ?wait= requests (server/api/end_waiters.h); ApiRoutes connects it to the managers.
  std::shared_ptr<EndWaiters> end_waiters = std::make_shared<EndWaiters>();
};

inline constexpr int kMaxRunsPageSize = 500;
inline constexpr std::size_t kMaxSeriesPoints = 1000000;
inline constexpr int kRunEventsInline = 1000;  // events GET /api/runs/{id} includes

Response HandleHealth(const ApiContext& context, const RouteRequest& request);
Response HandleCatalog(const ApiContext& context, const RouteRequest& request);
Response HandleListRuns(const ApiContext& context, const RouteRequest& request);
Response HandleGetRun(const ApiContext& context, const RouteRequest& request);
Response HandleGetSeries(const ApiContext& context, const RouteRequest& request);
Response HandleListEvents(const ApiContext& context, const RouteRequest& request);
Response HandleDeleteRun(const ApiContext& context, const RouteRequest& request);
Response HandlePatchRun(const ApiContext& context, const RouteRequest& request);
Response HandleCreateRun(const ApiContext& context, const RouteRequest& request);
Response HandleStopRun(const ApiContext& context, const RouteRequest& request);
Response HandleChangeParams(const ApiContext& context, const RouteRequest& request);
Response HandleListPresets(const ApiContext& context, const RouteRequest& request);
Response HandleGetPreset(const ApiContext& context, const RouteRequest& request);
Response HandleCompare(const ApiContext& context, const RouteRequest& request);
// The research loop (server/api/compare_handlers.cc, rerun_handlers.cc, campaign_handlers.cc;
// docs/research-api.md).
Response HandleCompareBands(const ApiContext& context, const RouteRequest& request);
Response HandleCompareSeries(const ApiContext& context, const RouteRequest& request);  // compare at scale (issue 12)
Response HandleListGolden(const ApiContext& context, const RouteRequest& request);
Response HandleGetGolden(const ApiContext& context, const RouteRequest& request);
Response HandleSetGolden(const ApiContext& context, const RouteRequest& request);
Response HandleClearGolden(const ApiContext& context, const RouteRequest& request);
Response HandleCheckRun(const ApiContext& context, const RouteRequest& request);
Response HandleRerun(const ApiContext& context, const RouteRequest& request);
Response HandleManifest(const ApiContext& context, const RouteRequest& request);
Response HandlePromote(const ApiContext& context, const RouteRequest& request);
Response HandleExportRun(const ApiContext& context, const RouteRequest& request);
Response HandleCreateBatch(const ApiContext& context, const RouteRequest& request);
Response HandleListBatches(const ApiContext& context, const RouteRequest& request);
Response HandleGetBatch(const ApiContext& context, const RouteRequest& request);
Response HandleCancelBatch(const ApiContext& context, const RouteRequest& request);
Response HandleCreateTuning(const ApiContext& context, const RouteRequest& request);
Response HandleListTunings(const ApiContext& context, const RouteRequest& request);
Response HandleGetTuning(const ApiContext& context, const RouteRequest& request);
Response HandleCancelTuning(const ApiContext& context, const RouteRequest& request);
Response HandleApplyTuning(const ApiContext& context, const RouteRequest& request);
// Studies (server/api/study_handlers.cc; docs/studies.md).
Response HandleCreateStudy(const ApiContext& context, const RouteRequest& request);
Response HandleListStudies(const ApiContext& context, const RouteRequest& request);
Response HandleGetStudy(const ApiContext& context, const RouteRequest& request);
Response HandleCancelStudy(const ApiContext& context, const RouteRequest& request);
Response HandleStudyFile(const ApiContext& context, const RouteRequest& request);

// The OpenAPI 3.1 document of ApiRoutes and ApiWebSocketRoutes, and the declarations it is
// built from (server/api/openapi_document.h): one per route of ApiRoutes, then /ws/runs/{id}.
nlohmann::json OpenApiDocument(const std::string& version);
std::vector<OperationDeclaration> ApiOperations();

// The WebSocket endpoints: /ws/runs/{id} (live viewers) and /ws/runs/{id}/control (an external
// controller: ControllerWebSocketRoute).
std::vector<WebSocketRoute> ApiWebSocketRoutes(std::shared_ptr<const ApiContext> context);
WebSocketRoute ControllerWebSocketRoute(std::shared_ptr<const ApiContext> context);

// Submits a run (RunManager::Submit prepares it once) and answers 201 {"id", "status"} plus
// `extra`, 400 invalid_scenario with every issue, or 429 too_many_queued.
Response SubmitRunResponse(RunManager& runs, const nlohmann::json& scenario, RunManager::SubmitOptions options,
                           const nlohmann::json& extra = nlohmann::json::object());

// The route table. The context must outlive the routes (shared ownership keeps it so).
std::vector<Route> ApiRoutes(std::shared_ptr<const ApiContext> context);

// A run as the API shows it; `detail` adds scenario, channels, metrics and event_count.
nlohmann::json RunToJson(const RunRecord& run, bool detail);

}  // namespace wmrlab
