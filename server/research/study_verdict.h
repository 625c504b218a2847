#pragma once
// A study's verdict rules (server/research/study_spec.h, docs/studies.md) judged on the metric
// values of its runs: threshold, ranking, paired_difference (t or Wilcoxon, with the statistics
// of server/research/study_stats.h), all, unverifiable, each optionally restricted to the
// members at one grid point ("where"). A run that did not finish contributes NaN: an aggregate
// over it is NaN, which satisfies no comparison, and the reason says how many runs failed.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/research/study_spec.h"

namespace wmrlab {

struct StudyMemberResult {
  std::size_t index = 0;
  std::optional<std::int64_t> run_id;
  std::string status;                              // the run's; "" when it was never created
  nlohmann::json values = nlohmann::json::object();  // the member's grid point: pointer -> value
  std::optional<std::uint64_t> seed;
  std::vector<double> metrics;  // one per Study::metrics, NaN when missing or the run did not finish
};

struct StudyGroupResult {
  std::string label;
  std::int64_t batch_id = 0;
  std::vector<StudyMemberResult> members;
};

// {"name", "rule", "verdict", "reason", ...the rule's statistics}; the caller adds "expected".
nlohmann::json JudgeRule(const Study& study, const nlohmann::json& rule, const std::vector<StudyGroupResult>& groups);

// One verdict out of several: all reproduced -> reproduced; any not_reproduced -> not_reproduced;
// otherwise unverifiable.
std::string CombineVerdicts(const std::vector<std::string>& verdicts);

// The metric names a rule reads (an "all" rule's together), in first-use order.
std::vector<std::string> RuleMetrics(const nlohmann::json& rule);

}  // namespace wmrlab
