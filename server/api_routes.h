#pragma once
// The wmrlab HTTP API: the route table and its handlers. Each handler is a plain function of
// (context, request) -> response; the table binds them to methods and paths in one place.
//
//   GET    /api/health                 {"status": "ok", "version": ..., "store": {...}}
//   GET    /api/catalog                plants, references, disturbances, controllers with schemas
//   GET    /api/runs                   ?limit=50&offset=0&status=a,b&controller=&preset=&name=
//   GET    /api/runs/{id}              one run with scenario, channels, metrics
//   GET    /api/runs/{id}/series       ?channels=x,y&max_points=2000&from=0&to=10
//   GET    /api/runs/{id}/events       ?kind=&limit=1000&offset=0
//   DELETE /api/runs/{id}              with its samples, metrics and events (409 while active)
//
// Query parameters are checked strictly: an unknown one is a 400 naming it (a typo such as
// ?limt=5 is reported, not silently ignored).

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/router.h"
#include "server/store.h"
#include "server/store_writer.h"

namespace wmrlab {

struct ApiContext {
  Store* store = nullptr;                      // required by the runs routes
  const StoreWriter* writer = nullptr;         // optional: its counters appear in /api/health
  std::function<nlohmann::json()> catalog;     // the catalog document (see catalog_json.h)
  std::string version;                         // reported by /api/health
};

inline constexpr int kMaxRunsPageSize = 500;
inline constexpr std::size_t kMaxSeriesPoints = 1000000;

Response HandleHealth(const ApiContext& context, const RouteRequest& request);
Response HandleCatalog(const ApiContext& context, const RouteRequest& request);
Response HandleListRuns(const ApiContext& context, const RouteRequest& request);
Response HandleGetRun(const ApiContext& context, const RouteRequest& request);
Response HandleGetSeries(const ApiContext& context, const RouteRequest& request);
Response HandleListEvents(const ApiContext& context, const RouteRequest& request);
Response HandleDeleteRun(const ApiContext& context, const RouteRequest& request);

// The route table. The context must outlive the routes (shared ownership keeps it so).
std::vector<Route> ApiRoutes(std::shared_ptr<const ApiContext> context);

// A run as the API shows it; `detail` adds scenario, channels, metrics and event_count.
nlohmann::json RunToJson(const RunRecord& run, bool detail);

}  // namespace wmrlab
