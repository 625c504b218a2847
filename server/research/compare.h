#pragma once
// Comparing stored runs (GET /api/compare, docs/research-api.md): scenario differences, the
// parameter axes of the parallel-coordinates and scatter plots, the metric table with the best
// value per column, its CSV and LaTeX forms, and Monte Carlo bands of one channel. Pure
// functions of the runs' records and series; the handler fetches them.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/storage/store.h"

namespace wmrlab {

// The comparison document: ids, runs (summaries with channels and seed), differences,
// parameters, metrics (with best), common_channels. `metric_filter`: pointers to keep (empty:
// all numeric metric leaves).
nlohmann::json CompareRuns(const std::vector<RunRecord>& runs, const std::vector<std::string>& metric_filter);

// One row per run: id, name, status, the differing parameters, then the metrics.
std::string ComparisonCsv(const nlohmann::json& comparison);

// A LaTeX tabular of the same table; the best value of each metric column in \textbf.
std::string ComparisonLatex(const nlohmann::json& comparison);

// Mean, 95 % confidence band of the mean (Student t), min and max of `channel` over the runs'
// series, linearly interpolated on `points` times evenly spread over [0, the longest run's end].
// At each time only runs whose series reach it count (n per point is reported).
nlohmann::json ChannelBands(const std::vector<Series>& series, const std::string& channel, int points);

// Two-sided 97.5 % quantile of Student's t with `dof` degrees of freedom.
double StudentT975(int dof);

}  // namespace wmrlab
