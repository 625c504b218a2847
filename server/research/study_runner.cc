#include "server/research/study_runner.h"

#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <thread>

#include "server/common/version.h"
#include "server/research/batch_manager.h"
#include "server/research/study_stats.h"
#include "server/scenarios/scenario_overrides.h"

namespace wmrlab {
namespace {

using json = nlohmann::json;

json JsonNumber(double value) { return std::isfinite(value) ? json(value) : json(nullptr); }

std::string GroupsAt(const Study& study) { return study.reduced && study.document.contains("reduced") &&
                                                  study.document["reduced"].contains("runs") ? "/reduced/runs/" : "/runs/"; }

}  // namespace

std::vector<std::int64_t> StartStudyBatches(const Study& study, const StudyExecutor& executor, const json& batch_extras) {
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < study.groups.size(); ++i) {
    json document = study.groups[i].batch;
    // study-<name>[-reduced]-<label>: only [A-Za-z0-9_.-], so that it also serves as a Slurm job
    // name and a work directory (slurm_executor.h puts the batch's name in both).
    if (!document.contains("name"))
      document["name"] = "study-" + study.name + (study.reduced ? "-reduced-" : "-") + study.groups[i].label;
    for (const auto& [key, value] : batch_extras.items()) document[key] = value;
    try {
      ids.push_back(executor.start(document));
    } catch (const ValidationError& e) {
      for (std::int64_t id : ids) executor.cancel(id);
      std::vector<ValidationIssue> issues;
      for (const auto& issue : e.issues()) issues.push_back({GroupsAt(study) + std::to_string(i) + issue.pointer, issue.rule, issue.got});
      throw ValidationError(std::move(issues));
    } catch (...) {
      for (std::int64_t id : ids) executor.cancel(id);
      throw;
    }
  }
  return ids;
}

json StudyProgress(ResearchStore& research, const std::vector<std::int64_t>& batch_ids) {
  std::int64_t done = 0, failed = 0, running = 0, total = 0;
  for (std::int64_t id : batch_ids) {
    const auto batch = research.GetBatch(id);
    if (!batch) continue;
    const json progress = BatchJson(*batch, false)["progress"];
    done += progress.value("done", std::int64_t{0});
    failed += progress.value("failed", std::int64_t{0});
    running += progress.value("running", std::int64_t{0});
    total += progress.value("total", std::int64_t{0});
  }
  return {{"done", done}, {"failed", failed}, {"running", running}, {"total", total},
          {"fraction", total ? static_cast<double>(done + failed) / static_cast<double>(total) : 0.0},
          {"batch_ids", batch_ids}};
}

bool WaitForStudyBatches(ResearchStore& research, const StudyExecutor& executor, const std::vector<std::int64_t>& batch_ids,
                         const std::function<void(const json&)>& on_progress, const std::atomic<bool>* cancel,
                         double poll_seconds) {
  bool cancel_sent = false;
  for (;;) {
    if (cancel && cancel->load() && !cancel_sent) {
      for (std::int64_t id : batch_ids) executor.cancel(id);
      cancel_sent = true;
    }
    bool active = false;
    for (std::int64_t id : batch_ids) active = active || executor.is_active(id);
    if (on_progress) on_progress(StudyProgress(research, batch_ids));
    if (!active) return !cancel_sent;
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_seconds));
  }
}

std::vector<StudyGroupResult> CollectStudyResults(const Study& study, ResearchStore& research,
                                                  const std::vector<std::int64_t>& batch_ids) {
  std::vector<StudyGroupResult> groups;
  for (std::size_t g = 0; g < study.groups.size() && g < batch_ids.size(); ++g) {
    StudyGroupResult group;
    group.label = study.groups[g].label;
    group.batch_id = batch_ids[g];
    const auto batch = research.GetBatch(batch_ids[g], true);
    if (!batch) {
      groups.push_back(std::move(group));
      continue;
    }
    for (std::size_t i = 0; i < batch->plan.size(); ++i) {
      StudyMemberResult member;
      member.index = i;
      const BatchMember plan = BatchMember::FromJson(batch->plan[i]);
      member.values = plan.values;
      member.seed = plan.seed;
      member.metrics.assign(study.metrics.size(), std::numeric_limits<double>::quiet_NaN());
      for (const auto& record : batch->members) {
        if (static_cast<std::size_t>(record.index) != i) continue;
        member.run_id = record.run_id;
        member.status = record.run_status;
      }
      if (member.run_id && member.status == "finished") {
        const auto run = research.runs().GetRun(*member.run_id);
        if (run && run->metrics.is_object()) {
          for (std::size_t m = 0; m < study.metrics.size(); ++m) {
            std::string rule;
            const json* value = FindAtPointer(run->metrics, study.metrics[m].pointer, rule);
            if (value && value->is_number()) member.metrics[m] = value->get<double>();
          }
        }
      }
      group.members.push_back(std::move(member));
    }
    groups.push_back(std::move(group));
  }
  return groups;
}

