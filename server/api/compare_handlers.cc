// The research loop's handlers that read stored runs side by side (docs/research-api.md):
// compare, Monte Carlo bands, golden runs and checks against a baseline. Declared in
// server/api/api_routes.h, bound in its route table; reruns, promote and exports are in
// server/api/rerun_handlers.cc, batches and tunings in server/api/campaign_handlers.cc.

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
#include "server/research/tuning_manager.h"
#include "server/scenarios/json_file.h"
#include "server/storage/research_store.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

constexpr std::size_t kMaxCompareRuns = 500;

// The runs a compare or bands request names (?ids=, ?batch=, ?tuning= or a filter), one page of
// at most kMaxCompareRuns: a batch may have kMaxBatchMembers (server/research/batch_plan.h) members, and
// one response holds every run's record, so larger selections are paged with offset and limit.
struct RunSelection {
  std::vector<std::int64_t> ids;  // this page, oldest first
  std::string field;              // the query parameter that named the runs
  std::int64_t offset = 0, limit = 0, total = 0;
  json Page() const { return {{"offset", offset}, {"limit", limit}, {"total", total}, {"returned", ids.size()}}; }
};

RunSelection SelectRuns(const ApiContext& context, const RouteRequest& request) {
  const bool by_ids = request.Query("ids").has_value();
  const bool by_batch = request.Query("batch").has_value();
  const bool by_tuning = request.Query("tuning").has_value();
  const bool by_filter = request.Query("preset") || request.Query("status") || request.Query("controller") ||
                         request.Query("name");
  const int ways = int{by_ids} + int{by_batch} + int{by_tuning} + int{by_filter};
  if (ways != 1)
    throw ApiError(http::status::bad_request, ways == 0 ? "missing_parameter" : "invalid_parameter",
                   "name the runs by exactly one of ids, batch, tuning or a filter (preset, status, controller, name)",
                   "ids", "e.g. ?ids=1,2,3 or ?batch=7");
  RunSelection selection;
  selection.field = by_ids ? "ids" : by_batch ? "batch" : by_tuning ? "tuning" : "";
  for (const char* filter : {"preset", "status", "controller", "name"})
    if (selection.field.empty() && request.Query(filter)) selection.field = filter;
  if (by_ids) {
    for (const char* paging : {"offset", "limit"})
      if (request.Query(paging))
        throw ApiError(http::status::bad_request, "invalid_parameter",
                       std::string(paging) + " pages a batch, tuning or filter selection, not an explicit ids list", paging);
    const std::vector<std::string> items = SplitList(*request.Query("ids"), "ids");
    if (items.size() > kMaxCompareRuns)
      throw ApiError(http::status::bad_request, "too_many_runs",
                     "ids lists " + std::to_string(items.size()) + " runs; at most " + std::to_string(kMaxCompareRuns) +
                         " can be compared in one request",
                     "ids", "compare a batch with ?batch=ID&offset=N&limit=" + std::to_string(kMaxCompareRuns));
    for (const std::string& item : items) {
      try {
        selection.ids.push_back(PositiveId(item, "ids"));
      } catch (const ApiError&) {
        throw ApiError(http::status::bad_request, "invalid_parameter",
                       "ids must be run ids separated by commas, got " + Quoted(*request.Query("ids")), "ids",
                       "e.g. ?ids=1,2");
      }
    }
    selection.limit = selection.total = static_cast<std::int64_t>(selection.ids.size());
  } else {
    const int max = static_cast<int>(kMaxCompareRuns);
    selection.limit = QueryInteger(request, "limit", by_filter ? 50 : max, 1, max);
    selection.offset = QueryInteger(request, "offset", 0, 0, std::numeric_limits<int>::max());
    std::vector<std::int64_t> all;  // batch and tuning: at most kMaxBatchMembers ids, small
    if (by_batch) {
      const std::int64_t batch_id = PositiveId(*request.Query("batch"), "batch");
      auto batch = RequireResearch(context).GetBatch(batch_id, false);
      if (!batch) throw ApiError(http::status::not_found, "batch_not_found", "no batch " + std::to_string(batch_id), "batch");
      for (const auto& member : batch->members)
        if (member.run_id) all.push_back(*member.run_id);
    } else if (by_tuning) {
      const std::int64_t tuning_id = PositiveId(*request.Query("tuning"), "tuning");
      auto tuning = RequireResearch(context).GetTuning(tuning_id);
      if (!tuning)
        throw ApiError(http::status::not_found, "tuning_not_found", "no tuning " + std::to_string(tuning_id), "tuning");
      for (const auto& trial : tuning->trials) all.insert(all.end(), trial.run_ids.begin(), trial.run_ids.end());
    } else {
      RunQuery query;
      query.limit = static_cast<int>(selection.limit);
      query.offset = static_cast<int>(selection.offset);
      if (auto status = request.Query("status")) query.statuses = SplitList(*status, "status");
      query.controller = request.Query("controller");
      query.preset = request.Query("preset");
      query.name_contains = request.Query("name");
      const RunPage page = RequireStore(context).ListRuns(query);
      for (const auto& run : page.runs) selection.ids.push_back(run.id);
      std::reverse(selection.ids.begin(), selection.ids.end());  // oldest first, like ids= lists usually are
      selection.total = page.total;
    }
    if (by_batch || by_tuning) {
      selection.total = static_cast<std::int64_t>(all.size());
      const auto from = std::min<std::size_t>(all.size(), static_cast<std::size_t>(selection.offset));
      const auto to = std::min<std::size_t>(all.size(), from + static_cast<std::size_t>(selection.limit));
      selection.ids.assign(all.begin() + static_cast<std::ptrdiff_t>(from), all.begin() + static_cast<std::ptrdiff_t>(to));
    }
  }
  if (selection.ids.empty())
    throw ApiError(http::status::bad_request, "no_runs",
                   selection.total > 0 ? "offset " + std::to_string(selection.offset) + " is past the selection's " +
                                             std::to_string(selection.total) + " runs"
                                       : std::string("the selection names no runs"),
                   selection.total > 0 ? "offset" : selection.field);
  return selection;
}

