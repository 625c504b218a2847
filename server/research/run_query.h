#pragma once
// The run table's query (issue 12 "Runs"; GET /api/runs?filter=&metrics=&sort=&order=):
// a small filter language compiled to SQL with bound parameters, and the page of runs it
// selects with the metric values asked for.
//
//   controller = rmpc and metrics.errors.position_error.rms < 0.05 and (tag = thesis or tag = ch3)
//
// Fields: id, name, preset, controller, status, note, tag, created (Unix ms, or an ISO date
// "2026-12-18" / "2026-12-18T10:30:00Z", UTC), params.<dotted path into the scenario>,
// metrics.<dotted path into the metrics>. Operators: = != < <= > >= and ~ (substring, ASCII
// case-insensitive). Values: numbers, "quoted" or 'quoted' strings, or bare words
// ([A-Za-z0-9_.:/+-]). `and` binds tighter than `or`; parentheses group. A comparison of a
// JSON value with a number holds only where the value is a number (a diverged run's "NaN"
// never passes `< 0.05` nor `> 0.05`); `!=` holds wherever `=` does not (also for a missing
// value). Bounded: kMaxQueryChars characters, kMaxQueryDepth nested parentheses,
// kMaxQueryComparisons comparisons.

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/storage/store.h"

namespace wmrlab {

inline constexpr std::size_t kMaxQueryChars = 2000;
inline constexpr int kMaxQueryDepth = 16;
inline constexpr int kMaxQueryComparisons = 64;
inline constexpr std::size_t kMaxQueryMetrics = 32;

// A query that does not parse: where (0-based character offset) and what was expected there.
class QueryError : public std::runtime_error {
 public:
  QueryError(std::size_t position, const std::string& message)
      : std::runtime_error(message), position_(position) {}
  std::size_t position() const { return position_; }

 private:
  std::size_t position_;
};

// A column to sort by, or a metric to return: a field name (name, created, ...), params.<path>,
// metrics.<path>, or a JSON pointer (/errors/position_error/rms) into the metrics.
// Throws QueryError (position within `text`) when it names nothing sortable.
struct RunColumn {
  enum class Kind { kColumn, kScenario, kMetric } kind = Kind::kColumn;
  std::string sql_column;  // kColumn: the runs table's column
  std::string json_path;   // kScenario / kMetric: SQLite JSON path ($."a"."b"[0])
};
RunColumn ParseRunColumn(const std::string& text);

struct RunListRequest {
  std::string filter;                    // "" = every run
  std::vector<std::string> metrics;      // as sent; returned under these names
  std::optional<std::string> sort;       // default: id (newest first)
  bool ascending = false;
  // The older exact filters of GET /api/runs, ANDed with the query.
  std::vector<std::string> statuses;
  std::optional<std::string> controller, preset, name_contains;
  int limit = 50;
  int offset = 0;
};

struct RunListRow {
  RunRecord run;                   // summary fields, note and tags
  nlohmann::json metric_values;    // object: metric as asked -> value (null when absent)
};

struct RunListPage {
  std::vector<RunListRow> rows;
  std::int64_t total = 0;  // matching runs, all pages
};

// Throws QueryError for a bad filter (QueryError::position into request.filter), and
// std::invalid_argument naming the parameter ("sort" / "metrics: ...") for a bad sort or metric.
RunListPage ListRunsByQuery(Store& store, const RunListRequest& request);

// Checks the filter only (the same QueryError); for clients that validate as one types.
void CheckRunFilter(const std::string& filter);

}  // namespace wmrlab
