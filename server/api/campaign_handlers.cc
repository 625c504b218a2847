// The research loop's campaign handlers (docs/research-api.md): batches of runs over declared
// parameters and seeds, and automatic tunings of gains. Declared in server/api/api_routes.h,
// bound in its route table.

#include <algorithm>
#include <cmath>
#include <limits>

#include "controllers/assembly/simulation_builder.h"
#include "server/api/api_routes.h"
#include "server/api/queue_refusal.h"
#include "server/api/request_parts.h"
#include "server/api/series_stream.h"
#include "server/api/writable_store.h"
#include "server/common/json_response.h"
#include "server/research/batch_manager.h"
#include "server/research/compare.h"
#include "server/research/golden_check.h"
#include "server/research/slurm_batches.h"
#include "server/research/tuning_manager.h"
#include "server/scenarios/json_file.h"
#include "server/storage/research_store.h"

namespace wmrlab {

using json = nlohmann::json;

// --- batches ---------------------------------------------------------------------------------

// "executor": "slurm": the shards go to Slurm, the server merges them as they end.
static Response CreateSlurmBatch(const ApiContext& context, const json& body) {
  if (!context.slurm_batches)
    throw ApiError(http::status::service_unavailable, "no_slurm", "this server submits no batches to Slurm", "executor");
  try {
    const auto started = context.slurm_batches->Start(body);
    return JsonResponse(http::status::created, {{"id", started.id}, {"status", "running"}, {"total", started.total},
                                                {"executor", "slurm"}, {"array_job", started.array_job},
                                                {"shards", started.shards}});
  } catch (const ValidationError& e) {
    return ValidationErrorResponse(e.issues());
  } catch (const std::runtime_error& e) {
    throw ApiError(http::status::service_unavailable, "slurm_unavailable", e.what(), "executor",
                   "is Slurm reachable from the server (sbatch, SLURM_CONF)?");
  }
}

Response HandleCreateBatch(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  if (!context.batches) throw ApiError(http::status::service_unavailable, "no_batches", "this server runs no batches");
  const json body = RequireObjectBody(request);
  if (SlurmBatches::Wants(body)) return CreateSlurmBatch(context, body);
  try {
    const auto started = context.batches->Start(body);
    return JsonResponse(http::status::created, {{"id", started.id}, {"status", "running"}, {"total", started.total}});
  } catch (const ValidationError& e) {
    return ValidationErrorResponse(e.issues());
  } catch (const QueueFullError& e) {
    return TooManyQueuedResponse(e);
  }
}

Response HandleListBatches(const ApiContext& context, const RouteRequest& request) {
  const int limit = QueryInteger(request, "limit", 50, 1, 500);
  const int offset = QueryInteger(request, "offset", 0, 0, std::numeric_limits<int>::max());
  ResearchStore& research = RequireResearch(context);
  json list = json::array();
  for (const auto& summary : research.ListBatches(limit, offset))
    if (auto batch = research.GetBatch(summary.id)) list.push_back(BatchJson(*batch, false));
  return JsonResponse(http::status::ok, {{"batches", std::move(list)}, {"limit", limit}, {"offset", offset}});
}

Response HandleGetBatch(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = ParseRunId(request.Param("id"));
  const std::string members = request.Query("members").value_or("1");
  if (members != "0" && members != "1")
    throw ApiError(http::status::bad_request, "invalid_parameter", "members must be 0 or 1, got " + Quoted(members), "members");
  const bool with_members = members == "1";
  return AnswerWhenEnded(
      context, request, EndKind::kBatch, id, [&context, id] { return !context.batches || !context.batches->IsActive(id); },
      [&context, id, with_members] {
        auto batch = RequireResearch(context).GetBatch(id);
        if (!batch) throw ApiError(http::status::not_found, "batch_not_found", "no batch " + std::to_string(id), "id");
        return JsonResponse(http::status::ok, BatchJson(*batch, with_members));
      });
}

Response HandleCancelBatch(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = ParseRunId(request.Param("id"));
  if (context.batches && context.batches->Cancel(id))
    return JsonResponse(http::status::accepted, {{"id", id}, {"status", "cancelling"}});
  if (context.slurm_batches && context.slurm_batches->Cancel(id))
    return JsonResponse(http::status::accepted, {{"id", id}, {"status", "cancelled"}});
  if (!RequireResearch(context).GetBatch(id, false))
    throw ApiError(http::status::not_found, "batch_not_found", "no batch " + std::to_string(id), "id");
  throw ApiError(http::status::conflict, "batch_not_active", "batch " + std::to_string(id) + " has already ended", "id");
}

// --- tunings ---------------------------------------------------------------------------------

Response HandleCreateTuning(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  if (!context.tunings) throw ApiError(http::status::service_unavailable, "no_tunings", "this server runs no tunings");
  const json body = RequireObjectBody(request);
  try {
    const std::int64_t id = context.tunings->Start(body);
    return JsonResponse(http::status::created, {{"id", id}, {"status", "running"}});
  } catch (const ValidationError& e) {
    return ValidationErrorResponse(e.issues());
  } catch (const QueueFullError& e) {
    return TooManyQueuedResponse(e);
  }
}

Response HandleListTunings(const ApiContext& context, const RouteRequest& request) {
  const int limit = QueryInteger(request, "limit", 50, 1, 500);
  const int offset = QueryInteger(request, "offset", 0, 0, std::numeric_limits<int>::max());
  json list = json::array();
  for (const auto& tuning : RequireResearch(context).ListTunings(limit, offset)) list.push_back(TuningJson(tuning, false));
  return JsonResponse(http::status::ok, {{"tunings", std::move(list)}, {"limit", limit}, {"offset", offset}});
}

Response HandleGetTuning(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = ParseRunId(request.Param("id"));
  return AnswerWhenEnded(
      context, request, EndKind::kTuning, id, [&context, id] { return !context.tunings || !context.tunings->IsActive(id); },
      [&context, id] {
        auto tuning = RequireResearch(context).GetTuning(id);
        if (!tuning) throw ApiError(http::status::not_found, "tuning_not_found", "no tuning " + std::to_string(id), "id");
        return JsonResponse(http::status::ok, TuningJson(*tuning, true));
      });
}

Response HandleCancelTuning(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = ParseRunId(request.Param("id"));
  if (context.tunings && context.tunings->Cancel(id))
    return JsonResponse(http::status::accepted, {{"id", id}, {"status", "cancelling"}});
  if (!RequireResearch(context).GetTuning(id))
    throw ApiError(http::status::not_found, "tuning_not_found", "no tuning " + std::to_string(id), "id");
  throw ApiError(http::status::conflict, "tuning_not_active", "tuning " + std::to_string(id) + " has already ended", "id");
}

Response HandleApplyTuning(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  const std::int64_t id = ParseRunId(request.Param("id"));
  if (!context.tunings) throw ApiError(http::status::service_unavailable, "no_tunings", "this server runs no tunings");
  auto tuning = RequireResearch(context).GetTuning(id);
  if (!tuning) throw ApiError(http::status::not_found, "tuning_not_found", "no tuning " + std::to_string(id), "id");
  auto scenario = context.tunings->BestScenario(id);
  if (!scenario)
    throw ApiError(http::status::conflict, "no_trials", "tuning " + std::to_string(id) + " has no finished trial yet", "id");
  RunManager::SubmitOptions options;
  if (tuning->spec.contains("preset") && tuning->spec["preset"].is_string()) options.preset = tuning->spec["preset"].get<std::string>();
  return SubmitRunResponse(RequireRuns(context), *scenario, std::move(options), {{"tuning", id}});
}

}  // namespace wmrlab