// A run of the selection; a missing one is the fault of the parameter that named it.
RunRecord RequireSelectedRun(Store& store, std::int64_t id, const RunSelection& selection) {
  auto run = store.GetRun(id);
  if (!run)
    throw ApiError(http::status::not_found, "run_not_found", "no run " + std::to_string(id) + " (named by " +
                   selection.field + ")", selection.field);
  return std::move(*run);
}

}  // namespace

Response HandleCompare(const ApiContext& context, const RouteRequest& request) {
  const std::string format = request.Query("format").value_or("json");
  if (format != "json" && format != "csv" && format != "latex")
    throw ApiError(http::status::bad_request, "invalid_parameter", "format must be json, csv or latex, got " + Quoted(format),
                   "format");
  Store& store = RequireStore(context);
  const RunSelection selection = SelectRuns(context, request);
  std::vector<RunRecord> runs;
  for (std::int64_t id : selection.ids) runs.push_back(RequireSelectedRun(store, id, selection));
  std::vector<std::string> metrics;
  if (auto list = request.Query("metrics")) metrics = SplitList(*list, "metrics");
  json comparison = CompareRuns(runs, metrics);
  // The metrics in each run (the two-run view reads them there) and the golden baseline.
  std::optional<std::string> common_preset = runs.front().preset;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    comparison["runs"][i]["metrics"] = runs[i].metrics;
    if (runs[i].preset != common_preset) common_preset.reset();
  }
  comparison["baseline"] = nullptr;
  if (common_preset && context.research)
    if (auto golden = context.research->Golden(*common_preset)) {
      comparison["baseline"] = {{"preset", golden->preset}, {"run_id", golden->run_id}};
      for (json& run : comparison["runs"]) run["golden"] = run["id"] == golden->run_id;
    }
  comparison["page"] = selection.Page();
  if (format == "csv") return TextResponse(ComparisonCsv(comparison), "text/csv; charset=utf-8", "comparison.csv");
  if (format == "latex") return TextResponse(ComparisonLatex(comparison), "application/x-tex; charset=utf-8", "comparison.tex");
  return JsonResponse(http::status::ok, comparison);
}

Response HandleCompareBands(const ApiContext& context, const RouteRequest& request) {
  const auto channel = request.Query("channel");
  if (!channel) throw ApiError(http::status::bad_request, "missing_parameter", "channel is required", "channel", "e.g. x_e");
  const int points = QueryInteger(request, "points", 200, 2, 5000);
  Store& store = RequireStore(context);
  std::vector<Series> series;
  const RunSelection selection = SelectRuns(context, request);
  for (std::int64_t id : selection.ids) {
    SeriesQuery query;
    query.channels = {*channel};
    try {
      auto one = store.GetSeries(id, query);
      if (!one)
        throw ApiError(http::status::not_found, "run_not_found", "no run " + std::to_string(id) + " (named by " +
                       selection.field + ")", selection.field);
      series.push_back(std::move(*one));
    } catch (const UnknownChannelError&) {
      throw ApiError(http::status::bad_request, "unknown_channel",
                     "run " + std::to_string(id) + " has no channel " + Quoted(*channel), "channel");
    }
  }
  json bands = ChannelBands(series, *channel, points);
  bands["page"] = selection.Page();
  return JsonResponse(http::status::ok, bands);
}

