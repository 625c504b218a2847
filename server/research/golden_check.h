#pragma once
// Checking a run against a baseline ("golden") run with tolerances (POST /api/runs/{id}/check,
// docs/research-api.md). Per channel: a run sample at time t passes when it lies within
// [lo - allowed, hi + allowed], where lo and hi are the baseline's minimum and maximum over
// [t - time, t + time] (linearly interpolated at the window's ends, so time = 0 compares with the
// baseline interpolated at t) and allowed = abs + rel * max(|lo|, |hi|). A run that ended more
// than `time` before the baseline fails the channel at its end (reason "ended"). Per metric:
// |value - baseline| <= abs + rel * |baseline|. The first violation of each channel is reported.
// Wall-clock quantities (the solve_us channel, the /solver/solve_us_* metrics) differ between
// identical runs and are not checked unless listed.

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "server/storage/store.h"
#include "sim/validation.h"

namespace wmrlab {

struct Tolerance {
  double abs = 1e-9;
  double rel = 1e-9;
  double time = 0;  // s
};

struct CheckSpec {
  std::optional<std::int64_t> baseline;  // default: the golden run of the run's preset
  Tolerance defaults;
  std::map<std::string, Tolerance> channels;
  std::map<std::string, Tolerance> metrics;  // by flattened JSON pointer
  bool only_listed = false;
};

CheckSpec ParseCheckSpec(const nlohmann::json& body, ValidationIssues& issues);

bool IsWallClockChannel(const std::string& channel);
bool IsWallClockMetric(const std::string& pointer);

// The channels the check compares (either given or every common one but wall-clock ones).
std::vector<std::string> CheckedChannels(const CheckSpec& spec, const RunRecord& run, const RunRecord& baseline);

// The report: {"pass", "run_id", "baseline", "channels": [...], "metrics": [...],
// "failed_channels", "failed_metrics"}. `run_series` and `baseline_series` hold "t" first and
// then (at least) the CheckedChannels, full resolution.
nlohmann::json CheckRun(const CheckSpec& spec, const RunRecord& run, const Series& run_series, const RunRecord& baseline,
                        const Series& baseline_series);

}  // namespace wmrlab
