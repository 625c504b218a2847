#pragma once
// The studies table (server/storage/store_schema.cc, "studies"): one row per study run through
// the server (POST /api/studies): its name, whether reduced, status, batch ids and, once ended,
// its verdict, report.json and report files (report.md, report.tex, *.svg), kept in the row so
// that GET /api/studies/{id}/report.md needs no file system. The SQL lives here, beside its use.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/storage/store.h"

namespace wmrlab {

struct StudyRecord {
  std::int64_t id = 0;
  std::string name;
  bool reduced = false;
  std::string status;
  std::string message;
  std::int64_t created_at_ms = 0;
  std::optional<std::int64_t> ended_at_ms;
  std::vector<std::int64_t> batch_ids;
  std::string verdict;     // "" until ended with a report
  nlohmann::json report;   // null until then
  // Filled by Get only (the catalog leaves them out).
  std::map<std::string, std::string> files;
};

class StudyStore {
 public:
  explicit StudyStore(Store& store) : store_(store) {}

  std::int64_t Create(const std::string& name, bool reduced, const std::vector<std::int64_t>& batch_ids);
  void End(std::int64_t id, const std::string& status, const std::string& message, const nlohmann::json& report,
           const std::map<std::string, std::string>& files);
  std::optional<StudyRecord> Get(std::int64_t id, bool with_files);
  // Newest first, without files.
  std::vector<StudyRecord> List(int limit, int offset);
  // The newest row of each (name, reduced) that ended with a report, without files.
  std::vector<StudyRecord> LatestEnded();
  // Rows left running by a previous server: marked interrupted (their batches were, too).
  int MarkInterrupted();

 private:
  Store& store_;
};

}  // namespace wmrlab
