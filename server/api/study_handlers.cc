// The studies routes (docs/studies.md): a paper's claim run as batches with a verdict and a
// report. Declared in server/api/api_routes.h, bound in its route table; the work is
// server/research/study_manager.h's.
//   POST /api/studies {"name", "reduced": false, "executor": "local"}  -> 201 {"id", "status", "batch_ids", "total"}
//   GET  /api/studies                     every study file with its last results (full and reduced)
//   GET  /api/studies/{id}                status, progress, batch ids; the report once ended
//   POST /api/studies/{id}/cancel         cancels its batches
//   GET  /api/studies/{id}/files/{file}   report.md, report.tex, report.json or a figure's .svg

#include "server/api/api_routes.h"
#include "server/api/queue_refusal.h"
#include "server/api/request_parts.h"
#include "server/api/writable_store.h"
#include "server/common/json_response.h"
#include "server/research/study_manager.h"
#include "server/scenarios/json_file.h"

namespace wmrlab {

using json = nlohmann::json;

static StudyManager& RequireStudies(const ApiContext& context) {
  if (!context.studies) throw ApiError(http::status::service_unavailable, "no_studies", "this server runs no studies");
  return *context.studies;
}

Response HandleCreateStudy(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  StudyManager& studies = RequireStudies(context);
  const json body = RequireObjectBody(request);
  for (const auto& [key, value] : body.items())
    if (key != "name" && key != "reduced" && key != "executor")
      throw ApiError(http::status::bad_request, "invalid_body", Quoted(key) + " is not a field of a study request", "/" + PointerToken(key),
                     "fields: name, reduced, executor");
  // Read through find(): the optimiser cannot prove operator[] of a const object non-null.
  const auto name = body.find("name");
  if (name == body.end() || !name->is_string() || !IsStudyName(name->get<std::string>()))
    throw ApiError(http::status::bad_request, "invalid_body",
                   "name must be a study's name ([a-z0-9-]{1,64}), got " + (name == body.end() ? std::string("nothing") : RenderValue(*name)),
                   "/name", "GET /api/studies lists them");
  bool reduced = false;
  if (const auto flag = body.find("reduced"); flag != body.end()) {
    if (!flag->is_boolean())
      throw ApiError(http::status::bad_request, "invalid_body", "reduced must be true or false, got " + RenderValue(*flag), "/reduced");
    reduced = flag->get<bool>();
  }
  std::string executor = "local";
  if (const auto chosen = body.find("executor"); chosen != body.end()) {
    if (!chosen->is_string() || (chosen->get<std::string>() != "local" && chosen->get<std::string>() != "slurm"))
      throw ApiError(http::status::bad_request, "invalid_body", "executor must be local or slurm, got " + RenderValue(*chosen),
                     "/executor");
    executor = chosen->get<std::string>();
  }
  try {
    const auto started = studies.Start(name->get<std::string>(), reduced, executor);
    return JsonResponse(http::status::created,
                        {{"id", started.id}, {"status", "running"}, {"batch_ids", started.batch_ids}, {"total", started.total}});
  } catch (const InputError& e) {
    throw ApiError(http::status::not_found, "study_not_found", e.what(), "/name", "GET /api/studies lists them");
  } catch (const ValidationError& e) {
    return ValidationErrorResponse(e.issues(), "invalid_study");
  } catch (const QueueFullError& e) {
    return TooManyQueuedResponse(e);
  } catch (const StudiesBusyError& e) {
    throw ApiError(http::status::too_many_requests, "too_many_studies", e.what(), std::nullopt, "retry when one has ended");
  } catch (const std::invalid_argument& e) {
    throw ApiError(http::status::service_unavailable, "no_slurm", e.what(), "/executor");
  } catch (const ApiError&) {
    throw;
  } catch (const std::runtime_error& e) {
    // sbatch's refusal; any other failure (a store that cannot write) goes to the router's
    // handling of it.
    if (executor != "slurm") throw;
    throw ApiError(http::status::service_unavailable, "slurm_unavailable", e.what(), "/executor",
                   "is Slurm reachable from the server (sbatch, SLURM_CONF)?");
  }
}

Response HandleListStudies(const ApiContext& context, const RouteRequest& /*request*/) {
  return JsonResponse(http::status::ok, RequireStudies(context).Catalog());
}

Response HandleGetStudy(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = PositiveId(request.Param("id"), "id");
  auto study = RequireStudies(context).StudyJson(id);
  if (!study) throw ApiError(http::status::not_found, "study_not_found", "no study " + std::to_string(id), "id");
  return JsonResponse(http::status::ok, *study);
}

Response HandleCancelStudy(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = PositiveId(request.Param("id"), "id");
  if (!RequireStudies(context).Cancel(id))
    throw ApiError(http::status::conflict, "study_not_running", "study " + std::to_string(id) + " is not running", "id");
  return JsonResponse(http::status::accepted, {{"id", id}, {"status", "cancelling"}});
}

Response HandleStudyFile(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = PositiveId(request.Param("id"), "id");
  const std::string& file = request.Param("file");
  auto record = RequireStudies(context).Record(id);
  if (!record) throw ApiError(http::status::not_found, "study_not_found", "no study " + std::to_string(id), "id");
  auto found = record->files.find(file);
  if (found == record->files.end()) {
    std::string known;
    for (const auto& [name, text] : record->files) known += (known.empty() ? "" : ", ") + name;
    throw ApiError(http::status::not_found, "file_not_found", "study " + std::to_string(id) + " has no file " + Quoted(file),
                   "file", known.empty() ? "the study has not ended with a report" : "files: " + known);
  }
  const char* type = file.ends_with(".svg")    ? "image/svg+xml"
                     : file.ends_with(".tex")  ? "application/x-tex"
                     : file.ends_with(".json") ? "application/json"
                                               : "text/markdown; charset=utf-8";
  Response response = TextResponse(found->second, type);
  // A figure opened on its own is an SVG document: no script or external load may run in it.
  response.set("Content-Security-Policy", "default-src 'none'; style-src 'unsafe-inline'");
  return response;
}

}  // namespace wmrlab