// The samples of many runs in one answer (the dashboard's compare view of 100 runs asked one
// GET /api/runs/{id}/series per run: under load the requests, not the reads, were the cost).
// Bounded before anything is read: one compare page of runs, at most kMaxCompareSeriesChannels
// channels, max_points 2..5000, and runs x channels x max_points at most
// kMaxCompareSeriesValues. A run that lacks a channel answers the others and names it.
Response HandleCompareSeries(const ApiContext& context, const RouteRequest& request) {
  constexpr std::size_t kMaxCompareSeriesChannels = 32;
  constexpr std::size_t kMaxCompareSeriesValues = 2000000;  // ~16 MB of doubles, ~40 MB of text
  const auto list = request.Query("channels");
  if (!list) throw ApiError(http::status::bad_request, "missing_parameter", "channels is required", "channels", "e.g. t,x,y");
  // t is always answered first (as GET /api/runs/{id}/series does), asked or not.
  std::vector<std::string> channels = SplitList(*list, "channels");
  std::erase(channels, std::string("t"));
  if (channels.empty() || channels.size() > kMaxCompareSeriesChannels)
    throw ApiError(http::status::bad_request, "invalid_parameter",
                   "channels lists " + std::to_string(channels.size()) + " channels besides t; 1 to " +
                       std::to_string(kMaxCompareSeriesChannels) + " may be asked",
                   "channels", "t is always answered first; name the others, e.g. t,x,y");
  const int max_points = QueryInteger(request, "max_points", 500, 2, 5000);
  const RunSelection selection = SelectRuns(context, request);
  const std::size_t bound = selection.ids.size() * (channels.size() + 1) * static_cast<std::size_t>(max_points);
  if (bound > kMaxCompareSeriesValues)
    throw ApiError(http::status::bad_request, "too_many_values",
                   std::to_string(selection.ids.size()) + " runs x " + std::to_string(channels.size() + 1) +
                       " columns x max_points " + std::to_string(max_points) + " = " + std::to_string(bound) +
                       " values; at most " + std::to_string(kMaxCompareSeriesValues) + " in one answer",
                   "max_points", "ask fewer points, channels or runs (limit pages a batch)");
  Store& store = RequireStore(context);
  json runs = json::array();
  for (std::int64_t id : selection.ids) {
    SeriesQuery query;
    query.channels = channels;
    query.max_points = static_cast<std::size_t>(max_points);
    json missing = json::array();
    std::optional<Series> series;
    try {
      series = store.GetSeries(id, query);
    } catch (const UnknownChannelError& e) {
      // Read again with the channels this run has; the others are named in `missing`.
      std::vector<std::string> present;
      for (const std::string& name : channels) {
        if (std::find(e.available().begin(), e.available().end(), name) != e.available().end())
          present.push_back(name);
        else
          missing.push_back(name);
      }
      query.channels = present;
      if (!present.empty()) series = store.GetSeries(id, query);
    }
    if (!series && missing.size() < channels.size())
      throw ApiError(http::status::not_found, "run_not_found",
                     "no run " + std::to_string(id) + " (named by " + selection.field + ")", selection.field);
    json values = json::object();
    if (series)
      for (std::size_t c = 0; c < series->channels.size(); ++c) values[series->channels[c]] = series->columns[c];
    runs.push_back({{"id", id}, {"values", std::move(values)}, {"missing", std::move(missing)},
                    {"total_samples", series ? series->total_samples : 0}, {"downsampled", series && series->downsampled}});
  }
  return JsonResponse(http::status::ok, {{"max_points", max_points}, {"runs", std::move(runs)}, {"page", selection.Page()}});
}

Response HandleListGolden(const ApiContext& context, const RouteRequest& /*request*/) {
  json list = json::array();
  for (const auto& golden : RequireResearch(context).ListGolden())
    list.push_back({{"preset", golden.preset}, {"run_id", golden.run_id}, {"set_at_ms", golden.set_at_ms}});
  return JsonResponse(http::status::ok, {{"golden", std::move(list)}});
}

namespace {

// A name no preset can have is the request's fault (400), for GET, PUT and DELETE alike; a valid
// name without a golden run is 404.
std::string GoldenPresetName(const RouteRequest& request) {
  std::string preset = request.Param("name");
  if (!IsValidPresetName(preset))
    throw ApiError(http::status::bad_request, "invalid_parameter", "invalid preset name " + Quoted(preset), "name",
                   "preset names are letters, digits, '-', '_' and '.', not starting with '.' (GET /api/presets lists them)");
  return preset;
}

}  // namespace

