#pragma once
// Runs a study (server/research/study_spec.h): each runs group is one batch, started through a
// StudyExecutor (the BatchManager here or in `wmrlab study`, or SlurmBatches for
// --executor slurm / "executor": "slurm"), all groups at once; then every member's metrics are
// read from the store, the verdicts judged (server/research/study_verdict.h) and the report
// document built (report.json; docs/studies.md), which server/research/study_report.h renders.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/research/study_spec.h"
#include "server/research/study_verdict.h"
#include "server/storage/research_store.h"

namespace wmrlab {

// How a study's batches run. `start` throws ValidationError (pointers into the batch document),
// QueueFullError or std::runtime_error.
struct StudyExecutor {
  std::string name = "local";
  std::function<std::int64_t(const nlohmann::json& batch_document)> start;
  std::function<bool(std::int64_t batch_id)> is_active;
  std::function<void(std::int64_t batch_id)> cancel;
};

// Starts one batch per group, in order. When one refuses to start, the ones started are
// cancelled and the error rethrown; a ValidationError's pointers then lead into the study file
// (/runs/<i>/... or /reduced/runs/<i>/...).
std::vector<std::int64_t> StartStudyBatches(const Study& study, const StudyExecutor& executor,
                                            const nlohmann::json& batch_extras = nlohmann::json::object());

// The groups' progress added up: {"done", "failed", "running", "total", "fraction", "batch_ids"}.
nlohmann::json StudyProgress(ResearchStore& research, const std::vector<std::int64_t>& batch_ids);

// Blocks until no batch is active (polling every `poll_seconds`); `on_progress` sees
// StudyProgress each round; `cancel` (optional) set cancels the batches. Returns false when
// cancelled.
bool WaitForStudyBatches(ResearchStore& research, const StudyExecutor& executor, const std::vector<std::int64_t>& batch_ids,
                         const std::function<void(const nlohmann::json&)>& on_progress,
                         const std::atomic<bool>* cancel, double poll_seconds = 0.2);

// Every member's metric values, in group order (batch_ids[i] holds group i).
std::vector<StudyGroupResult> CollectStudyResults(const Study& study, ResearchStore& research,
                                                  const std::vector<std::int64_t>& batch_ids);

struct StudyTiming {
  std::int64_t started_at_ms = 0;
  double wall_seconds = 0;
  std::string executor = "local";
};

// report.json: the study's words, verdicts with statistics, per-group per-metric summaries,
// per-member values, paper values, code version, date, run and batch ids, wall time.
nlohmann::json BuildStudyReport(const Study& study, const std::vector<StudyGroupResult>& groups,
                                const std::vector<std::int64_t>& batch_ids, const StudyTiming& timing);

// ISO 8601 UTC of a Unix time in ms ("2026-12-18T01:13:13Z").
std::string IsoUtc(std::int64_t unix_ms);

}  // namespace wmrlab
