#pragma once
// A run's labels: its name, tags and note (issue 12 "Runs"), their bounds and their rows. The
// name is the runs table's `name` column, the note its `note` column, the tags one row each in
// run_tags (indexed by tag: store_schema.cc, migration 3 -> 4).
//
// Bounds, the same for POST /api/runs, PATCH /api/runs/{id} and `wmrlab run`:
//   name  1..200 characters (bytes of UTF-8)
//   tags  at most 32, each 1..64 characters of [A-Za-z0-9_.:-], no repeats
//   note  at most 10,000 characters

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/storage/sqlite_handle.h"

namespace wmrlab {

class Store;

inline constexpr std::size_t kMaxRunNameBytes = 200;
inline constexpr std::size_t kMaxRunTags = 32;
inline constexpr std::size_t kMaxRunTagBytes = 64;
inline constexpr std::size_t kMaxRunNoteBytes = 10000;

// What is wrong with one label, for the error JSON: the field (a JSON pointer such as /tags/3),
// the value as sent and the rule it breaks.
struct RunLabelProblem {
  std::string field;
  std::string message;
  std::string rule;
};

struct RunLabels {
  std::optional<std::string> name;
  std::optional<std::vector<std::string>> tags;
  std::optional<std::string> note;
  bool empty() const { return !name && !tags && !note; }
};

// Reads and bounds `name`, `tags` and `note` of `body` (a JSON object; other keys are left
// alone). The first problem found, or the labels present.
std::optional<RunLabelProblem> ParseRunLabels(const nlohmann::json& body, RunLabels& labels);
bool IsValidRunTag(const std::string& tag);

// The LIKE pattern (escape character '\\') matching `text` literally anywhere: the runs list's
// `name` filter and the run query's `~`.
std::string ContainsPattern(const std::string& text);

// Inserts the tags of a new run (inside the caller's write transaction).
void InsertRunTags(Database& db, std::int64_t run_id, const std::vector<std::string>& tags);
// The run's tags, sorted.
std::vector<std::string> ReadRunTags(Database& db, std::int64_t run_id);

// Changes the labels present in `labels` of a stored run (any status: a label is not the
// run's data). False when there is no such run. A full disk throws (and marks the store).
bool UpdateRunLabels(Store& store, std::int64_t run_id, const RunLabels& labels);

}  // namespace wmrlab