std::string IsoUtc(std::int64_t unix_ms) {
  const std::time_t seconds = static_cast<std::time_t>(unix_ms / 1000);
  std::tm parts{};
  gmtime_r(&seconds, &parts);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &parts);
  return text;
}

json BuildStudyReport(const Study& study, const std::vector<StudyGroupResult>& groups,
                      const std::vector<std::int64_t>& batch_ids, const StudyTiming& timing) {
  json report = {{"study", study.name}, {"paper", study.paper}, {"title", study.title}, {"claim", study.claim},
                 {"where", study.where}, {"preset_claim", study.preset_claim}, {"reduced", study.reduced},
                 {"reduced_note", study.reduced_note}, {"paper_values", study.paper_values},
                 {"assumptions", study.assumptions}, {"notes", study.notes}, {"code_version", CodeVersion()},
                 {"date", IsoUtc(timing.started_at_ms)}, {"started_at_ms", timing.started_at_ms},
                 {"wall_seconds", timing.wall_seconds}, {"executor", timing.executor}, {"batch_ids", batch_ids}};
  json metrics = json::array();
  for (const auto& metric : study.metrics)
    metrics.push_back({{"name", metric.name}, {"pointer", metric.pointer}, {"unit", metric.unit}});
  report["metrics"] = metrics;

  json run_ids = json::array();
  json group_list = json::array();
  for (const auto& group : groups) {
    json statistics = json::object();
    for (std::size_t m = 0; m < study.metrics.size(); ++m) {
      std::vector<double> values;
      for (const auto& member : group.members) values.push_back(member.metrics[m]);
      const SampleSummary s = Summarize(values, 0.95);
      statistics[study.metrics[m].name] = {{"n", s.n}, {"missing", s.nan}, {"mean", JsonNumber(s.mean)},
                                           {"sd", JsonNumber(s.sd)}, {"min", JsonNumber(s.min)},
                                           {"max", JsonNumber(s.max)}, {"median", JsonNumber(s.median)},
                                           {"ci95", {JsonNumber(s.ci_low), JsonNumber(s.ci_high)}}};
    }
    json members = json::array();
    std::size_t failed = 0;
    for (const auto& member : group.members) {
      json values = json::object();
      for (std::size_t m = 0; m < study.metrics.size(); ++m) values[study.metrics[m].name] = JsonNumber(member.metrics[m]);
      if (member.status != "finished") ++failed;
      if (member.run_id) run_ids.push_back(*member.run_id);
      members.push_back({{"index", member.index}, {"run_id", member.run_id ? json(*member.run_id) : json(nullptr)},
                         {"status", member.status}, {"seed", member.seed ? json(*member.seed) : json(nullptr)},
                         {"point", member.values}, {"metrics", values}});
    }
    group_list.push_back({{"label", group.label}, {"batch_id", group.batch_id}, {"members", members},
                          {"runs", group.members.size()}, {"failed", failed}, {"statistics", statistics}});
  }
  report["groups"] = group_list;
  report["run_ids"] = run_ids;

  json verdicts = json::array();
  std::vector<std::string> values;
  bool all_match = true;
  for (const auto& verdict : study.verdicts) {
    json judged = JudgeRule(study, verdict.rule, groups);
    judged["name"] = verdict.name;
    judged["definition"] = verdict.rule;
    judged["expected"] = verdict.expected;
    judged["matches_expected"] = judged["verdict"] == verdict.expected;
    all_match = all_match && judged["matches_expected"].get<bool>();
    values.push_back(judged["verdict"]);
    verdicts.push_back(std::move(judged));
  }
  report["verdicts"] = verdicts;
  // A paper value tied to one of ours ("ours": {"group", "metric", "aggregate"}) shows ours beside it.
  for (auto& value : report["paper_values"]) {
    if (!value.contains("ours") || !value["ours"].is_object()) continue;
    const json& ours = value["ours"];
    const std::string aggregate = ours.value("aggregate", std::string("mean"));
    json rule = {{"rule", "threshold"}, {"group", ours.value("group", std::string())},
                 {"metric", ours.value("metric", std::string())}, {"op", "<="}, {"value", 0}, {"aggregate", aggregate}};
    if (ours.contains("where")) rule["where"] = ours["where"];
    const json judged = JudgeRule(study, rule, groups);
    value["ours_value"] = judged.contains("aggregate_value") ? judged["aggregate_value"] : json(nullptr);
    value["ours_text"] = aggregate + " of " + ours.value("group", std::string()) + " over " +
                         std::to_string(judged.value("n", std::size_t{0})) + " runs";
  }
  report["verdict"] = CombineVerdicts(values);
  report["matches_expected"] = all_match;
  return report;
}

}  // namespace wmrlab