Response HandleGetGolden(const ApiContext& context, const RouteRequest& request) {
  const std::string preset = GoldenPresetName(request);
  auto golden = RequireResearch(context).Golden(preset);
  if (!golden)
    throw ApiError(http::status::not_found, "golden_not_found", "preset " + Quoted(preset) + " has no golden run", "name",
                   "PUT /api/presets/{name}/golden {\"run_id\": id} sets one");
  return JsonResponse(http::status::ok, {{"preset", golden->preset}, {"run_id", golden->run_id}, {"set_at_ms", golden->set_at_ms}});
}

Response HandleSetGolden(const ApiContext& context, const RouteRequest& request) {
  RequireWritableStore(context);
  const std::string preset = GoldenPresetName(request);
  const json body = RequireObjectBody(request);
  for (const auto& [key, value] : body.items())
    if (key != "run_id")
      throw ApiError(http::status::bad_request, "unknown_field", "unknown field " + Quoted(key), "/" + PointerToken(key),
                     "the body is {\"run_id\": id}");
  if (!body.contains("run_id") || !body["run_id"].is_number_integer() || body["run_id"].get<std::int64_t>() < 1)
    throw ApiError(http::status::bad_request, "invalid_field",
                   "run_id must be a run id (integer >= 1), got " + (body.contains("run_id") ? SafeDump(body["run_id"]) : "nothing"),
                   "/run_id");
  const std::int64_t run_id = body["run_id"].get<std::int64_t>();
  const RunRecord run = RequireRun(RequireStore(context), run_id);
  if (run.status == "queued" || run.status == "running")
    throw ApiError(http::status::conflict, "run_active", "run " + std::to_string(run_id) + " has not ended", "/run_id",
                   "a baseline must be a finished run");
  RequireResearch(context).SetGolden(preset, run_id);
  return JsonResponse(http::status::ok, {{"preset", preset}, {"run_id", run_id}});
}

Response HandleClearGolden(const ApiContext& context, const RouteRequest& request) {
  const std::string preset = GoldenPresetName(request);
  if (!RequireResearch(context).ClearGolden(preset))
    throw ApiError(http::status::not_found, "golden_not_found", "preset " + Quoted(preset) + " has no golden run", "name");
  return JsonResponse(http::status::ok, {{"preset", preset}, {"run_id", nullptr}});
}

Response HandleCheckRun(const ApiContext& context, const RouteRequest& request) {
  const std::int64_t id = ParseRunId(request.Param("id"));
  const json body = OptionalObjectBody(request);
  ValidationIssues issues;
  const CheckSpec spec = ParseCheckSpec(body, issues);
  if (!issues.empty()) return ValidationErrorResponse(issues.issues());
  Store& store = RequireStore(context);
  const RunRecord run = RequireRun(store, id);
  std::int64_t baseline_id = 0;
  if (spec.baseline) {
    baseline_id = *spec.baseline;
  } else {
    if (!run.preset)
      throw ApiError(http::status::bad_request, "no_baseline", "run " + std::to_string(id) + " was not made from a preset",
                     "/baseline", "give {\"baseline\": run_id}");
    auto golden = RequireResearch(context).Golden(*run.preset);
    if (!golden)
      throw ApiError(http::status::not_found, "golden_not_found", "preset " + Quoted(*run.preset) + " has no golden run",
                     "/baseline", "PUT /api/presets/{name}/golden {\"run_id\": id}, or give {\"baseline\": run_id}");
    baseline_id = golden->run_id;
  }
  auto baseline = store.GetRun(baseline_id);
  if (!baseline)
    throw ApiError(http::status::not_found, "run_not_found", "no baseline run " + std::to_string(baseline_id), "/baseline");
  for (const RunRecord* record : {&run, static_cast<const RunRecord*>(&*baseline)})
    if (record->status == "queued" || record->status == "running")
      throw ApiError(http::status::conflict, "run_active", "run " + std::to_string(record->id) + " has not ended",
                     record == &run ? "id" : "/baseline",
                     "check a run once it has ended");
  SeriesQuery query;
  query.channels = CheckedChannels(spec, run, *baseline);
  const auto available = [&](const RunRecord& record) {
    SeriesQuery present;
    for (const std::string& name : query.channels)
      if (std::find(record.channels.begin(), record.channels.end(), name) != record.channels.end())
        present.channels.push_back(name);
    if (present.channels.empty()) present.channels = {"t"};
    return present;
  };
  auto run_series = store.GetSeries(run.id, available(run));
  auto baseline_series = store.GetSeries(baseline->id, available(*baseline));
  if (!run_series || !baseline_series) throw RunNotFoundError(!run_series ? run.id : baseline->id);
  return JsonResponse(http::status::ok, CheckRun(spec, run, *run_series, *baseline, *baseline_series));
}

}  // namespace wmrlab
