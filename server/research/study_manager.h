#pragma once
// The server's studies (POST /api/studies; docs/studies.md): Start loads the study file, starts
// one batch per runs group through the BatchManager (or SlurmBatches with "executor": "slurm")
// and records a studies row; one driver thread then waits for each active study's batches,
// collects the metrics, judges the verdicts and stores report.json with the report files in the
// row. At most kMaxActiveStudies run at once (beyond: StudiesBusyError, HTTP 429).

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/research/study_runner.h"
#include "server/research/study_spec.h"
#include "server/research/study_store.h"
#include "server/storage/research_store.h"

namespace wmrlab {

class BatchManager;
class SlurmBatches;

inline constexpr std::size_t kMaxActiveStudies = 4;

class StudiesBusyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class StudyManager {
 public:
  // `slurm` may be null (then "executor": "slurm" is refused).
  StudyManager(ResearchStore& research, BatchManager& batches, SlurmBatches* slurm, std::filesystem::path studies_directory);
  ~StudyManager();  // Shutdown()
  StudyManager(const StudyManager&) = delete;
  StudyManager& operator=(const StudyManager&) = delete;

  struct Started {
    std::int64_t id = 0;
    std::vector<std::int64_t> batch_ids;
    std::size_t total = 0;
  };
  // Throws InputError (no such study), ValidationError (the file's problems, with pointers into
  // it), StudiesBusyError, QueueFullError (the batches' research slots), std::invalid_argument
  // (an executor this server does not have).
  Started Start(const std::string& name, bool reduced, const std::string& executor = "local");
  bool IsActive(std::int64_t id) const;
  bool Cancel(std::int64_t id);
  // GET /api/studies/{id}: the row with progress; with the report once ended.
  std::optional<nlohmann::json> StudyJson(std::int64_t id);
  // GET /api/studies: every study file with its last results (full and reduced).
  nlohmann::json Catalog();
  std::optional<StudyRecord> Record(std::int64_t id) { return studies_.Get(id, true); }
  const std::filesystem::path& directory() const { return directory_; }

  void Shutdown();

 private:
  struct Active {
    std::int64_t id = 0;
    Study study;
    std::vector<std::int64_t> batch_ids;
    StudyExecutor executor;
    std::int64_t started_at_ms = 0;
    std::chrono::steady_clock::time_point begin;
    std::atomic<bool> cancelled{false};
  };
  void DriverLoop();
  void Finish(Active& active);  // driver thread

  ResearchStore& research_;
  BatchManager& batches_;
  SlurmBatches* slurm_;
  std::filesystem::path directory_;
  StudyStore studies_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::int64_t, std::shared_ptr<Active>> active_;
  bool stopping_ = false;
  std::thread driver_;
};

}  // namespace wmrlab
